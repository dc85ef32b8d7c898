"""Sweeps on Dask: families of co-simulations through the FMUs, from a laptop to a cluster.

The paper's claims are about families of runs: the accuracy ``sup |sigma^(j)| ~ tau^(r-j)``
against tau, convergence from a region of initial conditions, insensitivity to disturbances
that keep condition (2). A sweep is the cartesian product of ``--grid NAME=V1,V2,...`` values
times ``--samples N`` Monte Carlo draws (uniform in ``[LOW, HIGH]`` for each
``--perturb NAME=LOW:HIGH``, seeded by ``--seed``); every point is one co-simulation through the
FMUs (:func:`hosm.scenario.run_fmus`).

Where the points run
--------------------
On a Dask ``LocalCluster`` with one single-threaded worker *process* per core (``--workers N``
to choose), or on an existing cluster (``--scheduler ADDRESS``). Processes, not threads: every
pythonfmu call takes the GIL. Inside the worker, each point runs in a fresh child process
(``python -m hosm.sweep --run-point``), so that an FMU that crashes its host (a segfault)
costs one point, reported as a failed row, not the worker and the other points in flight on
it. (pythonfmu 0.7.0 also frees an FMU script's module dictionary after a few
instantiations in one process; the FMU scripts carry a work-around, and one co-simulation per
process would be safe even without it.) The price is about 0.2-0.4 s of start-up per point.

The child dies with the worker (``PR_SET_PDEATHSIG`` on Linux), so a killed worker leaves no
orphan behind; Dask reschedules the killed worker's points on the others.

Results
-------
``OUT/results.jsonl``: one JSON object per line and per finished run, written by the client
only, appended and ``fsync``-ed as each run completes, so that an interrupted sweep loses at most
the runs in flight. Fields::

    id                 stable id of the point (see below)
    scenario           scenario name
    overrides          {NAME: value} applied to the scenario (grid values and samples)
    sample             Monte Carlo sample index 0..N-1, or null
    status             "ok" or "failed"
    message            why it failed (one line), or null
    signals            the metrics, sigma^(j) for j = 0..
    sup                sup |sigma^(j)| over the scenario's window, j = 0.. (null if failed or
                       not finite)
    r                  the controller's sliding order (relative degree)
    threshold          the convergence threshold eps (--converged-below)
    convergence_time   first t after which |sigma| < eps up to the horizon [s], or null
    converged          status ok and convergence_time <= the window's start (defined below)
    seconds            wall time of the co-simulation [s]
    wall               wall time of the point's process, start-up included [s]
    worker             host:pid of the Dask worker that ran it
    finished           UTC time the client wrote the row (ISO 8601)

The id is the first 16 hex digits of the SHA-256 of the scenario's name and file contents, the
convergence threshold and the sorted overrides (numbers in canonical form, so ``tau=1e-2`` and
``tau=0.01`` are one point). Rows are keyed by id: the client ignores a second completion of an
id, writes at most one ``ok`` row per id, and ``--resume`` skips every id that has one (failed
points run again). A truncated last line (the client killed mid-write) is ignored on reading.

Converged
---------
A run has *converged* when it finished (status ok) and ``|sigma|`` stays below
``eps = --converged-below`` (default 1e-2, in the units of sigma) from some time
``t_c <= window start`` up to the end of the horizon; ``t_c`` is its convergence time
(:func:`hosm_core.metrics.convergence_time`). So a run converges when it is inside the eps band
before the accuracy window opens and never leaves it.

Outputs
-------
A tau sweep (``--grid tau=...`` with two values or more) writes ``OUT/loglog.png``: sup
``|sigma^(j)|`` against tau on log-log axes with the least-squares slopes
(:func:`hosm_core.metrics.loglog_slope`) beside Levant's ``r - j``. A Monte Carlo sweep
(``--samples``) writes ``OUT/convergence.png``, the histogram of convergence times, and prints
the fraction converged. ``OUT/summary.json`` holds the same figures.

References
----------
A. Levant, "Universal single-input-single-output (SISO) sliding-mode controllers with
finite-time convergence", IEEE Trans. Automat. Contr. 46(9):1447-1451, 2001 (the accuracy
``tau^(r-j)`` of the r-sliding controllers with sampling step tau, Section IV).
"""
import contextlib
import datetime
import hashlib
import itertools
import json
import math
import os
import signal
import socket
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from hosm_core.errors import HosmError

RESULTS = "results.jsonl"
MARKER = "HOSM-SWEEP-ROW "
DEFAULT_CONVERGED_BELOW = 1e-2
CONTROLLER_MODEL = "HosmController"
TOP_LEVEL_FLOAT = ("tau", "stop")


class SweepError(HosmError, ValueError):
    """A sweep specification is malformed (unknown name, empty grid, bad range, ...)."""


