"""The chattering measure in `hosm run`, `hosm reproduce` and the implicit-law scenarios.

The figure is hosm_core.metrics.chattering everywhere: TV(u) per second over the window and
the share of the window's steps at abs(u) = alpha. chain4: tau = 1e-2, horizon 12 s, window
[10, 12], x(0) = (1, 1, 1, 1), exact derivatives, alpha = 40.
"""
import json
import subprocess
import sys

import numpy as np
import pytest
from fmpy.util import read_csv

from hosm import reproduce, scenario as sc
from hosm_core.metrics import Monitor, chattering


def hosm(*args):
    p = subprocess.run([sys.executable, "-m", "hosm.cli", *args], capture_output=True,
                       text=True, timeout=600)
    return p.returncode, p.stdout, p.stderr


def test_the_monitor_keeps_every_window_step_of_u():
    """The streamed figure (the monitor) equals the one of the full record, to the bit."""
    s = sc.load("chain4")
    mon = sc.monitor(s)
    res = sc.run_in_process(s, record_every=1, monitor=mon)
    streamed = sc.chattering(mon, s)
    assert streamed == sc.chattering(res, s)
    assert streamed == chattering(res["time"], res["controller.u"], 40.0, (10.0, 12.0))
    assert streamed["saturated_share"] == 1.0            # explicit: every step at +-alpha
    t, _ = mon.window_samples("controller.u")
    assert t[0] == 10.0 and t[-1] == 12.0 and t.size == 201
    # the sups are those of the metrics alone, as before the control column was added
    plain = Monitor(s.metrics, s.window)
    plain.add(res["time"], np.column_stack([res[m] for m in s.metrics]))
    assert sc.accuracy(mon, s) == plain.sups()


@pytest.mark.fmus
@pytest.mark.parametrize("backend", ["python", "native"])
def test_run_prints_and_writes_the_chattering_of_u(tmp_path, fmu_dir, backend):
    out = tmp_path / "o"
    rc, stdout, err = hosm("--build-dir", str(fmu_dir), "run", "chain4", "-q", "--no-build",
                           "--backend", backend, "--out", str(out))
    assert rc == 0, err
    summary = json.loads((out / "summary.json").read_text())
    res = read_csv(str(out / "result.csv"))
    assert len(res) == 1201                              # every step in the CSV
    assert summary["chattering"] == chattering(res["time"], res["controller.u"], 40.0,
                                               (10.0, 12.0))
    assert summary["chattering"]["saturated_share"] == 1.0
    line = next(x for x in stdout.splitlines() if x.startswith("chain4      1e-02  0"))
    assert f"{summary['chattering']['tv_per_s']:.3g}" in line and "100.0%" in line


@pytest.mark.fmus
def test_chain4_implicit_through_the_native_fmus(tmp_path, fmu_dir):
    """law_discretization = 1, g_n = 1: sup |sigma| at least 100x below the explicit law,
    every sigma^(j) below it, no step at abs(u) = alpha, TV(u)/s at least 100x below."""
    figs = {}
    for name in ("chain4", "chain4-implicit"):
        out = tmp_path / name
        rc, _, err = hosm("--build-dir", str(fmu_dir), "run", name, "-q", "--no-build",
                          "--backend", "native", "--out", str(out))
        assert rc == 0, err
        figs[name] = json.loads((out / "summary.json").read_text())
    ex, im = figs["chain4"], figs["chain4-implicit"]
    assert ex["ours"][0] / im["ours"][0] >= 100
    assert all(i < e for i, e in zip(im["ours"], ex["ours"]))
    assert im["chattering"]["saturated_share"] == 0.0
    assert ex["chattering"]["tv_per_s"] / im["chattering"]["tv_per_s"] >= 100


def test_reproduce_puts_the_implicit_rows_beside_their_explicit_twins():
    """In process (hosm_core's components), chain4-implicit at the paper's taus 1e-2, 1e-4:
    the twin rows are chain4's, and the records carry both chattering figures."""
    rows = reproduce.plan(only=["chain4-implicit"])
    assert [(r.case, r.tau, r.kind) for r in rows] == [
        ("chain4-implicit", 1e-2, "implicit"), ("chain4", 1e-2, "paper"),
        ("chain4-implicit", 1e-4, "implicit"), ("chain4", 1e-4, "paper")]
    results, _ = reproduce.run(rows, serial=True, quiet=True, in_process=True)
    recs = reproduce.implicit_records(rows, results)
    assert [r["tau"] for r in recs] == [1e-2, 1e-4]
    for rec, twin in zip(recs, (results[1], results[3])):
        assert rec["explicit"] == twin["sups"]
        assert rec["explicit_over_implicit"][0] >= 100
        assert rec["chattering"]["saturated_share"] == 0.0
        assert rec["explicit_chattering"]["saturated_share"] == 1.0
    paper, _ = reproduce.records(rows, results)
    assert [p["chattering"] for p in paper] == [twin["chattering"]
                                                for twin in (results[1], results[3])]
    assert all(r.figures for r in rows if r.kind == "implicit")


@pytest.mark.fmus
def test_a_sweep_point_carries_the_chattering_into_its_table(fmu_dir):
    """A sweep point of chain4 (tau = 1e-2) run through the FMUs: its row's figure is the
    same as `hosm run`'s, and the table prints it."""
    from hosm import sweep
    plan = sweep.plan("chain4", grid=["tau=1e-2"])
    row = sweep.run_point(sweep.job(sweep.spec(plan, fmu_dir), plan.points[0]))
    assert row["status"] == "ok", row["message"]
    s = sc.load("chain4")
    res = sc.run_in_process(s, record_every=1)
    assert row["chattering"] == sc.chattering(res, s)      # hosm_core equals the FMUs
    assert row["chattering"]["saturated_share"] == 1.0
    head, line = sweep.format_rows(plan, {plan.points[0].id: row}).splitlines()[:2]
    assert "TV(u)/s" in head and "100.0%" in line
    assert f"{row['chattering']['tv_per_s']:.3g}" in line


def test_a_window_of_one_sample_has_no_chattering_figure_but_keeps_its_sups():
    """window [11.995, 12] at tau = 1e-2 (the last step alone): no TV rate, the sups stand."""
    s = sc.load("chain4").with_overrides(sets=["window=11.995:12"])
    mon = sc.monitor(s)
    sc.run_in_process(s, monitor=mon)
    assert mon.window_samples("controller.u")[0].tolist() == [12.0]
    assert sc.chattering(mon, s) is None
    assert len(sc.accuracy(mon, s)) == 4
