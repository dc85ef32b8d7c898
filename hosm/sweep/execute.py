"""Running a sweep: the Dask cluster (LocalCluster or --scheduler), the points in chunks
with a bounded number in flight, worker deaths, the results file and the report (see
:mod:`hosm.sweep`; where each point runs: :mod:`hosm.sweep.points`).

The client submits the points in chunks sized to about ``chunk_seconds`` of work each (one
point per chunk until the first rows say what a point costs, one per chunk always with
``isolate``), keeps two chunks per worker thread in flight, and writes each row to
``results.jsonl`` as its chunk returns, one fsync per chunk. So the client's and the
scheduler's memory do not grow with the sweep (the plan's points aside), and the per-task
cost of Dask (milliseconds) is shared by a chunk's points.

A worker that dies (a crash in an FMU, a killed process) is restarted by its nanny; the
scheduler runs its chunks again elsewhere, up to ``distributed.scheduler.allowed-failures``
times (the LocalCluster here: once). When it gives up on a chunk (``KilledWorker``), each of
the chunk's points is run once more, alone: with nothing else in flight, so that a crash
takes no other point with it (the other chunks in flight finish first). From then on one
chunk per worker thread is in flight. A point whose second run ends the same way is a failed
row that says so. The points of a chunk that did not crash are not
lost, and every row written stays.
"""
import collections
import contextlib
import datetime
import os
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path