class SchedulerError(HosmError, ConnectionError):
    """The Dask scheduler cannot be reached, or went away during the sweep."""


# --- the points --------------------------------------------------------------------------

@dataclass(frozen=True)
class Point:
    """One co-simulation of the sweep: the scenario with ``overrides`` applied."""

    id: str
    overrides: tuple          # ((NAME, value), ...): grid names first, then perturbed names
    sample: int = None        # Monte Carlo sample index, None without --samples

    @property
    def sets(self):
        """The overrides as ``NAME=VALUE`` strings for :meth:`Scenario.with_overrides`."""
        return [f"{n}={_text(v)}" for n, v in self.overrides]

    def label(self, skip=()):
        return ", ".join(f"{n}={_short(v)}" for n, v in self.overrides if n not in skip) or "-"


@dataclass
class Plan:
    """A validated sweep: the base scenario and every point, in order."""

    scenario: object          # hosm.scenario.Scenario, without the overrides
    scenario_text: str        # the scenario file, shipped to the workers as is
    points: list
    grid: dict                # NAME -> [values], in the order given
    perturb: dict             # NAME -> (low, high)
    samples: int
    seed: int
    threshold: float

    @property
    def is_tau_sweep(self):
        return len(self.grid.get("tau", ())) >= 2

    @property
    def is_monte_carlo(self):
        return self.samples > 0


def _text(value):
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, float):
        return repr(value)
    return str(value)


def _short(value):
    return f"{value:.4g}" if isinstance(value, float) else _text(value)


def _split_assignment(item, flag, example):
    if "=" not in item:
        raise SweepError(f"{flag} {item!r}: expected NAME={example}")
    name, rhs = (x.strip() for x in item.split("=", 1))
    if not name:
        raise SweepError(f"{flag} {item!r}: expected NAME={example}")
    return name, rhs


def _check_name(scenario, name, flag):
    """Raise SweepError unless NAME is something Scenario.with_overrides accepts; return the
    default value that gives its type (None for a top-level name)."""
    from hosm_core.errors import ScenarioError
    try:
        return scenario.check_name(name, f"{flag} {name}")
    except ScenarioError as e:
        raise SweepError(str(e)) from None


def _canonical(name, text, default, flag):
    """VALUE of ``NAME=VALUE`` parsed as its parameter's type (float, int, bool; window as
    "start:end"; ordering by its full name), so that equal values give equal ids."""
    from hosm_core.closed_loop import check_ordering
    where = f"{flag} {name}={text}"

    def number():
        try:
            v = float(text)
        except ValueError:
            raise SweepError(f"{where}: expected a number") from None
        if not math.isfinite(v):
            raise SweepError(f"{where}: expected a finite number")
        return v

    if name in TOP_LEVEL_FLOAT:
        return number()
    if name == "window":
        parts = text.split(":")
        if len(parts) != 2:
            raise SweepError(f"{where}: expected START:END, e.g. window=10:12")
        lo, hi = (_canonical("window", p, 0.0, flag) for p in parts)
        return f"{lo!r}:{hi!r}"
    if name == "ordering":
        try:
            return check_ordering(text)
        except HosmError as e:
            raise SweepError(f"{where}: {e}") from None
    if isinstance(default, bool):
        t = text.lower()
        if t in ("1", "true", "yes", "on"):
            return True
        if t in ("0", "false", "no", "off"):
            return False
        raise SweepError(f"{where}: expected true or false")
    if isinstance(default, int):
        v = number()
        if v != int(v):
            raise SweepError(f"{where}: expected an integer")
        return int(v)
    return number()


def parse_grid(scenario, items):
    """``["NAME=V1,V2,...", ...]`` -> {NAME: [values]} (canonical values, in order)."""
    grid = {}
    for item in items or ():
        name, rhs = _split_assignment(item, "--grid", "V1,V2,...")
        default = _check_name(scenario, name, "--grid")
        texts = [t.strip() for t in rhs.split(",")]
        if not rhs or any(not t for t in texts):
            raise SweepError(f"--grid {item!r}: expected NAME=V1,V2,... with at least one "
                             "value and no empty ones")
        if name in grid:
            raise SweepError(f"--grid {name}: given twice: expected each NAME once")
        values = [_canonical(name, t, default, "--grid") for t in texts]
        seen = set()
        for t, v in zip(texts, values):
            if v in seen:
                raise SweepError(f"--grid {item!r}: value {t} appears twice")
            seen.add(v)
        grid[name] = values
    return grid


