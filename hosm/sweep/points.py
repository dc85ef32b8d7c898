"""A sweep's points where they run: warm (the default) or each in a child process
(``--isolate``); see :mod:`hosm.sweep`.

Warm: a worker reads the scenario once, extracts and instantiates its FMUs once (a
:class:`hosm.master.Cosimulation`) and, between points, resets them (``fmi2Reset`` /
``fmi3Reset``) and sets the next point's parameters. Both backends' reset returns an
instance to its state just after instantiation, so a warm point's row equals the same point
run alone, bit for bit (``tests/test_warm.py``). A user's FMU is instantiated anew for each
point instead (its reset is not ours to vouch for), from the folder it was extracted to
once. A point that fails is a failed row with its reason, and the instances are made again
for the next one; a point that kills its process (a crash in an FMU's native code) costs
the worker, which Dask's nanny restarts (:mod:`hosm.sweep.execute` reruns or reports it).

Isolated: each point runs in a fresh child process of the worker
(:func:`run_point_process`, :mod:`hosm.isolation`), which costs the start-up of a Python
process, the imports and the FMUs' extraction per point (about 0.3 to 2 s), and survives
anything the FMU does to its host.
"""
import math
import os
import socket
import time
from pathlib import Path

from hosm_core.errors import HosmError

from .plan import CONTROLLER_MODEL, override_text


def spec(plan_, build_dir, backend="python", fmi=2):
    """What every point of a sweep shares, shipped with each task: the scenario file's text
    (a user's FMU named relative to it is found from its folder), the convergence threshold
    and where the FMUs are.

    Parameters
    ----------
    plan_ : hosm.sweep.plan.Plan
        The sweep.
    build_dir : str or Path
        The build folder (absolute once here: the workers read it from their own working
        folder).
    backend : {"python", "native"}
        Which FMUs.
    fmi : {2, 3}
        Their FMI version.
    """
    return {"scenario": plan_.scenario.name,
            "scenario_file": Path(plan_.scenario.source).name,
            "scenario_dir": str(Path(plan_.scenario.source).resolve().parent),
            "scenario_text": plan_.scenario_text, "threshold": plan_.threshold,
            "build_dir": str(Path(build_dir).resolve()), "backend": backend, "fmi": fmi}


def job(spec_, point):
    """One point with its sweep's :func:`spec`: what :func:`run_point` runs.

    Parameters
    ----------
    spec_ : dict
        From :func:`spec`.
    point : hosm.sweep.plan.Point or (id, overrides, sample)
        The point.
    """
    pid, overrides, sample = _fields(point)
    return {**spec_, "id": pid, "overrides": [list(o) for o in overrides], "sample": sample}


def _fields(point):
    if isinstance(point, (tuple, list)):
        return tuple(point)
    return point.id, point.overrides, point.sample


def row(job_, status, message=None, **values):
    """A result row of ``job_`` (the fields of ``results.jsonl``, docs/guides/sweeps.md).

    Parameters
    ----------
    job_ : dict
        From :func:`job`.
    status : {"ok", "failed"}
        The outcome.
    message : str, optional
        Why it failed, one line.
    **values
        The figures (sup, convergence_time, ...).
    """
    out = {"id": job_["id"], "scenario": job_["scenario"],
           "overrides": {n: v for n, v in job_["overrides"]}, "sample": job_["sample"],
           "status": status, "message": message, "signals": None, "sup": None, "r": None,
           "chattering": None, "threshold": job_["threshold"], "convergence_time": None,
           "converged": False,
           "seconds": None, "wall": None, "worker": None, "finished": None}
    out.update(values)
    return out


def one_line(e):
    """The first three non-empty lines of an exception's text, joined by " / ".

    Parameters
    ----------
    e : BaseException
        The exception.
    """
    lines = [x.strip() for x in str(e).splitlines() if x.strip()]
    return " / ".join(lines[:3]) or type(e).__name__


