"""Sweeps on Dask (hosm.sweep): a real LocalCluster with 2 worker processes, real FMUs.

- the planner: products, canonical ids, seeded draws, bad input (fast, no cluster);
- the tau sweep of chain4: log-log slopes within 0.5 of Levant's r - j = 4 - j;
- a worker killed mid-sweep loses and duplicates nothing: results equal the uninterrupted run;
- a point whose FMU crashes its process is one failed row (warm: its worker died twice, with
  --isolate: its child), and every other point's row equals the point run alone;
- an interrupted sweep resumed with --resume reruns no finished point;
- the CLI: bad input is one line on stderr and a non-zero exit.
"""
import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

from hosm import builder, sweep
from helpers.sweep_faults import CRASH_D0, WorkerKiller, crashing_plant

pytestmark = [pytest.mark.fmus, pytest.mark.xdist_group("sweep")]  # one worker: the module fixtures once (conftest)

REPO = Path(__file__).resolve().parent.parent
# horizon 12 s, window [10, 12] (the paper's), every tau divides 12
TAUS = "1e-2,5e-3,4e-3,3e-3,2e-3"
SAME = ("id", "overrides", "sample", "status", "sup", "convergence_time", "converged", "r")


@pytest.fixture(scope="module")
def build_dir(tmp_path_factory):
    path = tmp_path_factory.mktemp("fmus")
    builder.ensure(path)
    return path


@pytest.fixture(scope="module")
def client():
    with sweep.connect(workers=2) as c:
        yield c


@pytest.fixture(scope="module")
def reference(client, build_dir, tmp_path_factory):
    """The uninterrupted tau sweep of chain4."""
    p = sweep.plan("chain4", grid=[f"tau={TAUS}"])
    return sweep.run_sweep(p, tmp_path_factory.mktemp("reference"), client=client,
                           build_dir=build_dir, quiet=True)


def lines(path):
    return [json.loads(x) for x in Path(path).read_text().splitlines() if x.strip()]


def same(row):
    return {k: row[k] for k in SAME}


# --- the planner -------------------------------------------------------------------------

def test_points_are_the_product_of_the_grids_times_the_samples():
    p = sweep.plan("chain4", grid=["tau=1e-2,5e-3", "controller.alpha=30,40,50"], samples=2,
                   perturb=["plant.x0_0=0:2"])
    assert len(p.points) == 2 * 3 * 2
    assert len({q.id for q in p.points}) == len(p.points)
    # the same draws for every grid point (common random numbers) and for the same seed
    draws = {q.sample: dict(q.overrides)["plant.x0_0"] for q in p.points}
    again = sweep.plan("chain4", grid=["tau=1e-2"], samples=2, perturb=["plant.x0_0=0:2"])
    assert {q.sample: dict(q.overrides)["plant.x0_0"] for q in again.points} == draws
    assert all(0 <= v <= 2 for v in draws.values())


def test_the_id_depends_on_the_values_not_their_spelling():
    a = sweep.plan("chain4", grid=["tau=1e-2,0.005", "controller.discrete_delta=true"])
    b = sweep.plan("chain4", grid=["tau=0.01,5e-3", "controller.discrete_delta=1"])
    assert [q.id for q in a.points] == [q.id for q in b.points]
    c = sweep.plan("chain4", grid=["tau=0.01,5e-3"], converged_below=1e-3)
    assert not {q.id for q in c.points} & {q.id for q in a.points}


