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


@pytest.mark.fmus
def test_implicit_pole_meets_both_goals_on_chain4_at_1e4(tmp_path, fmu_dir):
    """chain4 at tau = 1e-4, exact derivatives, native FMUs (12 s, window [10, 12]): with the
    default implicit_pole = 0.5 the implicit law is 147x below the explicit one on sigma but
    only 8.6x on TV(u) per second; implicit_pole = 0.55 meets both goals (measured 124x and
    10.7x), with no step at abs(u) = alpha."""
    figs = {}
    for name, sets in (("chain4", ()), ("chain4-implicit", ()),
                       ("chain4-implicit", ("--set", "controller.implicit_pole=0.55"))):
        out = tmp_path / f"{name}{len(sets)}"
        rc, _, err = hosm("--build-dir", str(fmu_dir), "run", name, "-q", "--no-build",
                          "--backend", "native", "--tau", "1e-4", *sets, "--out", str(out))
        assert rc == 0, err
        figs[(name, bool(sets))] = json.loads((out / "summary.json").read_text())
    ex = figs[("chain4", False)]
    for pole, meets_tv in ((False, False), (True, True)):
        im = figs[("chain4-implicit", pole)]
        assert ex["ours"][0] / im["ours"][0] >= 100, pole
        tv = ex["chattering"]["tv_per_s"] / im["chattering"]["tv_per_s"]
        assert (tv >= 10) == meets_tv, (pole, tv)
        assert im["chattering"]["saturated_share"] == 0.0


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


# --- with control integrators: the law's output u^(k) beside u ---------------------------------
# car4: one control integrator (k = 1, the law gives u'), tau = 1e-4, eq. (4), alpha = 40,
# exact derivatives, x = y = phi = theta = 0, cut to the horizon [0, 2] s, window [1, 2] s.
CAR4_SHORT = ["--set", "stop=2", "--set", "window=1:2"]


@pytest.mark.fmus
@pytest.mark.parametrize("backend", ["python", "native"])
def test_run_reports_the_chattering_of_u_and_of_the_laws_output(tmp_path, fmu_dir, backend):
    """summary.json's figures of u and of u' are the metric on result.csv's columns
    controller.u and controller.law_output, exactly; the table prints both."""
    out = tmp_path / "o"
    rc, stdout, err = hosm("--build-dir", str(fmu_dir), "run", "car4", "-q", "--no-build",
                           "--backend", backend, "--out", str(out), *CAR4_SHORT)
    assert rc == 0, err
    summary = json.loads((out / "summary.json").read_text())
    res = read_csv(str(out / "result.csv"))
    assert len(res) == 20001                             # every step in the CSV
    c = summary["chattering"]
    law = c.pop("law_output")
    assert c == chattering(res["time"], res["controller.u"], 40.0, (1.0, 2.0))
    assert law == dict(k=1, **chattering(res["time"], res["controller.law_output"], 40.0,
                                          (1.0, 2.0)))
    # the law switches u' = +-40 on every step of the window; the integrated u is smooth
    assert law["saturated_share"] == 1.0 and c["saturated_share"] == 0.0
    assert law["tv_per_s"] > 100 * c["tv_per_s"]
    head, line = [x for x in stdout.splitlines() if x.startswith(("case", "car4 "))][:2]
    assert "TV(u)/s" in head and "TV(u^(k))/s" in head and "|u^(k)|=a" in head
    assert line.split()[6:10] == [f"{c['tv_per_s']:.3g}", "0.0%", f"{law['tv_per_s']:.3g}",
                                  "100.0%"]


def test_a_loop_without_integrators_has_no_law_output_column():
    """chain4 (k = 0): no law_output in the record, the figure or the table's header."""
    from hosm.report import case_record, format_table
    s = sc.load("chain4").with_overrides(sets=["stop=1", "window=0.5:1"])
    assert ("controller", "law_output") not in s.record and sc.law_output_of(s) is None
    mon = sc.monitor(s)
    sc.run_in_process(s, monitor=mon)
    c = sc.chattering(mon, s)
    assert set(c) == {"tv_per_s", "saturated_share"}
    head = format_table([case_record(s, sc.accuracy(mon, s), 0.0, (False, None), c)])
    assert "u^(k)" not in head and head.splitlines()[0].endswith("|u|=alph  window")


