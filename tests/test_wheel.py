"""The package as users get it: a wheel, installed into a fresh environment, builds the FMUs
from an empty folder and runs them."""
import os
import shutil
import subprocess
import sys
import sysconfig
import zipfile
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parent.parent

pytestmark = pytest.mark.xdist_group("wheel")  # one worker, one wheel


@pytest.fixture(scope="module")
def wheel(tmp_path_factory):
    """(the wheel, pip's output): ``pip wheel`` of the checkout once (build isolation, as a
    user builds it; default verbosity, so that its warnings show).

    The sources are copied first, without ``build/``, ``.venv`` and ``.git``: setuptools builds
    in the source tree's ``build/``, which the suite's other workers fill at the same time (a
    fresh clone's ``make test`` once failed here with ``File exists:
    'build/bdist.linux-x86_64/wheel/hosm-0.1.0.dist-info'``)."""
    out = tmp_path_factory.mktemp("wheels")
    src = tmp_path_factory.mktemp("wheel-src") / "hosm"
    shutil.copytree(REPO, src, ignore=shutil.ignore_patterns(
        ".git", ".venv", "build", "out", "*.egg-info", "__pycache__", ".pytest_cache"))
    (src / "build").mkdir()
    proc = subprocess.run([sys.executable, "-m", "pip", "wheel", "--no-deps", "-w", out, src],
                          cwd=out, capture_output=True, text=True, timeout=900)
    text = proc.stdout + proc.stderr
    assert proc.returncode == 0, text[-3000:]
    (path,) = out.glob("hosm-*.whl")
    return path, text


def _run(cmd, cwd, env=None):
    proc = subprocess.run([str(c) for c in cmd], cwd=cwd, env=env, capture_output=True,
                          text=True, timeout=900)
    assert proc.returncode == 0, f"{cmd} failed:\n{proc.stdout[-3000:]}\n{proc.stderr[-3000:]}"
    return proc.stdout


@pytest.mark.fmus
def test_wheel_installs_into_a_fresh_venv_and_builds_from_an_empty_folder(wheel, tmp_path):
    """pip wheel (with build isolation, as a user builds it), then a new venv whose own
    site-packages holds only the wheel; its dependencies (numpy, fmpy, pythonfmu, ...) come
    from this test's environment through a .pth line (a --system-site-packages of this
    venv: nothing of the checkout is on the path, and the checkout's editable hook is not
    loaded). In an empty folder, `hosm build` writes ./build and `hosm run chain4` runs."""
    wheel, _ = wheel
    names = zipfile.ZipFile(wheel).namelist()
    for needed in ("fmu_src/hosm_fmu_adapter.py", "fmu_src/hosm_fmu_loader.py",
                   "fmu_src/HosmController/interface.csv",
                   "fmu_src/HosmController/model.toml", "fmu_src/HosmController/model.c",
                   "fmu_src/TrivialFloor/trivial_floor_fmu.py",
                   "fmu_src/KinematicCar/README.md", "fmu_src/KinematicCar/model.py",
                   "hosm_core/component.py",
                   "hosm/scenarios/car3.toml", "hosm/builder/pythonfmu.py",
                   "hosm/cmaster/cmaster.c", "hosm/cmaster/fmi2_load.h"):
        assert needed in names, needed

    venv = tmp_path / "venv"
    _run([sys.executable, "-m", "venv", "--without-pip", venv], cwd=tmp_path)
    py = venv / "bin" / "python"
    site = Path(_run([py, "-c", "import sysconfig; print(sysconfig.get_paths()['purelib'])"],
                     cwd=tmp_path).strip())
    (site / "deps_from_test_env.pth").write_text(sysconfig.get_paths()["purelib"] + "\n")
    _run([sys.executable, "-m", "pip", "--python", py, "install", "-q", "--no-deps", wheel],
         cwd=tmp_path)

    empty = tmp_path / "empty"
    empty.mkdir()
    env = {k: v for k, v in os.environ.items() if k != "PYTHONPATH"}
    where = _run([py, "-c", "import hosm, hosm_core, fmu_src; print(hosm.__file__, "
                  "hosm_core.__file__, fmu_src.__file__)"], cwd=empty, env=env).split()
    assert all(Path(w).is_relative_to(site) for w in where), where

    hosm = venv / "bin" / "hosm"
    # this machine's native binaries: the tests pay for every platform once (conftest)
    out = _run([hosm, "build", "--quiet", "--platforms", "host"], cwd=empty, env=env)
    for model in ("HosmController", "KinematicCar", "IntegratorChain", "TrivialFloor"):
        assert (empty / "build" / f"{model}.fmu").is_file(), out
    out = _run([hosm, "run", "chain4", "--tau", "1e-2", "--no-build", "--quiet"], cwd=empty,
               env=env)
    assert "chain4: tau = 0.01 s" in out and "through the FMUs" in out, out
    assert (empty / "out" / "chain4" / "summary.json").is_file()
    # the C master that hosm bench and the gain search run, from site-packages: car3's
    # native FMUs under it for 100 steps
    out = _run([py, "-c", "import sys, hosm.cmaster as m; "
                "assert m.SOURCE.is_relative_to(sys.argv[1]); "
                "r = m.run([m.car3_system('build', build=False)], 100, repeats=1); "
                "print(r['car3-cmaster-native'].results)", site], cwd=empty, env=env)
    assert out.startswith("[") and "nan" not in out, out


@pytest.mark.integration  # pip wheel
def test_building_the_wheel_prints_no_package_would_be_ignored(wheel):
    """The model folders are declared as packages of their data files (pyproject.toml), so
    setuptools has nothing to guess: pip wheel (build isolation, default verbosity) prints no
    "Package would be ignored" and no other setuptools warning about our packages, and the
    wheel still carries every model folder's files."""
    wheel, out = wheel
    assert "would be ignored" not in out, out[-3000:]
    assert "fmu_src." not in out, out[-3000:]   # no warning naming one of our folders
    names = set(zipfile.ZipFile(wheel).namelist())
    from hosm import models
    for model in models.names():
        for f in ("interface.csv", "model.toml", "README.md", f"{model}_ref.csv"):
            if (REPO / "fmu_src" / model / f).is_file():
                assert f"fmu_src/{model}/{f}" in names, (model, f)
    assert {"fmu_src/native/hosm_model.h", "hosm/scenarios/car3-output.toml"} <= names
