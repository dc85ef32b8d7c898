"""``hosm reproduce``: the paper's table and the output-feedback rows, run in parallel.

Each row is one co-simulation through the FMUs (an output-feedback row is two: the loop fed
sigma alone and the same loop fed the exact derivatives, :func:`hosm.report.exact_variant`).
The rows run on a Dask ``LocalCluster`` with one single-threaded worker process per core (the
sweep's, :func:`hosm.sweep.connect`), each row in a fresh child process of its worker
(:mod:`hosm.isolation`), the longest first; ``serial=True`` runs them one after the other in
this process instead. Either way a row is :func:`run_row` on the same job, so the figures
are the same doubles (``tests/test_reproduce.py`` checks it bit for bit).

The rows of a scenario are the taus of its ``[[paper]]`` entries (its own tau if it has
none), so a scenario of a user's FMU makes rows like the paper's; the paper's own cases are
:data:`PAPER_CASES` and the output-feedback rows :data:`hosm.report.OUTPUT_ROWS`.
"""
import os
import sys
import time
from dataclasses import dataclass
from pathlib import Path

#: the paper's examples, in the order of its table; their rows are their [[paper]] taus
PAPER_CASES = ("chain4", "car4", "car3")


@dataclass(frozen=True)
class Row:
    """One co-simulation of the report.

    Attributes
    ----------
    case : str
        A scenario name or file.
    tau : float
        The communication step [s].
    kind : str
        ``"paper"``, ``"output"`` (sigma alone fed back), ``"exact"`` (its
        exact-derivative twin, :func:`hosm.report.exact_variant`), ``"implicit"`` (a
        scenario of the implicit law, beside its explicit twin:
        :data:`hosm.report.IMPLICIT_ROWS`) or ``"explicit"`` (a scenario of the implicit law
        run with the explicit law, :func:`hosm.report.explicit_variant`).
    figures : bool
        Write the CSV and the figures of this run (into ``DIR/<case>/tau=<tau>/``).
    """

    case: str
    tau: float
    kind: str = "paper"
    figures: bool = False

    @property
    def label(self):
        what = {"paper": "", "output": " sigma alone", "exact": " exact derivatives",
                "implicit": " implicit law", "explicit": " explicit law"}
        return f"{self.name} tau={self.tau:g}{what[self.kind]}"

    @property
    def name(self):
        return Path(self.case).stem if self.case.endswith(".toml") else self.case


def rows_of(scenario):
    """The :class:`Row` list of one scenario: one per ``[[paper]]`` tau (its own tau when it
    has none), each writing its figures.

    Parameters
    ----------
    scenario : str
        A scenario name or file.
    """
    from . import scenario as sc
    s = sc.load(scenario)
    taus = [t for t, _ in s.paper] or [s.tau]
    return [Row(scenario, t, "paper", figures=True) for t in taus]


def case_names():
    """The case names of the default report, in its order: the paper's cases, the
    output-feedback rows' and the implicit-law rows' (what ``--only`` takes)."""
    from .report import IMPLICIT_ROWS, OUTPUT_ROWS
    names = list(PAPER_CASES) + [c for c, _ in OUTPUT_ROWS] + [c for c, _, _ in IMPLICIT_ROWS]
    return list(dict.fromkeys(names))


