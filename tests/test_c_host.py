"""The FMUs in a C host of our own (``tests/chost/host.c``), which loads an FMU with dlopen as
a C tool does, in many fresh processes: the exit path of pythonfmu 0.7.0's runtime.

Each process instantiates one FMU (default parameters), sets up at t = 0, initializes, steps
300 steps of 1 ms with every Real input at 0.1 sin(t), terminates and then either frees the
instance and closes the library (``free``) or does not (``nofree``), and exits. Before
``guard_exit`` (``fmu_src/pythonfmu_workarounds.py``), a pythonfmu FMU that imports numpy aborted this
host at ``exit()`` ("free(): corrupted unsorted chunks", SIGABRT) in nearly every run; see
``docs/pythonfmu-exit-report.md``. The pythonfmu FMUs run with the environment of the README's
C-host section (``embedded_python_env``: libpython preloaded, PYTHONHOME, PYTHONPATH), the
native ones with ``PATH`` only.

Asserted per FMU and mode over :data:`RUNS` processes, two at a time: every process exits 0
after printing its result line, and the sum of |outputs| after the last step is the same in
every run and the same digits for the pythonfmu and the native FMU (the backends are equal bit
for bit).

Why :data:`RUNS` = 20 processes per FMU and mode catch the defect: before ``guard_exit``,
this host aborted in 50 of 50 ``nofree`` runs of each numpy FMU. A regression that brings
back even a quarter of that rate passes 20 runs with probability 0.75^20 = 0.3 %. The
``free`` mode aborted in none of 50 runs even then; its runs check that freeing the instance
and closing the library stays clean, and a path that breaks that does so in every run.
``-n 50`` below is the longer count the README's figures were measured with.
Cost on the 2-core machine: 200 pythonfmu processes (about 0.2 s of CPU each for
TrivialFloor, 0.3 to 0.45 s for the FMUs that import numpy); 50 a mode took 500, 154 s of CPU
for the module.

``python tests/test_c_host.py BUILD_DIR [-n RUNS]`` prints the same counts for any build folder
(for a before/after comparison).
"""
import collections
import concurrent.futures
import re
import subprocess
import sys
import zipfile
from pathlib import Path

import pytest

from hosm import cmaster
from hosm.builder import native

pytestmark = [pytest.mark.fmus, pytest.mark.tools]  # gcc

HERE = Path(__file__).resolve().parent
SOURCE = HERE / "chost" / "host.c"
MODELS = ("HosmController", "KinematicCar", "IntegratorChain", "RobustDifferentiator",
          "TrivialFloor")
MODES = ("free", "nofree")
RUNS = 20
STEPS = 300
NATIVE_ENV = {"PATH": "/usr/bin:/bin"}
LINE = re.compile(r"ok (\w+) steps=(\d+) outputs=(\d+) sum=(\S+)")


def compile_host(dest):
    """``tests/chost/host.c`` compiled with the project's C flags into ``dest/host``."""
    exe = Path(dest) / "host"
    cmd = ["gcc", "-std=c99", "-O2", "-Wall", "-Wextra", "-Werror", "-pedantic", "-I",
           str(cmaster.HOST_LIBRARY.parent), "-I", str(native.fmi_headers_dir()), str(SOURCE),
           "-ldl", "-lm", "-o", str(exe)]
    proc = subprocess.run(cmd, capture_output=True, text=True)
    assert proc.returncode == 0, proc.stderr
    return exe


def extract(fmu, dest):
    with zipfile.ZipFile(fmu) as z:
        z.extractall(dest)
    return Path(dest)


def _one(cmd, env):
    try:
        p = subprocess.run(cmd, env=env, capture_output=True, text=True, timeout=120,
                           stdin=subprocess.DEVNULL)
        return p.returncode, p.stdout, p.stderr
    except subprocess.TimeoutExpired as exc:
        return "timeout", exc.stdout or "", exc.stderr or ""


