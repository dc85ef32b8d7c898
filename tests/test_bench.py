"""The bench's lean baseline computes what the in-process loop computes (so the ratio
car3-in-process / car3-lean compares the same work), and --json writes the rows."""
import json

import numpy as np
import pytest

from hosm import bench
from hosm_core.closed_loop import simulate


def test_car3_lean_equals_the_in_process_loop_bit_for_bit():
    """2000 steps of tau = 1e-3 from the scenario's initial state, past t_enable = 0.5 s:
    sigma, its three derivatives and u are the same doubles."""
    steps = 2000
    s = bench.car3_scenario(steps)
    out = simulate(s.components(), s.connections, s.tau, s.stop, order=s.order,
                   record_every=steps)
    ref = [out[f][-1] for f in ("plant.sigma", "plant.sigma_d1", "plant.sigma_d2",
                                "plant.sigma_d3", "controller.u")]
    assert list(bench.car3_lean(steps)) == ref
    assert ref[-1] != 0.0  # the controller is on


def test_json_rows(tmp_path, monkeypatch):
    monkeypatch.setattr(bench, "measure", lambda *a, **k: {"car3-lean": (2.0, 0.0),
                                                           "car3-in-process": (3.0, 1.5)})
    path = tmp_path / "b.json"
    bench.main(steps=10, json_path=path, core=False)
    doc = json.loads(path.read_text())
    assert doc["rows"] == [{"name": "car3-lean", "what": bench.ROWS["car3-lean"][0],
                            "us_per_step": 2.0, "setup_ms": 0.0},
                           {"name": "car3-in-process", "what": bench.ROWS["car3-in-process"][0],
                            "us_per_step": 3.0, "setup_ms": 1.5}]
    # the file says where and when it was measured (docs/measurements renders it)
    assert {"date", "commit", "machine", "load", "command"} <= set(doc["meta"])
    assert np.isclose(doc["ratios"]["car3-in-process/car3-lean"], 1.5)


def test_car3_pure_functions_equal_the_lean_loop_bit_for_bit():
    """The bare loop of the public pure functions (the row car3-pure) computes the same
    doubles as car3-lean: 2000 steps of tau = 1e-3, past t_enable."""
    assert bench.car3_pure(2000) == bench.car3_lean(2000)
    assert bench.car3_pure(2000)[-1] != 0.0


def test_measure_separates_the_cost_per_step_from_the_setup(monkeypatch):
    """A row that costs 20 ms once and 50 us per step: measure() gives 50 us per step and
    20 ms of setup, not (20 ms + n 50 us) / n. The row advances a clock of its own (the one
    measure() reads), so the figures are exact whatever the machine's load."""
    clock = [0.0]
    monkeypatch.setattr(bench.time, "perf_counter", lambda: clock[0])

    def factory(steps, build_dir):
        def run():
            clock[0] += 0.02 + steps * 50e-6
        return run
    monkeypatch.setitem(bench.ROWS, "sleepy", ("test row", factory))
    monkeypatch.setattr("hosm.builder.ensure", lambda *a, **k: None)
    (us, setup_ms), = bench.measure(steps=1000, repeats=2, rows=["sleepy"]).values()
    assert us == pytest.approx(50.0, rel=1e-9)
    assert setup_ms == pytest.approx(20.0, rel=1e-9)
