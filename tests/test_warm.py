"""Warm FMUs: a system instantiated once and reset between runs gives what a run alone gives,
bit for bit, on every backend and FMI version (issue 30).

- :class:`hosm.master.Cosimulation`: runs that differ in parameters, tau and ordering, one
  after the other on the same instances, against :func:`hosm.master.cosimulate` of each on
  new instances: every recorded column of every step equal bit for bit; a run that failed in
  an FMI call (the controller refuses sigma'' = inf) leaves the next run equal too;
- a sweep's :class:`hosm.sweep.PointRunner` (what a Dask worker keeps): the rows of points run
  one after the other, a failing point and a timed-out point among them, equal the rows of
  each point run alone (a new runner), every figure;
- the FMI 2.0 messages reach the callbacks the FMU was given, whichever callbacks were made
  last and after a master's run (no process-wide logger to point back).
"""
import math
import shutil

import numpy as np
import pytest
from fmpy import extract, read_model_description
from fmpy.fmi1 import FMICallException
from fmpy.fmi2 import FMU2Slave

from hosm import master, scenario as sc, sweep
from hosm.master import FMUError

pytestmark = pytest.mark.fmus

FLAVOURS = {"python": ("python", 2), "native": ("native", 2), "native-fmi3": ("native", 3)}
# chain4: the plant's derivatives measured; car3-output: sigma alone, the controller's own
# differentiator (its internal state is what a reset must clear)
RUNS = {
    "chain4": (["window=2:3"], [["plant.x0_0=0.7"], ["controller.alpha=30", "tau=5e-3"],
                                ["plant.x0_0=1.3", "ordering=jacobi"], []]),
    "car3-output": (["window=1.5:2"], [["controller.alpha=25"], ["plant.v=9", "tau=2e-3"],
                                       ["ordering=jacobi"], []]),
}
FIGURES = ("id", "status", "message", "sup", "signals", "r", "convergence_time", "converged")


def same_bits(a, b):
    return a.dtype == b.dtype and all(
        np.array_equal(np.ascontiguousarray(a[n]).view(np.uint64),
                       np.ascontiguousarray(b[n]).view(np.uint64)) for n in a.dtype.names)


def _alone(fmus, s):
    return master.cosimulate(fmus, s.connections, s.tau, s.stop, s.parameters, s.ordering,
                             s.order, s.record)


@pytest.mark.parametrize("flavour", FLAVOURS)
@pytest.mark.parametrize("name", RUNS)
def test_a_warm_run_equals_the_run_alone_bit_for_bit(name, flavour, fmu_dir):
    backend, fmi = FLAVOURS[flavour]
    common, runs = RUNS[name]
    base = sc.load(name).with_overrides(stop=2.0 if name == "car3-output" else 3.0,
                                        sets=common)
    fmus = base.fmus(fmu_dir, backend, fmi)
    with master.Cosimulation(fmus, base.connections, base.record, base.order) as system:
        for sets in runs:
            s = base.with_overrides(sets=sets)
            warm = system.run(s.tau, s.stop, s.parameters, s.ordering)
            alone = _alone(fmus, s)
            assert len(warm) == round(s.stop / s.tau) + 1
            assert same_bits(warm, alone), (flavour, sets)
        assert system.runs == len(runs)       # one instantiation, reset between the runs


@pytest.mark.parametrize("flavour", FLAVOURS)
def test_after_a_failed_run_the_next_equals_the_run_alone(flavour, fmu_dir):
    backend, fmi = FLAVOURS[flavour]
    base = sc.load("chain4").with_overrides(stop=3.0, sets=["window=2:3"])
    fmus = base.fmus(fmu_dir, backend, fmi)
    good = base.with_overrides(sets=["plant.x0_0=0.8"])
    with master.Cosimulation(fmus, base.connections, base.record, base.order) as system:
        system.run(good.tau, good.stop, good.parameters)
        bad = base.with_overrides(sets=["plant.x0_3=1e308"])   # x''' overflows at t = 1.8
        with pytest.raises(FMUError, match=r"step 180 at t = 1\.8 of 'controller'.*sigma_d2 = "
                                           r"inf at t = 1\.8: expected a finite measurement"):
            system.run(bad.tau, bad.stop, bad.parameters)
        assert same_bits(system.run(good.tau, good.stop, good.parameters), _alone(fmus, good))
        assert system.runs == 1                # instantiated again after the failure


