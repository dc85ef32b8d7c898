"""``hosm``: build the FMUs, co-simulate the paper's examples (or your own FMU), reproduce the
paper's table, sweep, plot, bench.

Every user mistake ends in one line on stderr and exit status 2, never a traceback. The
handlers here are thin: each reads its options and calls a library function with typed
arguments (:func:`hosm.sweep.main`, :func:`hosm.tuning.run`,
:func:`hosm.toolchains.crosscheck.crosscheck`, :func:`hosm.reproduce.run`, ...). The global
options (``--build-dir``, ``--quiet``) are one parent parser shared by every command, so they
may come before or after it.
"""
import argparse
import json
import re
import sys
import textwrap
import time
from pathlib import Path

from hosm_core.errors import HosmError

EXAMPLES = """examples:
  hosm build                                  build the FMUs into build/
  hosm build --platforms host                 the same, native binaries for this machine only
  hosm run chain4 --tau 1e-4                  co-simulate a scenario, print its accuracy
  hosm run car3 --set controller.alpha=25 --out out/car3
  hosm reproduce --json out/reproduce.json    every row of the paper's table (and beyond it)
  hosm fmu msd/MassSpringDamper.py            your pythonfmu plant script as a self-contained FMU
  hosm init-scenario msd/MassSpringDamper.fmu --sigma x --u F --r 2 --C 5 --Km 0.8 --KM 1.25
                                              a scenario for your own plant FMU
  hosm run msd/MassSpringDamper.toml          ... and run it
  hosm tune --r 3 --C 1.56 --Km 19.9 --KM 23.3 --alpha 20    alpha and L for a plant's bounds
  hosm plot out/car3/result.csv               figures from a saved result
  hosm bench                                  microseconds per communication step
"""


class _Wrap(argparse.HelpFormatter):
    """argparse's formatter with option help wrapped at spaces only: textwrap's default
    also breaks after a hyphen, and a scenario's name (chain4-output-known) came out cut in
    two in ``--help``."""

    def _split_lines(self, text, width):
        return textwrap.wrap(" ".join(text.split()), width, break_on_hyphens=False)


class _RawWrap(argparse.RawDescriptionHelpFormatter, _Wrap):
    """:class:`_Wrap` for the parsers whose description and epilog are laid out by hand."""


class _Parser(argparse.ArgumentParser):
    """argparse's parser, taking ``-1e-3`` for a value: argparse reads a word that starts
    with ``-`` as an option unless it looks like a negative number, and its test for one
    knows no exponent, so ``--tau -1e-3`` ended in "expected one argument" instead of the
    check of tau. An unrecognized argument is reported with the usage of the command it
    was given to, not the top-level one."""

    NUMBER = re.compile(r"^-(\d+\.?\d*|\.\d+)([eE][-+]?\d+)?$")

    def __init__(self, *args, formatter_class=argparse.HelpFormatter, **kwargs):
        formatter_class = {argparse.HelpFormatter: _Wrap,
                           argparse.RawDescriptionHelpFormatter: _RawWrap}.get(
                               formatter_class, formatter_class)
        super().__init__(*args, formatter_class=formatter_class, **kwargs)
        self._negative_number_matcher = self.NUMBER

    def parse_args(self, args=None, namespace=None):
        args, extra = self.parse_known_args(args, namespace)
        if extra:
            command = getattr(args, "command", None)
            where = self._commands.choices.get(command, self) if command else self
            where.error(f"unrecognized arguments: {' '.join(extra)}")
        return args


def _scenario_help(default=None):
    from .scenario import available
    text = f"{', '.join(available())}, or a path to a scenario .toml"
    return text + (f" (default: {default})" if default else "")


def _scenario(args):
    from . import scenario as sc
    s = sc.load(args.scenario)
    return s.with_overrides(tau=args.tau, stop=args.stop, sets=args.set or (),
                            converged_below=getattr(args, "converged_below", None))


_ENSURED = {}  # (build_dir, backend) -> FMU paths, checked once per command


def _ensure_fmus(build_dir, quiet, backend="python", fmi=2, names=None):
    """The FMUs (``names``, default all), built when missing or stale; checked once per
    command. What was built is said on stderr (one line per FMU), what was up to date is not."""
    import contextlib
    import io
    from .backends import ensure
    key = (str(build_dir), backend, fmi, None if names is None else tuple(names))
    if key not in _ENSURED:
        said = io.StringIO()
        with contextlib.redirect_stdout(said):
            _ENSURED[key] = ensure(build_dir, backend, names=names, quiet=quiet, fmi=fmi)
        for line in said.getvalue().splitlines():
            if ": built " in line:
                print(f"hosm: {line}", file=sys.stderr)
    return _ENSURED[key]


