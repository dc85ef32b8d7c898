"""hosm reproduce: the rows in parallel (a LocalCluster, each row in its own process) give the
same doubles as one after the other in one process; the verdict says what the rows say."""
import json
import math
import re
import subprocess
import sys

import pytest

from hosm import reproduce
from hosm.report import IMPLICIT_ROWS, OUTPUT_ROWS, verdict


def _rec(case, tau, ours, paper):
    ratio = [o / p for o, p in zip(ours, paper)]
    return dict(case=case, tau=tau, ours=ours, paper=paper, ratio=ratio,
                ok=all(1 / 3 <= r <= 3 for r in ratio))


def _out(case, tau, ours, paper, exact):
    er = [o / e for o, e in zip(ours, exact)]
    return dict(case=case, tau=tau, ours=ours, paper=paper, exact=exact, exact_ratio=er,
                goals=dict(sigma_10x_below_paper=ours[0] <= paper[0] / 10,
                           derivatives_within_1_5x_of_exact=all(r <= 1.5 for r in er[1:])))


def test_the_verdict_names_the_worst_ratio_and_every_missed_goal():
    records = [_rec("chain4", 1e-2, [1.89e-4, 1.33e-3], [1.3e-4, 1.7e-3]),
               _rec("car3", 1e-3, [1.07e-2, 4.33e-2], [3.6e-3, 2.6e-2])]
    beyond = [_out("car3-output", 1e-3, [1.21e-4, 8.67e-3, 1.95], [3.6e-3, 2.6e-2, 1.94],
                   [1.07e-2, 1.05e-2, 0.589]),
              _out("chain4-output", 1e-2, [1.86e-3, 1.0e-3], [1.3e-4, 1.7e-3],
                   [1.89e-4, 1.33e-3])]
    lines, ok = verdict(records, beyond)
    assert ok
    assert lines[0].startswith("The paper's table within 3x: yes (4 figures in 2 rows; "
                               "worst: car3 tau=0.001 sup |sigma| 2.97x")
    assert lines[1] == "Output-feedback goals: 3 of 5 met, 2 missed:"
    assert lines[2] == ("  - car3-output tau=0.001: sup |sigma''| is 3.31x the "
                        "exact-derivative loop's (goal <= 1.5x)")
    assert lines[3].startswith("  - chain4-output tau=0.01: sup |sigma| = 0.00186 is 14.3x the "
                               "paper (goal <= paper / 10)")
    assert "chain4-output tau=0.01: sup |sigma'| is" not in "\n".join(lines)  # 0.75x: met
    assert lines[4] == ("Verdict: the paper's claim HOLDS (4 of 4 figures within 3x); our "
                        "further goals beyond the paper (sigma alone fed back): 3 of 5 met, 2 "
                        "missed, the reasons measured in docs/limitations.md")
    assert len(lines) == 5
    # one figure beyond 3x turns the verdict
    records.append(_rec("car4", 1e-4, [4e-5], [9.6e-6]))
    lines, ok = verdict(records, [])
    assert not ok and "within 3x: NO" in lines[0] and "car4 tau=0.0001" in lines[0]
    assert math.isclose(float(lines[0].split("a factor of ")[1].rstrip(")")), 4e-5 / 9.6e-6,
                        rel_tol=1e-2)


def test_the_verdict_holds_each_row_to_the_goal_its_table_shows():
    """chain4-output's sigma row is held to its exact-derivative loop (sigma_goal = exact),
    as the table flags it: the closing list names the same misses as the table's MISSED
    cells, with the same goal (issue 26: the table said <= 1.5 exact, the list paper / 10)."""
    from hosm import scenario as sc
    from hosm.report import format_output_table, misses, output_record
    s = sc.load("chain4-output")
    # sigma 1.4x the exact loop and 14x the paper: met by its own goal; j = 3 at 3x: missed
    rec = output_record(s, [1.82e-3, 1.0e-3, 2e-2, 3.0], [1.3e-3, 1.33e-3, 2.06e-2, 1.0],
                        1.0, (True, 8.0))
    table = format_output_table([rec]).splitlines()[1:]
    assert [line.split()[-4:] for line in table] == [["met", "(<=", "1.5", "exact)"]] * 3 + \
        [["MISSED", "(<=", "1.5", "exact)"]]
    reasons, goals = misses([rec])
    assert goals == 4 and reasons == ["chain4-output tau=0.01: sup |sigma'''| is 3x the "
                                      "exact-derivative loop's (goal <= 1.5x)"]
    assert sum("MISSED" in line for line in table) == len(reasons)
    lines, ok = verdict([], [rec])
    assert ok and lines[-1] == ("Verdict: our further goals beyond the paper (sigma alone fed "
                                "back): 3 of 4 met, 1 missed, the reasons measured in "
                                "docs/limitations.md")


