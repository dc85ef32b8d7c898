"""ecospy's native files find libtbb.so.12 from PyPI's tbb package by themselves: the install
script gives ``libecosc.so`` and the ``ecos`` binary a run path to ``<venv>/lib``. No root, no
apt package, no preload, no ``LD_LIBRARY_PATH``: the checks run in ``env -i``, so a system
``libtbb12`` (which a machine may have) could not be what is found."""
import subprocess
import sys
from pathlib import Path

import pytest

from hosm.toolchains import ecos

pytestmark = pytest.mark.tools  # Ecos

CLEAN = ["env", "-i", "PATH=/usr/bin:/bin"]


def _libtbb_line(ldd_output):
    lines = [x for x in ldd_output.splitlines() if "libtbb.so.12" in x]
    assert len(lines) == 1, ldd_output
    return lines[0]


def test_the_venv_has_pypi_libtbb():
    assert ecos.tbb_library_dir() == Path(sys.prefix) / "lib", \
        "run tools/install_external_masters.sh"


@pytest.mark.parametrize("name", ["ecos", "libecosc.so"])
def test_ecospy_elf_files_resolve_the_venv_libtbb_in_a_clean_environment(name):
    elf = ecos.ecos_executable().parent / name
    ldd = subprocess.run([*CLEAN, "ldd", str(elf)], capture_output=True, text=True,
                         check=True).stdout
    line = _libtbb_line(ldd)
    assert str(ecos.tbb_library_dir().resolve()) in str(Path(line.split("=>")[1].split()[0])
                                                           .resolve()), line


def test_import_ecospy_in_a_clean_environment_maps_only_the_venv_libtbb():
    """A plain ``import ecospy`` (no hosm code, no preload) in ``env -i``."""
    code = ("import ecospy\n"
            "print(ecospy.EcosLib.version())\n"
            "maps = open('/proc/self/maps').read().split()\n"
            "print(sorted({p for p in maps if 'libtbb.so' in p}))\n")
    out = subprocess.run([*CLEAN, sys.executable, "-c", code], capture_output=True, text=True,
                         check=True).stdout.splitlines()
    assert out[0].startswith("v" + ecos.ECOSPY_VERSION)
    mapped = eval(out[1], {})  # a list of str
    d = ecos.tbb_library_dir().resolve()
    assert mapped and all(Path(p).resolve().parent == d for p in mapped), mapped


def test_the_ecos_binary_runs_in_a_clean_environment():
    out = subprocess.run([*CLEAN, str(ecos.ecos_executable()), "--version"],
                         capture_output=True, text=True)
    assert out.returncode == 0 and ecos.ECOSPY_VERSION in out.stdout, out.stderr