class PointTimeout(HosmError):
    """A point ran past its ``timeout`` (checked between steps, every 1 % of the run)."""


class PointRunner:
    """Runs the points of one sweep in this process, its FMUs instantiated once.

    Parameters
    ----------
    spec_ : dict
        From :func:`spec` (or a :func:`job`: its point is not run by itself).
    unzip_root : str or Path, optional
        Where the FMUs are extracted (a Dask worker's local folder, which Dask clears even
        after a crash; default: the system's temporary folder).
    """

    def __init__(self, spec_, unzip_root=None):
        self.spec = spec_
        self.unzip_root = unzip_root
        self._base = None
        self._system = None     # hosm.master.Cosimulation
        self._key = None        # what it was made from

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()

    def base(self):
        """The sweep's scenario, without the point's overrides (read once)."""
        if self._base is None:
            from .. import scenario as sc
            self._base = sc.loads(self.spec["scenario_text"], self.spec["scenario_file"],
                                  base_dir=self.spec.get("scenario_dir"))
        return self._base

    def system(self, s):
        """The Cosimulation of scenario ``s``: the one of the previous point when the FMU files
        (size, mtime) and the system's structure are the same, else a new one; or the
        message saying which FMU is missing.

        Parameters
        ----------
        s : hosm.scenario.Scenario
            The point's scenario.

        Returns
        -------
        (hosm.master.Cosimulation or None, str or None)
        """
        fmus = s.fmus(self.spec["build_dir"], self.spec.get("backend", "python"),
                      self.spec.get("fmi", 2))
        stamp = []
        for path in fmus.values():
            try:
                st = os.stat(path)
            except OSError:
                if path in s.user_fmus().values():
                    return None, (f"the scenario's FMU {path} is missing on "
                                  f"{socket.gethostname()}: expected it at the same path "
                                  "on every worker")
                return None, (f"FMU {path} is missing on {socket.gethostname()}: build the "
                              "FMUs there first (hosm build --build-dir ...)")
            stamp.append((path, st.st_size, st.st_mtime_ns))
        key = (tuple(stamp), s.connections, tuple(s.record), s.order)
        if self._system is None or key != self._key:
            from ..master import Cosimulation
            self.close()
            self._system = Cosimulation(fmus, s.connections, s.record, s.order,
                                        renew=tuple(s.user_fmus()), unzip_root=self.unzip_root)
            self._key = key
        return self._system, None

    def run(self, point, timeout=None):
        """Co-simulate one point; return its row. Every failure (a missing FMU, an FMI call
        that fails, a bad parameter, the timeout) is a row with status "failed" and a
        one-line message, never an exception.

        Parameters
        ----------
        point : hosm.sweep.plan.Point or (id, overrides, sample)
            The point.
        timeout : float, optional
            Seconds after which the point is stopped (between two steps) and failed.
        """
        from hosm_core.closed_loop import step_count
        from .. import models, scenario as sc
        started = time.perf_counter()
        j = job(self.spec, point)
        try:
            s = self.base().with_overrides(sets=[f"{n}={override_text(v)}"
                                                 for n, v in j["overrides"]])
            system, missing = self.system(s)
            if missing:
                return self._stamped(row(j, "failed", missing), started)
            ctrl = [i for i, m in s.models.items() if m == CONTROLLER_MODEL]
            r = (s.parameters[ctrl[0]].get("r", models.component(CONTROLLER_MODEL)
                                           .PARAMETERS["r"]) if ctrl else None)
            mon = sc.monitor(s)  # the figures at every step; two rows recorded
            t0 = time.perf_counter()
            system.run(s.tau, s.stop, s.parameters, s.ordering,
                       record_every=step_count(s.tau, s.stop), monitor=mon,
                       progress=_deadline(timeout, started))
            seconds = time.perf_counter() - t0
            sup = [float(v) for v in sc.accuracy(mon, s)]
            converged, t_c = sc.convergence(mon, s, threshold=j["threshold"])
            chattering = sc.chattering(mon, s)
        except PointTimeout as e:
            return self._stamped(row(j, "failed", str(e)), started)
        except HosmError as e:
            return self._stamped(row(j, "failed", one_line(e)), started)
        except Exception as e:  # not a user's mistake: name it, the sweep goes on
            return self._stamped(row(j, "failed", f"{type(e).__name__}: {one_line(e)}"),
                                 started)
        finite = all(math.isfinite(v) for v in sup)
        return self._stamped(row(
            j, "ok", None if finite else "non-finite sigma in the window",
            signals=list(s.metrics), sup=[v if math.isfinite(v) else None for v in sup],
            r=r, chattering=chattering, convergence_time=t_c, converged=converged,
            seconds=seconds), started)

    @staticmethod
    def _stamped(out, started):
        out["wall"] = time.perf_counter() - started
        out["worker"] = f"{socket.gethostname()}:{os.getpid()}"
        return out

    def close(self):
        """Free the FMUs (once)."""
        if self._system is not None:
            self._system.close()
            self._system = None
            self._key = None


