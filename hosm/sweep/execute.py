"""Running a sweep: one point in an isolated child process, the Dask cluster (LocalCluster
or --scheduler), retries and the report (see :mod:`hosm.sweep`)."""
import contextlib
import datetime
import math
import os
import socket
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path


from hosm_core.errors import HosmError

from ..isolation import clean_sys_path
from .plan import (CONTROLLER_MODEL, RESULTS, Plan, SchedulerError, SweepError,
                   override_text)
from .results import ResultsFile


# --- one point, in a worker --------------------------------------------------------------

def point_job(plan_, point, build_dir):
    """What a worker needs to run one point (:func:`run_point_process`), as plain data.

    Parameters
    ----------
    plan_ : Plan
        The sweep.
    point : Point
        The point.
    build_dir : str or Path
        The build folder of the FMUs.
    """
    return {"id": point.id, "scenario": plan_.scenario.name,
            "scenario_file": Path(plan_.scenario.source).name,
            # a user's FMU named relative to the scenario file is found from its folder
            "scenario_dir": str(Path(plan_.scenario.source).resolve().parent),
            "scenario_text": plan_.scenario_text, "overrides": [list(o) for o in point.overrides],
            "sample": point.sample, "threshold": plan_.threshold,
            "build_dir": str(Path(build_dir).resolve())}


def _row(job, status, message=None, **values):
    row = {"id": job["id"], "scenario": job["scenario"],
           "overrides": {n: v for n, v in job["overrides"]}, "sample": job["sample"],
           "status": status, "message": message, "signals": None, "sup": None, "r": None,
           "chattering": None,
           "threshold": job["threshold"], "convergence_time": None, "converged": False,
           "seconds": None, "wall": None, "worker": None, "finished": None}
    row.update(values)
    return row


def run_point(job):
    """Co-simulate one point through the FMUs in this process; return its row.

    Every failure (a missing FMU, an FMI call that fails, a bad parameter) is a row with
    status "failed" and a one-line message, never an exception.

    Parameters
    ----------
    job : dict
        The point: scenario text, overrides, build folder, backend, threshold.
    """
    from hosm_core.closed_loop import step_count
    from .. import models, scenario as sc
    try:
        base = sc.loads(job["scenario_text"], job["scenario_file"],
                        base_dir=job.get("scenario_dir"))
        s = base.with_overrides(sets=[f"{n}={override_text(v)}" for n, v in job["overrides"]])
        missing = [p for p in s.fmus(job["build_dir"]).values() if not Path(p).is_file()]
        if missing and missing[0] in s.user_fmus().values():
            return _row(job, "failed", f"the scenario's FMU {missing[0]} is missing on "
                                       f"{socket.gethostname()}: expected it at the same path "
                                       "on every worker")
        if missing:
            return _row(job, "failed", f"FMU {missing[0]} is missing on {socket.gethostname()}: "
                                       "build the FMUs there first (hosm build --build-dir ...)")
        ctrl = [i for i, m in s.models.items() if m == CONTROLLER_MODEL]
        r = (s.parameters[ctrl[0]].get("r", models.component(CONTROLLER_MODEL)
                                       .PARAMETERS["r"]) if ctrl else None)
        t0 = time.perf_counter()
        mon = sc.monitor(s)  # the figures at every step; two rows recorded
        sc.run_fmus(s, job["build_dir"], record_every=step_count(s.tau, s.stop), monitor=mon)
        seconds = time.perf_counter() - t0
        sup = [float(v) for v in sc.accuracy(mon, s)]
        converged, t_c = sc.convergence(mon, s, threshold=job["threshold"])
        chattering = sc.chattering(mon, s)
    except HosmError as e:
        return _row(job, "failed", _one_line(e))
    except Exception as e:  # not a user's mistake: name it, the sweep goes on
        return _row(job, "failed", f"{type(e).__name__}: {_one_line(e)}")
    finite = all(math.isfinite(v) for v in sup)
    return _row(job, "ok", None if finite else "non-finite sigma in the window",
                signals=list(s.metrics), sup=[v if math.isfinite(v) else None for v in sup],
                r=r, chattering=chattering, convergence_time=t_c, converged=converged,
                seconds=seconds)


def _one_line(e):
    lines = [x.strip() for x in str(e).splitlines() if x.strip()]
    return " / ".join(lines[:3]) or type(e).__name__


