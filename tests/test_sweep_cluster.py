"""Sweeps on a cluster started as users start one: ``dask scheduler`` and two ``dask worker``
processes (each with its nanny) on 127.0.0.1, the sweep reaching it by --scheduler.

- a Monte Carlo of chain4 through the native FMUs, uninterrupted: every row ok, and the
  workers, warm, never imported matplotlib;
- the same sweep with a worker process killed (SIGKILL) while it runs a chunk of points: its
  nanny restarts it, the scheduler runs the chunk again, the sweep completes, the rows
  written before the kill stay as they were, and the results equal the uninterrupted run,
  with no point lost and none written twice.
"""
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from hosm import builder, sweep
from helpers.sweep_faults import WorkerKiller

pytestmark = pytest.mark.fmus

DASK = Path(sys.executable).parent / "dask"
SAME = ("id", "overrides", "sample", "status", "sup", "convergence_time", "converged", "r")


def _start(args, log):
    """A process in its own session, so that it and its children end together."""
    return subprocess.Popen([str(DASK), *args], stdout=log, stderr=subprocess.STDOUT,
                            stdin=subprocess.DEVNULL, start_new_session=True)


def _stop(proc):
    if proc.poll() is None:
        os.killpg(proc.pid, signal.SIGTERM)
        try:
            proc.wait(timeout=20)
        except subprocess.TimeoutExpired:
            os.killpg(proc.pid, signal.SIGKILL)
            proc.wait()


@pytest.fixture(scope="module")
def scheduler(tmp_path_factory):
    """The address of a scheduler with two worker processes (two ``dask worker`` commands,
    one thread each)."""
    d = tmp_path_factory.mktemp("cluster")
    file = d / "scheduler.json"
    log = open(d / "cluster.log", "w")
    procs = [_start(["scheduler", "--host", "127.0.0.1", "--port", "0", "--no-dashboard",
                     "--scheduler-file", str(file)], log)]
    try:
        deadline = time.monotonic() + 60
        while not file.is_file() and time.monotonic() < deadline:
            assert procs[0].poll() is None, (d / "cluster.log").read_text()
            time.sleep(0.2)
        address = json.loads(file.read_text())["address"]
        for _ in range(2):
            procs.append(_start(["worker", address, "--nthreads", "1", "--host", "127.0.0.1",
                                 "--no-dashboard"], log))
        from distributed import Client
        with Client(address, timeout=30) as c:
            c.wait_for_workers(2, timeout=60)
        yield address
    finally:
        for p in reversed(procs):
            _stop(p)
        log.close()


@pytest.fixture(scope="module")
def build_dir(tmp_path_factory):
    path = tmp_path_factory.mktemp("fmus")
    builder.ensure(path)
    return path


def _lines(path):
    return [json.loads(x) for x in Path(path).read_text().splitlines() if x.strip()]


def _same(row):
    return {k: row[k] for k in SAME}


def test_a_worker_process_killed_mid_sweep_on_a_started_cluster(scheduler, build_dir,
                                                               tmp_path):
    # chain4 (tau = 1e-2, 1200 steps, window [10, 12]), x(0) in [0.5, 1.5]
    p = sweep.plan("chain4", samples=40, perturb=["plant.x0_0=0.5:1.5"])
    reference = sweep.run_sweep(p, tmp_path / "reference", scheduler=scheduler,
                                build_dir=build_dir, quiet=True, backend="native")
    assert reference.cluster and scheduler in reference.cluster
    assert all(r["status"] == "ok" and r["converged"] for r in reference.rows.values())
    from distributed import Client
    with Client(scheduler, timeout=30) as c:   # warm, and no figure drawn: no matplotlib
        assert set(c.run(lambda: "matplotlib" in sys.modules).values()) == {False}

    kill_a_busy_worker = WorkerKiller()
    killed = kill_a_busy_worker.killed
    out = tmp_path / "killed"
    report = sweep.run_sweep(p, out, scheduler=scheduler, build_dir=build_dir, quiet=True,
                             backend="native", on_result=kill_a_busy_worker)
    assert killed, "no result came while a worker had a point in flight: nothing was killed"
    assert killed["in_flight"] >= 1
    written = _lines(out / sweep.RESULTS)
    assert sorted(r["id"] for r in written) == sorted(q.id for q in p.points)  # no loss, no dup
    before = kill_a_busy_worker.written
    assert [r["id"] for r in written[:len(before)]] == before      # kept as written
    # every point equals its reference run, but for one the issue allows "marked failed": a
    # point of the killed worker's that Dask gave up on, its message saying so (a fresh clone's
    # make test once had one such row, with the suite's other worker loading the cores)
    ours, theirs = report.ordered(), reference.ordered()
    failed = [r for r in ours if r["status"] == "failed"]
    assert len(failed) <= killed["in_flight"], [r["message"] for r in failed]
    assert all("worker process died" in r["message"] for r in failed), \
        [r["message"] for r in failed]
    assert [_same(r) for r in ours if r["status"] == "ok"] == \
        [_same(t) for r, t in zip(ours, theirs) if r["status"] == "ok"]
    assert len(ours) == len(theirs)
    # the killed worker's pid is gone and its nanny started another: still two workers
    with Client(scheduler, timeout=30) as c:
        c.wait_for_workers(2, timeout=60)
        pids = set(c.run(os.getpid).values())
    assert killed["pid"] not in pids and len(pids) == 2
