"""The known input of the differentiators (issue 28): ``w``, the known part of a derivative
``f^(m)`` of the differentiated signal, held over each sampling step.

Pure functions: the zero-order-hold weights of the explicit schemes (:func:`zoh_weights`),
the rational weights of the implicit scheme (:func:`known_input_weights`) and the terms they
give (:func:`known_input_terms`); :class:`KnownInput` holds the values and caches the weights
for :class:`hosm_core.differentiators.RobustExactDifferentiator` and
:class:`hosm_core.filtering.FilteringDifferentiator`. Derivation and the tests that hold it:
docs/design/known-input.md.

References
----------
Levant, Int. J. Control 76(9/10), 2003 (the differentiator); Livne and Levant, Automatica
50(8), 2014 (the Taylor scheme); Seeber, arXiv:2404.02770, 2024 (the implicit scheme); Davila,
Fridman and Levant, IEEE TAC 50(11), 2005 (an observer that uses the known input).
"""
import math
from fractions import Fraction

from .errors import MeasurementError, ParameterError, SimulationError
from .gains import MAX_ORDER
from .implicit_differentiator import implicit_output_weights
from .powers import ipow
from .validation import as_int, finite_measurement

def _finite(name, value):
    """``value`` as a finite float (plain finite floats pass at once), else MeasurementError
    naming ``name``."""
    if value.__class__ is not float or value - value != 0.0:  # NaN for NaN and +-inf
        try:
            value = finite_measurement(name, value)
        except MeasurementError:
            raise
        except (TypeError, ValueError):
            raise MeasurementError(f"{name} = {value!r}: expected a finite measurement") \
                from None
    return value


def check_input(w, degree):
    """Return the known input ``w`` as a float: finite (MeasurementError), and 0 when the
    differentiator has no known input (``degree`` None; ParameterError).

    Parameters
    ----------
    w : float
        The known input.
    degree : int or None
        The differentiator's ``input_degree``.
    """
    w = _finite("w", w)
    if w and degree is None:
        _refuse(w)
    return w


def _refuse(w):
    raise ParameterError(f"w = {w!r}: expected 0 (this differentiator has no known input: "
                         "input_degree = None)")


def check_turn(pending, f):
    """``estimate(f)`` refuses a sample while the previous one awaits its ``hold``
    (SimulationError).

    Parameters
    ----------
    pending : (float, float) or None
        ``(f, tau)`` of the sample awaiting its hold, or None.
    f : float
        The new sample, for the message.
    """
    if pending is not None:
        raise SimulationError(f"sample f = {f!r}: expected hold() for the previous sample "
                              f"first (f = {pending[0]!r})")


def hold_input(pending, known, w):
    """The bookkeeping of ``hold(w)`` that both differentiators share: the sample awaiting its
    hold (SimulationError without one), ``w`` refused without a known input, else held.

    Parameters
    ----------
    pending : (float, float) or None
        ``(f, tau)`` of the sample that
        :meth:`hosm_core.differentiators.RobustExactDifferentiator.estimate` absorbed.
    known : KnownInput or None
        The known input.
    w : float
        Its value over the coming step.

    Returns
    -------
    (float, float)
        ``pending``.
    """
    if pending is None:
        raise SimulationError(f"hold(w = {w!r}): expected a sample first (estimate())")
    if known is None:
        if w:
            _refuse(w)
    else:
        known.hold(w)
    return pending


def zoh_weights(tau, degree, order):
    """The exact contribution of a known input over one step: ``b_i = tau^(m-i) / (m-i)!``.

    With ``m = degree``: for ``m = n + 1`` a unit ``f^(n+1)`` held over the step adds
    ``b_i`` to ``z_i``, ``i = 0..n`` (the zero-order hold of the chain ``z_i' = z_{i+1}``);
    for ``m <= n`` a unit jump of ``f^(m)`` at the step's start adds ``b_i``, ``i = 0..m``
    (``b_m = 1``: the jump itself). ``tau^p`` is :func:`hosm_core.powers.ipow`.

    Parameters
    ----------
    tau : float
        The step [s], > 0.
    degree : int
        ``m``, 1..n+1: the derivative of f that the known input is a part of.
    order : int
        ``n``.

    Returns
    -------
    tuple of float
        ``b_0, ..., b_min(m, n)``.
    """
    return tuple(ipow(tau, degree - i) / math.factorial(degree - i)
                 for i in range(min(degree, order) + 1))


