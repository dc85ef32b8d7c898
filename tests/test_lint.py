"""ruff over the whole tree finds nothing, with the rules of pyproject.toml's [tool.ruff] and
the version pinned in its test extra (a newer ruff may add findings: the pin decides)."""
import re
import subprocess
import sys
import tomllib
from pathlib import Path

REPO = Path(__file__).resolve().parent.parent


def _ruff(*args):
    return subprocess.run([sys.executable, "-m", "ruff", *args], cwd=REPO, capture_output=True,
                          text=True)


def test_ruff_is_the_pinned_version():
    project = tomllib.loads((REPO / "pyproject.toml").read_text(encoding="utf-8"))
    [pin] = [r for r in project["project"]["optional-dependencies"]["test"]
             if r.startswith("ruff")]
    want = re.fullmatch(r"ruff==([\d.]+)", pin).group(1)
    assert _ruff("--version").stdout.split() == ["ruff", want]


def test_ruff_check_is_clean():
    proc = _ruff("check", "--no-cache", "--output-format", "concise", ".")
    assert proc.returncode == 0, proc.stdout + proc.stderr