def plan(scenarios=(), only=(), paper_only=False):
    """The rows of a report.

    Parameters
    ----------
    scenarios : sequence of str
        Scenario names or files: their rows (:func:`rows_of`); if empty, the paper's cases
        and the output-feedback rows.
    only : sequence of str
        Only these case names (:func:`case_names`; another name raises
        :class:`~hosm_core.errors.ScenarioError`).
    paper_only : bool
        No output-feedback rows and no implicit-law rows.
    """
    from hosm_core.errors import ScenarioError
    from .report import IMPLICIT_ROWS, OUTPUT_ROWS
    if scenarios:
        return [r for s in scenarios for r in rows_of(s)]
    unknown = [case for case in only if case not in case_names()]
    if unknown:
        raise ScenarioError(f"--only {unknown[0]}: expected one of {', '.join(case_names())}")
    rows = [r for case in PAPER_CASES if not only or case in only for r in rows_of(case)]
    if not paper_only:
        for case, tau in OUTPUT_ROWS:
            if not only or case in only:
                rows += [Row(case, tau, "output", figures=True), Row(case, tau, "exact")]
        for case, tau, (twin, kind) in IMPLICIT_ROWS:
            if only and case not in only:
                continue
            rows.append(Row(case, tau, "implicit", figures=True))
            have = {(r.case, r.tau, r.kind) for r in rows}
            need = [kind] + (["exact"] if kind == "output" else [])
            rows += [Row(twin, tau, k) for k in need if (twin, tau, k) not in have]
    return rows


def figures_folder(figures_dir, scenario):
    """Where a row writes its CSV and figures: ``DIR/<case>/tau=<tau>/``.

    Parameters
    ----------
    figures_dir : str or Path
        The ``--figures`` folder.
    scenario : hosm.scenario.Scenario
        The row's scenario, at its tau.
    """
    return Path(figures_dir) / scenario.name / f"tau={scenario.tau:g}"


def variant(scenario, kind):
    """The loop a row of ``kind`` runs: the scenario itself, or for ``"exact"`` and
    ``"explicit"`` its twin (:func:`hosm.report.exact_variant`,
    :func:`hosm.report.explicit_variant`).

    Parameters
    ----------
    scenario : hosm.scenario.Scenario
        The row's scenario, at its tau.
    kind : str
        The row's kind (:class:`Row`).
    """
    from .report import exact_variant, explicit_variant
    make = {"exact": exact_variant, "explicit": explicit_variant}.get(kind)
    return make(scenario) if make else scenario


def run_row(job, progress=None):
    """Run one row through the FMUs (or in process); return ``sups``, ``converged`` and
    ``convergence_time`` (:func:`hosm.scenario.convergence`),
    ``seconds`` (wall), ``cpu`` (this process's CPU time; on a loaded machine the figure that
    says what the row costs) and the paths ``written``. The same function runs in a child process and in
    the serial loop.

    Parameters
    ----------
    job : dict
        case, tau, kind, sets, backend, fmi, build_dir, figures_dir, csv_rows, in_process (as
        :func:`run` makes it).
    progress : callable, optional
        Called as ``progress(steps_done, steps)`` every few thousand steps.
    """
    from hosm_core.closed_loop import every_for, step_count
    from . import scenario as sc
    s = variant(sc.load(job["case"]).with_overrides(tau=job["tau"], sets=job["sets"]),
                job["kind"])
    figures_dir = job.get("figures_dir")
    n = step_count(s.tau, s.stop)
    every = every_for(n, job.get("csv_rows") or 50_000) if figures_dir else n
    mon = sc.monitor(s)
    steps = None if progress is None else (lambda k: progress(k, n))
    t0, c0 = time.perf_counter(), time.process_time()
    if job.get("in_process"):
        result = sc.run_in_process(s, record_every=every, monitor=mon, progress=steps)
    else:
        result = sc.run_fmus(s, job["build_dir"], record_every=every, monitor=mon,
                             backend=job["backend"], fmi=job.get("fmi", 2), progress=steps)
    seconds, cpu = time.perf_counter() - t0, time.process_time() - c0
    converged, t_c = sc.convergence(mon, s)
    out = dict(sups=[float(v) for v in sc.accuracy(mon, s)], seconds=seconds, cpu=cpu,
               converged=converged, convergence_time=t_c, chattering=sc.chattering(mon, s),
               written=[])
    if figures_dir:
        from .figures import write_run
        from .report import case_record
        rec = case_record(s, out["sups"], seconds, (converged, t_c), out["chattering"])
        _, paths = write_run(s, result, rec, figures_folder(figures_dir, s), job.get("csv_rows"))
        out["written"] = [str(p) for p in paths]
    return out


