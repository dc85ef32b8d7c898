"""The C master (hosm/cmaster/cmaster.c, what hosm bench and the gain search's native backend
run) couples the native FMUs as hosm.master does: car3 under it ends on the doubles of the
in-process loop, and its study mode's sups over a window are those of the recorded
in-process run."""
import numpy as np
import pytest

from hosm import cmaster
from hosm import scenario as sc
from hosm_core.closed_loop import simulate

pytestmark = pytest.mark.fmus

STEPS = 2000


def _in_process(steps, scenario="car3", sets=()):
    s = sc.load(scenario).with_overrides(stop=steps * 1e-3,
                                         sets=[f"window=0:{steps * 1e-3}", *sets])
    return simulate(s.components(), s.connections, s.tau, s.stop, order=s.order,
                    record=[("plant", v) for v in ("sigma", "sigma_d1", "sigma_d2",
                                                   "sigma_d3")] + [("controller", "u")])


def test_car3_under_the_c_master_equals_the_in_process_loop():
    """2000 steps of tau = 1e-3 (past t_enable = 0.5 s): the last sigma, sigma', sigma'',
    sigma''' and u, bit for bit; the floor's ring carries its start value 0."""
    res = cmaster.run([cmaster.car3_system(), cmaster.floor_system()], STEPS, repeats=1)
    out = _in_process(STEPS)
    want = [out[f][-1] for f in ("plant.sigma", "plant.sigma_d1", "plant.sigma_d2",
                                 "plant.sigma_d3", "controller.u")]
    assert res["car3-cmaster-native"].results == want
    assert want[-1] != 0.0
    assert res["floor-cmaster-native"].results == [0.0]
    assert res["car3-cmaster-native"].us_per_step > 0.0


def test_the_implicit_cost_benchmark_times_the_implicit_loop():
    """benchmarks.implicit_cmaster's systems (car3-implicit, its explicit twin, car3),
    2000 steps of tau = 1e-3: each ends on the in-process loop's doubles, and the implicit
    and explicit loops differ (what the ratio compares is the two laws)."""
    from benchmarks import implicit_cmaster
    res = cmaster.run(implicit_cmaster.systems(), STEPS, repeats=1)
    names = ("plant.sigma", "plant.sigma_d1", "plant.sigma_d2", "plant.sigma_d3",
             "controller.u")
    for name, scenario, sets in (("car3-implicit", "car3-implicit", ()),
                                 ("car3-implicit@explicit", "car3-implicit",
                                  ["controller.law_discretization=0"]),
                                 ("car3", "car3", ())):
        out = _in_process(STEPS, scenario, sets)
        assert res[name].results == [out[f][-1] for f in names], name
    assert res["car3-implicit"].results != res["car3-implicit@explicit"].results


def test_study_mode_sups_records_and_stop():
    """The window's sups are the in-process record's, the record holds every 100th point
    and the last, and a stop limit below the first point stops the run at once."""
    car = cmaster.car3_system()
    car.reads = [("plant", "sigma"), ("controller", "u")]
    car.window, car.record_every = (0.5, 1.25), 100
    res = cmaster.run([car], STEPS, repeats=1)["car3-cmaster-native"]
    out = _in_process(STEPS)
    t = out["time"]
    inside = (t >= 0.5) & (t <= 1.25)
    assert res.sup == [np.abs(out["plant.sigma"][inside]).max(),
                       np.abs(out["controller.u"][inside]).max()]
    assert res.steps_done == STEPS and not res.stopped and not res.failed
    assert res.rows.shape == (STEPS // 100 + 1, 2)
    assert (res.rows[:, 0] == out["plant.sigma"][::100]).all()
    car.stop = (-1.0, 1e9)  # |sigma| > -1 at the first point
    res = cmaster.run([car], STEPS, repeats=1)["car3-cmaster-native"]
    assert res.stopped and res.steps_done == 0 and res.rows.shape == (1, 2)