def test_the_verdict_counts_the_implicit_goals_beside_the_others():
    """The implicit-law rows' goals (implicit_goal_checks: sigma 10x here, each derivative no
    worse) are counted in the verdict's last line as their own clause, and a miss points to
    the implicit-law design page; the exit status is still the paper's table alone."""
    from hosm import scenario as sc
    from hosm.report import implicit_goal_checks, implicit_record
    s = sc.load("car3-implicit").with_overrides(tau=2e-5)
    rec = implicit_record(s, [1.250e-7, 2.5e-5, 3.283e-5], [1.258e-7, 2.581e-5, 1.939e-2], 1.0,
                          (True, 8.0), None, None, "car3-output (exact)")
    assert [met for met, _ in implicit_goal_checks(rec)] == [False, True, True]
    records = [_rec("car3", 2e-5, [4.7e-6], [2.8e-6])]
    lines, ok = verdict(records, [], [rec])
    assert ok
    assert lines[-2] == "Implicit-law goals: 2 of 3 met, 1 missed (listed under its table)"
    assert lines[-1] == ("Verdict: the paper's claim HOLDS (1 of 1 figures within 3x); the "
                         "implicit law's goals: 2 of 3 met, 1 missed, the reasons measured in "
                         "docs/design/implicit-law.md")


def test_the_rows_come_from_the_scenarios():
    rows = reproduce.plan()
    paper = [(r.case, r.tau) for r in rows if r.kind == "paper"]
    assert paper == [("chain4", 1e-2), ("chain4", 1e-4), ("car4", 1e-4), ("car3", 1e-3),
                     ("car3", 2e-5)]
    assert [(r.case, r.tau) for r in rows if r.kind == "output"] == OUTPUT_ROWS
    assert [(r.case, r.tau) for r in rows if r.kind == "exact"] == OUTPUT_ROWS
    # the figures: every row at each of its taus, the output-feedback rows too (not their
    # exact twins)
    # the implicit-law rows, each after the rows that hold its explicit twin already
    implicit = [(r.case, r.tau) for r in rows if r.kind == "implicit"]
    assert implicit == [(c, t) for c, t, _ in IMPLICIT_ROWS]
    # the twins of kind "explicit" (the implicit scenario with the explicit law) are rows of
    # their own; the other twins are rows of the paper and of the output cases already
    explicit = [(r.case, r.tau) for r in rows if r.kind == "explicit"]
    assert explicit == [(tw, t) for _, t, (tw, k) in IMPLICIT_ROWS if k == "explicit"]
    assert ("car3-implicit-rk4", 2e-5) in explicit
    assert len(rows) == len(paper) + 2 * len(OUTPUT_ROWS) + len(IMPLICIT_ROWS) + len(explicit)
    assert [(r.case, r.tau) for r in rows if r.figures] == paper + OUTPUT_ROWS + implicit
    assert not any(r.figures for r in rows if r.kind == "exact")
    assert reproduce.plan(paper_only=True) == [r for r in rows if r.kind == "paper"]


@pytest.mark.fmus
def test_parallel_rows_equal_the_serial_rows_bit_for_bit(tmp_path, fmu_dir):
    """chain4 and chain4-output (with its exact twin), shortened to 1 s (window [0.5, 1]) at
    the paper's taus 1e-2 and 1e-4: six co-simulations through the pythonfmu FMUs, on a
    2-worker LocalCluster and in this process; every sup and convergence time the same
    double, and the same printed table and verdict."""
    reports, outs = {}, {}
    for how in ("--serial", "--workers=2"):
        path = tmp_path / f"{how.strip('-')}.json"
        p = subprocess.run([sys.executable, "-m", "hosm.cli", "--build-dir", str(fmu_dir),
                            "reproduce", "--only", "chain4", "--only", "chain4-output",
                            "--no-build", "--set", "stop=1", "--set", "window=0.5:1", how,
                            "--json", str(path)], capture_output=True, text=True, timeout=900)
        assert p.returncode in (0, 1), p.stderr
        reports[how] = json.loads(path.read_text())["cases"]
        outs[how] = p.stdout
        progress = [x for x in p.stderr.splitlines() if re.match(r"\[\s*\d+/6\]", x)]
        assert len(progress) == 6, p.stderr     # one line per row (beside the status lines)
    serial, parallel = reports["--serial"], reports["--workers=2"]
    assert len(serial) == 4
    for a, b in zip(serial, parallel):
        for key in ("case", "tau", "ours", "paper", "ratio", "convergence_time", "exact"):
            assert a.get(key) == b.get(key), (key, a.get(key), b.get(key))
    def table(out):   # what differs: the JSON file's name and the wall time
        return [x for x in out.splitlines() if "co-simulations" not in x and "wrote" not in x]
    assert table(outs["--serial"]) == table(outs["--workers=2"])
    assert any(x.startswith("Output-feedback goals: ") for x in table(outs["--serial"]))