def _simulate(s, args, desc=None):
    """Run through the FMUs (or in process with --in-process); return (result, seconds,
    monitor). The figures are computed at every step by the monitor; the result keeps at
    most --csv-rows rows (every k-th step), so memory does not grow with the horizon."""
    from . import scenario as sc
    from .progress import Progress
    from hosm_core.closed_loop import every_for, step_count
    backend = args.backend or "python"
    fmi = getattr(args, "fmi", None) or 2
    if args.in_process and (backend != "python" or fmi != 2):
        option = f"--fmi {fmi}" if fmi != 2 else f"--backend {backend}"
        raise HosmError(f"{option} with --in-process: expected one of them (in process runs "
                        "hosm_core, no FMUs)")
    n = step_count(s.tau, s.stop)
    every = every_for(n, getattr(args, "csv_rows", None) or 50_000)
    mon = sc.monitor(s)
    if not args.in_process and not args.no_build and s.own_models():
        # the scenario's own models only (a user's FMU is not built)
        _ensure_fmus(args.build_dir, args.quiet, backend, fmi, names=s.own_models())
    t0 = time.perf_counter()   # the co-simulation's time, not the build check's
    if args.in_process:  # (a user's FMU has no in-process twin: one line says so)
        result = sc.run_in_process(s, record_every=every, monitor=mon)
    else:
        bar = Progress(n, desc or s.name, "step", quiet=args.quiet)
        try:
            result = sc.run_fmus(s, args.build_dir, progress=bar.set, record_every=every,
                                 monitor=mon, backend=backend, fmi=fmi)
        finally:
            bar.close()
    return result, time.perf_counter() - t0, mon


def cmd_build(args):
    from . import builder
    from .toolchains.ssp import build_extras
    backends = args.backend or tuple(builder.BACKENDS)
    built = builder.build(args.build_dir, names=args.models or None, backends=backends,
                        force=args.force, quiet=args.quiet, platforms=args.platforms)
    extras = build_extras(args.build_dir, backends=backends) if not args.models else []
    if not args.quiet:   # the table of the files; --quiet: errors only
        for backend, paths in built.items():
            for name, p in paths.items():
                print(f"{name:<22} {backend:<7} {p}")
        for p in extras:
            print(f"{p.stem + ' (SSP)':<22} {'':<7} {p}")
    return 0


def cmd_fmu(args):
    from .pythonfmu_support import build, check_standalone
    from .userfmu import describe
    path = build(args.script, dest=args.out, extra=args.with_ or ())
    md = describe(path)
    kinds = {}
    for v in md.modelVariables:
        kinds.setdefault(v.causality, []).append(v.name)
    print(f"wrote {path}: model {md.modelName}, FMI {md.fmiVersion} co-simulation; "
          + "; ".join(f"{k}s {', '.join(kinds[k])}" for k in ("input", "output", "parameter")
                      if k in kinds))
    if not args.no_check:
        failed = check_standalone(path)
        if failed:
            raise HosmError(f"{path} was built but fails to run where hosm is not installed "
                            f"(python -S, fmpy): {failed.splitlines()[-1]}")
        print("checked: it instantiates and steps in a Python where hosm cannot be imported")
    print(f"next: hosm init-scenario {path} --sigma OUTPUT --u INPUT --r R --C C --Km KM "
          "--KM KM")
    return 0


def _fmus_label(args, scenario):
    """What the run's header line says it ran through: "the FMUs", "the native FMUs" or
    "the native FMI 3.0 FMUs" of the project's models, and each user's FMU by its file and
    FMI version ("our native FMI 3.0 FMU (controller) and your FMI 2.0 FMU MSD.fmu
    (plant)")."""
    from . import userfmu
    kind = ("FMUs" if args.backend != "native" else "native FMUs" if (args.fmi or 2) == 2
            else f"native FMI {args.fmi}.0 FMUs")
    if not scenario.fmu_files:
        return f"the {kind}"
    ours = [i for i in scenario.models if scenario.is_ours(i)]
    parts = [f"our {kind if len(ours) > 1 else kind[:-1]} ({', '.join(ours)})"] if ours else []
    parts += [f"your FMI {userfmu.fmi_version(p)} FMU {Path(p).name} ({i})"
              for i, p in scenario.fmu_files.items()]
    return " and ".join(parts)