def run_point_process(job, timeout=None):
    """The Dask task: run :func:`run_point` in a fresh child process of this worker
    (:mod:`hosm.isolation`; see the module docstring for why) and return its row. A crash or
    a timeout is a failed row naming the signal or the time.

    Parameters
    ----------
    job : dict
        As for :func:`run_point`.
    timeout : float, optional
        Seconds after which the child is killed and the point reported failed.
    """
    from ..isolation import run_function
    o = run_function("hosm.sweep.execute:run_point", (job,), timeout=timeout)
    if o.crashed or not o.has_value:
        if o.timed_out:
            message = f"timed out after {timeout:g} s"
        elif o.error is not None and not o.crashed:
            message = f"{type(o.error).__name__}: {_one_line(o.error)}"
        else:
            tail = o.tail()
            message = f"the co-simulation process died ({o.how()})" + (f": {tail}" if tail
                                                                      else "")
        row = _row(job, "failed", message)
    else:
        row = o.value
    row["wall"] = o.seconds
    row["worker"] = f"{socket.gethostname()}:{os.getpid()}"
    return row


# --- the cluster -------------------------------------------------------------------------

@contextlib.contextmanager
def connect(scheduler=None, workers=None, timeout=10.0, quiet=True):
    """A ``distributed.Client``: on the scheduler at ``scheduler``, or on a new LocalCluster
    with ``workers`` single-threaded worker processes (default: one per core) on 127.0.0.1.

    Parameters
    ----------
    scheduler : str, optional
        The address of an existing scheduler (``tcp://HOST:PORT``).
    workers : int, optional
        LocalCluster worker processes (default: one per core).
    timeout : float
        Seconds to reach ``scheduler``.
    quiet : bool
        Print nothing.
    """
    import logging
    from distributed import Client, LocalCluster
    if scheduler:
        if workers:
            raise SweepError("--workers applies to the LocalCluster: expected no --workers "
                             "with --scheduler")
        # the connection attempts log one warning per retry; the error below says it once
        log = logging.getLogger("distributed")
        level = log.level
        log.setLevel(logging.CRITICAL)
        try:
            client = Client(scheduler, timeout=timeout)
        except (OSError, TimeoutError) as e:
            raise SchedulerError(f"cannot reach the Dask scheduler at {scheduler} within "
                                 f"{timeout:g} s ({type(e).__name__}): expected a running "
                                 "scheduler, e.g. tcp://HOST:8786") from None
        except (ValueError, TypeError) as e:
            raise SchedulerError(f"--scheduler {scheduler!r}: {e}: expected an address such as "
                                 "tcp://HOST:8786") from None
        finally:
            log.setLevel(level)
        try:
            yield client
        finally:
            client.close()
        return
    n = int(workers or os.cpu_count() or 1)
    if n < 1:
        raise SweepError(f"--workers {n}: expected at least 1")
    # the scheduler serves HTTP (health, metrics) even without a dashboard: on an ephemeral
    # port of 127.0.0.1, so that sweeps side by side do not fight over 8787
    # the workers are spawned with this process's sys.path: not the FMUs' resources/ that
    # pythonfmu left on it (their bundled hosm_core would shadow the installed one)
    with clean_sys_path():
        cluster = LocalCluster(n_workers=n, threads_per_worker=1, processes=True,
                               host="127.0.0.1", dashboard_address="127.0.0.1:0",
                               scheduler_kwargs={"dashboard": False},
                               silence_logs=logging.ERROR if quiet else logging.WARNING)
    try:
        client = Client(cluster)
        try:
            yield client
        finally:
            client.close()
    finally:
        cluster.close()


def describe(client):
    """A one-line description of the cluster ``client`` is connected to.

    Parameters
    ----------
    client : distributed.Client
        A connected Dask client.

    Returns
    -------
    str
    """
    info = client.scheduler_info()
    n = len(info.get("workers", {}))
    return f"{n} worker{'s' if n != 1 else ''} at {info.get('address', '?')}"


# --- the sweep ---------------------------------------------------------------------------

@dataclass
class SweepReport:
    """What :func:`run_sweep` did.

    Attributes
    ----------
    plan : Plan
        The sweep.
    out : pathlib.Path
        Its output folder.
    rows : dict
        Id -> row, for every point of the plan that has one.
    executed : list of str
        The ids run by this call, in completion order.
    skipped : list of str
        The ids taken from the results file.
    seconds : float
        Wall time of the call [s].
    cluster : str
        What the points ran on.
    """

    plan: Plan
    out: Path
    rows: dict
    executed: list = field(default_factory=list)
    skipped: list = field(default_factory=list)
    seconds: float = 0.0
    cluster: str = ""

    def ordered(self):
        """The rows in the plan's order (the points that finished)."""
        return [self.rows[p.id] for p in self.plan.points if p.id in self.rows]