def _row_in_child(job):
    """The Dask task: :func:`run_row` in a fresh child process of the worker."""
    from .isolation import call
    return call("hosm.reproduce:run_row", (job,), what=f"the co-simulation of {job['label']}")


def _cost(row):
    """Steps of a row, for submitting the longest first."""
    from . import scenario as sc
    return sc.load(row.case).stop / row.tau


def run(rows, *, sets=(), backend="python", build_dir=None, figures_dir=None, csv_rows=None,
        workers=None, serial=False, quiet=False, in_process=False, fmi=2, heartbeat=None):
    """Run ``rows``; return their results in the order of ``rows`` (see :func:`run_row`) and
    the wall time. On stderr (unless ``quiet``): one line per finished row, and while rows
    run a status line at least every ``heartbeat`` seconds (the rows finished, running and
    waiting; serial: the running row's steps).

    Parameters
    ----------
    rows : list of Row
        From :func:`plan`.
    sets : sequence of str
        ``NAME=VALUE`` overrides of every row.
    backend : str
        ``"python"`` or ``"native"``.
    build_dir : str or Path, optional
        The build folder.
    figures_dir : str or Path, optional
        Where the rows that write figures write them (``DIR/<case>/tau=<tau>/``).
    csv_rows : int, optional
        At most this many CSV rows.
    workers : int, optional
        LocalCluster worker processes (default: one per core).
    serial : bool
        One after the other in this process, no Dask.
    quiet : bool
        No progress lines.
    in_process : bool
        Run hosm_core's components, no FMUs.
    fmi : int
        The FMUs' FMI version (2, or 3 with the native backend).
    heartbeat : float, optional
        The longest silence [s] while rows run (default :data:`hosm.progress.HEARTBEAT`).
    """
    from .scenario import DEFAULT_BUILD_DIR
    build_dir = str(Path(build_dir or DEFAULT_BUILD_DIR).resolve())
    jobs = [dict(case=str(Path(r.case).resolve()) if r.case.endswith(".toml") else r.case,
                 tau=r.tau, kind=r.kind, sets=list(sets), backend=backend, fmi=fmi,
                 build_dir=build_dir, csv_rows=csv_rows, label=r.label, in_process=in_process,
                 figures_dir=str(Path(figures_dir).resolve()) if figures_dir and r.figures
                 else None) for r in rows]
    from .progress import Heartbeat
    results = [None] * len(rows)
    t0 = time.perf_counter()
    beat = Heartbeat(heartbeat) if heartbeat else Heartbeat()

    def say(line):
        if not quiet:
            print(line, file=sys.stderr, flush=True)

    def done(i, res):
        results[i] = res
        k = sum(x is not None for x in results)
        say(f"[{k:>2}/{len(rows)}] {rows[i].label}: {res['seconds']:.1f} s wall, "
            f"{res['cpu']:.1f} s CPU, sup |sigma| {res['sups'][0]:.3g}")

    if serial:
        for i, job in enumerate(jobs):
            def steps(k, n, i=i):
                if beat.due():
                    say(f"[{beat.elapsed:.0f} s] row {i + 1} of {len(rows)} running, "
                        f"{rows[i].label}: {k}/{n} steps; {i} finished")
            done(i, run_row(job, progress=None if quiet else steps))
        return results, time.perf_counter() - t0
    from distributed import TimeoutError as DaskTimeout, wait
    from .sweep import connect
    n = int(workers or os.cpu_count() or 1)
    if not quiet:
        from .progress import plural
        print(f"running {plural(len(rows), 'co-simulation')} on "
              f"{plural(n, 'worker process', 'worker processes')}, the longest first ...",
              file=sys.stderr, flush=True)
    order = sorted(range(len(rows)), key=lambda i: -_cost(rows[i]))
    with connect(workers=n, quiet=True) as client:
        futures = {}
        for rank, i in enumerate(order):   # Dask runs a higher priority first
            futures[client.submit(_row_in_child, jobs[i], pure=False, retries=0,
                                  priority=len(order) - rank)] = i
        pending = set(futures)
        try:
            while pending:
                try:
                    finished, pending = wait(pending, timeout=beat.seconds,
                                             return_when="FIRST_COMPLETED")
                except DaskTimeout:
                    finished = ()
                for f in finished:   # a row's error is raised here, the rest cancelled
                    done(futures[f], f.result())
                if pending and (beat.due() or not finished):
                    say(_status(client, futures, pending, beat.elapsed,
                                [r.label for r in rows]))
        finally:
            client.cancel([f for f in futures if not f.done()])
    return results, time.perf_counter() - t0