def test_reproduce_gives_car4_both_figures_and_leaves_the_other_rows_blank():
    """In process, car4 (k = 1) and chain4 (k = 0) cut to 2 s: car4's record holds u's and
    u''s figures, the streamed ones equal to the full record's; in the paper's table the
    u^(k) cells are filled on car4's sigma line alone, chain4's lines keep their figures."""
    from hosm.report import format_table
    rows = [r for r in reproduce.plan(only=["car4", "chain4"]) if r.tau in (1e-4,)]
    assert [(r.case, r.kind) for r in rows] == [("chain4", "paper"), ("car4", "paper")]
    sets = ["stop=2", "window=1:2"]
    results, _ = reproduce.run(rows, sets=sets, serial=True, quiet=True, in_process=True)
    records, _ = reproduce.records(rows, results, sets)
    chain4, car4 = records
    s = sc.load("car4").with_overrides(sets=sets)
    full = sc.run_in_process(s, record_every=1)
    assert car4["chattering"] == sc.chattering(full, s)
    assert car4["chattering"]["law_output"]["k"] == 1
    assert "law_output" not in chain4["chattering"]
    lines = format_table(records).splitlines()
    assert "TV(u^(k))/s" in lines[0]
    law = car4["chattering"]["law_output"]
    car4_lines = [x for x in lines if x.startswith("car4 ")]
    assert f"{law['tv_per_s']:.3g}" in car4_lines[0].split()
    assert all(len(x.split()) == len(car4_lines[1].split()) for x in car4_lines[1:])
    for x, j in zip([x for x in lines if x.startswith("chain4 ")], range(4)):
        assert x.split()[3] == f"{chain4['ours'][j]:.3e}"
        assert (x.split()[6:8] == [f"{chain4['chattering']['tv_per_s']:.3g}",
                                   f"{100 * chain4['chattering']['saturated_share']:.1f}%"]
                if j == 0 else len(x.split()) == len(car4_lines[1].split()))


@pytest.mark.fmus
def test_a_sweep_point_with_integrators_carries_both_into_its_table(fmu_dir):
    """A sweep point of car4 (stop = 2, window [1, 2]) through the FMUs: its row's figures of
    u and u' are hosm_core's, and the table prints both."""
    from hosm import sweep
    plan = sweep.plan("car4", grid=["stop=2", "window=1:2"])
    row = sweep.run_point(sweep.job(sweep.spec(plan, fmu_dir), plan.points[0]))
    assert row["status"] == "ok", row["message"]
    s = sc.load("car4").with_overrides(sets=["stop=2", "window=1:2"])
    res = sc.run_in_process(s, record_every=1)
    assert row["chattering"] == sc.chattering(res, s)      # hosm_core equals the FMUs
    law = row["chattering"]["law_output"]
    assert law["k"] == 1 and law["saturated_share"] == 1.0
    head, line = sweep.format_rows(plan, {plan.points[0].id: row}).splitlines()[:2]
    assert "TV(u^(k))/s" in head and "|u^(k)|=a" in head
    assert f"{law['tv_per_s']:.3g}" in line.split() and "100.0%" in line.split()


@pytest.mark.fmus
@pytest.mark.parametrize("fmi", ["2", "3"])
def test_implicit_output_scenarios_through_the_native_fmus_equal_hosm_core(tmp_path, fmu_dir,
                                                                             fmi):
    """chain4-implicit-output (filtering differentiator of order 6, n_f = 1, L = 100) and
    car3-implicit-output (order 5, L = 100), both fed g_n u, through the native FMUs of FMI
    ``fmi``: every sup |sigma^(j)| and the chattering of u equal the in-process loop's
    doubles (hosm.studies.implicit_law.run_loop); car3's TV(u) per second is 0.208."""
    from hosm.studies import implicit_law as st

    for name, case in (("chain4-implicit-output", "chain4"), ("car3-implicit-output", "car3")):
        out = tmp_path / f"{name}-{fmi}"
        rc, _, err = hosm("--build-dir", str(fmu_dir), "run", name, "-q", "--no-build",
                          "--backend", "native", "--fmi", fmi, "--out", str(out))
        assert rc == 0, err
        summary = json.loads((out / "summary.json").read_text())
        s = sc.load(name)
        s, res = st.run_loop(case, s.tau, "output", "implicit")
        f = st.figures_of(s, res, float(s.parameters["controller"]["alpha"]))
        assert summary["ours"] == f["sups"], name
        assert summary["chattering"]["tv_per_s"] == f["u"]["tv_per_s"], name
        assert summary["chattering"]["saturated_share"] == 0.0
        if case == "car3":
            assert f["u"]["tv_per_s"] == pytest.approx(0.208, rel=0.01)