@pytest.mark.parametrize("kw, match", [
    (dict(grid=["controller.alfa=1,2"]), r"unknown parameter 'alfa' of controller"),
    (dict(grid=["ctrl.alpha=1"]), r"unknown instance 'ctrl'"),
    (dict(grid=["controller.alpha="]), r"at least one value"),
    (dict(grid=["controller.alpha=1,,2"]), r"no empty ones"),
    (dict(grid=["tau=1e-2,0.01"]), r"appears twice"),
    (dict(grid=["tau=7e-3"]), r"divides the horizon"),
    (dict(grid=["controller.alpha=0"]), r"alpha"),
    (dict(samples=3), r"at least one --perturb"),
    (dict(samples=3, perturb=["plant.x0_0=2:1"]), r"LOW < HIGH"),
    (dict(samples=3, perturb=["plant.n=1:4"]), r"real INSTANCE.PARAMETER"),
    (dict(), r"nothing to sweep"),
])
def test_bad_specifications_say_what_was_expected(kw, match):
    with pytest.raises(sweep.SweepError, match=match):
        sweep.plan("chain4", **kw)


def test_a_failing_point_is_a_failed_row(tmp_path):
    """No FMUs where the job says: the task returns a failed row, it does not raise."""
    p = sweep.plan("chain4", grid=["tau=1e-2"])
    row = sweep.run_point_process(sweep.job(sweep.spec(p, tmp_path), p.points[0]))
    assert row["status"] == "failed" and "missing" in row["message"]
    assert row["id"] == p.points[0].id and row["sup"] is None


# --- on the cluster ----------------------------------------------------------------------

def test_tau_sweep_of_chain4_has_slopes_r_minus_j(reference):
    rows = reference.ordered()
    assert len(rows) == 5 and all(r["status"] == "ok" for r in rows)
    fits = sweep.tau_slopes(reference.plan, reference.rows)
    assert [f["j"] for f in fits] == [0, 1, 2, 3]
    for f in fits:
        assert f["expected"] == 4 - f["j"]
        assert abs(f["slope"] - f["expected"]) < 0.5, f
    paths = sweep.write_outputs(reference)
    assert (reference.out / "loglog.png").stat().st_size > 0
    summary = json.loads((reference.out / "summary.json").read_text())
    assert [f["slope"] for f in summary["slopes"]] == [f["slope"] for f in fits]
    assert reference.out / "loglog.png" in paths


def test_monte_carlo_reports_the_fraction_converged(client, build_dir, tmp_path):
    """Initial conditions x(0) in [-2, 2] at tau = 1e-2: alpha = 40 converges from all."""
    p = sweep.plan("chain4", grid=["tau=1e-2"], samples=3, perturb=["plant.x0_0=-2:2"])
    report = sweep.run_sweep(p, tmp_path, client=client, build_dir=build_dir, quiet=True)
    (stats,) = sweep.monte_carlo(p, report.rows)
    rows = report.ordered()
    assert stats["runs"] == 3 and stats["converged"] == sum(r["converged"] for r in rows) == 3
    assert stats["fraction"] == 1.0
    assert stats["times"] == sorted(r["convergence_time"] for r in rows)
    assert all(0 < t <= 10.0 for t in stats["times"])     # before the window [10, 12]
    sweep.write_outputs(report)
    assert (tmp_path / "convergence.png").stat().st_size > 0
    assert "3/3 converged (100.0 %)" in sweep.format_monte_carlo(p, [stats])


def test_a_killed_worker_loses_and_duplicates_nothing(client, build_dir, reference, tmp_path):
    kill_a_busy_worker = WorkerKiller()
    killed = kill_a_busy_worker.killed

    p = sweep.plan("chain4", grid=[f"tau={TAUS}"])
    report = sweep.run_sweep(p, tmp_path, client=client, build_dir=build_dir, quiet=True,
                             on_result=kill_a_busy_worker)
    assert killed, "no result came while a worker had a point in flight: nothing was killed"
    assert killed["in_flight"] >= 1
    written = lines(tmp_path / sweep.RESULTS)
    assert sorted(r["id"] for r in written) == sorted(q.id for q in p.points)  # no loss, no dup
    assert sorted(report.executed) == sorted(q.id for q in p.points)
    assert [same(r) for r in report.ordered()] == [same(r) for r in reference.ordered()]
    assert sweep.tau_slopes(p, report.rows) == sweep.tau_slopes(reference.plan, reference.rows)


