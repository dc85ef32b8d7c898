"""Soak: a long car3 run whose resident memory must not grow with the horizon.

``python -m benchmarks.soak [--fmu-steps N] [--in-process-steps M] [--rows R] [--backend B]``

car3 (the scenario file: nested 3-sliding controller, cascade differentiator, kinematic car
by explicit Euler, Gauss-Seidel with the controller first) at tau = 1e-3 s over N (through
the FMUs, :mod:`hosm.master`) and M (in process, :mod:`hosm_core.closed_loop`) steps. The
sups over the last 10 % of the horizon and the convergence time are computed online
(:class:`hosm_core.metrics.Monitor`); at most R rows are recorded (every k-th step). The
resident set size (VmRSS of /proc/self/status) is read at the first progress tick, after
1 % of the steps (the start: initialized, buffers allocated, the transient of the
convergence staircases over) and after the last step; the growth from the start to the last step
must stay under 1 MiB (the exit status is 1 otherwise). The result array (``--rows`` rows,
assembled after the last step) is reported beside it.

The defaults, 1e6 steps through the FMUs and 1e7 in process, fit in a few minutes on a
shared machine (the FMUs cost about 30 us a step; 1e7 of them would take over 5 minutes).
"""
import argparse
import sys
import time

LIMIT = 1 << 20  # bytes


def rss():
    """This process's resident set size in bytes (Linux)."""
    with open("/proc/self/status") as f:
        for line in f:
            if line.startswith("VmRSS:"):
                return int(line.split()[1]) * 1024
    raise RuntimeError("VmRSS not found in /proc/self/status")


def soak(kind, steps, rows=10_000, build_dir=None, backend="python"):
    """Run car3 for ``steps`` steps; return a dict of the figures and the two RSS."""
    from hosm import scenario as sc
    from hosm_core.closed_loop import every_for
    tau = 1e-3
    stop = steps * tau
    s = sc.load("car3").with_overrides(tau=tau, stop=stop, sets=[f"window={0.9 * stop}:{stop}"])
    mon = sc.monitor(s)
    seen = {}

    def progress(k):
        if "first" not in seen:
            seen["first"] = (k, rss())
        if "start" not in seen and k >= steps // 100:
            seen["start"] = (k, rss())
        seen["end"] = (k, rss()) if k == steps else seen.get("end")

    t0 = time.perf_counter()
    every = every_for(steps, rows)
    if kind == "fmu":
        result = sc.run_fmus(s, build_dir, record_every=every, progress=progress, monitor=mon,
                             backend=backend)
    else:
        result = sc.run_in_process(s, record_every=every, monitor=mon, progress=progress)
    seconds = time.perf_counter() - t0
    end = seen["end"][1]  # after the last step, before the result array is assembled
    return dict(kind=kind, steps=steps, tau=tau, window=s.window, rows=len(result),
                every=every, first_step=seen["first"][0], rss_first=seen["first"][1],
                start_step=seen["start"][0], rss_start=seen["start"][1],
                rss_end=end, growth=end - seen["start"][1], seconds=seconds,
                rss_after=rss(), result_bytes=result.nbytes,
                sups=sc.accuracy(mon, s), t_conv=sc.sigma_convergence_time(mon, s))


def main(argv=None):
    ap = argparse.ArgumentParser(prog="python -m benchmarks.soak", description=__doc__.split("\n")[0])
    ap.add_argument("--fmu-steps", type=float, default=1e6)
    ap.add_argument("--in-process-steps", type=float, default=1e7)
    ap.add_argument("--rows", type=int, default=10_000, help="rows recorded at most")
    ap.add_argument("--build-dir")
    ap.add_argument("--backend", choices=("python", "native"), default="python",
                    help="whose FMUs the FMU soak runs (native: about 20x fewer us a step)")
    args = ap.parse_args(argv)
    from hosm.backends import ensure
    ensure(args.build_dir, args.backend, quiet=True)
    ok = True
    for kind, steps in (("in-process", int(args.in_process_steps)), ("fmu", int(args.fmu_steps))):
        if steps <= 0:
            continue
        r = soak(kind, steps, args.rows, args.build_dir, args.backend)
        good = r["growth"] < LIMIT
        ok &= good
        label = f"fmu ({args.backend})" if kind == "fmu" else kind
        print(f"soak {label}: car3, {r['steps']:.3g} steps of tau = {r['tau']:g} s "
              f"({r['seconds']:.0f} s wall), {r['rows']} rows kept (every {r['every']}. step); "
              f"RSS {r['rss_first'] / 2**20:.2f} MiB after step {r['first_step']}, "
              f"{r['rss_start'] / 2**20:.2f} MiB after step {r['start_step']} (1 %), "
              f"{r['rss_end'] / 2**20:.2f} MiB after the last step: growth "
              f"{r['growth'] / 2**10:.0f} KiB ({'ok' if good else 'OVER'} the 1 MiB limit); "
              f"{r['rss_after'] / 2**20:.2f} MiB with the result array "
              f"({r['result_bytes'] / 2**20:.2f} MiB, bounded by --rows); "
              f"sup|sigma^(j)| over [{r['window'][0]:g}, {r['window'][1]:g}] = "
              + ", ".join(f"{v:.3g}" for v in r["sups"])
              + "; convergence time " + ("never" if r["t_conv"] is None
                                         else f"{r['t_conv']:.6g} s"), flush=True)
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
