"""hosm reproduce: the rows in parallel (a LocalCluster, each row in its own process) give the
same doubles as one after the other in one process; the verdict says what the rows say."""
import json
import math
import subprocess
import sys

import pytest

from hosm import reproduce
from hosm.report import OUTPUT_ROWS, verdict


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
    assert len(lines) == 4
    # one figure beyond 3x turns the verdict
    records.append(_rec("car4", 1e-4, [4e-5], [9.6e-6]))
    lines, ok = verdict(records, [])
    assert not ok and "within 3x: NO" in lines[0] and "car4 tau=0.0001" in lines[0]
    assert math.isclose(float(lines[0].split("a factor of ")[1].rstrip(")")), 4e-5 / 9.6e-6,
                        rel_tol=1e-2)


def test_the_rows_come_from_the_scenarios():
    rows = reproduce.plan()
    paper = [(r.case, r.tau) for r in rows if r.kind == "paper"]
    assert paper == [("chain4", 1e-2), ("chain4", 1e-4), ("car4", 1e-4), ("car3", 1e-3),
                     ("car3", 2e-5)]
    assert [(r.case, r.tau) for r in rows if r.kind == "output"] == OUTPUT_ROWS
    assert [(r.case, r.tau) for r in rows if r.kind == "exact"] == OUTPUT_ROWS
    # the figures: each paper case at its own scenario tau
    assert [(r.case, r.tau) for r in rows if r.figures] == [("chain4", 1e-2), ("car4", 1e-4),
                                                           ("car3", 1e-3)]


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
        progress = [x for x in p.stderr.splitlines() if x.startswith("[")]
        assert len(progress) == 6, p.stderr     # one line per row
    serial, parallel = reports["--serial"], reports["--workers=2"]
    assert len(serial) == 4
    for a, b in zip(serial, parallel):
        for key in ("case", "tau", "ours", "paper", "ratio", "convergence_time", "exact"):
            assert a.get(key) == b.get(key), (key, a.get(key), b.get(key))
    def table(out):   # what differs: the JSON file's name and the wall time
        return [x for x in out.splitlines() if "co-simulations" not in x and "wrote" not in x]
    assert table(outs["--serial"]) == table(outs["--workers=2"])
    assert any(x.startswith("Output-feedback goals: ") for x in table(outs["--serial"]))
