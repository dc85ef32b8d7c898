"""The sampled-data closed loop in process: components coupled at a fixed step tau.

This is the reference that the FMU co-simulation (``hosm.master``) must equal: the same
components, the same connections, the same orderings, the same integer step counting.

Orderings
---------
``"gauss-seidel"``: components step one after the other in ``order``; before each steps, its
inputs are copied from the current outputs (so a plant stepped after the controller sees the
control computed from the same sample: no extra delay).
``"jacobi"``: all inputs are copied from the outputs at t_i, then every component steps (a
sampled controller's output reaches the plant one communication step later).

The schedule is written once, :func:`couple`; the master (:mod:`hosm.master`, FMUs through
fmpy) and the replays of other tools (:mod:`hosm.toolchains.compare`, with each tool's time
arithmetic as the ``times`` argument) run the same function on their own units. Recording
(:class:`Recorder`) keeps every k-th row and feeds a :class:`hosm_core.metrics.Monitor` at
every step, so memory does not grow with the horizon.
"""
import numpy as np

from .errors import ParameterError
from .validation import as_int, as_positive

ORDERINGS = ("gauss-seidel", "jacobi")


def step_count(tau, stop, start=0.0):
    """The number of communication steps of size ``tau`` in [start, stop].

    ``(stop - start) / tau`` must be an integer to 1e-9 relative; time is then always
    ``start + i * tau``, never a float accumulator.

    Parameters
    ----------
    tau : float
        The communication step [s], > 0.
    stop, start : float
        The end and start of the run [s].
    """
    tau = as_positive("tau", tau)
    span = float(stop) - float(start)
    if not span > 0:
        raise ParameterError(f"stop = {stop}: expected a horizon > start = {start}")
    if tau > span:
        raise ParameterError(f"tau = {tau}: expected a step no larger than the horizon "
                             f"{span}")
    n = round(span / tau)
    if abs(n * tau - span) > 1e-9 * span:
        raise ParameterError(f"tau = {tau}: expected a step that divides the horizon {span} "
                             f"(got {span / tau} steps)")
    return n


def check_ordering(ordering):
    """The canonical name of a coupling ordering.

    Parameters
    ----------
    ordering : str
        ``gauss-seidel`` (also ``gs``, ``seidel``) or ``jacobi`` (also ``j``), any case.

    Returns
    -------
    str
        ``"gauss-seidel"`` or ``"jacobi"``.

    Raises
    ------
    ParameterError
        Any other value.
    """
    o = str(ordering).lower().replace("_", "-")
    if o in ("gs", "gauss-seidel", "seidel"):
        return "gauss-seidel"
    if o in ("jacobi", "j"):
        return "jacobi"
    raise ParameterError(f"ordering = {ordering!r}: expected one of {', '.join(ORDERINGS)}")


def result_dtype(record):
    """The structured dtype of a result: ``time`` and one ``"<instance>.<var>"`` field per
    recorded variable.

    Parameters
    ----------
    record : sequence of (str, str)
        (instance, variable) pairs.

    Returns
    -------
    numpy.dtype
    """
    return np.dtype([("time", float)] + [(f"{i}.{v}", float) for i, v in record])


def hosm_times(tau, n, start=0.0):
    """Our time convention: ``(t_i, h_i) = (start + i tau, tau)``, i = 0..n-1, an integer
    count (time is never accumulated).

    Parameters
    ----------
    tau : float
        The communication step [s].
    n : int
        The number of steps.
    start : float
        The start time [s].
    """
    return ((start + i * tau, tau) for i in range(n))


def every_for(n, max_rows):
    """The smallest k such that keeping every k-th of ``n`` steps (plus t = start) gives at
    most ``max_rows`` rows.

    Parameters
    ----------
    n : int
        The number of steps.
    max_rows : int or None
        The most rows wanted (None: every step).
    """
    max_rows = as_int("max_rows", max_rows, 2, None)
    return n // max_rows + 1  # n // k <= max_rows - 1  <=>  k > n / max_rows