def _deadline(timeout, started):
    """A progress callback that raises :class:`PointTimeout` once ``timeout`` seconds have
    passed since ``started`` (None: no timeout)."""
    if timeout is None:
        return None

    def check(steps):
        if time.perf_counter() - started > timeout:
            raise PointTimeout(f"timed out after {timeout:g} s (at step {steps})")
    return check


def run_point(job_):
    """Co-simulate one point (a :func:`job`) on new instances, in this process; its row.

    Parameters
    ----------
    job_ : dict
        From :func:`job`.
    """
    with PointRunner(job_) as runner:
        return runner.run((job_["id"], job_["overrides"], job_["sample"]))


def run_point_process(job_, timeout=None):
    """:func:`run_point` in a fresh child process of this worker (:mod:`hosm.isolation`)
    and its row. A crash or a timeout is a failed row naming the signal or the time.

    Parameters
    ----------
    job_ : dict
        From :func:`job`.
    timeout : float, optional
        Seconds after which the child is killed and the point reported failed.
    """
    from ..isolation import run_function
    o = run_function("hosm.sweep.points:run_point", (job_,), timeout=timeout)
    if o.crashed or not o.has_value:
        if o.timed_out:
            message = f"timed out after {timeout:g} s"
        elif o.error is not None and not o.crashed:
            message = f"{type(o.error).__name__}: {one_line(o.error)}"
        else:
            tail = o.tail()
            message = f"the co-simulation process died ({o.how()})" + (f": {tail}" if tail
                                                                      else "")
        out = row(job_, "failed", message)
    else:
        out = o.value
    out["wall"] = o.seconds
    out["worker"] = f"{socket.gethostname()}:{os.getpid()}"
    return out


def run_points(spec_, points, timeout=None):
    """The Dask task of a warm sweep: ``points`` on this worker's :class:`PointRunner` (kept
    by :class:`hosm.sweep.warm.WarmPoints` between tasks; a new one closed after the task
    where that plugin is not registered); their rows.

    Parameters
    ----------
    spec_ : dict
        From :func:`spec`.
    points : list of (id, overrides, sample)
        The points, in order.
    timeout : float, optional
        Per point (:meth:`PointRunner.run`).
    """
    from .warm import worker_runner
    runner = worker_runner(spec_)
    if runner is not None:
        return [runner.run(p, timeout) for p in points]
    with PointRunner(spec_) as runner:
        return [runner.run(p, timeout) for p in points]


def run_points_isolated(spec_, points, timeout=None):
    """The Dask task of an ``--isolate`` sweep: each point in its own child process
    (:func:`run_point_process`); their rows.

    Parameters
    ----------
    spec_ : dict
        The sweep's :func:`spec`, shared by the points.
    points : list of (id, overrides, sample)
        The chunk's points, run one after the other.
    timeout : float, optional
        Seconds per point after which its child is killed.
    """
    return [run_point_process(job(spec_, p), timeout) for p in points]