@pytest.fixture(scope="module")
def crash_scenario(tmp_path_factory):
    return crashing_plant(tmp_path_factory.mktemp("crash"))


@pytest.mark.parametrize("isolate", [False, True], ids=["warm", "isolated"])
def test_a_point_that_crashes_its_process_is_a_failed_row_and_no_other(
        isolate, client, build_dir, crash_scenario, tmp_path):
    p = sweep.plan(str(crash_scenario), grid=[f"plant.d0=0.5,{CRASH_D0!r},0.25,1.0,2.0,0.75"])
    report = sweep.run_sweep(p, tmp_path, client=client, build_dir=build_dir, quiet=True,
                             isolate=isolate)
    written = lines(tmp_path / sweep.RESULTS)
    assert sorted(r["id"] for r in written) == sorted(q.id for q in p.points)  # one row each
    by_d0 = {dict(q.overrides)["plant.d0"]: report.rows[q.id] for q in p.points}
    crashed = by_d0.pop(CRASH_D0)
    assert crashed["status"] == "failed"
    if isolate:
        assert crashed["message"].startswith("the co-simulation process died (killed by "
                                             "signal SIGSEGV)"), crashed["message"]
    else:
        assert crashed["message"].startswith("its worker process died while running it, and "
                                             "again when it was run alone (KilledWorker)")
        assert "--isolate" in crashed["message"]
    spec = sweep.spec(p, build_dir)
    for q in p.points:
        d0 = dict(q.overrides)["plant.d0"]
        if d0 != CRASH_D0:
            alone = sweep.run_point(sweep.job(spec, q))
            assert alone["status"] == "ok"
            assert same(by_d0[d0]) == same(alone), d0


def test_an_interrupted_sweep_resumes_without_rerunning(client, build_dir, tmp_path):
    p = sweep.plan("chain4", grid=["tau=1e-2,8e-3,6e-3,5e-3"])

    def interrupt_after_two(row, c):
        if len(lines(tmp_path / sweep.RESULTS)) == 2:
            raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        sweep.run_sweep(p, tmp_path, client=client, build_dir=build_dir, quiet=True,
                        on_result=interrupt_after_two)
    results = tmp_path / sweep.RESULTS
    first = results.read_bytes()
    done = [r["id"] for r in lines(results)]
    assert len(done) == 2
    with pytest.raises(sweep.SweepError, match="--resume"):
        sweep.run_sweep(p, tmp_path, client=client, build_dir=build_dir, quiet=True)
    # a client killed while writing leaves a line cut short: it is ignored
    with open(results, "ab") as f:
        f.write(b'{"id": "cut-sh')

    report = sweep.run_sweep(p, tmp_path, client=client, build_dir=build_dir, resume=True,
                             quiet=True)
    assert sorted(report.skipped) == sorted(done)
    assert sorted(report.executed) == sorted(q.id for q in p.points if q.id not in done)
    assert results.read_bytes().startswith(first)          # finished rows untouched
    rows = sweep.ResultsFile(results).read()
    assert sorted(rows) == sorted(q.id for q in p.points)
    assert len(results.read_text().splitlines()) == 2 + 1 + 2  # 2 rows, the cut line, 2 rows

    again = sweep.run_sweep(p, tmp_path, client=None, resume=True, quiet=True)
    assert again.executed == [] and len(again.skipped) == 4   # no cluster needed


# --- the command -------------------------------------------------------------------------

def hosm(*argv, tmp=None):
    env = dict(os.environ, PYTHONPATH=os.pathsep.join(
        [str(REPO)] + [x for x in [os.environ.get("PYTHONPATH")] if x]))
    return subprocess.run([sys.executable, "-m", "hosm.cli", *argv], capture_output=True,
                          text=True, env=env, cwd=tmp, timeout=120)


