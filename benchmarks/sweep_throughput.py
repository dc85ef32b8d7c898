"""``python -m benchmarks.sweep_throughput``: a sweep's points per second against the
stepping-only bound, for both backends, and its scaling from 1 to 2 workers on a real
``dask scheduler`` with ``dask worker`` processes.

Each case is a Monte Carlo of a paper scenario (its own tau, horizon and window; chain4:
x(0) uniform in [0.5, 1.5], tau = 1e-2 s, 1,200 steps, window [10, 12] s; car3: y(0)
uniform in [-1, 1] m, tau = 1e-3 s, 30,000 steps, window [25, 30] s; seed 0):

- the *stepping-only bound*: the same points co-simulated one after the other in this
  process on FMUs instantiated once (:class:`hosm.sweep.PointRunner`), the sum of the
  co-simulations' times (reset, initialization, steps, termination, the figures' monitor;
  not the scenario's parsing nor the instantiation) divided by the workers;
- the *sweep*: ``hosm sweep``'s path (:func:`hosm.sweep.run_sweep`, warm workers) on a
  LocalCluster of ``--workers`` single-threaded processes, its wall time from the first
  submit to the last row written (the cluster's start is shown apart);
- their *ratio*, sweep wall / bound (1 would be no overhead at all), and how *busy* the
  workers were: the sum of the points' wall times on their workers (the co-simulation, the
  point's scenario and, for a worker's first point, the imports and the FMUs'
  instantiation) over workers x sweep wall (the rest is Dask, the client and idle time),
  and *co-sim*, the points' co-simulation times on the workers over the same in this
  process (above 1: the workers' steps ran slower, sharing the cores);
- with ``--isolate-points``, the same for ``--isolate`` (a child process per point);
- the scaling: one sweep on a started ``dask scheduler`` with one ``dask worker`` process,
  then the same with a second one (``--nthreads 1`` each), and the speed-up;
- ``--long N`` instead: one Monte Carlo of N chain4 points (native) on the LocalCluster, its
  wall time, points per second and the peak resident memory of the client (this process)
  and of each worker process (``getrusage``'s ``ru_maxrss``).

Every sweep's rows must equal the in-process rows of the same points, figure for figure
(the warm workers' promise): the benchmark says so, or exits 1.

A benchmark, not a test: the machine's load moves the figures; compare the ratios of one
run, and read the load average it prints.
"""
import argparse
import contextlib
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from hosm_core.errors import HosmError

#: scenario -> its Monte Carlo perturbation
CASES = {"chain4": "plant.x0_0=0.5:1.5", "car3": "plant.y0=-1:1"}
SAME = ("id", "status", "sup", "convergence_time", "converged")


def stepping_bound(plan, build_dir, backend):
    """The points of ``plan`` one after the other in this process on one warm runner; return
    (sum of their co-simulations' seconds, their rows)."""
    from hosm import sweep
    spec = sweep.spec(plan, build_dir, backend)
    with sweep.PointRunner(spec) as runner:
        rows = [runner.run(p) for p in plan.points]
    bad = [r for r in rows if r["status"] != "ok"]
    if bad:
        raise HosmError(f"point {bad[0]['id']} failed in process: {bad[0]['message']}")
    return sum(r["seconds"] for r in rows), rows


def timed_sweep(plan, client, build_dir, backend, isolate=False):
    """One sweep of ``plan`` on ``client``'s cluster; return (wall [s], rows in plan order)."""
    from hosm import sweep
    with tempfile.TemporaryDirectory(prefix="hosm_throughput_") as tmp:
        report = sweep.run_sweep(plan, tmp, client=client, build_dir=build_dir, quiet=True,
                                 backend=backend, isolate=isolate)
        return report.seconds, [dict(r) for r in report.ordered()]


def _same(rows, reference):
    return [[r[k] for k in SAME] for r in rows] == [[r[k] for k in SAME] for r in reference]