def cmd_run(args):
    from . import scenario as sc
    from .figures import write_run
    from .progress import every
    from .report import case_record, convergence_line, format_table
    s = _scenario(args)
    out = Path(args.out or Path("out") / s.name)
    out.mkdir(parents=True, exist_ok=True)
    try:
        result, seconds, mon = _simulate(s, args)
    except HosmError as e:
        partial = getattr(e, "result", None)
        if partial is not None and len(partial):
            from fmpy.util import write_csv
            path = out / "partial.csv"
            write_csv(str(path), partial[::max(1, -(-len(partial) // args.csv_rows))])
            print(f"hosm: results up to t = {partial['time'][-1]:.9g} saved in {path}",
                  file=sys.stderr)
        raise
    rec = case_record(s, sc.accuracy(mon, s), seconds, sc.convergence(mon, s),
                      sc.chattering(mon, s))
    print(f"{s.name}: tau = {s.tau:g} s, horizon [0, {s.stop:g}] s, window "
          f"[{s.window[0]:g}, {s.window[1]:g}] s, {s.ordering}"
          + (", in process" if args.in_process else
             f", through {_fmus_label(args, s)}")
          + f", {seconds:.1f} s wall")
    print(format_table([rec]))
    print(convergence_line(rec))
    step, paths = write_run(s, result, rec, out, args.csv_rows)
    print(f"wrote {paths[0]} ({every(step)}), {paths[1]}, "
          + ", ".join(p.name for p in paths[2:]))
    return 1 if args.expect_converged and not rec["converged"] else 0


#: the settings of ``hosm reproduce``, for its measurement file's metadata
REPRODUCE_WHAT = ("Every row of Levant (2001)'s table, the output-feedback rows and the "
                  "implicit-law rows beside their explicit twins, co-simulated "
                  "through the built FMUs by hosm.master (Gauss-Seidel, controller first), "
                  "with the scenario files' settings (hosm/scenarios/*.toml): the paper's "
                  "initial conditions, horizons 12 s (chain4), 20 s (car4), 30 s (car3), the "
                  "chain stepped exactly under the zero-order hold, the car by explicit Euler "
                  "as the paper (car3-implicit-rk4: by classical RK4), the sup over the window "
                  "given per row.")


def cmd_reproduce(args):
    from . import reproduce
    from .measurement import meta
    from .report import (SCHEMA, FACTOR, format_implicit_table, format_output_table,
                         format_table, verdict)
    started = meta("The paper's table through the FMUs (hosm reproduce)", REPRODUCE_WHAT)
    if args.in_process and (args.backend != "python" or args.fmi != 2):
        option = f"--fmi {args.fmi}" if args.fmi != 2 else f"--backend {args.backend}"
        raise HosmError(f"{option} with --in-process: expected one of them (in process runs "
                        "hosm_core, no FMUs)")
    rows = reproduce.plan(args.scenarios, args.only or (), args.paper_only)
    if not args.no_build and not args.in_process:
        _ensure_fmus(args.build_dir, args.quiet, args.backend, args.fmi)
    results, seconds = reproduce.run(
        rows, sets=args.set or (), backend=args.backend, build_dir=args.build_dir,
        figures_dir=args.figures, workers=args.workers, serial=args.serial, quiet=args.quiet,
        in_process=args.in_process, fmi=args.fmi)
    records, beyond = reproduce.records(rows, results, args.set or ())
    if records:
        print("The paper's table (Levant 2001) against our co-simulation, sup |sigma^(j)| over "
              f"the window; ratio = ours / paper (within {FACTOR:g}x is the target)")
        print(format_table(records))
    if beyond:
        print()
        print("Beyond the paper: sigma alone fed back (the controller's arbitrary-order "
              "differentiator, the tuning rule's L), beside the paper and the same loop fed "
              "exact derivatives; through the FMUs, windows as the paper's rows")
        print(format_output_table(beyond))
    implicit = reproduce.implicit_records(rows, results, args.set or ())
    if implicit:
        print()
        print("Beyond the paper: the implicit law (law_discretization = 1, input_gain = g_n) "
              "beside the same loop with the explicit law; sup |sigma^(j)| over the window, "
              "explicit / implicit (above 1: the implicit law is more accurate) with its goal "
              "(sigma: 100x for chain4-implicit, no worse for car4-implicit, 10x for the "
              "others; each derivative: no worse), the chattering of u over the window, and "
              "how the plant is stepped (the car: explicit Euler as the paper, or classical "
              "RK4; the chain: exactly)")
        print(format_implicit_table(implicit))
    if args.json:
        Path(args.json).parent.mkdir(parents=True, exist_ok=True)
        Path(args.json).write_text(json.dumps({"schema": SCHEMA, "meta": started,
                                               "cases": records + beyond + implicit},
                                              indent=2))
        print(f"wrote {args.json}")
    written = [p for res in results for p in res["written"] if p.endswith(".png")]
    if written:
        print(f"figures: {', '.join(sorted(written))}")
    lines, ok = verdict(records, beyond, implicit)
    where = "one after the other" if args.serial else "in parallel"
    how = ("in process" if args.in_process else f"through the {args.backend} FMUs"
           if args.fmi == 2 else f"through the native FMI {args.fmi}.0 FMUs")
    print()
    cpu = sum(res["cpu"] for res in results)
    print(f"{len(rows)} co-simulations {how} {where}, {seconds:.1f} s wall (the rows' own CPU "
          f"time: {cpu:.1f} s)"
          + ("; the native FMUs give the same figures: --backend native"
             if args.backend == "python" and not args.in_process else ""))
    print("\n".join(lines))
    return 0 if ok else 1


def cmd_tune(args):
    from .tuning import run
    return run(r=args.r, C=args.C, Km=args.Km, KM=args.KM, alpha=args.alpha,
               margin=args.margin, plant=args.plant, measure=args.measure or (),
               tau=args.tau, discretization=args.discretization,
               filtering_order=args.filtering_order, C_alpha=args.C_alpha,
               input_gain=args.input_gain)


def cmd_init_scenario(args):
    from .init_scenario import write
    from .tuning import format_suggestion
    path, rec = write(args.fmu, sigma=args.sigma, u=args.u, r=args.r, C=args.C, Km=args.Km,
                      KM=args.KM, derivatives=_names(args.derivatives),
                      metrics=_names(args.metrics), alpha=args.alpha, tau=args.tau,
                      stop=args.stop, window=args.window, out=args.out, force=args.force,
                      input_gain=args.input_gain)
    if not args.quiet:   # the rule's block; --quiet: the file written only
        print(format_suggestion(rec))
    print(f"wrote {path}: next, hosm run {path}")
    return 0


def _names(text):
    return [x.strip() for x in (text or "").split(",") if x.strip()]


def cmd_plot(args):
    from fmpy.util import read_csv
    from .figures import make_figures
    path = Path(args.result)
    if not path.is_file():
        raise HosmError(f"result file {str(path)!r} does not exist: expected a CSV written by "
                        "`hosm run`")
    try:
        result = read_csv(str(path))
    except Exception as e:
        raise HosmError(f"result file {str(path)!r} is not a result CSV ({e})") from None
    summary = path.parent / "summary.json"
    rec = json.loads(summary.read_text()) if summary.is_file() else {}
    figs = make_figures(result, args.out or path.parent, record=rec, units=rec.get("units"),
                        title=path.parent.name or path.stem)
    for p in figs:
        print(p)
    return 0


def cmd_bench(args):
    from .bench import main as bench_main
    return bench_main(steps=args.steps, build_dir=args.build_dir, quiet=args.quiet,
                      json_path=args.json, backend=args.backend, fmi=args.fmi)


def cmd_sweep(args):
    from .sweep import main
    return main(args.scenario, grid=args.grid, sets=args.set or (), samples=args.samples,
                perturb=args.perturb,
                seed=args.seed, converged_below=args.converged_below, out=args.out,
                scheduler=args.scheduler, workers=args.workers,
                connect_timeout=args.connect_timeout, build_dir=args.build_dir,
                resume=args.resume, timeout=args.timeout, quiet=args.quiet,
                backend=args.backend, table_rows=args.table_rows, fmi=args.fmi,
                isolate=args.isolate)


def cmd_crosscheck(args):
    from .toolchains.crosscheck import crosscheck
    return crosscheck(args.out, build_dir=args.build_dir, backend=args.backend,
                      validate=not args.no_validate, masters=args.masters,
                      scenarios=args.scenarios, quiet=args.quiet)


def cmd_ssp(args):
    from .toolchains.ssp import scenario_ssp
    print(scenario_ssp(args.scenario, out=args.out, tau=args.tau, stop=args.stop,
                       sets=args.set or (), backend=args.backend, build_dir=args.build_dir,
                       quiet=args.quiet))
    return 0


def cmd_compatibility(args):
    from . import compatibility
    written = compatibility.write(test_records=args.records, by_hand_file=args.by_hand,
                                  json_out=args.json, page=args.page)
    if not args.quiet:
        for path in written:
            print(f"compatibility: written {path}")
    return 0


# --- the parser ---------------------------------------------------------------------------

def _global_options(p, defaults):
    """--build-dir and --quiet: on the top-level parser with their defaults, on the parent of
    every command with none (so a value given after the command wins, and one given before it
    is not overwritten)."""
    from .scenario import DEFAULT_BUILD_DIR
    p.add_argument("--build-dir", default=str(DEFAULT_BUILD_DIR) if defaults
                   else argparse.SUPPRESS,
                   help="where the FMUs are (default: %s)" % DEFAULT_BUILD_DIR)
    p.add_argument("--quiet", "-q", action="store_true",
                   default=False if defaults else argparse.SUPPRESS,
                   help="no progress (on a terminal a bar, otherwise a plain line per stage) "
                        "and no informative blocks (build's file table, init-scenario's "
                        "tuning block): the results, the files written and errors only")
    return p


def _scenario_options(q):
    from .backends import add_argument as backend_argument
    q.add_argument("--set", action="append", metavar="NAME=VALUE",
                   help="override a parameter (controller.alpha=30, plant.x0=1, "
                        "ordering=jacobi, window=10:12); repeatable")
    q.add_argument("--in-process", action="store_true",
                   help="run the same loop with hosm_core only, without FMUs (the project's "
                        "models only: a user's FMU has no in-process twin)")
    q.add_argument("--no-build", action="store_true",
                   help="use the FMUs in the build directory as they are (default: build "
                        "them first when missing or out of date)")
    backend_argument(q)


def _add_run_and_reproduce(sub, common):
    from . import reproduce
    r = sub.add_parser("run", parents=[common],
                       help="co-simulate one scenario; print the accuracy table, write the "
                            "CSV and the figures")
    r.add_argument("scenario", help=_scenario_help())
    r.add_argument("--tau", type=float, help="communication step [s]")
    r.add_argument("--stop", type=float, help="horizon [s]")
    r.add_argument("--out", help="output folder (default: out/SCENARIO)")
    r.add_argument("--csv-rows", type=int, default=50_000,
                   help="at most this many CSV rows (decimated; default %(default)s)")
    r.add_argument("--converged-below", type=float, metavar="EPS",
                   help="converged: |sigma| < EPS from a t_c <= the window's start to the end, "
                        "the rule of hosm sweep (default: the scenario's converged_below, "
                        "1e-2 without one)")
    r.add_argument("--expect-converged", action="store_true",
                   help="exit status 1 when the loop did not converge (for tests in CI)")
    _scenario_options(r)
    r.set_defaults(func=cmd_run)

    rp = sub.add_parser(
        "reproduce", parents=[common], formatter_class=argparse.RawDescriptionHelpFormatter,
        help="run every row of the paper's table through the FMUs, in parallel; print ours, "
             "the paper's, their ratio and a verdict",
        epilog="Exit status: 0 when every figure with a paper value is within 3x of it, 1 "
               "when not (the output-feedback goals are reported, not counted), 2 on bad input.")
    rp.add_argument("scenarios", nargs="*", metavar="SCENARIO",
                    help="the rows of these scenarios instead (one per [[paper]] tau, or their "
                         "own tau): " + _scenario_help())
    rp.add_argument("--json", metavar="FILE", help="write the JSON report (schema in README)")
    rp.add_argument("--only", action="append", metavar="CASE",
                    help=f"only these cases ({', '.join(reproduce.case_names())}); "
                         "repeatable")
    rp.add_argument("--paper-only", action="store_true",
                    help="only the paper's rows (not the output-feedback rows)")
    rp.add_argument("--figures", metavar="DIR",
                    help="write the CSV and figures of each row at its scenario's own tau into "
                         "DIR/<case>/ (car3, car4, chain4 like the paper's Fig. 1)")
    rp.add_argument("--workers", type=int, metavar="N",
                    help="worker processes of the LocalCluster (default: one per core)")
    rp.add_argument("--serial", action="store_true",
                    help="one row after the other in this process (no Dask); the same figures")
    _scenario_options(rp)
    rp.set_defaults(func=cmd_reproduce)


def _add_init_scenario(sub, common):
    i = sub.add_parser(
        "init-scenario", parents=[common],
        help="write a starting scenario for your own plant FMU: HosmController connected to "
             "the outputs and input you name, alpha and L from your bounds",
        description="Write a scenario that couples HosmController to your plant FMU: "
                    "--sigma (a plant output) to controller.sigma, controller.u to --u (a "
                    "plant input), the gains from the tuning rule for sigma^(r) = h + g u, "
                    "|h| <= C, Km <= g <= KM (hosm tune).")
    i.add_argument("fmu", help="your plant's .fmu file (FMI 2.0 co-simulation)")
    i.add_argument("--sigma", required=True, metavar="OUTPUT",
                   help="the plant output that is sigma (the controller drives it to 0)")
    i.add_argument("--u", required=True, metavar="INPUT", help="the plant input of the control")
    i.add_argument("--derivatives", metavar="OUT1,OUT2,...",
                   help="plant outputs sigma', ..., sigma^(r-1), if it has them (then measured, "
                        "derivative_source = 1; default: the controller's differentiator "
                        "estimates them from sigma alone)")
    i.add_argument("--metrics", metavar="OUT1,OUT2,...",
                   help="plant outputs whose sup over the window form the table (default: "
                        "--sigma and --derivatives)")
    i.add_argument("--r", type=int, required=True, help="relative degree of sigma to u")
    i.add_argument("--C", type=float, required=True, help="bound of |h| in sigma^(r) = h + g u")
    i.add_argument("--Km", type=float, required=True, help="lower bound of g > 0")
    i.add_argument("--KM", type=float, required=True, help="upper bound of g")
    i.add_argument("--alpha", type=float, help="alpha if already chosen (default: the rule's)")
    i.add_argument("--input-gain", type=float, default=0.0, metavar="G",
                   help="g_n, a nominal g: the controller feeds g_n u into its differentiator "
                        "(input_gain, implicit discretization) and L bounds only |h| + "
                        "max|g - g_n| alpha, as hosm tune --input-gain (default 0: none)")
    i.add_argument("--tau", type=float, default=1e-3, help="communication step [s] "
                                                           "(default %(default)g)")
    i.add_argument("--stop", type=float, default=10.0, help="horizon [s] (default %(default)g)")
    i.add_argument("--window", type=float, nargs=2, metavar=("START", "END"),
                   help="the window of the sups [s] (default: the second half of the horizon)")
    i.add_argument("--out", help="the scenario file (default: the FMU's name with .toml)")
    i.add_argument("--force", action="store_true", help="replace an existing --out")
    i.set_defaults(func=cmd_init_scenario)


def _add_sweep(sub, common):
    from .backends import add_argument as backend_argument
    from .sweep import RESULTS
    q = sub.add_parser(
        "sweep", parents=[common], formatter_class=argparse.RawDescriptionHelpFormatter,
        help="a family of co-simulations on Dask (tau, gains, initial conditions, Monte Carlo "
             "over plant uncertainty)",
        description="Run a family of co-simulations through the FMUs on Dask: the product of "
                    "the --grid values times --samples Monte Carlo draws, one co-simulation "
                    "per point, on a LocalCluster (one worker process per core) or on "
                    "--scheduler.",
        epilog=f"""examples:
  hosm sweep chain4 --grid tau=1e-2,5e-3,4e-3,3e-3,2e-3       slopes against Levant's r - j
  hosm sweep chain4 --grid controller.alpha=20,40,80 --grid tau=1e-2,5e-3
  hosm sweep chain4 --samples 100 --perturb plant.x0_0=-3:3 --perturb plant.x0_1=-3:3
  hosm sweep car3 --grid controller.alpha=15,20,25 --scheduler tcp://10.0.0.5:8786

OUT/{RESULTS} gets one JSON line per finished run as it completes; an interrupted sweep
continues with the same command and --resume. Exit status: 0 when every point ran ok, 1 when
some failed (see the table), 2 on bad input (one line on stderr).""")
    q.add_argument("scenario", help=_scenario_help())
    q.add_argument("--grid", action="append", metavar="NAME=V1,V2,...",
                   help="values of one name (tau, stop, window, ordering or "
                        "INSTANCE.PARAMETER); the sweep is the product of the grids; repeatable")
    q.add_argument("--samples", type=int, default=0, metavar="N",
                   help="Monte Carlo samples per grid point (needs --perturb)")
    q.add_argument("--perturb", action="append", metavar="NAME=LOW:HIGH",
                   help="draw INSTANCE.PARAMETER uniformly in [LOW, HIGH]; repeatable")
    q.add_argument("--seed", type=int, default=0, help="seed of the draws (default 0)")
    q.add_argument("--set", action="append", metavar="NAME=VALUE",
                   help="the same value at every point (a --grid of one value); repeatable")
    q.add_argument("--converged-below", type=float, metavar="EPS",
                   help="converged: |sigma| < EPS from a t_c <= the window's start to the end "
                        "(default: the scenario's converged_below, 1e-2 without one)")
    q.add_argument("--scheduler", metavar="ADDRESS",
                   help="an existing Dask scheduler (tcp://HOST:PORT); default: a LocalCluster")
    q.add_argument("--connect-timeout", type=float, default=10.0, metavar="SECONDS",
                   help="give up reaching --scheduler after this long (default %(default)g)")
    q.add_argument("--workers", type=int, metavar="N",
                   help="LocalCluster worker processes (default: one per core)")
    q.add_argument("--timeout", type=float, metavar="SECONDS",
                   help="stop a point after this long and report it failed")
    q.add_argument("--isolate", action="store_true",
                   help="run each point in a child process of its worker (0.3 to 2 s more "
                        "per point), for FMUs that may crash their host or hang in a step; "
                        "default: each worker instantiates the FMUs once and resets them "
                        "between points")
    q.add_argument("--out", help="output folder (default: out/sweep-SCENARIO)")
    q.add_argument("--resume", action="store_true",
                   help="continue the sweep in --out: skip the points already finished ok")
    q.add_argument("--table-rows", type=int, default=40, metavar="N",
                   help="print at most N rows of the table (default %(default)s)")
    backend_argument(q)
    q.set_defaults(func=cmd_sweep)


def _add_toolchains(sub, common):
    from .backends import add_argument as backend_argument
    c = sub.add_parser(
        "crosscheck", parents=[common],
        help="write the FMI cross-check tree of every FMU and validate it with "
             "fmpy.cross_check; or run scenarios under the other masters")
    c.add_argument("scenarios", nargs="*", metavar="SCENARIO",
                   help="instead of the tree: run these scenarios (a user's FMU allowed) "
                        "under libcosim, Ecos (API and CLI) and fmpy's simulate_ssp, in Jacobi "
                        "order, against hosm.master: " + _scenario_help())
    c.add_argument("--out", default=str(Path("out") / "crosscheck"),
                   help="root of the vendor tree (default: %(default)s)")
    c.add_argument("--no-validate", action="store_true",
                   help="only write the tree, do not simulate and validate it")
    c.add_argument("--masters", action="store_true",
                   help="also run car3 and chain4 under libcosim, Ecos (API and CLI) and "
                        "fmpy's simulate_ssp and print their differences from hosm.master")
    backend_argument(c, "python (default) or native: which FMUs go into the tree (native: "
                        "under hosm.native/<version>, beside the pythonfmu ones) and run "
                        "under the masters", fmi=False)
    c.set_defaults(func=cmd_crosscheck)

    s = sub.add_parser("ssp", parents=[common],
                       help="write a scenario's system as an SSP 1.0 file (`hosm build` "
                            "writes build/Car3.ssp)")
    s.add_argument("scenario", nargs="?", default="car3", help=_scenario_help("car3"))
    s.add_argument("--out", help="the .ssp file (default: out/<Scenario>.ssp)")
    s.add_argument("--tau", type=float, help="communication step [s] (DefaultExperiment)")
    s.add_argument("--stop", type=float, help="horizon [s] (DefaultExperiment)")
    s.add_argument("--set", action="append", metavar="NAME=VALUE",
                   help="override a parameter (controller.alpha=30); repeatable")
    backend_argument(s, "python (default) or native: whose FMUs the SSP holds (a user's FMU "
                        "goes in as it is)", fmi=False)
    s.set_defaults(func=cmd_ssp)

    from .compatibility import BY_HAND, JSON_OUT, PAGE, TEST_RECORDS
    k = sub.add_parser("compatibility", parents=[common],
                       help="the compatibility information: which importer ran which FMU, with "
                            "what result, from the importer tests' records and the runs made "
                            "by hand")
    k.add_argument("--records", default=str(TEST_RECORDS),
                   help="the importer tests' records (written by every pytest run of a test "
                        "marked importer; default: %(default)s)")
    k.add_argument("--by-hand", default=str(BY_HAND),
                   help="the runs made by hand (default: %(default)s)")
    k.add_argument("--json", default=str(JSON_OUT), help="the JSON file (default: %(default)s)")
    k.add_argument("--page", default=str(PAGE), help="the Markdown page (default: %(default)s)")
    k.set_defaults(func=cmd_compatibility)


def parser():
    from .backends import BACKENDS, add_argument as backend_argument
    from .models import names as model_names
    p = _Parser(
        prog="hosm", formatter_class=argparse.RawDescriptionHelpFormatter,
        description="Levant's arbitrary-order sliding-mode controllers as FMI 2.0 and 3.0 "
                    "co-simulation FMUs, co-simulated with fmpy at a fixed step tau.",
        epilog=EXAMPLES)
    _global_options(p, defaults=True)
    common = _global_options(argparse.ArgumentParser(add_help=False), defaults=False)
    sub = p._commands = p.add_subparsers(dest="command", metavar="COMMAND")

    b = sub.add_parser("build", parents=[common],
                       help="build the FMUs of every model folder (fmu_src/<Model>/), "
                            "pythonfmu and native, into the build directory")
    b.add_argument("models", nargs="*", metavar="MODEL",
                   help=f"models to build (default: all: {', '.join(model_names())})")
    b.add_argument("--backend", action="append", choices=BACKENDS,
                   help="build only this backend (repeatable; default: both)")
    b.add_argument("--force", action="store_true", help="rebuild even when up to date")
    b.add_argument("--platforms", default="all", metavar="LIST",
                   help="the native FMUs' binaries: all (default: linux64, aarch64-linux, "
                        "win64, darwin64), host (this machine's only: the quick build), or a "
                        "comma list of FMI 2.0 folder names or platform keys")
    b.set_defaults(func=cmd_build)

    f = sub.add_parser(
        "fmu", parents=[common],
        help="build your own pythonfmu plant script into a self-contained FMU (the "
             "workarounds file and its local imports inside), checked to run without hosm")
    f.add_argument("script", help="the FMU script: a pythonfmu.Fmi2Slave subclass")
    f.add_argument("--out", metavar="DIR", help="folder of the .fmu (default: the script's)")
    f.add_argument("--with", dest="with_", action="append", metavar="PATH",
                   help="one more file or folder for the FMU's resources/; repeatable")
    f.add_argument("--no-check", action="store_true",
                   help="skip the check that it runs in a Python without hosm")
    f.set_defaults(func=cmd_fmu)

    _add_run_and_reproduce(sub, common)
    _add_init_scenario(sub, common)

    from .tuning import add_arguments as tune_arguments
    tu = sub.add_parser("tune", parents=[common],
                        help="suggest alpha and the differentiator gain L from the plant's "
                             "bounds (|h| <= C, Km <= g <= KM), with the measured margin")
    tune_arguments(tu)
    tu.set_defaults(func=cmd_tune)

    pl = sub.add_parser("plot", parents=[common], help="figures from a result CSV")
    pl.add_argument("result", help="result.csv written by `hosm run` (its summary.json beside "
                                   "it gives the window, the paper's figures and the units)")
    pl.add_argument("--out", help="folder for the PNGs (default: next to the CSV)")
    pl.set_defaults(func=cmd_plot)

    be = sub.add_parser("bench", parents=[common],
                        help="microseconds per communication step: car3 through the FMUs, in "
                             "process, and two trivial FMUs (the floor)")
    be.add_argument("--steps", type=int, default=20_000, help="steps per measurement")
    be.add_argument("--json", metavar="FILE",
                    help='write {"rows": [{"name", "us_per_step"}, ...]} to FILE')
    backend_argument(be, "native: the native FMUs' rows too, beside the pythonfmu rows")
    be.set_defaults(func=cmd_bench)

    _add_toolchains(sub, common)
    _add_sweep(sub, common)
    return p


def main(argv=None):
    p = parser()
    args = p.parse_args(argv)
    if not getattr(args, "func", None):
        p.print_help()
        return 2
    try:
        if hasattr(args, "fmi"):  # --fmi 3 alone means the native backend
            from .backends import resolve
            resolve(args)
        return args.func(args)
    except HosmError as e:
        print(f"hosm: error: {e}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("hosm: interrupted", file=sys.stderr)
        return 130
    except BrokenPipeError:  # hosm ... | head
        import os
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 0


if __name__ == "__main__":
    sys.exit(main())