def run_sweep(plan_, out, *, client=None, scheduler=None, workers=None, connect_timeout=10.0,
              build_dir=None, resume=False, timeout=None, retries=2, quiet=False,
              on_result=None, backend="python", fmi=2):
    """Run every point of ``plan_`` not yet finished, on Dask, writing OUT/results.jsonl.

    Parameters
    ----------
    plan_ : Plan
        From :func:`plan`.
    out : str or Path
        Output folder.
    client : distributed.Client, optional
        Use this client (and its cluster); otherwise connect to ``scheduler`` or start a
        LocalCluster with ``workers`` processes (see :func:`connect`).
    build_dir : str or Path, optional
        Where the FMUs are; built here (on the client) when missing or stale, before any point
        is submitted, so that workers never race to build.
    backend : {"python", "native"}
        Which FMUs the points run (:mod:`hosm.backends`; native: ``build_dir/native``).
    fmi : {2, 3}
        Their FMI version (3: native only, ``build_dir/native/fmi3``).
    resume : bool
        Skip the points with an ok row in OUT/results.jsonl. Without it, a results file that
        already holds rows is an error.
    timeout : float, optional
        Seconds after which one point is stopped and reported failed.
    retries : int
        Dask retries of a task that raised (a point's own failures are rows, not raises).
    on_result : callable, optional
        ``on_result(row, client)`` after each row is written (tests use it to interrupt).
    scheduler : str, optional
        The address of an existing scheduler (see :func:`connect`).
    workers : int, optional
        LocalCluster worker processes.
    connect_timeout : float
        Seconds to reach ``scheduler``.
    quiet : bool
        No progress bar.

    Returns
    -------
    SweepReport
    """
    from .. import backends
    from ..scenario import DEFAULT_BUILD_DIR
    out = Path(out)
    results = ResultsFile(out / RESULTS)
    previous = results.read()
    if previous and not resume:
        raise SweepError(f"{results.path} already holds {len(previous)} results: pass --resume "
                         "to continue that sweep, or choose another --out")
    ids = {p.id for p in plan_.points}
    rows = {pid: r for pid, r in previous.items() if pid in ids and r.get("status") == "ok"}
    todo = [p for p in plan_.points if p.id not in rows]
    report = SweepReport(plan_, out, rows, skipped=[p.id for p in plan_.points if p.id in rows])
    if not todo:
        return report
    # absolute here, so that the build (which reads a relative path from the repository) and
    # the workers (which read it from their working directory) agree
    build_dir = Path(build_dir or DEFAULT_BUILD_DIR).resolve()
    fmu_dir = backends.fmu_dir(build_dir, backend, fmi)  # the points read their FMUs here
    with contextlib.ExitStack() as stack:
        if client is None:
            client = stack.enter_context(connect(scheduler, workers, connect_timeout, quiet))
        report.cluster = describe(client)
        backends.ensure(build_dir, backend, quiet=True, fmi=fmi)
        results.open()
        stack.callback(results.close)
        t0 = time.perf_counter()
        try:
            _execute(client, plan_, todo, fmu_dir, results, report, timeout, retries, quiet,
                     on_result)
        except KeyboardInterrupt:
            print(f"hosm: sweep interrupted after {len(report.executed)} of {len(todo)} runs; "
                  f"{results.path} keeps them: run the same command with --resume to finish",
                  file=sys.stderr)
            raise
        finally:
            report.seconds = time.perf_counter() - t0
    return report


def _execute(client, plan_, todo, build_dir, results, report, timeout, retries, quiet,
             on_result):
    from distributed import as_completed
    from ..progress import Progress
    point_of = {}        # future key -> Point
    pending = set()
    bar = Progress(len(plan_.points), f"sweep {plan_.scenario.name}", "run", quiet=quiet,
                   lines=10, initial=len(report.skipped))
    try:
        for p in todo:
            f = client.submit(run_point_process, point_job(plan_, p, build_dir), timeout,
                              pure=False, retries=retries)
            point_of[f.key] = p
            pending.add(f)
        for f in as_completed(list(pending)):
            pending.discard(f)
            p = point_of[f.key]
            if p.id in report.rows:    # a second completion of the same point
                f.release()
                continue
            if f.status == "finished":
                row = f.result()
            elif f.status == "cancelled":
                raise SchedulerError(f"the Dask cluster dropped the sweep with "
                                     f"{len(todo) - len(report.executed)} runs unfinished: run "
                                     "the same command with --resume to finish")
            else:
                e = f.exception()
                row = _row(point_job(plan_, p, build_dir), "failed",
                           f"{type(e).__name__}: {_one_line(e)}")
            # the row is ours now: a worker lost later must not make Dask run it again
            f.release()
            row["finished"] = datetime.datetime.now(datetime.timezone.utc).isoformat(
                timespec="milliseconds")
            results.append(row)
            if row["status"] == "ok":
                report.rows[p.id] = row
            else:
                report.rows.setdefault(p.id, row)
            report.executed.append(p.id)
            bar.update(1)
            if on_result is not None:
                on_result(row, client)
    finally:
        bar.close()
        if pending:
            client.cancel(list(pending))