def _executing(dask_worker):
    """The keys of the tasks a Dask worker is executing now (run on each worker by
    :func:`_status`): not those it holds queued, which ``Client.processing`` counts too."""
    return [ts.key for ts in dask_worker.state.executing]


def _status(client, futures, pending, elapsed, labels):
    """The status line of the rows on the cluster: finished, running (by label), waiting."""
    key_of = {f.key: f for f in pending}
    running = [futures[key_of[k]] for keys in client.run(_executing).values() for k in keys
               if k in key_of]
    labels = ", ".join(labels[i] for i in sorted(running))
    return (f"[{elapsed:.0f} s] {len(futures) - len(pending)} of {len(futures)} rows finished, "
            f"{len(running)} running" + (f" ({labels})" if labels else "")
            + f", {len(pending) - len(running)} waiting")


def records(rows, results, sets=()):
    """The report's records: the paper-kind rows (:func:`hosm.report.case_record`) and the
    output rows with their exact twins (:func:`hosm.report.output_record`).

    Parameters
    ----------
    rows : list of Row
    results : list of dict
        From :func:`run`, in the order of ``rows``.
    sets : sequence of str
        The overrides the rows ran with.
    """
    from . import scenario as sc
    from .report import case_record, output_record
    paper, beyond = [], []
    by_key = {(r.case, r.tau, r.kind): res for r, res in zip(rows, results)}
    for r, res in zip(rows, results):
        s = sc.load(r.case).with_overrides(tau=r.tau, sets=sets)
        if r.kind == "paper":
            paper.append(case_record(s, res["sups"], res["seconds"],
                                     (res["converged"], res["convergence_time"]),
                                     res.get("chattering")))
        elif r.kind == "output":
            exact = by_key[(r.case, r.tau, "exact")]
            beyond.append(output_record(s, res["sups"], exact["sups"], res["seconds"],
                                        (res["converged"], res["convergence_time"]),
                                        res.get("chattering")))
    return paper, beyond


def implicit_records(rows, results, sets=()):
    """The records of the implicit-law rows beside their explicit twins
    (:func:`hosm.report.implicit_record`), in the order of ``rows``; the parameters as
    :func:`records`'.
    """
    from . import scenario as sc
    from .report import IMPLICIT_ROWS, implicit_record
    twins = {(case, tau): twin for case, tau, twin in IMPLICIT_ROWS}
    by_key = {(r.case, r.tau, r.kind): res for r, res in zip(rows, results)}
    out = []
    for r, res in zip(rows, results):
        if r.kind != "implicit":
            continue
        twin_case, twin_kind = twins[(r.case, r.tau)]
        twin = by_key[(twin_case, r.tau, twin_kind)]
        s = sc.load(r.case).with_overrides(tau=r.tau, sets=sets)
        out.append(implicit_record(s, res["sups"], twin["sups"], res["seconds"],
                                   (res["converged"], res["convergence_time"]),
                                   res.get("chattering"), twin.get("chattering"),
                                   f"{twin_case} ({twin_kind})"))
    return out
