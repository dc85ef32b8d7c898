"""``make test``'s groups hold: under ``pytest -n 2 --dist loadgroup`` with this suite's
conftest hook, every test of one ``xdist_group`` runs on one worker (a child pytest on a probe
module of 8 grouped and 8 free tests).

Without the hook (pytest 9.2 with pytest-xdist 3.8, pytest-xdist issue 1386) the grouped
tests are spread over both workers, and each worker builds what the group shares.
"""
import re
import subprocess
import sys
from pathlib import Path

import pytest

CONFTEST = Path(__file__).resolve().parent / "conftest.py"

PROBE = '''
import time
import pytest

@pytest.mark.xdist_group("probe")
@pytest.mark.parametrize("i", range(8))
def test_grouped(i):
    time.sleep(0.05)

@pytest.mark.parametrize("i", range(8))
def test_free(i):
    time.sleep(0.05)
'''


@pytest.mark.integration  # a child pytest with two workers
def test_a_group_runs_on_one_worker(tmp_path):
    (tmp_path / "test_probe.py").write_text(PROBE)
    # the suite's hook alone (its other hooks keep records for the real suite)
    (tmp_path / "conftest.py").write_text(
        "import runpy\n"
        f"pytest_collection_modifyitems = runpy.run_path({str(CONFTEST)!r})"
        "['pytest_collection_modifyitems']\n")
    proc = subprocess.run([sys.executable, "-m", "pytest", "-p", "no:cacheprovider", "-n", "2",
                           "--dist", "loadgroup", "-v", "-W", "ignore", "test_probe.py"],
                          cwd=tmp_path, capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stdout[-2000:] + proc.stderr[-2000:]
    ran = re.findall(r"\[(gw\d)\] \[ *\d+%\] PASSED test_probe\.py::(test_\w+)\[(\d)\]",
                     proc.stdout)
    assert len(ran) == 16, proc.stdout[-2000:]
    grouped = {gw for gw, name, _ in ran if name == "test_grouped"}
    assert len(grouped) == 1, ran