def parse_perturb(scenario, items):
    """``["NAME=LOW:HIGH", ...]`` -> {NAME: (low, high)}; NAME a real parameter."""
    perturb = {}
    for item in items or ():
        name, rhs = _split_assignment(item, "--perturb", "LOW:HIGH")
        default = _check_name(scenario, name, "--perturb")
        if "." not in name or isinstance(default, (bool, int)):
            raise SweepError(f"--perturb {name}: expected a real INSTANCE.PARAMETER (a float "
                             "such as plant.x0_0 or controller.alpha)")
        parts = rhs.split(":")
        if len(parts) != 2 or not all(p.strip() for p in parts):
            raise SweepError(f"--perturb {item!r}: expected NAME=LOW:HIGH, e.g. "
                             "plant.x0_0=0.5:1.5")
        low, high = (_canonical(name, p.strip(), 0.0, "--perturb") for p in parts)
        if not low < high:
            raise SweepError(f"--perturb {item!r}: expected LOW < HIGH, got {low:g} >= "
                             f"{high:g}")
        if name in perturb:
            raise SweepError(f"--perturb {name}: given twice: expected each NAME once")
        perturb[name] = (low, high)
    return perturb


def point_id(scenario_name, scenario_text, threshold, overrides):
    """The stable id of a point (see the module docstring)."""
    key = json.dumps({"scenario": scenario_name,
                      "scenario_sha256": hashlib.sha256(scenario_text.encode()).hexdigest(),
                      "threshold": float(threshold),
                      "overrides": sorted([n, v] for n, v in overrides)}, sort_keys=True)
    return hashlib.sha256(key.encode()).hexdigest()[:16]


def plan(scenario, grid=(), samples=0, perturb=(), seed=0,
         converged_below=DEFAULT_CONVERGED_BELOW):
    """Validate a sweep and list its points.

    Parameters
    ----------
    scenario : str
        A shipped scenario name (chain4, car3, car4) or a path to a scenario .toml.
    grid : sequence of str
        ``NAME=V1,V2,...``; NAME as for :meth:`hosm.scenario.Scenario.with_overrides`
        (tau, stop, window, ordering or INSTANCE.PARAMETER).
    samples : int
        Monte Carlo samples per grid point (0: none); needs ``perturb``.
    perturb : sequence of str
        ``INSTANCE.PARAMETER=LOW:HIGH``, drawn uniformly; the same draws for every grid point.
    seed : int
        Seed of ``numpy.random.default_rng``.
    converged_below : float
        The convergence threshold eps on ``|sigma|`` (units of sigma), > 0.

    Returns
    -------
    Plan

    Raises
    ------
    SweepError
        An unknown name, an empty grid, a bad range, a point the scenario rejects.
    """
    from . import scenario as sc
    base = sc.load(scenario)
    text = Path(base.source).read_text()
    g = parse_grid(base, grid)
    p = parse_perturb(base, perturb)
    samples = int(samples or 0)
    if samples < 0:
        raise SweepError(f"--samples {samples}: expected a count >= 0")
    if int(seed) < 0:
        raise SweepError(f"--seed {seed}: expected an integer >= 0")
    if samples and not p:
        raise SweepError(f"--samples {samples}: expected at least one --perturb NAME=LOW:HIGH")
    if p and not samples:
        raise SweepError("--perturb needs --samples N (N >= 1)")
    both = sorted(set(g) & set(p))
    if both:
        raise SweepError(f"{both[0]} is both in --grid and --perturb: expected it in one")
    if not g and not samples:
        raise SweepError("nothing to sweep: expected at least one --grid NAME=V1,V2,... or "
                         "--samples N --perturb NAME=LOW:HIGH")
    try:
        threshold = float(converged_below)
    except (TypeError, ValueError):
        threshold = math.nan
    if not (math.isfinite(threshold) and threshold > 0):
        raise SweepError(f"--converged-below {converged_below!r}: expected a number > 0")

    draws = None
    if samples:
        rng = np.random.default_rng(int(seed))
        lows = np.array([lo for lo, _ in p.values()])
        highs = np.array([hi for _, hi in p.values()])
        draws = rng.uniform(lows, highs, size=(samples, len(p)))
    points, seen = [], set()
    names = list(g)
    for combo in itertools.product(*(g[n] for n in names)):
        for k in range(samples) if samples else [None]:
            overrides = tuple(zip(names, combo))
            if k is not None:
                overrides += tuple((n, float(v)) for n, v in zip(p, draws[k]))
            pid = point_id(base.name, text, threshold, overrides)
            if pid in seen:      # two identical draws: one run
                continue
            seen.add(pid)
            point = Point(pid, overrides, k)
            _check_point(base, point)
            points.append(point)
    return Plan(base, text, points, g, p, samples, int(seed), threshold)


def _check_point(base, point):
    """The scenario must accept the point's overrides and build its components."""
    try:
        s = base.with_overrides(sets=point.sets)
        s.components()
    except HosmError as e:
        msg = str(e)
        if msg.startswith("--set "):          # with_overrides names its own flag
            msg = msg.split(": ", 1)[-1]
        raise SweepError(f"point {point.label()}: {msg}") from None


