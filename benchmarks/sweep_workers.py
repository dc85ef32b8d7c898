"""``python -m benchmarks.sweep_workers``: wall time of one sweep with 1 and 2 Dask workers.

The same sweep (chain4 through the FMUs, N Monte Carlo samples of x(0) in [0.5, 1.5] at one
tau) runs on a fresh LocalCluster of each size on this machine; the table gives the sweep's wall
time (first submit to last row written; the cluster's start-up is shown apart), the speed-up
over one worker and the wall time per point. The rows of every run must be equal (the same
co-simulations): the benchmark says so, or fails.

A benchmark, not a test: machines are noisy, so compare the ratios of one run.
"""
import argparse
import os
import sys
import tempfile
import time

from hosm_core.errors import HosmError


def bench(points=8, tau=2e-3, workers=(1, 2), build_dir=None, quiet=True):
    """Run the sweep once per worker count; return [(workers, startup s, sweep s, rows)]."""
    from hosm import sweep
    from hosm import builder
    builder.ensure(build_dir)
    p = sweep.plan("chain4", grid=[f"tau={tau!r}"], samples=points,
                   perturb=["plant.x0_0=0.5:1.5"])
    out = []
    for n in workers:
        t0 = time.perf_counter()
        with sweep.connect(workers=n) as client:
            startup = time.perf_counter() - t0
            client.wait_for_workers(n)
            with tempfile.TemporaryDirectory(prefix="hosm_sweep_bench_") as tmp:
                report = sweep.run_sweep(p, tmp, client=client, build_dir=build_dir,
                                         quiet=quiet)
        out.append((n, startup, report.seconds, report.ordered()))
    return p, out


def main(argv=None):
    ap = argparse.ArgumentParser(prog="python -m benchmarks.sweep_workers",
                                 description=__doc__.split("\n")[0])
    ap.add_argument("--points", type=int, default=8, help="points in the sweep (default 8)")
    ap.add_argument("--tau", type=float, default=2e-3,
                    help="communication step [s] (divides 12; default 2e-3: 6000 steps)")
    ap.add_argument("--workers", default="1,2", help="worker counts (default 1,2)")
    ap.add_argument("--build-dir", help="where the FMUs are (default: build/)")
    ap.add_argument("--quiet", "-q", action="store_true", help="no progress bars")
    args = ap.parse_args(argv)
    try:
        counts = [int(x) for x in args.workers.split(",") if x.strip()]
        if not counts or min(counts) < 1:
            raise ValueError
    except ValueError:
        print(f"hosm: error: --workers {args.workers!r}: expected counts >= 1 such as 1,2",
              file=sys.stderr)
        return 2
    load = os.getloadavg()[0] if hasattr(os, "getloadavg") else float("nan")
    try:
        p, runs = bench(args.points, args.tau, counts, args.build_dir, args.quiet)
    except HosmError as e:
        print(f"hosm: error: {e}", file=sys.stderr)
        return 2
    keys = ("id", "status", "sup", "convergence_time")
    ref = [{k: r[k] for k in keys} for r in runs[0][3]]
    same = all([{k: r[k] for k in keys} for r in rows] == ref for *_, rows in runs)
    ok = sum(r["status"] == "ok" for r in runs[0][3])
    per_point = sum(r["seconds"] for r in runs[0][3]) / max(1, len(runs[0][3]))
    print(f"hosm sweep bench: chain4 through the FMUs, {len(p.points)} points (Monte Carlo of "
          f"plant.x0_0 in [0.5, 1.5]), tau = {args.tau:g} s, horizon 12 s "
          f"({round(12 / args.tau)} steps); {ok}/{len(p.points)} ok; "
          f"co-simulation {per_point:.2f} s per point on 1 worker; {os.cpu_count()} cores, "
          f"load average {load:.1f} before")
    print(f"{'workers':>7} {'cluster start [s]':>17} {'sweep wall [s]':>14} "
          f"{'speed-up':>8} {'s/point':>8}")
    base = runs[0][2]
    for n, startup, seconds, rows in runs:
        print(f"{n:>7} {startup:>17.2f} {seconds:>14.2f} {base / seconds:>8.2f} "
              f"{seconds / len(rows):>8.2f}")
    print("rows equal across worker counts: " + ("yes" if same else "NO"))
    return 0 if same and ok == len(p.points) else 1


if __name__ == "__main__":
    sys.exit(main())
