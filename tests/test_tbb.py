"""ecospy finds libtbb.so.12 from PyPI's tbb package in this environment (no root, no apt):
hosm.toolchains.masters preloads it for the library and puts it on LD_LIBRARY_PATH for the
ecos binary."""
import ast
import subprocess
import sys
from pathlib import Path

import pytest

from hosm.toolchains import masters

pytestmark = pytest.mark.integration


def test_ecospy_loads_the_venv_libtbb():
    d = masters.tbb_library_dir()
    assert d == Path(sys.prefix) / "lib", "run tools/install_external_masters.sh"
    code = ("from hosm.toolchains import masters\n"
            "ecospy = masters._import_optional('ecospy', 'ecospy', masters._ECOS_EXTRA)\n"
            "print(ecospy.EcosLib.version())\n"
            "maps = open('/proc/self/maps').read().split()\n"
            "print(sorted({p for p in maps if 'libtbb.so' in p}))\n")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         check=True).stdout.splitlines()
    assert out[0].startswith("v" + masters.ECOSPY_VERSION)
    mapped = ast.literal_eval(out[1])  # every libtbb mapped in the process is the venv's
    assert mapped and all(Path(p).parent == d for p in mapped), mapped


def test_the_ecos_binary_runs_with_the_venv_libtbb():
    env = masters.embedded_python_env()
    assert env["LD_LIBRARY_PATH"].split(":")[0] == str(masters.tbb_library_dir())
    exe = masters._ecos_executable()
    ldd = subprocess.run(["ldd", str(exe)], env=env, capture_output=True, text=True).stdout
    line = [x for x in ldd.splitlines() if "libtbb.so.12" in x]
    assert line and str(masters.tbb_library_dir()) in line[0], ldd
    out = subprocess.run([str(exe), "--version"], env=env, capture_output=True, text=True)
    assert out.returncode == 0 and masters.ECOSPY_VERSION in out.stdout