# --- one point, in a worker --------------------------------------------------------------

def _job(plan_, point, build_dir):
    return {"id": point.id, "scenario": plan_.scenario.name,
            "scenario_file": Path(plan_.scenario.source).name,
            "scenario_text": plan_.scenario_text, "overrides": [list(o) for o in point.overrides],
            "sample": point.sample, "threshold": plan_.threshold,
            "build_dir": str(Path(build_dir).resolve())}


def _row(job, status, message=None, **values):
    row = {"id": job["id"], "scenario": job["scenario"],
           "overrides": {n: v for n, v in job["overrides"]}, "sample": job["sample"],
           "status": status, "message": message, "signals": None, "sup": None, "r": None,
           "threshold": job["threshold"], "convergence_time": None, "converged": False,
           "seconds": None, "wall": None, "worker": None, "finished": None}
    row.update(values)
    return row


def run_point(job):
    """Co-simulate one point through the FMUs in this process; return its row.

    Every failure (a missing FMU, an FMI call that fails, a bad parameter) is a row with
    status "failed" and a one-line message, never an exception.
    """
    from hosm_core import components
    from . import scenario as sc
    try:
        with tempfile.TemporaryDirectory(prefix="hosm_sweep_") as tmp:
            path = Path(tmp) / job["scenario_file"]
            path.write_text(job["scenario_text"])
            base = sc.load(str(path))
        s = base.with_overrides(sets=[f"{n}={_text(v)}" for n, v in job["overrides"]])
        missing = [p for p in s.fmus(job["build_dir"]).values() if not Path(p).is_file()]
        if missing:
            return _row(job, "failed", f"FMU {missing[0]} is missing on {socket.gethostname()}: "
                                       "build the FMUs there first (hosm build --build-dir ...)")
        ctrl = [i for i, m in s.models.items() if m == CONTROLLER_MODEL]
        r = (s.parameters[ctrl[0]].get("r", components.COMPONENTS[CONTROLLER_MODEL]
                                       .PARAMETERS["r"]) if ctrl else None)
        t0 = time.perf_counter()
        result = sc.run_fmus(s, job["build_dir"])
        seconds = time.perf_counter() - t0
        sup = [float(v) for v in sc.accuracy(result, s)]
        t_c = sc.sigma_convergence_time(result, s, threshold=job["threshold"])
    except HosmError as e:
        return _row(job, "failed", _one_line(e))
    except Exception as e:  # not a user's mistake: name it, the sweep goes on
        return _row(job, "failed", f"{type(e).__name__}: {_one_line(e)}")
    finite = all(math.isfinite(v) for v in sup)
    return _row(job, "ok", None if finite else "non-finite sigma in the window",
                signals=list(s.metrics), sup=[v if math.isfinite(v) else None for v in sup],
                r=r, convergence_time=t_c,
                converged=bool(finite and t_c is not None and t_c <= s.window[0]),
                seconds=seconds)


def _one_line(e):
    lines = [x.strip() for x in str(e).splitlines() if x.strip()]
    return " / ".join(lines[:3]) or type(e).__name__


def run_point_process(job, timeout=None):
    """The Dask task: run :func:`run_point` in a fresh child process of this worker (see the
    module docstring for why) and return its row."""
    pkg_root = str(Path(__file__).resolve().parent.parent)
    env = dict(os.environ)
    env["PYTHONPATH"] = os.pathsep.join([pkg_root] + [p for p in [env.get("PYTHONPATH")] if p])
    env["HOSM_SWEEP_PARENT"] = str(os.getpid())
    t0 = time.perf_counter()
    try:
        proc = subprocess.run([sys.executable, "-m", "hosm.sweep", "--run-point"],
                              input=json.dumps(job), capture_output=True, text=True, env=env,
                              timeout=timeout)
    except subprocess.TimeoutExpired:
        row = _row(job, "failed", f"timed out after {timeout:g} s")
    else:
        row = None
        for line in reversed(proc.stdout.splitlines()):
            if line.startswith(MARKER):
                row = json.loads(line[len(MARKER):])
                break
        if row is None:
            rc = proc.returncode
            how = (f"signal {signal.Signals(-rc).name}" if rc < 0 and -rc in signal.valid_signals()
                   else f"exit status {rc}")
            tail = [x for x in proc.stderr.strip().splitlines() if x.strip()][-2:]
            row = _row(job, "failed", f"the co-simulation process died ({how})"
                       + (": " + " / ".join(tail) if tail else ""))
    row["wall"] = time.perf_counter() - t0
    row["worker"] = f"{socket.gethostname()}:{os.getpid()}"
    return row