def run_many(host, unzipdir, mode, runs, env, jobs=2):
    """``runs`` fresh processes of the host on ``unzipdir``, ``jobs`` at a time: a list of
    (exit status, stdout, stderr)."""
    cmd = [str(host), mode, str(unzipdir), str(STEPS)]
    with concurrent.futures.ThreadPoolExecutor(jobs) as pool:
        return list(pool.map(lambda _: _one(cmd, env), range(runs)))


def summary(results):
    """(exit statuses counted, the set of result lines' sums, a sample of a bad run)."""
    codes = collections.Counter(rc for rc, _, _ in results)
    sums = set()
    bad = None
    for rc, out, err in results:
        m = LINE.fullmatch(out.strip())
        if m:
            sums.add(m.group(4))
        if rc != 0 or not m:
            bad = bad or f"exit status {rc}\n{out[-500:]}\n{err[-1500:]}"
    return codes, sums, bad


def python_env():
    from hosm.toolchains.common import embedded_python_env
    return embedded_python_env()


@pytest.fixture(scope="module")
def host(tmp_path_factory):
    return compile_host(tmp_path_factory.mktemp("chost"))


@pytest.fixture(scope="module")
def native_sums(host, fmu_dir, tmp_path_factory):
    """The result line's sum of each native FMU in the C host (one run each)."""
    from hosm import backends
    sums = {}
    for model in MODELS:
        d = extract(backends.fmu_dir(fmu_dir, "native") / f"{model}.fmu",
                    tmp_path_factory.mktemp(f"native_{model}"))
        codes, found, bad = summary(run_many(host, d, "free", 1, NATIVE_ENV))
        assert bad is None, bad
        sums[model] = found.pop()
    return sums


@pytest.mark.importer("c-host", backend="python", what="tests/chost/host.c (dlopen, 300 "
                       "steps, exit) in fresh processes: the results, and no abort at exit")
@pytest.mark.parametrize("model", MODELS)
def test_pythonfmu_fmu_never_aborts_a_c_host_at_exit(host, fmu_dir, native_sums, model,
                                                     tmp_path):
    d = extract(fmu_dir / f"{model}.fmu", tmp_path / model)
    env = python_env()
    for mode in MODES:
        codes, sums, bad = summary(run_many(host, d, mode, RUNS, env))
        assert codes == {0: RUNS}, f"{model} {mode}: exit statuses {dict(codes)}; {bad}"
        assert sums == {native_sums[model]}, (model, mode, sums, native_sums[model])


@pytest.mark.importer("c-host", backend="native", what="tests/chost/host.c (dlopen, 300 "
                       "steps, exit) in fresh processes: the results, and no abort at exit")
@pytest.mark.parametrize("model", MODELS)
def test_native_fmu_never_aborts_a_c_host_at_exit(host, fmu_dir, native_sums, model, tmp_path):
    from hosm import backends
    d = extract(backends.fmu_dir(fmu_dir, "native") / f"{model}.fmu", tmp_path / model)
    for mode in MODES:
        codes, sums, bad = summary(run_many(host, d, mode, RUNS, NATIVE_ENV))
        assert codes == {0: RUNS}, f"{model} {mode}: exit statuses {dict(codes)}; {bad}"
        assert sums == {native_sums[model]}


def main(argv=None):
    import argparse
    import tempfile
    ap = argparse.ArgumentParser(description="exit statuses of the C host, per FMU and mode")
    ap.add_argument("build_dir", type=Path)
    ap.add_argument("-n", type=int, default=RUNS, help="processes per FMU and mode")
    args = ap.parse_args(argv)
    with tempfile.TemporaryDirectory(prefix="hosm_chost_") as tmp:
        exe = compile_host(tmp)
        for backend, folder, env in (("python", args.build_dir, python_env()),
                                     ("native", args.build_dir / "native", NATIVE_ENV)):
            for model in MODELS:
                d = extract(folder / f"{model}.fmu", Path(tmp) / backend / model)
                for mode in MODES:
                    codes, sums, _ = summary(run_many(exe, d, mode, args.n, env))
                    print(f"{backend:6} {model:20} {mode:6} exit statuses {dict(codes)} "
                          f"sums {sorted(sums)}", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