@pytest.mark.parametrize("flavour", FLAVOURS)
def test_a_runners_rows_equal_each_point_run_alone(flavour, fmu_dir):
    """What a Dask worker does with its points, here in this process: a failing point
    (x''' = 1e308 overflows) and a timed-out one between good ones cost only their own row."""
    backend, fmi = FLAVOURS[flavour]
    plan = sweep.plan("chain4", grid=["plant.x0_3=1.0,1e308,2.0", "controller.alpha=30,40"])
    spec = sweep.spec(plan, fmu_dir, backend, fmi)
    with sweep.PointRunner(spec) as runner:
        rows = [runner.run(p) for p in plan.points]
        stopped = runner.run(plan.points[0], timeout=1e-9)
        after = runner.run(plan.points[-1])
    alone = [sweep.run_point(sweep.job(spec, p)) for p in plan.points]
    assert [[r[k] for k in FIGURES] for r in rows] == [[r[k] for k in FIGURES] for r in alone]
    status = {dict(p.overrides)["plant.x0_3"]: r["status"] for p, r in zip(plan.points, rows)}
    assert status == {1.0: "ok", 1e308: "failed", 2.0: "ok"}
    failed = [r for r in rows if r["status"] == "failed"]
    assert len(failed) == 2 and all("expected a finite measurement" in r["message"]
                                    for r in failed)
    ok = [r for r in rows if r["status"] == "ok"]
    assert all(r["converged"] and r["sup"][0] < 1e-3 and math.isfinite(r["seconds"])
               for r in ok)
    assert stopped["status"] == "failed" and stopped["message"].startswith("timed out after")
    assert [after[k] for k in FIGURES] == [rows[-1][k] for k in FIGURES]


def test_fmi2_messages_reach_the_callbacks_of_their_fmu(fmu_dir):
    """Two sets of callbacks, a master's run between them and an FMU on fmpy's default
    callbacks: each FMU's message (a set of an unknown value reference) reaches its own
    sink; before the fix the process-wide logger was the last one registered."""
    path = str(fmu_dir / "native" / "HosmController.fmu")
    md = read_model_description(path)
    got = {"a": [], "b": []}
    callbacks = {k: master.FMI2Callbacks(lambda i, st, c, m, k=k: got[k].append(m.decode()))
                 for k in got}
    units, folders = {}, []
    try:
        for k in got:
            folders.append(extract(path))
            units[k] = FMU2Slave(guid=md.guid, unzipDirectory=folders[-1], instanceName=k,
                                 modelIdentifier=md.coSimulation.modelIdentifier)
            units[k].instantiate(callbacks=callbacks[k].struct, loggingOn=True)
        s = sc.load("chain4").with_overrides(stop=0.1, sets=["window=0:0.1"])
        sc.run_fmus(s, fmu_dir, backend="native")     # a master's own callbacks between
        folders.append(extract(path))
        other = FMU2Slave(guid=md.guid, unzipDirectory=folders[-1], instanceName="other",
                          modelIdentifier=md.coSimulation.modelIdentifier)
        other.instantiate(loggingOn=False)             # fmpy's printer takes the proxy
        master.FMI2Callbacks.claim()
        for k in ("b", "a"):
            with pytest.raises(FMICallException):
                units[k].setReal([99999], [1.0])
        assert len(got["a"]) == len(got["b"]) == 1
        for k in got:
            assert got[k][0].startswith(f"HosmController '{k}': fmi2SetReal failed: "), got
        other.freeInstance()
    finally:
        for u in units.values():
            u.freeInstance()
        for f in folders:
            shutil.rmtree(f, ignore_errors=True)
