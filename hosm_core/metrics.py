"""Figures of merit for simulated records: sup errors, log-log slopes, convergence times,
chattering (the total variation of the control per second, the share of saturated steps).

The paper reports accuracy as the sup of ``|sigma^(j)|`` over a window after convergence
(Levant 2001, e.g. t in [10, 12] for the x'''' = u case) and checks the
asymptotic law ``tau^(r-j)`` by comparing several steps. These helpers compute exactly those
figures, so that tests and the CLI report the same numbers.

Each figure has one definition, an accumulator fed with blocks of samples in time order
(:class:`WindowSup`, :class:`Exceedance`). The offline functions (:func:`sup_abs`,
:func:`convergence_time`) feed a whole record as one block; a running co-simulation feeds
:class:`Monitor`, which passes its samples on in blocks of ``chunk`` rows, so its memory
does not grow with the horizon.
"""
import numpy as np

from .errors import ParameterError


def _fail(name, value, allowed):
    raise ParameterError(f"{name} = {value!r}: expected {allowed}")


def _record(t, x):
    t = np.asarray(t, dtype=float)
    x = np.asarray(x, dtype=float)
    if t.ndim != 1 or t.size == 0:
        _fail("t", t.shape, "a non-empty 1-D array of times")
    if x.ndim not in (1, 2) or x.shape[0] != t.size:
        _fail("x", x.shape, f"shape ({t.size},) or ({t.size}, m) to match t")
    return t, x


class WindowSup:
    """Running sup of ``|x|`` over the samples with ``t0 <= t <= t1`` (both inclusive), one
    value per column; NaN in the window propagates (a diverged run is not accurate).

    ``add(t, x)`` takes a block in time order: ``t`` of shape (N,), ``x`` of shape (N, m).

    Parameters
    ----------
    columns : int
        The number of columns m.
    window : (float, float), optional
        ``(t0, t1)``; None: every sample.
    """

    def __init__(self, columns, window=None):
        self.window = window
        self.sup = np.full(columns, -np.inf)
        self.count = 0

    def add(self, t, x):
        """Fold a block of samples into the running sup.

        Parameters
        ----------
        t : numpy.ndarray
            Times, shape (k,).
        x : numpy.ndarray
            Values, shape (k, columns); only the rows with t inside the window count.
        """
        if self.window is not None:
            mask = (t >= self.window[0]) & (t <= self.window[1])
            x = x[mask]
        if x.shape[0]:
            self.sup = np.maximum(self.sup, np.max(np.abs(x), axis=0))
            self.count += x.shape[0]


class Exceedance:
    """The times at which ``a = max_j |x_j|`` crosses any threshold, kept online.

    Holds the strict suffix maxima of ``a`` (the samples above everything after them) with
    the time of the sample that follows each, and the strict prefix minima with their times;
    NaN counts as +inf (never below a threshold). Both staircases are short for a signal
    that converges (a decreasing transient, then a bounded band), and neither grows with a
    horizon spent in the band.

    Parameters
    ----------
    first_below : bool
        Also keep the prefix minima (for :meth:`first_time`).
    """

    def __init__(self, first_below=True):
        self.first_below = first_below  # keep the prefix minima (for first_time)
        self.top = np.empty(0)        # strict suffix maxima, decreasing
        self.top_next = np.empty(0)   # the time of the sample after each (NaN: pending)
        self.low = np.empty(0)        # strict prefix minima, decreasing
        self.low_t = np.empty(0)
        self.t_first = None
        self.a_last = None

    def add(self, t, a):
        """A block: times ``t`` (N,) and ``a`` (N,) = max over columns of ``|x|``.

        Parameters
        ----------
        t : numpy.ndarray
            Times, shape (N,), after the samples so far.
        a : numpy.ndarray
            ``max_j |x_j|`` at those times, shape (N,).
        """
        if not t.size:
            return
        a = np.where(np.isnan(a), np.inf, a)
        if self.t_first is None:
            self.t_first = float(t[0])
        if self.top_next.size and np.isnan(self.top_next[-1]):
            self.top_next[-1] = t[0]
        suffix = np.maximum.accumulate(a[::-1])[::-1]
        later = np.append(suffix[1:], -np.inf)
        keep = np.flatnonzero(a > later)
        t_next = np.append(t[1:], np.nan)[keep]
        alive = np.count_nonzero(self.top > suffix[0])
        self.top = np.concatenate([self.top[:alive], a[keep]])
        self.top_next = np.concatenate([self.top_next[:alive], t_next])
        self.a_last = float(a[-1])
        if not self.first_below:
            return
        before = self.low[-1] if self.low.size else np.inf
        earlier = np.minimum(before, np.concatenate([[np.inf], np.minimum.accumulate(a)[:-1]]))
        new = np.flatnonzero(a < earlier)
        self.low = np.concatenate([self.low, a[new]])
        self.low_t = np.concatenate([self.low_t, t[new]])

    def hold_time(self, threshold):
        """First sample time from which ``a < threshold`` up to the last sample (None if the
        last sample is not below).

        Parameters
        ----------
        threshold : float
            The threshold.
        """
        if self.a_last is None or not self.a_last < threshold:
            return None
        above = np.count_nonzero(self.top >= threshold)
        return self.t_first if above == 0 else float(self.top_next[above - 1])

    def first_time(self, threshold):
        """First sample time at which ``a < threshold`` (None: never).

        Parameters
        ----------
        threshold : float
            The threshold.
        """
        if not self.first_below:
            raise ParameterError("hold_until_end = False: expected a monitor created with "
                                 "first_below=True")
        k = np.count_nonzero(self.low >= threshold)
        return None if k == self.low.size else float(self.low_t[k])