from ..isolation import clean_sys_path
from . import points as _points
from .plan import RESULTS, Plan, SchedulerError, SweepError
from .results import ResultsFile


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
        # a chunk whose worker died runs once more (allowed_failures), then point by point
        cluster = LocalCluster(n_workers=n, threads_per_worker=1, processes=True,
                               host="127.0.0.1", dashboard_address="127.0.0.1:0",
                               scheduler_kwargs={"dashboard": False, "allowed_failures": 1},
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
    rows : hosm.sweep.results.Rows
        Id -> row, for every point of the plan that has one, read from the results file on
        access.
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
    rows: object
    executed: list = field(default_factory=list)
    skipped: list = field(default_factory=list)
    seconds: float = 0.0
    cluster: str = ""

    def ordered(self):
        """The rows in the plan's order (the points that finished)."""
        return [self.rows[p.id] for p in self.plan.points if p.id in self.rows]


def run_sweep(plan_, out, *, client=None, scheduler=None, workers=None, connect_timeout=10.0,
              build_dir=None, resume=False, timeout=None, retries=2, quiet=False,
              on_result=None, backend="python", fmi=2, isolate=False, chunk_seconds=0.5):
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
        Seconds after which one point is stopped and reported failed (warm: checked between
        steps, every 1 % of the run; isolated: the child is killed).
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
    isolate : bool
        Run each point in a child process of its worker (:mod:`hosm.sweep.points`): for
        FMUs that may crash their host or hang in a step.
    chunk_seconds : float
        The work per task the chunks are sized to [s].

    Returns
    -------
    SweepReport
    """
    from .. import backends
    from ..scenario import DEFAULT_BUILD_DIR
    out = Path(out)
    results = ResultsFile(out / RESULTS)
    rows, found = results.index({p.id for p in plan_.points})
    if found and not resume:
        raise SweepError(f"{results.path} already holds {found} results: pass --resume "
                         "to continue that sweep, or choose another --out")
    todo = [p for p in plan_.points if p.id not in rows]
    report = SweepReport(plan_, out, rows, skipped=[p.id for p in plan_.points if p.id in rows])
    if not todo:
        return report
    # absolute here, so that the build (which reads a relative path from the repository) and
    # the workers (which read it from their working directory) agree
    build_dir = Path(build_dir or DEFAULT_BUILD_DIR).resolve()
    spec_ = _points.spec(plan_, build_dir, backend, fmi)
    ours = plan_.scenario.own_models()
    with contextlib.ExitStack() as stack:
        if client is None:
            client = stack.enter_context(connect(scheduler, workers, connect_timeout, quiet))
        report.cluster = describe(client)
        if ours:
            backends.ensure(build_dir, backend, names=ours, quiet=True, fmi=fmi)
        if not isolate:
            from .warm import WarmPoints
            client.register_plugin(WarmPoints())
        results.open()
        stack.callback(results.close)
        t0 = time.perf_counter()
        try:
            _execute(client, spec_, todo, results, report, timeout, retries, quiet,
                     on_result, isolate, chunk_seconds)
        except KeyboardInterrupt:
            print(f"hosm: sweep interrupted after {len(report.executed)} of {len(todo)} runs; "
                  f"{results.path} keeps them: run the same command with --resume to finish",
                  file=sys.stderr)
            raise
        finally:
            report.seconds = time.perf_counter() - t0
    return report


class Chunks:
    """The points still to run, handed out in chunks of about ``seconds`` of work.

    The cost of a point is the median wall time of the last chunk's rows; until a chunk has
    come back, and always with ``size``, a chunk has that many points (1 by default). Near
    the end a chunk is at most 1/(2 ``threads``) of what is left, so that the workers finish
    together. Points given to :meth:`again` go first, one per chunk, once each.

    Parameters
    ----------
    points : iterable of Point
        The points, in order.
    threads : int
        The cluster's worker threads.
    seconds : float
        The work per chunk [s].
    size : int, optional
        A fixed chunk size.
    """

    MOST = 256

    def __init__(self, points, threads, seconds=0.5, size=None):
        self.todo = collections.deque(points)
        self.single = collections.deque()
        self.threads = max(1, int(threads))
        self.seconds = seconds
        self.size = size
        self.cost = None
        self.retried = set()    # ids run again after a KilledWorker
        self.depth = 2          # chunks in flight per thread

    def __len__(self):
        return len(self.todo) + len(self.single)

    def next(self):
        """The next chunk (a list of points), or an empty list when none is left."""
        if self.single:
            return [self.single.popleft()]
        k = self.size or 1
        if self.size is None and self.cost:
            k = max(1, min(self.MOST, int(self.seconds / self.cost),
                           -(-len(self.todo) // (2 * self.threads))))
        return [self.todo.popleft() for _ in range(min(k, len(self.todo)))]

    def observe(self, rows):
        """Take the cost of a point from a returned chunk's rows (their ``wall``).

        Parameters
        ----------
        rows : list of dict
            The chunk's result rows.
        """
        walls = sorted(r["wall"] for r in rows if r.get("wall"))
        if walls:
            self.cost = walls[len(walls) // 2]

    def again(self, points):
        """Run the points of a chunk whose worker kept dying once more, one per chunk, with
        one chunk per thread in flight from now on; return those already run again (their
        second run ended the same way).

        Parameters
        ----------
        points : list of Point
            The chunk's points.
        """
        self.depth = 1
        twice = [p for p in points if p.id in self.retried]
        for p in points:
            if p.id not in self.retried:
                self.retried.add(p.id)
                self.single.append(p)
        return twice


def _task_failure(error, isolate):
    """The failed row's message for a point whose task raised ``error``."""
    from distributed import KilledWorker
    if isinstance(error, KilledWorker) or error is None:
        return (f"its worker process died while running it, and again when it was run "
                f"alone ({type(error).__name__ if error is not None else 'future lost'})"
                + ("" if isolate else ": an FMU that crashes its host? run the sweep with "
                   "--isolate (each point in its own process)"))
    return f"{type(error).__name__}: {_points.one_line(error)}"


def _execute(client, spec_, todo, results, report, timeout, retries, quiet, on_result,
             isolate, chunk_seconds):
    from distributed import KilledWorker, as_completed
    from ..progress import Progress
    task = _points.run_points_isolated if isolate else _points.run_points
    threads = sum(client.nthreads().values()) or 1
    chunks = Chunks(todo, threads, chunk_seconds, size=1 if isolate else None)
    in_flight = {}            # future key -> (future, points)
    done = as_completed()
    bar = Progress(len(report.plan.points), f"sweep {report.plan.scenario.name}", "run",
                   quiet=quiet, lines=10, initial=len(report.skipped))

    alone = set()             # keys of the chunks running a point again alone

    def submit():
        while True:
            if chunks.single or alone:
                # a point run again alone has the cluster to itself: a single-threaded
                # worker may hold a second task beside the one it runs (the scheduler's
                # worker-saturation), and a crash would take that one with it
                if in_flight or not chunks.single:
                    return
            elif len(in_flight) >= chunks.depth * threads:
                return
            single = bool(chunks.single)
            batch = chunks.next()
            if not batch:
                return
            f = client.submit(task, spec_, [(p.id, p.overrides, p.sample) for p in batch],
                              timeout, pure=False, retries=retries)
            in_flight[f.key] = (f, batch)
            if single:
                alone.add(f.key)
            done.add(f)

    try:
        submit()
        for f in done:
            _, batch = in_flight.pop(f.key)
            alone.discard(f.key)
            if f.status == "finished":
                rows = f.result()
            elif f.status == "cancelled":
                raise SchedulerError(f"the Dask cluster dropped the sweep with "
                                     f"{len(todo) - len(report.executed)} runs unfinished: run "
                                     "the same command with --resume to finish")
            else:
                e = f.exception()
                # a future lost with its worker can end with no exception at all (seen under
                # load on a started scheduler: status not finished, exception None): the same
                # case as KilledWorker, its points run again alone
                if isinstance(e, KilledWorker) or e is None:
                    batch = chunks.again(batch)    # which of them killed it? each alone
                message = _task_failure(e, isolate)
                rows = [_points.row(_points.job(spec_, p), "failed", message) for p in batch]
            # the rows are ours now: a worker lost later must not make Dask run them again
            f.release()
            _write(rows, results, report, bar, client, on_result)
            chunks.observe(rows)
            submit()
    finally:
        bar.close()
        if in_flight:
            client.cancel([f for f, _ in in_flight.values()])


def _write(rows, results, report, bar, client, on_result):
    """Append a chunk's rows to the results file (one fsync) and note them in the report."""
    try:
        for row in rows:
            if report.rows.is_ok(row["id"]):     # a second completion of the same point
                continue
            row["finished"] = datetime.datetime.now(datetime.timezone.utc).isoformat(
                timespec="milliseconds")
            report.rows.keep(row["id"], results.append(row), row["status"] == "ok")
            report.executed.append(row["id"])
            bar.update(1)
            if on_result is not None:
                on_result(row, client)
    finally:
        results.sync()
