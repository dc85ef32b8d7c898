"""Every command and Python snippet of the documentation runs (integration).

The pages of ``docs/`` (the site's hand-written pages) and ``README.md`` hold fenced
blocks: ``sh`` blocks are commands, run in order in one bash shell each with ``set -e``;
``console`` blocks are a command after ``$ `` and its output, which must be printed exactly;
``python`` blocks run as scripts. Each runs in a scratch folder in which ``build`` is the
session's freshly built FMUs (both backends, the layout of ``hosm build``) and the venv's
``bin`` is first on PATH, so ``hosm``, ``fmpy`` and ``python`` are the project's.

A block that cannot run here (minutes long, a server, another platform's shell) says so in
an HTML comment right above it: ``<!-- illustrative: why, and which test covers it -->``.
The fast tier checks that such blocks are few and give a reason, and that every Python
block compiles.
"""
import os
import re
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parent.parent
DOCS = REPO / "docs"
#: at most this many illustrative-only blocks in all the pages
MAX_ILLUSTRATIVE = 8

_FENCE = re.compile(r"(?P<note><!--\s*illustrative:(?P<why>.*?)-->\s*\n)?"
                    r"^(?P<indent>[ ]*)```(?P<lang>[\w-]+)[^\n]*\n(?P<body>.*?)^(?P=indent)```",
                    re.M | re.S)


def blocks():
    """(page, line, language, code, illustrative reason or None) of every fenced block."""
    out = []
    for path in [REPO / "README.md", *sorted(DOCS.rglob("*.md"))]:
        text = path.read_text(encoding="utf-8")
        for m in _FENCE.finditer(text):
            indent = len(m["indent"])
            code = "\n".join(line[indent:] for line in m["body"].split("\n"))
            line = text.count("\n", 0, m.start("indent")) + 1
            why = m["why"].strip() if m["note"] else None
            out.append((path.relative_to(REPO).as_posix(), line, m["lang"], code, why))
    return out


BLOCKS = blocks()
RUN = [b for b in BLOCKS if b[2] in ("sh", "console", "python") and b[4] is None]


def test_illustrative_blocks_are_few_and_say_why():
    marked = [b for b in BLOCKS if b[4] is not None]
    assert len(marked) <= MAX_ILLUSTRATIVE, [f"{p}:{n}" for p, n, *_ in marked]
    assert all(len(why) > 20 for *_, why in marked)


def test_every_python_block_compiles():
    for page, line, lang, code, _ in BLOCKS:
        if lang == "python":
            compile(code, f"{page}:{line}", "exec")


def test_there_are_blocks_to_run():
    langs = {b[2] for b in RUN}
    assert {"sh", "console", "python"} <= langs


@pytest.fixture(scope="module")
def scratch(fmu_dir, tmp_path_factory):
    """A folder whose ``build`` is a copy of the session's FMUs plus what ``hosm build`` adds
    (the SSP files): the layout of a checkout after ``hosm build``."""
    d = tmp_path_factory.mktemp("docblocks")
    shutil.copytree(fmu_dir, d / "build")
    proc = subprocess.run([str(Path(sys.executable).parent / "hosm"), "--quiet", "--build-dir",
                           str(d / "build"), "build"], capture_output=True, text=True)
    assert proc.returncode == 0, proc.stderr
    assert (d / "build" / "native" / "Car3.ssp").is_file()
    return d


def _env():
    venv_bin = str(Path(sys.executable).parent)
    return dict(os.environ, PATH=venv_bin + os.pathsep + os.environ.get("PATH", ""),
                MPLBACKEND="Agg", PYTHONPATH=str(REPO))


@pytest.mark.fmus
@pytest.mark.xdist_group("all_platforms")  # one scratch build (conftest)
@pytest.mark.parametrize("block", RUN, ids=[f"{p}:{n}" for p, n, *_ in RUN])
def test_block_runs(block, scratch, tmp_path):
    page, line, lang, code, _ = block
    work = tmp_path / "w"
    work.mkdir()
    (work / "build").symlink_to(scratch / "build", target_is_directory=True)
    where = f"{page}:{line}"
    if lang == "python":
        proc = subprocess.run([sys.executable, "-c", code], cwd=work, env=_env(),
                              capture_output=True, text=True, timeout=600)
        assert proc.returncode == 0, f"{where}\n{proc.stderr[-3000:]}"
    elif lang == "sh":
        proc = subprocess.run(["bash", "-e", "-o", "pipefail", "-c", code], cwd=work,
                              env=_env(), capture_output=True, text=True, timeout=600)
        assert proc.returncode == 0, f"{where}\n{proc.stdout[-1500:]}\n{proc.stderr[-3000:]}"
    else:
        for command, expected in _console(code):
            proc = subprocess.run(["bash", "-e", "-c", command], cwd=work, env=_env(),
                                  capture_output=True, text=True, timeout=600)
            assert proc.returncode == 0, f"{where}: {command}\n{proc.stderr[-3000:]}"
            assert proc.stdout.rstrip("\n") == expected, f"{where}: {command}"


def _console(code):
    """(command, expected output) of each ``$ `` line of a console block."""
    out, current = [], None
    for line in code.rstrip("\n").split("\n"):
        if line.startswith("$ "):
            current = [line[2:], []]
            out.append(current)
        elif current is not None:
            current[1].append(line)
    return [(c, "\n".join(lines)) for c, lines in out]