def _check_window(window):
    if window is None:
        return None
    try:
        t0, t1 = (float(w) for w in window)
    except (TypeError, ValueError):
        _fail("window", window, "a pair (t0, t1) of times")
    return t0, t1


def _check_threshold(threshold):
    threshold = float(threshold)
    if not (np.isfinite(threshold) and threshold > 0.0):
        _fail("threshold", threshold, "a finite number > 0")
    return threshold


class Monitor:
    """The figures of a run computed as it goes: sup ``|x|`` over a window per column and
    the convergence times, in memory that does not grow with the horizon.

    Parameters
    ----------
    names : sequence of str
        The columns (for example ``"plant.sigma"``), in the order of :meth:`push`'s values.
    window : (float, float), optional
        The window of the sups (both ends inclusive); default every sample.
    chunk : int
        Samples are buffered and handed to the accumulators in blocks of this many rows.
    first_below : bool
        Also keep what :meth:`convergence_time` needs for ``hold_until_end=False`` (the
        prefix minima, which grow slowly as ever smaller values come).
    controls : sequence of str
        More columns, pushed after ``names``' values, whose samples inside the window are
        kept whole for :meth:`window_samples` (memory: the window's steps, not the horizon's).
        They have no sup and no convergence time.
    """

    def __init__(self, names, window=None, chunk=1024, first_below=False, controls=()):
        self.metrics = list(names)
        self.controls = [c for c in controls if c not in self.metrics]
        self.names = self.metrics + self.controls
        self.window = _check_window(window)
        self.chunk = int(chunk)
        self._rows = []
        self._sup = WindowSup(len(self.metrics), self.window)
        self._exceed = {name: Exceedance(first_below) for name in self.metrics}
        self._kept_t, self._kept = [], []
        self.count = 0
        self.t_last = None

    def push(self, t, values):
        """One sample: the time and one value per column.

        Parameters
        ----------
        t : float
            The sample's time [s].
        values : sequence of float
            One value per column.
        """
        self._rows.append((t, *values))
        if len(self._rows) >= self.chunk:
            self.flush()

    def add(self, t, x):
        """A block: ``t`` (N,) and ``x`` (N, m), in time order after the samples so far.

        Parameters
        ----------
        t : numpy.ndarray
            Times, shape (N,).
        x : numpy.ndarray
            Values, shape (N, m), one column per name.
        """
        self.flush()
        self._add(np.asarray(t, dtype=float), np.asarray(x, dtype=float))

    def flush(self):
        """Fold the rows pushed since the last flush into the running figures."""
        if self._rows:
            block = np.array(self._rows, dtype=float)
            self._rows = []
            self._add(block[:, 0], block[:, 1:])

    def _add(self, t, x):
        m = len(self.metrics)
        if self.controls:
            inside = (np.ones(t.shape, bool) if self.window is None else
                      (t >= self.window[0]) & (t <= self.window[1]))
            self._kept_t.append(t[inside])
            self._kept.append(x[inside, m:])
            x = x[:, :m]
        self._sup.add(t, x)
        a = np.abs(x)
        for k, name in enumerate(self.metrics):
            self._exceed[name].add(t, a[:, k])
        self.count += t.size
        if t.size:
            self.t_last = float(t[-1])

    def sups(self):
        """sup ``|x|`` over the window, one float per column."""
        self.flush()
        if self._sup.count == 0:
            span = "no sample" if self.t_last is None else f"t up to {self.t_last}"
            _fail("window", self.window, f"at least one sample; {span}")
        return [float(v) for v in self._sup.sup]

    def sup(self, name):
        """sup |x| over the window of the column ``name``.

        Parameters
        ----------
        name : str
            A column name.

        Returns
        -------
        float
        """
        return self.sups()[self.metrics.index(name)]

    def window_samples(self, name):
        """The times and values of the control column ``name`` inside the window.

        Parameters
        ----------
        name : str
            One of ``controls``.

        Returns
        -------
        (numpy.ndarray, numpy.ndarray)
        """
        self.flush()
        if name not in self.controls:
            _fail("control", name, f"one of the monitor's controls {self.controls}")
        k = self.controls.index(name)
        t = np.concatenate(self._kept_t) if self._kept_t else np.empty(0)
        u = (np.concatenate([b[:, k] for b in self._kept]) if self._kept else np.empty(0))
        return t, u

    def convergence_time(self, name, threshold, hold_until_end=True):
        """As :func:`convergence_time` for the column ``name``.

        Parameters
        ----------
        name : str
            A column name.
        threshold : float
            The band ``|x| < threshold``.
        hold_until_end : bool
            True: from then on up to the last sample; False: the first time below.
        """
        self.flush()
        threshold = _check_threshold(threshold)
        e = self._exceed[name]
        return e.hold_time(threshold) if hold_until_end else e.first_time(threshold)


