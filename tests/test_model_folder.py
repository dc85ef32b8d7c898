"""A model is one folder (``fmu_src/<Model>/``): the registry is the folders themselves.

The fast tests check every folder's manifest and what the registry derives from it; the
integration test copies ``fmu_src/TrivialFloor`` under a new name in a copy of the tree,
renames the model inside the folder and nowhere else, and builds, validates and runs both
backends' FMUs of the new model.
"""
import os
import shutil
import subprocess
import sys

import numpy as np
import pytest
from fmpy import read_model_description, simulate_fmu
from fmpy.validation import validate_fmu

from hosm import builder, models
from hosm_core import interface
from hosm_core.components import COMPONENTS, CORE_CLASSES
from hosm_core.errors import ModelError

NAMES = models.names()


def test_every_model_folder_is_a_registered_model():
    folders = sorted(p.name for p in models.root().iterdir()
                     if p.is_dir() and (p / "interface.csv").is_file())
    assert NAMES == folders
    assert sorted(COMPONENTS) == NAMES


@pytest.mark.parametrize("model", NAMES)
def test_the_manifest_names_its_folder_and_a_core_class(model):
    m = models.get(model)
    assert m.name == model and m.description
    assert COMPONENTS[model].__name__ == m.component and m.component in CORE_CLASSES
    assert m.crosscheck is not None, "every model ships a reference result"
    assert set(m.crosscheck["inputs"]) == set(COMPONENTS[model].INPUTS)
    assert set(m.crosscheck["outputs"]) <= set(COMPONENTS[model].OUTPUTS)
    assert m.reference.is_file()


def test_unknown_model_and_malformed_manifest_are_one_line_errors(tmp_path):
    with pytest.raises(ModelError, match=r"unknown model 'Nope': expected one of .*HosmController"):
        models.get("Nope")
    folder = tmp_path / "Bad"
    folder.mkdir()
    (folder / "model.toml").write_text('name = "Other"\ndescription = "x"\n'
                                       'component = "FloorCore"\npythonfmu = "adapter"\n')
    with pytest.raises(ModelError, match=r"name = 'Other': expected the folder's name 'Bad'"):
        interface.read_manifest(folder / "model.toml")
    (folder / "model.toml").write_text('name = "Bad"\ndescription = "x"\n'
                                       'component = "FloorCore"\npythonfmu = "python"\n')
    with pytest.raises(ModelError, match=r"pythonfmu = 'python': expected one of adapter, bare"):
        interface.read_manifest(folder / "model.toml")
    (folder / "model.toml").write_text('name = "Bad"\ndescription = "x"\ncomponent = "F"\n'
                                       'pythonfmu = "adapter"\ncolour = "red"\n')
    with pytest.raises(ModelError, match=r"unknown key\(s\) \['colour'\]"):
        interface.read_manifest(folder / "model.toml")


def _copy_tree_with_a_renamed_floor(src, new):
    """The packages in ``src``, with fmu_src/TrivialFloor copied to fmu_src/<new> and the
    model renamed inside the copied folder only (file contents and names)."""
    for pkg in (builder.CORE, builder.FMU_SRC, builder.ROOT / "hosm"):
        shutil.copytree(pkg, src / pkg.name, ignore=shutil.ignore_patterns("__pycache__"))
    folder = src / "fmu_src" / new
    shutil.copytree(src / "fmu_src" / "TrivialFloor", folder)
    for f in list(folder.iterdir()):
        f.write_text(f.read_text().replace("TrivialFloor", new))
        f.rename(folder / f.name.replace("TrivialFloor", new))
    return folder


@pytest.mark.fmus
def test_a_copied_and_renamed_folder_is_a_new_model_in_both_backends(tmp_path):
    src, out, new = tmp_path / "src", tmp_path / "build", "MyFloor"
    _copy_tree_with_a_renamed_floor(src, new)
    env = dict(os.environ, PYTHONPATH=str(src))
    proc = subprocess.run([sys.executable, "-m", "hosm.cli", "--build-dir", str(out), "build",
                           new, "--platforms", "host"], cwd=tmp_path, env=env,
                          capture_output=True, text=True)
    assert proc.returncode == 0, proc.stderr
    for fmu in (out / f"{new}.fmu", out / "native" / f"{new}.fmu"):
        assert validate_fmu(str(fmu)) == [], fmu
        md = read_model_description(str(fmu))
        assert md.modelName == new and md.coSimulation.modelIdentifier == new
        u = np.array([(0.0, 0.5), (0.05, 0.5), (0.05, -1.5), (0.1, -1.5)],
                     dtype=[("time", float), ("u", float)])
        res = simulate_fmu(str(fmu), stop_time=0.1, output_interval=0.01, input=u,
                           output=["y"])
        assert res["y"][-1] == -1.5 and res["y"][3] == 0.5, fmu