@contextlib.contextmanager
def started_scheduler(folder):
    """A ``dask scheduler`` process on 127.0.0.1 (no dashboard); yields (its address, a
    function that starts one more ``dask worker`` process with one thread)."""
    dask = Path(sys.executable).parent / "dask"
    log = open(Path(folder) / "cluster.log", "w")
    file = Path(folder) / "scheduler.json"
    procs = []

    def start(args):
        procs.append(subprocess.Popen([str(dask), *args], stdout=log, stderr=subprocess.STDOUT,
                                      cwd=folder))

    try:
        start(["scheduler", "--host", "127.0.0.1", "--port", "0", "--no-dashboard",
               "--scheduler-file", str(file)])
        deadline = time.monotonic() + 60
        while not file.is_file():
            if procs[0].poll() is not None or time.monotonic() > deadline:
                raise HosmError(f"dask scheduler did not start: see {folder}/cluster.log")
            time.sleep(0.2)
        address = json.loads(file.read_text())["address"]
        yield address, lambda: start(["worker", address, "--nthreads", "1", "--host",
                                      "127.0.0.1", "--no-dashboard"])
    finally:
        for p in reversed(procs):
            p.terminate()
        for p in reversed(procs):
            try:
                p.wait(timeout=20)
            except subprocess.TimeoutExpired:
                p.kill()
        log.close()


def scaling(plan, build_dir, backend):
    """The sweep on a started scheduler with 1, then 2 ``dask worker`` processes; return
    [(workers, wall, rows)]."""
    from distributed import Client
    out = []
    with tempfile.TemporaryDirectory(prefix="hosm_throughput_cluster_") as folder, \
            started_scheduler(folder) as (address, add_worker):
        with Client(address, timeout=30) as client:
            for n in (1, 2):
                add_worker()
                client.wait_for_workers(n, timeout=120)
                wall, rows = timed_sweep(plan, client, build_dir, backend)
                out.append((n, wall, rows))
    return out


def peak_rss_mib(client=None):
    """Peak resident memory [MiB] of this process, or of each of ``client``'s workers."""
    import resource

    def peak():
        return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
    if client is None:
        return peak()
    return sorted(client.run(peak).values())


def long_run(n, workers, build_dir):
    """``--long``: the Monte Carlo of ``n`` chain4 native points; print its figures."""
    from hosm import sweep
    p = sweep.plan("chain4", samples=n, perturb=[CASES["chain4"]])
    with sweep.connect(workers=workers) as client:
        client.wait_for_workers(workers)
        before = peak_rss_mib()
        wall, ok, converged = None, 0, 0
        with tempfile.TemporaryDirectory(prefix="hosm_throughput_long_") as tmp:
            report = sweep.run_sweep(p, tmp, client=client, build_dir=build_dir, quiet=True,
                                     backend="native")
            wall = report.seconds
            for pid in report.rows:
                r = report.rows[pid]
                ok += r["status"] == "ok"
                converged += bool(r["converged"])
            size = (Path(tmp) / sweep.RESULTS).stat().st_size
        client_peak, worker_peaks = peak_rss_mib(), peak_rss_mib(client)
    print(f"chain4 native Monte Carlo, {n} points: {wall:.1f} s wall ({n / wall:.1f} "
          f"points/s), {ok} ok, {converged} converged; results.jsonl {size / 2**20:.1f} MiB")
    print(f"peak resident memory: client {client_peak:.0f} MiB ({before:.0f} MiB before the "
          f"sweep), workers " + ", ".join(f"{m:.0f}" for m in worker_peaks) + " MiB")
    return 0 if ok == n else 1