def sup_abs(t, x, window=None):
    """Sup of ``|x|`` over the samples with ``t0 <= t <= t1``.

    Parameters
    ----------
    t : array_like, shape (N,)
        Sample times (s).
    x : array_like, shape (N,) or (N, m)
        The signal (for example an estimation error); one column per component.
    window : (float, float), optional
        ``(t0, t1)``, both ends inclusive; default the whole record.

    Returns
    -------
    float or numpy.ndarray
        The sup (a float for 1-D ``x``, one value per column for 2-D ``x``). NaN in the window
        propagates, so a diverged run is not reported as accurate.

    Raises
    ------
    ParameterError
        If the shapes disagree or the window holds no sample.
    """
    t, x = _record(t, x)
    window = _check_window(window)
    acc = WindowSup(x.shape[1] if x.ndim == 2 else 1, window)
    acc.add(t, x.reshape(t.size, -1))
    if acc.count == 0:
        _fail("window", window, f"at least one sample; t spans [{t[0]}, {t[-1]}]")
    return float(acc.sup[0]) if x.ndim == 1 else acc.sup


def loglog_slope(xs, ys):
    """Least-squares slope of ``log y`` against ``log x``.

    Used to check an accuracy law such as ``|z_i - f^(i)| ~ tau^(n+1-i)`` (Levant 2003) or
    ``~ eps^((n+1-i)/(n+1))``.

    Parameters
    ----------
    xs, ys : array_like
        At least two pairs; every value finite and ``> 0``; at least two distinct ``xs``.

    Returns
    -------
    float
    """
    xs = np.asarray(xs, dtype=float)
    ys = np.asarray(ys, dtype=float)
    if xs.ndim != 1 or xs.size < 2:
        _fail("xs", xs.tolist(), "a 1-D sequence of at least 2 values")
    if ys.shape != xs.shape:
        _fail("ys", ys.tolist(), f"{xs.size} values to match xs")
    for name, v in (("xs", xs), ("ys", ys)):
        if not (np.all(np.isfinite(v)) and np.all(v > 0.0)):
            _fail(name, v.tolist(), "finite values > 0")
    if np.unique(xs).size < 2:
        _fail("xs", xs.tolist(), "at least 2 distinct values")
    return float(np.polyfit(np.log(xs), np.log(ys), 1)[0])