def couple(units, times, ordering="gauss-seidel", initial_transfer=True, after_step=None):
    """The coupling schedule: step ``units`` at the communication points ``times``.

    Parameters
    ----------
    units : sequence of (pull, step)
        In stepping order. ``pull()`` copies the unit's inputs from the current outputs of
        the units it is connected to; ``step(t, h)`` advances it from t to t + h. In
        Gauss-Seidel order with the initial transfer, every ``pull`` may be None: then each
        ``step`` pulls its own inputs first (the same schedule, one call less per unit).
    times : iterable of (t, h)
        The communication points and steps (the time convention: :func:`hosm_times`, or a
        tool's own arithmetic).
    ordering : str
        "gauss-seidel": pull then step, one unit after the other; "jacobi": every unit
        pulls, then every unit steps.
    initial_transfer : bool
        False: no pull before the first step (the inputs keep their initial values).
    after_step : callable, optional
        ``after_step(k)`` after step k = 1, 2, ... (recording, progress).

    Returns
    -------
    int
        The number of steps taken.
    """
    units = list(units)
    if all(p is None for p, _ in units) and not check_ordering(ordering) == "jacobi" \
            and initial_transfer:  # steps that pull their own inputs
        steps = [s for _, s in units]
        k = 0
        if after_step is None:
            for t, h in times:
                for step in steps:
                    step(t, h)
                k += 1
        else:
            for t, h in times:
                for step in steps:
                    step(t, h)
                k += 1
                after_step(k)
        return k
    pulls = [p for p, _ in units]
    steps = [s for _, s in units]
    units = list(zip(pulls, steps))
    jacobi = check_ordering(ordering) == "jacobi"
    times = iter(times)
    k = 0
    if not initial_transfer:  # the first step without pulls
        for t, h in times:
            for step in steps:
                step(t, h)
            k = 1
            if after_step is not None:
                after_step(k)
            break
    if jacobi:
        for t, h in times:
            for pull in pulls:
                pull()
            for step in steps:
                step(t, h)
            k += 1
            if after_step is not None:
                after_step(k)
    elif after_step is None:
        for t, h in times:
            for pull, step in units:
                pull()
                step(t, h)
            k += 1
    else:
        for t, h in times:
            for pull, step in units:
                pull()
                step(t, h)
            k += 1
            after_step(k)
    return k