def main(argv=None):
    ap = argparse.ArgumentParser(prog="python -m benchmarks.sweep_throughput",
                                 description=__doc__.split("\n")[0].strip("`"))
    ap.add_argument("--chain4-points", type=int, default=1000,
                    help="chain4 native Monte Carlo points (default 1000)")
    ap.add_argument("--car3-points", type=int, default=200,
                    help="car3 native Monte Carlo points (default 200)")
    ap.add_argument("--python-points", type=int, default=60,
                    help="chain4 pythonfmu Monte Carlo points (default 60; 0: none)")
    ap.add_argument("--isolate-points", type=int, default=20,
                    help="chain4 native points with --isolate (default 20; 0: none)")
    ap.add_argument("--scaling-points", type=int, default=400,
                    help="chain4 native points of the 1 vs 2 worker runs on a started "
                         "scheduler (default 400; 0: none)")
    ap.add_argument("--long", type=int, default=0, metavar="N",
                    help="only a Monte Carlo of N chain4 native points: wall time and peak "
                         "memory of the client and the workers")
    ap.add_argument("--workers", type=int, default=2,
                    help="LocalCluster worker processes (default 2)")
    ap.add_argument("--build-dir", help="where the FMUs are (default: build/)")
    args = ap.parse_args(argv)
    counts = {k: getattr(args, k) for k in ("chain4_points", "car3_points", "python_points",
                                            "isolate_points", "scaling_points", "workers",
                                            "long")}
    bad = [k for k, v in counts.items() if v < 0 or (k == "workers" and v < 1)]
    if bad:
        print(f"hosm: error: --{bad[0].replace('_', '-')} {counts[bad[0]]}: expected a count "
              f">= {1 if bad[0] == 'workers' else 0}", file=sys.stderr)
        return 2
    from hosm import backends, sweep
    from hosm.scenario import DEFAULT_BUILD_DIR
    build_dir = Path(args.build_dir or DEFAULT_BUILD_DIR).resolve()
    if args.long:
        try:
            backends.ensure(build_dir, "native", quiet=True)
            return long_run(args.long, args.workers, build_dir)
        except HosmError as e:
            print(f"hosm: error: {e}", file=sys.stderr)
            return 2
    cases = [(name, "native", n, False) for name, n in (("chain4", args.chain4_points),
                                                        ("car3", args.car3_points)) if n]
    cases += [("chain4", "python", args.python_points, False)] * bool(args.python_points)
    cases += [("chain4", "native", args.isolate_points, True)] * bool(args.isolate_points)
    load = os.getloadavg()[0] if hasattr(os, "getloadavg") else float("nan")
    print(f"hosm sweep throughput: Monte Carlo (seed 0) of chain4 ({CASES['chain4']}, tau = "
          f"1e-2 s, 1200 steps) and car3 ({CASES['car3']}, tau = 1e-3 s, 30000 steps); "
          f"{args.workers} LocalCluster workers; {os.cpu_count()} cores, load average "
          f"{load:.1f} before")
    print(f"{'case':<24} {'points':>6} {'bound [s]':>9} {'sweep [s]':>9} {'points/s':>9} "
          f"{'bound pts/s':>11} {'ratio':>6} {'busy':>5} {'co-sim':>6}  rows equal")
    ok = True
    try:
        for b in sorted({c[1] for c in cases}):
            backends.ensure(build_dir, b, quiet=True)
        t0 = time.perf_counter()
        with sweep.connect(workers=args.workers) as client:
            client.wait_for_workers(args.workers)
            startup = time.perf_counter() - t0
            for name, backend, n, isolate in cases:
                p = sweep.plan(name, samples=n, perturb=[CASES[name]])
                step_s, reference = stepping_bound(p, build_dir, backend)
                bound = step_s / args.workers
                wall, rows = timed_sweep(p, client, build_dir, backend, isolate)
                same = _same(rows, reference)
                ok = ok and same
                label = f"{name} {backend}" + (" --isolate" if isolate else "")
                busy = sum(r["wall"] for r in rows) / (args.workers * wall)
                cosim = sum(r["seconds"] or 0 for r in rows) / step_s
                print(f"{label:<24} {n:>6} {bound:>9.2f} {wall:>9.2f} {n / wall:>9.1f} "
                      f"{n / bound:>11.1f} {wall / bound:>6.2f} {busy:>5.0%} {cosim:>6.2f}  "
                      f"{'yes' if same else 'NO'}", flush=True)
        print(f"(LocalCluster start {startup:.1f} s, not counted)")
        if args.scaling_points:
            p = sweep.plan("chain4", samples=args.scaling_points, perturb=[CASES["chain4"]])
            runs = scaling(p, build_dir, "native")
            print(f"scaling on a started dask scheduler, chain4 native, {args.scaling_points} "
                  f"points:")
            print(f"{'dask worker processes':>21} {'sweep [s]':>9} {'points/s':>9} "
                  f"{'speed-up':>8}")
            for n, wall, rows in runs:
                same = _same(rows, runs[0][2])
                ok = ok and same and all(r["status"] == "ok" for r in rows)
                print(f"{n:>21} {wall:>9.2f} {len(rows) / wall:>9.1f} "
                      f"{runs[0][1] / wall:>8.2f}" + ("" if same else "  rows differ"))
    except HosmError as e:
        print(f"hosm: error: {e}", file=sys.stderr)
        return 2
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