def _truncated_power(t, a, p):
    """``(t - a)_+^p / p!`` as a Fraction (``p = 0``: 1 for ``t > a``, the left limit)."""
    if t <= a:
        return Fraction(0)
    return Fraction(1) if p == 0 else Fraction((t - a) ** p, math.factorial(p))


def known_input_weights(order, degree):
    """The rational weights of a known input in the implicit scheme: ``(beta, gamma)``.

    Write the signal as ``f = K + g`` with ``K`` the known part: ``K^(m)`` (``m = degree``)
    is ``v_j`` on ``(t_{k-1-j}, t_{k-j}]``, ``j = 0, 1, ...`` (held over each step), and its
    higher derivatives vanish between samples. The implicit scheme run on ``g`` alone has the
    states ``x_j - nabla^j K(t_k) / h^j`` and the outputs ``y_i - K^(i)(t_k)``; folded back
    into the states ``x``, ``K`` changes two things (derivation: docs/design/known-input.md):

    * the last equation gains ``h W`` with ``W = nabla^(n+1) K(t_k) / h^(n+1)
      = h^(m-n-1) sum_j beta_j v_j`` (:func:`~hosm_core.implicit_differentiator.implicit_step`'s ``w``);
    * the outputs gain ``R_i = K^(i)(t_k) - sum_l A_il h^(l-i) nabla^l K(t_k) / h^l
      = h^(m-i) sum_j gamma_ij v_j`` (:func:`~hosm_core.implicit_differentiator.implicit_outputs`'s ``known``).

    ``beta_j``, ``gamma_ij`` are these for a unit ``v_j`` and ``h = 1``, ``t_k = 0``, with
    ``K_j(t) = ((t + j + 1)_+^m - (t + j)_+^m) / m!`` (``A``:
    :func:`~hosm_core.implicit_differentiator.implicit_output_weights`).
    Only ``v_0..v_n`` enter (``K_j`` is a polynomial of degree ``< m <= n + 1`` on the samples
    for ``j > n``). For ``m = n + 1``, ``beta`` are the integrals of the cardinal B-spline of
    degree ``n`` over its unit intervals (Eulerian numbers over ``(n+1)!``: ``1/2, 1/2`` for
    ``n = 1``, ``1/6, 2/3, 1/6`` for ``n = 2``), and for a constant input ``sum_j beta_j = 1``,
    ``sum_j gamma_ij = A_i,n+1``, the next term of Newton's formula.

    Parameters
    ----------
    order : int
        ``n``, 1..7.
    degree : int
        ``m``, 1..n+1.

    Returns
    -------
    (tuple of Fraction, tuple of tuple of Fraction)
        ``beta_0..beta_n`` and ``gamma[i][j]``, ``i, j = 0..n``.
    """
    n = as_int("order", order, 1, MAX_ORDER)
    m = as_int("input_degree", degree, 1, n + 1)
    a = implicit_output_weights(n)
    beta, gamma = [], [[] for _ in range(n + 1)]
    for j in range(n + 1):
        lo, hi = -(j + 1), -j
        samples = [_truncated_power(-q, lo, m) - _truncated_power(-q, hi, m)
                   for q in range(n + 2)]
        nabla = [sum((-1) ** q * math.comb(p, q) * samples[q] for q in range(p + 1))
                 for p in range(n + 2)]
        beta.append(nabla[n + 1])
        for i in range(n + 1):
            value = (_truncated_power(0, lo, m - i) - _truncated_power(0, hi, m - i)
                     if i <= m else Fraction(0))
            gamma[i].append(value - sum(a[i][p] * nabla[p] for p in range(i, n + 1)))
    return tuple(beta), tuple(tuple(row) for row in gamma)


def known_input_terms(v, beta, gamma):
    """``W = sum_j beta_j v_j`` and ``R_i = sum_j gamma_ij v_j`` (pure function), with the
    weights already scaled by the step (``beta_j h^(m-n-1)``, ``gamma_ij h^(m-i)``;
    :func:`known_input_weights`), summed from ``j = 0`` up.

    Parameters
    ----------
    v : sequence of float
        ``v_0..v_n``: the known input over the last step, the one before, ...
    beta : sequence of float
        The scaled ``beta_j``.
    gamma : sequence of sequence of float
        The scaled ``gamma_ij``.

    Returns
    -------
    (float, tuple of float)
        ``W`` (for :func:`~hosm_core.implicit_differentiator.implicit_step`) and ``R_0..R_n`` (for
        :func:`~hosm_core.implicit_differentiator.implicit_outputs`).
    """
    big_w = beta[0] * v[0]
    for j in range(1, len(v)):
        big_w += beta[j] * v[j]
    out = []
    for row in gamma:
        acc = row[0] * v[0]
        for j in range(1, len(v)):
            acc += row[j] * v[j]
        out.append(acc)
    return big_w, tuple(out)