def _die_with_parent():
    """Ask Linux to SIGKILL this process when the worker that started it dies."""
    parent = int(os.environ.get("HOSM_SWEEP_PARENT", "0"))
    if sys.platform.startswith("linux"):
        import ctypes
        try:
            ctypes.CDLL(None, use_errno=True).prctl(1, signal.SIGKILL)  # PR_SET_PDEATHSIG
        except (OSError, AttributeError):
            pass
    if parent and os.getppid() != parent:      # the worker died before prctl
        os._exit(1)


def _point_main():
    _die_with_parent()
    job = json.loads(sys.stdin.read())
    row = run_point(job)
    sys.stdout.write("\n" + MARKER + json.dumps(row) + "\n")
    sys.stdout.flush()
    return 0


# --- the results file --------------------------------------------------------------------

class ResultsFile:
    """``results.jsonl``, appended by the client only, one fsync-ed line per finished run."""

    def __init__(self, path):
        self.path = Path(path)
        self._f = None

    def read(self):
        """{id: row}: an id's ok row if it has one, else its last row. Lines that do not
        parse (a write cut short) are skipped."""
        rows = {}
        if not self.path.is_file():
            return rows
        with open(self.path, encoding="utf-8") as f:
            for line in f:
                try:
                    row = json.loads(line)
                    pid = row["id"]
                except (ValueError, KeyError, TypeError):
                    continue
                if rows.get(pid, {}).get("status") != "ok":
                    rows[pid] = row
        return rows

    def open(self):
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self._f = open(self.path, "a+b")
        try:
            import fcntl
            fcntl.flock(self._f.fileno(), fcntl.LOCK_EX | fcntl.LOCK_NB)
        except ImportError:
            pass
        except OSError:
            self._f.close()
            self._f = None
            raise SweepError(f"{self.path} is being written by another sweep: wait for it, "
                             "or choose another --out") from None
        self._f.seek(0, os.SEEK_END)
        if self._f.tell() > 0:
            self._f.seek(-1, os.SEEK_END)
            if self._f.read(1) != b"\n":       # a line cut short: start on a fresh one
                self._f.write(b"\n")
        return self

    def append(self, row):
        self._f.write((json.dumps(row) + "\n").encode("utf-8"))
        self._f.flush()
        os.fsync(self._f.fileno())

    def close(self):
        if self._f is not None:
            self._f.close()
            self._f = None


# --- the cluster -------------------------------------------------------------------------

@contextlib.contextmanager
def connect(scheduler=None, workers=None, timeout=10.0, quiet=True):
    """A ``distributed.Client``: on the scheduler at ``scheduler``, or on a new LocalCluster
    with ``workers`` single-threaded worker processes (default: one per core) on 127.0.0.1."""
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
    info = client.scheduler_info()
    n = len(info.get("workers", {}))
    return f"{n} worker{'s' if n != 1 else ''} at {info.get('address', '?')}"


# --- the sweep ---------------------------------------------------------------------------

@dataclass
class SweepReport:
    """What :func:`run_sweep` did: ``rows`` (id -> row) for every point of the plan that has
    one, ``executed`` the ids run by this call (in completion order), ``skipped`` the ids
    taken from the results file."""

    plan: Plan
    out: Path
    rows: dict
    executed: list = field(default_factory=list)
    skipped: list = field(default_factory=list)
    seconds: float = 0.0
    cluster: str = ""

    def ordered(self):
        return [self.rows[p.id] for p in self.plan.points if p.id in self.rows]


