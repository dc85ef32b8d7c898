"""The warm FMUs of a Dask worker: one :class:`hosm.sweep.points.PointRunner` per worker
thread, kept between tasks (see :mod:`hosm.sweep.points`).

:class:`WarmPoints` is a Dask worker plugin, registered by the sweep's client
(:func:`hosm.sweep.execute.run_sweep`); the scheduler gives it to every worker, a worker
that its nanny restarted included. It extracts the FMUs into the worker's local folder (which
Dask clears, even after the worker was killed) and frees them when the worker closes or the
next sweep's points come.

It also pauses the worker's statistical profiler while it is registered: every 10 ms that
profiler takes the GIL to sample every thread's stack, which slowed the pure-Python stepping
of a point by about a quarter (chain4 native on one LocalCluster worker: the co-simulations
1.6 to 1.7 times their time in one process with it, 1.3 times without). The dashboard's
profile page stays empty meanwhile; the teardown starts the profiler again.
"""
import threading

from distributed import WorkerPlugin, get_worker

from .points import PointRunner


class WarmPoints(WorkerPlugin):
    """Per worker thread, the runner of the last sweep it ran points of."""

    name = "hosm-warm-points"
    idempotent = True   # registered once per cluster: a second sweep reuses it

    #: the worker's periodic callbacks that are paused while the plugin is registered
    PAUSED = ("profile", "profile-cycle")

    def setup(self, worker):
        """On the worker: no runner yet; the profiler paused.

        Parameters
        ----------
        worker : distributed.Worker
            The worker the plugin is given to.
        """
        self._local = threading.local()
        self._runners = []
        self._lock = threading.Lock()
        self._root = worker.local_directory
        self._paused = []
        for name in self.PAUSED:
            pc = worker.periodic_callbacks.get(name)
            if pc is not None and pc.is_running():
                pc.stop()
                self._paused.append(pc)

    def runner(self, spec_):
        """This thread's runner of the sweep ``spec_`` (the previous sweep's closed).

        Parameters
        ----------
        spec_ : dict
            From :func:`hosm.sweep.points.spec`.
        """
        current = getattr(self._local, "runner", None)
        if current is not None and current.spec == spec_:
            return current
        fresh = PointRunner(spec_, unzip_root=self._root)
        with self._lock:
            if current is not None:
                current.close()
                self._runners.remove(current)
            self._runners.append(fresh)
        self._local.runner = fresh
        return fresh

    def teardown(self, worker):
        """On the worker's close: every runner closed (the FMUs freed), the profiler resumed.

        Parameters
        ----------
        worker : distributed.Worker
            The worker the plugin was given to.
        """
        with self._lock:
            for runner in self._runners:
                runner.close()
            self._runners.clear()
        for pc in self._paused:
            pc.start()
        self._paused.clear()


def worker_runner(spec_):
    """The calling Dask worker thread's runner of ``spec_``, or None outside a worker or
    where :class:`WarmPoints` is not registered.

    Parameters
    ----------
    spec_ : dict
        From :func:`hosm.sweep.points.spec`.
    """
    try:
        worker = get_worker()
    except ValueError:
        return None
    plugin = worker.plugins.get(WarmPoints.name)
    return None if plugin is None else plugin.runner(spec_)