class Recorder:
    """Rows of recorded values at every ``every``-th step, and a monitor fed at every step.

    Parameters
    ----------
    names : sequence of str
        Column names ("inst.var") of the rows, in the order ``read_row()`` returns them.
    read_row : callable
        The current recorded values, a sequence of floats.
    n : int
        Steps to come (the buffer is allocated once: ``n // every + 1`` rows).
    tau, start : float
        Row k holds time ``start + k tau``.
    every : int
        Keep every k-th communication point (t = start is always kept).
    monitor : hosm_core.metrics.Monitor, optional
        Fed ``(t, read_monitored())`` after every step (and at t = start).
    read_monitored : callable, optional
        The current values of the monitor's columns.
    progress : callable, optional
        Called as ``progress(steps_done)`` every few thousand steps.
    """

    def __init__(self, names, read_row, n, tau, start=0.0, every=1, monitor=None,
                 read_monitored=None, progress=None):
        self.names = list(names)
        self.read_row = read_row
        self.tau, self.start = tau, start
        self.every = as_int("record_every", every, 1, None)
        self.buf = np.empty((n // self.every + 1, 1 + len(self.names)))
        self.buf.fill(0.0)  # resident from the start: memory does not grow as rows come
        self.kept = 0
        self.k = 0            # steps done
        self.monitor, self.read_monitored = monitor, read_monitored
        self.progress = progress
        self.progress_every = max(1, min(5000, n // 100))
        if monitor is None and progress is None:  # decided once: rows only
            self.after_step = self._keep_every

    def keep(self, t):
        """Store one row (time and the recorded values) at time ``t``.

        Parameters
        ----------
        t : float
            The row's time [s].
        """
        row = self.buf[self.kept]
        row[0] = t
        row[1:] = self.read_row()
        self.kept += 1

    def begin(self):
        """Record the initial point ``t = start``."""
        self.keep(self.start)
        if self.monitor is not None:
            self.monitor.push(self.start, self.read_monitored())

    def after_step(self, k):
        """Record after communication step ``k``: the monitor, every ``every``-th row, the progress.

        Parameters
        ----------
        k : int
            Steps done (the time is ``start + k tau``).
        """
        self.k = k
        t = self.start + k * self.tau
        if self.monitor is not None:
            self.monitor.push(t, self.read_monitored())
        if k % self.every == 0:
            self.keep(t)
        if self.progress is not None and k % self.progress_every == 0:
            self.progress(k)

    def _keep_every(self, k):
        """:meth:`after_step` with no monitor and no progress: keep every ``every``-th row."""
        self.k = k
        if k % self.every == 0:
            self.keep(self.start + k * self.tau)

    def result(self, record):
        """The rows kept so far as a structured array (fields time and the record).

        Parameters
        ----------
        record : sequence of (str, str)
            The (instance, variable) pairs of the columns, in order.
        """
        out = np.zeros(self.kept, dtype=result_dtype(record))
        out["time"] = self.buf[:self.kept, 0]
        for k, name in enumerate(self.names):
            out[name] = self.buf[:self.kept, 1 + k]
        return out


def _unit(name, component, incoming, current, fused=False):
    """(pull, step) of an in-process component; ``current`` maps names to output dicts.
    ``fused``: (None, step), the step pulling its inputs first (see :func:`couple`)."""
    inputs = {dv: 0.0 for _, _, dv in incoming}
    links = tuple(incoming)
    do_step = component.do_step
    if len(links) == 1:  # one connection (the loops here): no loop over the links
        ((src, src_var, dst_var),) = links

        def pull():
            inputs[dst_var] = current[src][src_var]

        def pull_step(t, h):
            inputs[dst_var] = current[src][src_var]
            current[name] = do_step(t, h, inputs)
    else:
        def pull():
            for s, sv, dv in links:
                inputs[dv] = current[s][sv]

        def pull_step(t, h):
            for s, sv, dv in links:
                inputs[dv] = current[s][sv]
            current[name] = do_step(t, h, inputs)

    def step(t, h):
        current[name] = do_step(t, h, inputs)

    return (None, pull_step) if fused else (pull, step)


def simulate(components, connections, tau, stop, ordering="gauss-seidel", order=None,
             record=None, record_every=1, start=0.0, times=None, initial_transfer=True,
             monitor=None, monitored=None, progress=None):
    """Run the coupled components at step tau and return a structured array.

    Parameters
    ----------
    components : dict
        instance name -> component (see :mod:`hosm_core.component`).
    connections : sequence of (src_instance, src_var, dst_instance, dst_var)
    tau, stop, start : float
        Communication step, end and start time (stop - start a multiple of tau).
    ordering : str
        "gauss-seidel" (default) or "jacobi".
    order : sequence of str, optional
        Gauss-Seidel stepping order (default: the order of ``components``).
    record : sequence of (instance, var), optional
        Outputs to record (default: every output of every component).
    record_every : int
        Keep every k-th communication point (t = start is always kept).
    times : (array-like, array-like), optional
        The ``(t_k, h_k)`` passed to the components (another tool's time arithmetic); their
        length sets the number of steps. Default :func:`hosm_times`.
    initial_transfer : bool
        False: the connected inputs are 0.0 during the first step.
    monitor : hosm_core.metrics.Monitor, optional
        Fed at every step with the outputs ``monitored`` (default: the monitor's names).
    progress : callable, optional
        Called as ``progress(steps_done)`` every few thousand steps.
    monitored : sequence of str, optional
        The ``"inst.var"`` outputs fed to ``monitor`` (default: the monitor's names).

    Returns
    -------
    numpy.ndarray
        Fields ``time`` and ``"<instance>.<var>"``; the row at t holds the outputs after the
        step that ended at t (``u`` there is the control that was held over the step). The
        row k has time ``start + k tau``.
    """
    if times is None:
        n = step_count(tau, stop, start)
        times = hosm_times(tau, n, start)
    else:
        t, h = (np.asarray(x, dtype=float) for x in times)
        n = t.size
        times = zip(t.tolist(), h.tolist())
    order = list(order or components)
    if record is None:
        record = [(name, v) for name, c in components.items() for v in c.OUTPUTS]
    incoming = {name: [(s, sv, dv) for s, sv, d, dv in connections if d == name]
                for name in components}
    current = {name: c.outputs() for name, c in components.items()}
    fused = initial_transfer and check_ordering(ordering) == "gauss-seidel"
    units = [_unit(name, components[name], incoming[name], current, fused) for name in order]
    cols = [(i, v) for i, v in record]
    watch = [tuple(m.split(".", 1)) for m in (monitored or (monitor.names if monitor else ()))]
    rec = Recorder([f"{i}.{v}" for i, v in record],
                   lambda: [current[i][v] for i, v in cols], n, tau, start, record_every,
                   monitor, lambda: [current[i][v] for i, v in watch], progress)
    rec.begin()
    couple(units, times, ordering, initial_transfer, rec.after_step)
    return rec.result(record)