@pytest.mark.parametrize("argv, match", [
    (["--grid", "controller.alfa=1,2"], "unknown parameter 'alfa'"),
    (["--grid", "controller.alpha="], "at least one value"),
    (["--grid", "tau=1e-2", "--scheduler", "tcp://127.0.0.1:1", "--connect-timeout", "2"],
     "cannot reach the Dask scheduler at tcp://127.0.0.1:1"),
])
def test_bad_input_is_one_line_and_a_nonzero_exit(argv, match, tmp_path):
    proc = hosm("sweep", "chain4", *argv, "--out", str(tmp_path / "out"), tmp=tmp_path)
    assert proc.returncode != 0
    err = proc.stderr.strip().splitlines()
    assert len(err) == 1, proc.stderr
    assert err[0].startswith("hosm: error:") and match in err[0]
    assert "Traceback" not in proc.stderr


def test_cli_resume_of_a_finished_sweep_runs_nothing(reference, build_dir, tmp_path):
    out = reference.out
    proc = hosm("--build-dir", str(build_dir), "sweep", "chain4", "--grid", f"tau={TAUS}",
                "--out", str(out), "--resume", "--quiet", tmp=tmp_path)
    assert proc.returncode == 0, proc.stderr
    assert "5 points, 0 run now" in proc.stdout and "slope" in proc.stdout
    assert len(lines(out / sweep.RESULTS)) == 5


def test_native_backend_sweep_equals_the_python_one(client, build_dir, reference, tmp_path):
    """The same tau sweep of chain4 through the native FMUs (build_dir/native, built by the
    sweep): every row's figures equal the pythonfmu sweep's (the FMUs agree bit for bit)."""
    report = sweep.run_sweep(reference.plan, tmp_path, client=client, build_dir=build_dir,
                             quiet=True, backend="native")
    assert (build_dir / "native" / "IntegratorChain.fmu").is_file()
    assert [same(r) for r in report.ordered()] == [same(r) for r in reference.ordered()]


def test_native_fmi3_sweep_equals_the_python_one(client, build_dir, reference, tmp_path):
    """The same sweep through the native FMI 3.0 FMUs (build_dir/native/fmi3, built by the
    sweep): the same figures as the pythonfmu sweep's."""
    report = sweep.run_sweep(reference.plan, tmp_path, client=client, build_dir=build_dir,
                             quiet=True, backend="native", fmi=3)
    assert (build_dir / "native" / "fmi3" / "IntegratorChain.fmu").is_file()
    assert [same(r) for r in report.ordered()] == [same(r) for r in reference.ordered()]


def test_children_and_workers_import_the_installed_hosm_core_not_an_fmus(build_dir, tmp_path,
                                                                          monkeypatch):
    """pythonfmu leaves each instantiated FMU's resources/ first on the host's sys.path, and
    each holds a bundled hosm_core and its own model folder only. A sweep point's child and a
    new LocalCluster's workers (spawned with the host's sys.path) must still import the
    installed hosm_core and see every model (a KinematicCar extraction left first on the path
    once gave the children one model, KinematicCar, and failed every chain4 point)."""
    import inspect

    from fmpy import extract

    from hosm import isolation, models
    from hosm_core.component import Component
    resources = Path(extract(str(build_dir / "KinematicCar.fmu"), unzipdir=tmp_path / "car"))
    assert (resources / "resources" / "hosm_core" / "component.py").is_file()
    monkeypatch.syspath_prepend(str(resources / "resources"))
    names = models.names()
    assert len(names) > 1
    installed = inspect.getfile(Component)
    assert isolation.call("hosm.models:names", cwd=tmp_path) == names
    assert isolation.call("inspect:getfile", (Component,), cwd=tmp_path) == installed
    with sweep.connect(workers=1) as c:
        assert c.submit(models.names, pure=False).result() == names
        assert c.submit(inspect.getfile, Component, pure=False).result() == installed