def run_sweep(plan_, out, *, client=None, scheduler=None, workers=None, connect_timeout=10.0,
              build_dir=None, resume=False, timeout=None, retries=2, quiet=False,
              on_result=None, backend="python"):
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
    resume : bool
        Skip the points with an ok row in OUT/results.jsonl. Without it, a results file that
        already holds rows is an error.
    timeout : float, optional
        Seconds after which one point is stopped and reported failed.
    retries : int
        Dask retries of a task that raised (a point's own failures are rows, not raises).
    on_result : callable, optional
        ``on_result(row, client)`` after each row is written (tests use it to interrupt).

    Returns
    -------
    SweepReport
    """
    from . import backends
    from .scenario import DEFAULT_BUILD_DIR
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
    fmu_dir = backends.fmu_dir(build_dir, backend)  # the points read their FMUs from here
    with contextlib.ExitStack() as stack:
        if client is None:
            client = stack.enter_context(connect(scheduler, workers, connect_timeout, quiet))
        report.cluster = describe(client)
        backends.ensure(build_dir, backend, quiet=True)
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
    from tqdm import tqdm
    point_of = {}        # future key -> Point
    pending = set()
    bar = tqdm(total=len(plan_.points), initial=len(report.skipped), unit="run",
               desc=f"sweep {plan_.scenario.name}", file=sys.stderr, disable=quiet,
               mininterval=0.5, dynamic_ncols=True)
    try:
        for p in todo:
            f = client.submit(run_point_process, _job(plan_, p, build_dir), timeout,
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
                row = _row(_job(plan_, p, build_dir), "failed",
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


# --- figures of merit --------------------------------------------------------------------

def tau_slopes(plan_, rows):
    """Least-squares log-log slopes of sup |sigma^(j)| against tau, beside Levant's r - j.

    One fit per group of points that differ in tau only. Returns a list of dicts with keys
    group, j, slope (None with fewer than 2 usable taus), expected (r - j), taus, sups.
    """
    from hosm_core.metrics import loglog_slope
    groups = {}
    for p in plan_.points:
        row = rows.get(p.id)
        if row is None or row["status"] != "ok" or row["sup"] is None:
            continue
        key = p.label(skip=("tau",))
        groups.setdefault(key, []).append((dict(p.overrides)["tau"], row))
    fits = []
    for key, items in groups.items():
        items.sort(key=lambda x: x[0])
        r = items[0][1]["r"]
        for j in range(len(items[0][1]["sup"])):
            pairs = [(tau, row["sup"][j]) for tau, row in items
                     if row["sup"][j] is not None and row["sup"][j] > 0]
            taus = [t for t, _ in pairs]
            sups = [s for _, s in pairs]
            slope = loglog_slope(taus, sups) if len(set(taus)) >= 2 else None
            fits.append(dict(group=key, j=j, slope=slope,
                             expected=None if r is None else r - j, taus=taus, sups=sups))
    return fits


def monte_carlo(plan_, rows):
    """Fraction converged and convergence-time statistics per grid point.

    Returns a list of dicts with keys group, runs, ok, converged, fraction, times (the
    convergence times of the converged runs, sorted) and min/median/p90/max of them.
    """
    groups = {}
    for p in plan_.points:
        key = p.label(skip=tuple(plan_.perturb))
        groups.setdefault(key, []).append(rows.get(p.id))
    stats = []
    for key, rs in groups.items():
        done = [r for r in rs if r is not None]
        times = sorted(r["convergence_time"] for r in done if r["converged"])
        q = (lambda x: float(np.quantile(times, x))) if times else (lambda x: None)
        stats.append(dict(group=key, runs=len(rs), finished=len(done),
                          ok=sum(r["status"] == "ok" for r in done), converged=len(times),
                          fraction=len(times) / len(rs) if rs else 0.0, times=times,
                          min=q(0.0), median=q(0.5), p90=q(0.9), max=q(1.0)))
    return stats


def format_rows(plan_, rows, limit=40):
    """The table of runs: one line per point (at most ``limit``)."""
    names = list(plan_.grid) + list(plan_.perturb)
    width = {n: max(len(n), 10) for n in names}
    n_sig = max((len(r["sup"]) for r in rows.values() if r.get("sup")), default=0)
    head = (f"{'#':>4}  " + " ".join(f"{n:>{width[n]}}" for n in names)
            + f"  {'status':<6} " + " ".join(f"{f'sigma^({j})':>10}" for j in range(n_sig))
            + f" {'t_conv':>7} conv")
    lines = [head]
    for i, p in enumerate(plan_.points):
        if i == limit:
            lines.append(f"... {len(plan_.points) - limit} more rows in {RESULTS}")
            break
        row = rows.get(p.id)
        vals = dict(p.overrides)
        cells = " ".join(f"{_short(vals[n]):>{width[n]}}" for n in names)
        if row is None:
            lines.append(f"{i:>4}  {cells}  {'-':<6}")
            continue
        sup = row["sup"] or [None] * n_sig
        t_c = row["convergence_time"]
        line = (f"{i:>4}  {cells}  {row['status']:<6} "
                + " ".join(f"{s:>10.3e}" if s is not None else f"{'-':>10}" for s in sup)
                + f" {(f'{t_c:.3f}' if t_c is not None else '-'):>7} "
                + ("yes" if row["converged"] else "no"))
        if row["status"] != "ok":
            line += f"  {row['message']}"
        lines.append(line)
    return "\n".join(lines)


def format_slopes(fits):
    if all(f["slope"] is None for f in fits):
        return "log-log slopes: fewer than 2 taus finished ok, no slope to fit"
    lines = ["log-log slopes of sup |sigma^(j)| against tau (least squares), beside Levant's "
             "law tau^(r-j):",
             f"  {'group':<24} {'j':>2} {'slope':>7} {'r-j':>4} {'diff':>6}  taus"]
    for f in fits:
        s, e = f["slope"], f["expected"]
        d = abs(s - e) if s is not None and e is not None else None
        lines.append(f"  {f['group'][:24]:<24} {f['j']:>2} "
                     f"{(f'{s:.3f}' if s is not None else '-'):>7} "
                     f"{(str(e) if e is not None else '-'):>4} "
                     f"{(f'{d:.3f}' if d is not None else '-'):>6}  {len(f['taus'])}")
    return "\n".join(lines)


def format_monte_carlo(plan_, stats):
    ranges = ", ".join(f"{n} in [{lo:g}, {hi:g}]" for n, (lo, hi) in plan_.perturb.items())
    lines = [f"Monte Carlo: {plan_.samples} samples (seed {plan_.seed}) of {ranges}; converged = "
             f"|sigma| < {plan_.threshold:g} from t_c <= {plan_.scenario.window[0]:g} s to the "
             "end"]
    for s in stats:
        head = f"  {s['group']}: " if len(stats) > 1 or s["group"] != "-" else "  "
        t = (f"; t_c [s] min {s['min']:.3f}, median {s['median']:.3f}, 90 % {s['p90']:.3f}, "
             f"max {s['max']:.3f}" if s["times"] else "")
        lines.append(f"{head}{s['converged']}/{s['runs']} converged "
                     f"({100 * s['fraction']:.1f} %), {s['runs'] - s['ok']} not ok{t}")
    return "\n".join(lines)


def write_outputs(report):
    """summary.json and the figures (loglog.png, convergence.png); return their paths."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    plan_, out = report.plan, report.out
    out.mkdir(parents=True, exist_ok=True)
    paths = []
    summary = {"scenario": plan_.scenario.name, "points": len(plan_.points),
               "finished": len(report.rows),
               "ok": sum(r["status"] == "ok" for r in report.rows.values()),
               "grid": plan_.grid, "perturb": {k: list(v) for k, v in plan_.perturb.items()},
               "samples": plan_.samples, "seed": plan_.seed, "threshold": plan_.threshold,
               "window": list(plan_.scenario.window)}
    if plan_.is_tau_sweep:
        fits = tau_slopes(plan_, report.rows)
        summary["slopes"] = fits
        fig, ax = plt.subplots(figsize=(6.4, 4.8))
        for f in fits:
            if not f["taus"]:
                continue
            (line,) = ax.loglog(f["taus"], f["sups"], "o")
            if f["slope"] is not None:
                t = np.array(f["taus"])
                c = np.polyfit(np.log(t), np.log(f["sups"]), 1)
                ax.loglog(t, np.exp(np.polyval(c, np.log(t))), "-", color=line.get_color(),
                          label=(f"j={f['j']}: slope {f['slope']:.2f} (r-j = {f['expected']})"
                                 + (f", {f['group']}" if f["group"] != "-" else "")))
                if f["expected"] is not None:   # Levant's law through the largest tau
                    ax.loglog(t, f["sups"][-1] * (t / t[-1]) ** f["expected"], ":",
                              color=line.get_color(), alpha=0.7)
        ax.set_xlabel(r"$\tau$ [s]")
        ax.set_ylabel(r"$\sup\,|\sigma^{(j)}|$ over the window")
        ax.plot([], [], "k:", alpha=0.7, label=r"$\tau^{r-j}$ (Levant)")
        ax.set_title(f"{plan_.scenario.name}: accuracy against tau")
        ax.grid(True, which="both", alpha=0.3)
        ax.legend(fontsize=8)
        fig.tight_layout()
        paths.append(out / "loglog.png")
        fig.savefig(paths[-1], dpi=120)
        plt.close(fig)
    if plan_.is_monte_carlo:
        stats = monte_carlo(plan_, report.rows)
        summary["monte_carlo"] = stats
        fig, ax = plt.subplots(figsize=(6.4, 4.8))
        times = [t for s in stats for t in s["times"]]
        if times:
            ax.hist([s["times"] for s in stats], bins=min(30, max(5, len(times) // 3)),
                    label=[f"{s['group']}: {s['converged']}/{s['runs']}" for s in stats]
                    if len(stats) > 1 else None)
            ax.yaxis.get_major_locator().set_params(integer=True)
        conv = sum(s["converged"] for s in stats)
        runs = sum(s["runs"] for s in stats)
        ax.set_title(f"{plan_.scenario.name}: {conv}/{runs} converged "
                     f"(|sigma| < {plan_.threshold:g} before t = {plan_.scenario.window[0]:g})")
        ax.set_xlabel("convergence time t_c [s]")
        ax.set_ylabel("runs")
        if len(stats) > 1 and times:
            ax.legend(fontsize=8)
        fig.tight_layout()
        paths.append(out / "convergence.png")
        fig.savefig(paths[-1], dpi=120)
        plt.close(fig)
    (out / "summary.json").write_text(json.dumps(summary, indent=2))
    paths.append(out / "summary.json")
    return paths


# --- the command -------------------------------------------------------------------------

def add_arguments(q):
    """The options of ``hosm sweep`` (see :func:`main_from_args`)."""
    import argparse
    q.formatter_class = argparse.RawDescriptionHelpFormatter
    q.description = ("Run a family of co-simulations through the FMUs on Dask: the product of "
                     "the --grid values times --samples Monte Carlo draws, one co-simulation "
                     "per point, on a LocalCluster (one worker process per core) or on "
                     "--scheduler.")
    q.epilog = f"""examples:
  hosm sweep chain4 --grid tau=1e-2,5e-3,4e-3,3e-3,2e-3       slopes against Levant's r - j
  hosm sweep chain4 --grid controller.alpha=20,40,80 --grid tau=1e-2,5e-3
  hosm sweep chain4 --samples 100 --perturb plant.x0_0=-3:3 --perturb plant.x0_1=-3:3
  hosm sweep car3 --grid controller.alpha=15,20,25 --scheduler tcp://10.0.0.5:8786

OUT/{RESULTS} gets one JSON line per finished run as it completes; an interrupted sweep
continues with the same command and --resume. Exit status: 0 when every point ran ok, 1 when
some failed (see the table), 2 on bad input (one line on stderr)."""
    q.add_argument("scenario", help="chain4, car3, car4, or a path to a scenario .toml")
    q.add_argument("--grid", action="append", metavar="NAME=V1,V2,...",
                   help="values of one name (tau, stop, window, ordering or "
                        "INSTANCE.PARAMETER); the sweep is the product of the grids; repeatable")
    q.add_argument("--samples", type=int, default=0, metavar="N",
                   help="Monte Carlo samples per grid point (needs --perturb)")
    q.add_argument("--perturb", action="append", metavar="NAME=LOW:HIGH",
                   help="draw INSTANCE.PARAMETER uniformly in [LOW, HIGH]; repeatable")
    q.add_argument("--seed", type=int, default=0, help="seed of the draws (default 0)")
    q.add_argument("--converged-below", type=float, default=DEFAULT_CONVERGED_BELOW,
                   metavar="EPS", help="converged: |sigma| < EPS from a t_c <= the window's "
                                       "start to the end (default %(default)g)")
    q.add_argument("--scheduler", metavar="ADDRESS",
                   help="an existing Dask scheduler (tcp://HOST:PORT); default: a LocalCluster")
    q.add_argument("--connect-timeout", type=float, default=10.0, metavar="SECONDS",
                   help="give up reaching --scheduler after this long (default %(default)g)")
    q.add_argument("--workers", type=int, metavar="N",
                   help="LocalCluster worker processes (default: one per core)")
    q.add_argument("--timeout", type=float, metavar="SECONDS",
                   help="stop a point after this long and report it failed")
    q.add_argument("--out", help="output folder (default: out/sweep-SCENARIO)")
    q.add_argument("--resume", action="store_true",
                   help="continue the sweep in --out: skip the points already finished ok")
    q.add_argument("--table-rows", type=int, default=40, metavar="N",
                   help="print at most N rows of the table (default %(default)s)")
    q.add_argument("--quiet", "-q", action="store_true", default=argparse.SUPPRESS,
                   help="no progress bar")
    return q


def main_from_args(args):
    """``hosm sweep``: plan, run on Dask, print the table and the figures of merit."""
    quiet = bool(getattr(args, "quiet", False))
    p = plan(args.scenario, grid=args.grid, samples=args.samples, perturb=args.perturb,
             seed=args.seed, converged_below=args.converged_below)
    out = Path(args.out or Path("out") / f"sweep-{p.scenario.name}")
    report = run_sweep(p, out, scheduler=args.scheduler, workers=args.workers,
                       connect_timeout=args.connect_timeout, build_dir=args.build_dir,
                       resume=args.resume, timeout=args.timeout, quiet=quiet,
                       backend=getattr(args, "backend", "python"))
    rows = report.rows
    ok = sum(r["status"] == "ok" for r in rows.values())
    where = f" on {report.cluster}" if report.cluster else ""
    print(f"{p.scenario.name} sweep: {len(p.points)} points, {len(report.executed)} run now"
          f"{where} in {report.seconds:.1f} s, {len(report.skipped)} already in "
          f"{out / RESULTS}; {ok} ok, {len(rows) - ok} failed")
    print(format_rows(p, rows, limit=args.table_rows))
    if p.is_tau_sweep:
        print(format_slopes(tau_slopes(p, rows)))
    if p.is_monte_carlo:
        print(format_monte_carlo(p, monte_carlo(p, rows)))
    paths = write_outputs(report)
    print(f"wrote {out / RESULTS}, " + ", ".join(x.name for x in paths))
    return 0 if ok == len(p.points) else 1


if __name__ == "__main__":
    if sys.argv[1:] == ["--run-point"]:
        sys.exit(_point_main())
    print("python -m hosm.sweep is the per-point entry of `hosm sweep`; run `hosm sweep -h`",
          file=sys.stderr)
    sys.exit(2)
