"""A model is one folder (``fmu_src/<Model>/``): the registry is the folders themselves.

The fast tests check every folder's manifest and what the registry derives from it; the
integration tests copy a model folder under a new name in a copy of the tree and edit that
folder and nowhere else: ``TrivialFloor`` renamed, and ``LinearPlant`` renamed with one
equation changed in both languages (``model.py`` and ``model.c``), built, validated and run in
both backends and both FMI versions against the reference the copy's folder computes.
"""
import os
import re
import shutil
import subprocess
import sys

import numpy as np
import pytest
from fmpy import read_model_description, simulate_fmu
from fmpy.validation import validate_fmu

from hosm import builder, models
from hosm_core.component import Component
from hosm_core.errors import ModelError

NAMES = models.names()


def test_every_model_folder_is_a_registered_model():
    folders = sorted(p.name for p in models.root().iterdir()
                     if p.is_dir() and (p / "interface.csv").is_file())
    assert NAMES == folders


@pytest.mark.parametrize("model", NAMES)
def test_the_manifest_names_its_folder_and_model_py_its_component(model):
    m = models.get(model)
    assert m.name == model and m.description
    cls = m.component
    assert issubclass(cls, Component) and cls.__name__ == cls.MODEL == model
    assert cls.__module__ == f"fmu_src.{model}.model" and m.model_py.is_file()
    assert m.crosscheck is not None, "every model ships a reference result"
    assert set(m.crosscheck["inputs"]) == set(cls.INPUTS)
    assert set(m.crosscheck["outputs"]) <= set(cls.OUTPUTS)
    assert m.reference.is_file()


def test_unknown_model_and_malformed_manifest_are_one_line_errors(tmp_path):
    with pytest.raises(ModelError, match=r"unknown model 'Nope': expected one of .*HosmController"):
        models.get("Nope")
    folder = tmp_path / "Bad"
    folder.mkdir()
    (folder / "model.toml").write_text('name = "Other"\ndescription = "x"\n'
                                       'pythonfmu = "adapter"\n')
    with pytest.raises(ModelError, match=r"name = 'Other': expected the folder's name 'Bad'"):
        models.read_manifest(folder / "model.toml")
    (folder / "model.toml").write_text('name = "Bad"\ndescription = "x"\n'
                                       'pythonfmu = "python"\n')
    with pytest.raises(ModelError, match=r"pythonfmu = 'python': expected one of adapter, bare"):
        models.read_manifest(folder / "model.toml")
    (folder / "model.toml").write_text('name = "Bad"\ndescription = "x"\n'
                                       'pythonfmu = "adapter"\ncolour = "red"\n')
    with pytest.raises(ModelError, match=r"unknown key\(s\) \['colour'\]"):
        models.read_manifest(folder / "model.toml")


def _copy_tree_with_a_renamed_model(src, old, new):
    """The packages in ``src``, with fmu_src/<old> copied to fmu_src/<new> and the model
    renamed inside the copied folder only (file contents and names; ``hosm_core``'s classes
    of the same name, ``linear.LinearPlant``, keep theirs)."""
    for pkg in (builder.CORE, builder.FMU_SRC, builder.ROOT / "hosm"):
        shutil.copytree(pkg, src / pkg.name, ignore=shutil.ignore_patterns("__pycache__"))
    folder = src / "fmu_src" / new
    shutil.copytree(src / "fmu_src" / old, folder, ignore=shutil.ignore_patterns("__pycache__"))
    for f in list(folder.iterdir()):
        f.write_text(re.sub(rf"(?<!linear\.)\b{old}\b", new, f.read_text()))
        f.rename(folder / f.name.replace(old, new))
    return folder


def _hosm(src, cwd, *args):
    """Run ``python -m`` with ``args`` on the tree copied into ``src``; its stderr on failure."""
    proc = subprocess.run([sys.executable, "-m", *args], cwd=cwd, capture_output=True,
                          text=True, env=dict(os.environ, PYTHONPATH=str(src)))
    assert proc.returncode == 0, proc.stderr
    return proc.stdout