def input_degree_of(value, order):
    """None (no known input; also 0) or the degree ``m`` in 1..order+1 of the known input
    (ParameterError otherwise).

    Parameters
    ----------
    value : int or None
        The ``input_degree`` argument.
    order : int
        The differentiator's order ``n``.
    """
    if value is None or (not isinstance(value, bool) and value == 0):
        return None
    return as_int("input_degree", value, 1, order + 1)


class KnownInput:
    """The known input of a differentiator of order ``n``: its degree, the held values and the
    weights each discretization needs (shared by
    :class:`hosm_core.differentiators.RobustExactDifferentiator` and
    :class:`hosm_core.filtering.FilteringDifferentiator`).

    ``values`` are ``v_0..v_n``, the known input held over the step that the last sample
    began, the one before, and so on: the explicit schemes use ``v_0`` (for ``m <= n``, the
    jump ``v_0 - v_1`` at the step's start), the implicit one all of them
    (:func:`known_input_terms`).

    Parameters
    ----------
    order : int
        ``n``.
    degree : int
        ``m``, 1..n+1: the known input is the known part of ``f^(m)``, held over each step.
    """

    def __init__(self, order, degree):
        self.order = order
        self.degree = degree
        beta, gamma = known_input_weights(order, degree)
        self._beta = tuple(float(x) for x in beta)
        self._gamma = tuple(tuple(float(x) for x in row) for row in gamma)
        self._h = None
        self._scaled = None
        self._tau = None
        self._b = None
        self.reset()

    def reset(self):
        """No input held yet: ``v_j = 0``."""
        self.values = [0.0] * (self.order + 1)

    def hold(self, w):
        """``w`` becomes ``v_0``, the others move one step back.

        Parameters
        ----------
        w : float
            The known input held over the coming step.
        """
        self.values = [w] + self.values[:-1]

    def zoh(self, tau):
        """``(dw, b)`` for :func:`~hosm_core.differentiators.nonrecursive_step` once ``v_0``
        is held: ``dw = v_0`` for ``m = n + 1``, the jump ``v_0 - v_1`` for ``m <= n``; ``b``
        is :func:`zoh_weights` (cached by ``tau``); ``(0.0, None)`` when ``dw = 0``.

        Parameters
        ----------
        tau : float
            The step over which ``v_0`` is held [s].
        """
        v = self.values
        dw = v[0] if self.degree == self.order + 1 else v[0] - v[1]
        if not dw:
            return 0.0, None
        if tau != self._tau:
            self._tau = tau
            self._b = zoh_weights(tau, self.degree, self.order)
        return dw, self._b

    def implicit_terms(self, h):
        """``(W, R)`` of :func:`known_input_terms` for a step ``h``, or ``(0.0, None)`` while
        every held value is 0 (then the implicit step is that of no input, to the bit).

        Parameters
        ----------
        h : float
            The implicit step [s] (the weights are cached by it).
        """
        v = self.values
        if not any(v):
            return 0.0, None
        if h != self._h:
            self._h = h
            n, m = self.order, self.degree
            self._scaled = (tuple(b * h ** (m - n - 1) for b in self._beta),
                            tuple(tuple(g * h ** (m - i) for g in row)
                                  for i, row in enumerate(self._gamma)))
        return known_input_terms(v, *self._scaled)



class SplitStep:
    """One sample as two halves, ``estimate(f, tau)`` then ``hold(w)``: the :meth:`advance`
    that :class:`hosm_core.differentiators.RobustExactDifferentiator` and
    :class:`hosm_core.filtering.FilteringDifferentiator` share."""

    def advance(self, f, tau, w=0.0):
        """:meth:`update` on trusted arguments (``f`` a finite float, ``tau`` a float > 0,
        ``w`` a finite float, 0 without a known input): ``estimate`` then ``hold``.

        The per-sample path of a component that has checked its inputs once at its own
        boundary (:class:`hosm_core.component.Component`); the arithmetic of
        ``update``, which calls it after the checks.

        Parameters
        ----------
        f : float
            The sample ``f(t_k)``.
        tau : float
            The step to the next sample [s].
        w : float
            The known input held over ``[t_k, t_k + tau)``.

        Returns
        -------
        tuple of float
            The estimates at ``t_k`` (``update``).
        """
        out = self.estimate(f, tau)
        self.hold(w)
        return out