@pytest.mark.slow
def test_while_rows_run_on_dask_a_status_line_names_those_running(capsys):
    """A status line at least every heartbeat while rows run (issue 26: make demo printed
    nothing for about 5 minutes while its longest rows ran): the rows finished, the ones
    running by label, the ones waiting. One worker runs one row at a time, so never more
    than one is called running, though Dask queues a second on the worker."""
    rows = [reproduce.Row("chain4", 1e-3, "paper"), reproduce.Row("chain4", 2e-3, "paper")]
    results, _ = reproduce.run(rows, in_process=True, workers=1, heartbeat=0.2,
                               sets=["stop=4", "window=3:4"])
    assert [len(r["sups"]) for r in results] == [4, 4]
    err = capsys.readouterr().err.splitlines()
    status = [x for x in err if re.match(r"\[\d+ s\] \d of 2 rows finished", x)]
    assert status, err
    pattern = (r"\[\d+ s\] (\d) of 2 rows finished, (\d) running( \(chain4 tau=0\.00[12]\))?, "
               r"(\d) waiting$")
    counts = [re.match(pattern, x) for x in status]
    assert all(counts), status
    assert all(int(m[2]) <= 1 and int(m[1]) + int(m[2]) + int(m[4]) == 2 for m in counts), status
    assert any(m[2] == "1" for m in counts), status



def test_the_readme_says_which_goals_are_missed_and_links_the_reason():
    """Issue 26: "5 of 14 met, 9 missed" with exit status 0 and a README silent on the
    missed goals read as a partial failure. The README's counts and the rows it names are
    those of the committed report (docs/measurements/reproduce.json) by misses(), and it
    links the measured reason, a heading of docs/limitations.md."""
    from pathlib import Path

    from hosm.report import LIMITATIONS, misses
    repo = Path(reproduce.__file__).resolve().parent.parent
    readme = " ".join((repo / "README.md").read_text(encoding="utf-8").split())
    cases = json.loads((repo / "docs" / "measurements" / "reproduce.json").read_text())["cases"]
    reasons, goals = misses([c for c in cases if "exact" in c])
    m = re.search(r"\*\*Of their (\d+) figures, (\d+) meet the goal and (\d+) miss it\*\*",
                  readme)
    assert m and [int(g) for g in m.groups()] == [goals, goals - len(reasons), len(reasons)]
    assert f"{goals - len(reasons)} of {goals} met, {len(reasons)} missed" in readme
    for case in {r.split()[0] for r in reasons}:
        assert f"{case}'s" in readme, case
    link = re.search(r"\]\((docs/limitations\.md)#([a-z0-9-]+)\)", readme)
    assert link and link[1] == LIMITATIONS
    headings = [re.sub(r"[^a-z0-9 -]", "", h.lower()).replace(" ", "-") for h in
                re.findall(r"^#+ (.+)$", (repo / LIMITATIONS).read_text(), re.M)]
    assert link[2] in headings and "missed" in link[2]


@pytest.mark.slow
def test_car4_implicit_row_reports_the_law_output_chattering():
    """car4-implicit beside car4 (one control integrator; tau = 1e-4, 20 s, window [15, 20],
    exact derivatives, Euler car, in process): the implicit law's u' = u^(1) has TV per
    second at least 10x below the explicit one's (measured 3.82e5 -> 4.53e3) and is at
    |u'| = alpha on under 5 % of the window's steps (100 % -> 0.9 %); every sup |sigma^(j)|
    is no worse than the explicit loop's (1.03, 1.03, 1.03, 1.38); the table shows u^(1)'s
    figures on the sigma' line."""
    from hosm.report import format_implicit_table
    rows = [r for r in reproduce.plan(only=["car4-implicit"])]
    assert [(r.case, r.kind) for r in rows] == [("car4-implicit", "implicit"), ("car4", "paper")]
    results, _ = reproduce.run(rows, in_process=True, serial=True, quiet=True)
    (rec,) = reproduce.implicit_records(rows, results)
    le, li = rec["explicit_chattering"]["law_output"], rec["chattering"]["law_output"]
    assert li["k"] == 1
    assert le["tv_per_s"] / li["tv_per_s"] >= 10.0 and le["saturated_share"] == 1.0
    assert li["saturated_share"] < 0.05
    assert all(q >= 1.0 for q in rec["explicit_over_implicit"]), rec["explicit_over_implicit"]
    line = format_implicit_table([rec]).splitlines()[2]
    assert " 1 " in line and "u^(1)" in line and f"{li['tv_per_s']:.3g}" in line