def convergence_time(t, x, threshold, hold_until_end=True):
    """First time after which ``|x| < threshold``.

    Parameters
    ----------
    t : array_like, shape (N,)
        Sample times (s), increasing.
    x : array_like, shape (N,) or (N, m)
        The signal; for 2-D ``x`` every column must be below the threshold.
    threshold : float
        ``> 0``.
    hold_until_end : bool
        True (default): the first sample time from which ``|x|`` stays below the threshold up
        to the end of the record. False: the first sample time at which it is below.

    Returns
    -------
    float or None
        The time, or None if ``|x|`` is not below the threshold at the last sample (or, for
        ``hold_until_end=False``, never).
    """
    t, x = _record(t, x)
    threshold = _check_threshold(threshold)
    a = np.abs(x)
    e = Exceedance()
    e.add(t, a if a.ndim == 1 else np.max(a, axis=1))
    return e.hold_time(threshold) if hold_until_end else e.first_time(threshold)


#: A sample of the control counts as saturated when |u| >= |alpha| (1 - SATURATION_RTOL).
SATURATION_RTOL = 1e-9


def _control_window(t, u, window, least):
    """(t, u) restricted to the window, with at least ``least`` samples."""
    t, u = _record(t, u)
    if u.ndim != 1:
        _fail("u", u.shape, f"shape ({t.size},): one control signal")
    window = _check_window(window)
    if window is not None:
        mask = (t >= window[0]) & (t <= window[1])
        t, u = t[mask], u[mask]
    if t.size < least:
        _fail("window", window, f"at least {least} samples; it holds {t.size}")
    return t, u


def total_variation_rate(t, u, window=None):
    """The total variation of the control per second over the window: the sum of
    ``|u_{k+1} - u_k|`` over consecutive samples inside it, divided by its span
    ``t_last - t_first`` (the samples' times).

    A control that switches between +alpha and -alpha at every step of tau gives 2 alpha /
    tau; one that follows a smooth equivalent control gives the mean of |du/dt|.

    Parameters
    ----------
    t : array_like, shape (N,)
        Sample times [s], increasing.
    u : array_like, shape (N,)
        The control (or the law's output u^(k)) at those times.
    window : (float, float), optional
        ``(t0, t1)``, both ends inclusive; default the whole record.

    Returns
    -------
    float
        [units of u per second]; NaN in the window propagates.

    Raises
    ------
    ParameterError
        Shapes that disagree, or fewer than 2 samples (or a zero span) in the window.
    """
    t, u = _control_window(t, u, window, 2)
    span = float(t[-1] - t[0])
    if not span > 0.0:
        _fail("window", window, "samples spanning a positive time")
    return float(np.sum(np.abs(np.diff(u))) / span)


def saturation_share(t, u, alpha, window=None, rtol=SATURATION_RTOL):
    """The share of the window's samples at which the control is saturated,
    ``|u| >= |alpha| (1 - rtol)``.

    Parameters
    ----------
    t : array_like, shape (N,)
        Sample times [s].
    u : array_like, shape (N,)
        The control (or the law's output u^(k)).
    alpha : float
        The law's magnitude (nonzero; its sign is ignored).
    window : (float, float), optional
        ``(t0, t1)``, both ends inclusive; default the whole record.
    rtol : float
        The relative tolerance, in [0, 1).

    Returns
    -------
    float
        In [0, 1]; a NaN sample counts as not saturated.
    """
    t, u = _control_window(t, u, window, 1)
    alpha = float(alpha)
    if not (np.isfinite(alpha) and alpha != 0.0):
        _fail("alpha", alpha, "a finite nonzero magnitude")
    if not 0.0 <= rtol < 1.0:
        _fail("rtol", rtol, "a tolerance in [0, 1)")
    return float(np.mean(np.abs(u) >= abs(alpha) * (1.0 - rtol)))


def chattering(t, u, alpha, window=None):
    """Both chattering figures of the control over the window:
    ``{"tv_per_s": total_variation_rate, "saturated_share": saturation_share}``.

    Parameters
    ----------
    t, u, alpha, window
        As in :func:`saturation_share`.
    """
    return {"tv_per_s": total_variation_rate(t, u, window),
            "saturated_share": saturation_share(t, u, alpha, window)}