@pytest.mark.fmus
def test_a_copied_and_renamed_folder_is_a_new_model_in_both_backends(tmp_path):
    src, out, new = tmp_path / "src", tmp_path / "build", "MyFloor"
    _copy_tree_with_a_renamed_model(src, "TrivialFloor", new)
    _hosm(src, tmp_path, "hosm.cli", "--build-dir", str(out), "build", new, "--platforms",
          "host")
    for fmu in (out / f"{new}.fmu", out / "native" / f"{new}.fmu"):
        assert validate_fmu(str(fmu)) == [], fmu
        md = read_model_description(str(fmu))
        assert md.modelName == new and md.coSimulation.modelIdentifier == new
        u = np.array([(0.0, 0.5), (0.05, 0.5), (0.05, -1.5), (0.1, -1.5)],
                     dtype=[("time", float), ("u", float)])
        res = simulate_fmu(str(fmu), stop_time=0.1, output_interval=0.01, input=u,
                           output=["y"])
        assert res["y"][-1] == -1.5 and res["y"][3] == 0.5, fmu


def _edit(path, old, new):
    text = path.read_text()
    assert text.count(old) == 1, (path, old)
    path.write_text(text.replace(old, new))


@pytest.mark.fmus
def test_a_copied_plant_with_a_changed_equation_builds_and_runs_in_both_backends(tmp_path):
    """LinearPlant copied to MyPlant, and its input entering at half strength, x' = A x +
    B (u/2 + d), written once in model.py and once in model.c: nothing else edited, the
    copy's README table and reference MyPlant_ref.csv regenerated by ``python -m
    hosm.modeldocs``, then ``hosm build MyPlant``. Each FMU (pythonfmu, native FMI 2.0 and
    3.0) validates and, under fmpy.simulate_fmu on the manifest's experiment (u = cos t
    sampled and held, h = 0.01 s, 0..10 s), gives the copy's reference bit for bit; from rest
    with no disturbance and no reference the plant is linear, so halving u halves every
    output exactly: the reference is LinearPlant's times 0.5, bit for bit."""
    src, out, new = tmp_path / "src", tmp_path / "build", "MyPlant"
    folder = _copy_tree_with_a_renamed_model(src, "LinearPlant", new)
    _edit(folder / "model.py", 'self.plant.advance(inputs["u"], tau, t)',
          'self.plant.advance(0.5 * inputs["u"], tau, t)')
    _edit(folder / "model.c", "double u = v[VR_u], z[LP_AUG]",
          "double u = 0.5 * v[VR_u], z[LP_AUG]")
    _hosm(src, tmp_path, "hosm.modeldocs")
    _hosm(src, tmp_path, "hosm.cli", "--build-dir", str(out), "--quiet", "build", new,
          "--platforms", "host")

    ref = np.genfromtxt(folder / f"{new}_ref.csv", delimiter=",", names=True)
    theirs = np.genfromtxt(models.get("LinearPlant").reference, delimiter=",", names=True)
    case = models.read_manifest(folder / "model.toml")["crosscheck"]
    assert case["inputs"] == {"u": "cos(t)"} and ref.dtype.names == ("time", *case["outputs"])
    for name in case["outputs"]:
        np.testing.assert_array_equal(ref[name], 0.5 * theirs[name], err_msg=name)
    assert abs(ref["y"][-1] - 0.5 * -1.78079) < 1e-5  # LinearPlant's y(10 s), halved

    t = ref["time"]
    u = np.array(list(zip(t, np.cos(t))), dtype=[("time", float), ("u", float)])
    fmus = [out / f"{new}.fmu", out / "native" / f"{new}.fmu", out / "native" / "fmi3" /
            f"{new}.fmu"]
    for fmu in fmus:
        assert validate_fmu(str(fmu)) == [], fmu
        md = read_model_description(str(fmu))
        assert md.modelName == new and md.coSimulation.modelIdentifier == new
        res = simulate_fmu(str(fmu), stop_time=case["stop"], output_interval=case["step"],
                           input=u, output=list(case["outputs"]))
        for name in case["outputs"]:
            np.testing.assert_array_equal(res[name], ref[name], err_msg=f"{fmu}: {name}")
