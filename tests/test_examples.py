"""Every script in examples/ runs, from a fresh build, and prints what it claims.

Each example is run as a user runs it (a subprocess, in a scratch folder, on the FMUs of the
session's build), and the figure it prints is parsed and asserted.
"""
import re
import subprocess
import sys
from pathlib import Path

import pytest

from hosm import scenario as sc

EXAMPLES = Path(__file__).resolve().parent.parent / "examples"

pytestmark = pytest.mark.integration


def run_example(name, *args, cwd):
    proc = subprocess.run([sys.executable, str(EXAMPLES / name), *args], cwd=cwd,
                          capture_output=True, text=True, timeout=600)
    assert proc.returncode == 0, proc.stderr[-2000:]
    return proc.stdout


def figures(stdout, label):
    """The floats printed after ``label`` on each line that has it."""
    return [float(m.group(1)) for m in re.finditer(rf"{re.escape(label)}\s*([-+0-9.eE]+)", stdout)]


def test_car3_in_plain_fmpy_reproduces_the_paper_row(fmu_dir, tmp_path):
    out = run_example("car3_plain_fmpy.py", "--build-dir", str(fmu_dir), cwd=tmp_path)
    ours = [float(m) for m in re.findall(r"\|sigma\^\(\d\)\|: ([-+0-9.eE]+)", out)]
    s = sc.load("car3")
    paper = s.paper_values()
    assert len(ours) == 3
    for o, p in zip(ours, paper):
        assert 1 / 3 <= o / p <= 3, (o, p)
    # the same loop as the project's master: the same figures, to the 3 digits printed
    master = sc.accuracy(sc.run_fmus(s, fmu_dir), s)
    assert [float(f"{m:.3g}") for m in master] == ours
    assert (tmp_path / "car3_sigma.png").stat().st_size > 10_000
