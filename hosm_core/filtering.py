"""Robust exact filtering differentiators (Levant & Livne 2020): differentiation order n_d,
filtering order n_f.

The filtering differentiator of orders ``(n_d, n_f)`` estimates ``f, f', ..., f^(n_d)`` by
``z_0, ..., z_(n_d)`` like the standard differentiator of order ``n_d``, and carries ``n_f``
more states ``w_1, ..., w_(n_f)``, which integrate the output error ``z_0 - f``. Every
nonlinearity is driven by ``w_1`` instead of ``z_0 - f``, so noise enters only through its
``n_f``-fold integral: noise of large, even unbounded, amplitude is rejected when its local
average (the integrals over short intervals) is small, and without noise the estimates are
exact. With ``n = n_d + n_f`` and ``floor(x)^g = |x|^g sign(x)`` ([LL20]; (F1)-(F3) is the
numbering of ``docs/literature.md``: the paper's own equation numbers could not be read here,
the equations were read in public code implementing it, see that file)::

    w_j'   = -lt_(n+1-j) L^(j/(n+1)) floor(w_1)^((n+1-j)/(n+1)) + w_(j+1),  j = 1..n_f-1
    w_nf'  = -lt_(n_d+1) L^(n_f/(n+1)) floor(w_1)^((n_d+1)/(n+1)) + z_0 - f        (F1)
    z_i'   = -lt_(n_d-i) L^((n_f+i+1)/(n+1)) floor(w_1)^((n_d-i)/(n+1)) + z_(i+1),
             i = 0..n_d-1                                                             (F2)
    z_nd'  = -lt_0 L sign(w_1)                                                        (F3)

with the gains ``lt_0..lt_n`` of the standard non-recursive differentiator of order ``n``
(:data:`GAINS`). Written over one state vector ``x = (w_1, ..., w_nf, z_0, ..., z_nd)`` this
is the standard differentiator of order ``n`` with the error ``x_0 = w_1`` and the input
``-f`` added where ``w_nf`` meets ``z_0``: ``x_m' = -k_m floor(x_0)^((n-m)/(n+1)) + x_(m+1)``
(``- f`` for ``m = n_f - 1``), ``x_n' = -k_n sign(x_0)``, ``k_m = lt_(n-m) L^((m+1)/(n+1))``,
``k_n = lt_0 L``. ``L`` bounds ``|f^(n_d+1)|`` as for the standard differentiator of order
``n_d``; ``n_f`` changes the gains, not ``L``.

Discretizations (the step functions below):

* explicit Euler and the Livne-Levant Taylor terms on the ``z`` states only
  (:func:`filtering_step`; the discrete filtering differentiator of [LL20]);
* implicit Euler with bias-free outputs (:func:`filtering_implicit_step`): the derivation of
  :func:`hosm_core.implicit_differentiator.implicit_step` carries over unchanged (one scalar equation
  ``s G(rho) = P / (L h^(n+1))`` with the same ``G`` of order ``n``; ``P`` carries
  ``- h^(n_f) f``), and on the sliding set ``w = 0``, ``z_j = nabla^j f / h^j``, so the outputs
  are :func:`hosm_core.implicit_differentiator.implicit_outputs` of the ``z`` states (order ``n_d``).
  Derived in ``docs/literature.md`` (ours).

Every power goes through :func:`_pow` (one line to switch to another primitive).

References
----------
.. [LL20] A. Levant, M. Livne, "Robust exact filtering differentiators", European Journal of
   Control, 2020 (online September 2019), doi:10.1016/j.ejcon.2019.08.006.
.. [L03] A. Levant, "Higher-order sliding modes, differentiation and output-feedback
   control", Int. J. Control 76(9/10):924-941, 2003 (the gains of order n).
.. [LL14] M. Livne, A. Levant, "Proper discretization of homogeneous differentiators",
   Automatica 50(8):2007-2014, 2014 (the Taylor terms).
.. [S24] R. Seeber, "Proper implicit discretization of arbitrary-order robust exact
   differentiators", arXiv:2404.02770, 2024 (the idea of the implicit outputs).
"""
import math

import numpy as np

from . import differentiators as diff
from . import known_input as ki
from .differentiators import EULER, IMPLICIT, TAYLOR
from .errors import ParameterError, SimulationError
from .powers import ipow, rpow
from .validation import as_int, as_positive, check_sample, positive_vector, state_vector

MAX_ORDER = diff.MAX_ORDER
"""The largest differentiation order ``n_d`` (7, as the standard differentiator)."""
MAX_FILTERING_ORDER = 3
"""The largest filtering order ``n_f``."""

GAINS = {
    **diff.DEFAULT_GAINS,
    8: (1.1, 19.66, 171.73, 795.63, 1703.9, 1464.2, 608.99, 120.79, 14.0),
    9: (1.1, 26.93, 322.31, 2045.8, 6002.3, 7066.2, 4026.3, 1094.1, 173.72, 17.0),
    10: (1.1, 36.34, 586.78, 5025.4, 19895.0, 31601.0, 24296.0, 8908.0, 1908.5, 251.99, 20.0),
}
"""Non-recursive gains ``(lt_0, ..., lt_n)`` of order ``n = n_d + n_f`` (1..10).

1..7 are :data:`hosm_core.differentiators.DEFAULT_GAINS`; 8..10 convert Levant's recursive
gains ``lambda = 1.1, 1.5, 2, 3, 5, 7, 10, 12, 14, 17, 20`` by ``lt_n = lambda_n``,
``lt_k = lambda_k lt_(k+1)^(k/(k+1))`` (docs/literature.md says where each was read and how
it was checked).
"""

_INF = math.inf


def _pow(x, y):
    """``x ** y`` (libm ``pow``): the powers computed once per gain or step size (the
    per-step ones are :func:`hosm_core.powers.rpow` and :func:`~hosm_core.powers.ipow`, as in
    :mod:`hosm_core.differentiators`)."""
    return x ** y


def _fail(name, value, allowed):
    raise ParameterError(f"{name} = {value!r}: expected {allowed}")


def filtering_gains(lt, lipschitz, n):
    """``k_m = lt_(n-m) L^((m+1)/(n+1))``, ``m = 0..n-1``, and ``k_n = lt_0 L`` (F1)-(F3).

    Parameters
    ----------
    lt : sequence of float
        ``lt_0..lt_n`` (:data:`GAINS`).
    lipschitz : float
        ``L > 0``.
    n : int
        ``n_d + n_f``.

    Returns
    -------
    tuple of float
        ``k_0..k_n``, indexed like ``x = (w_1..w_nf, z_0..z_nd)``.
    """
    return tuple(lt[n - m] * _pow(lipschitz, (m + 1) / (n + 1)) for m in range(n)) + \
        (lt[0] * lipschitz,)


def filtering_step(x, f, tau, k, nf, c=None, w=0.0, b=None):
    """One explicit step of the filtering differentiator (pure function).

    With ``x = (w_1..w_nf, z_0..z_nd)``, ``n = len(x) - 1``, ``s = sign(w_1)`` and
    ``r = |w_1|^(1/(n+1))`` (equations (F1)-(F3))::

        x_m(k+1) = x_m(k) + tau (x_(m+1)(k) [- f(t_k) if m = nf - 1] - k_m r^(n-m) s)
        x_n(k+1) = x_n(k) - tau k_n s

    and, with Taylor coefficients ``c`` (Livne & Levant 2014 [LL14]), the ``z`` states
    (``m >= nf``) add ``sum_{j=2}^{n-m} c_j x_(m+j)(k)``; the ``w`` states stay Euler (they
    vanish on the ideal motion, so they carry no polynomial to integrate). A known input ``w``
    with its weights ``b`` (:func:`hosm_core.known_input.zoh_weights` of order ``n_d``)
    adds ``w b_i`` to ``z_i`` last, as in :func:`hosm_core.differentiators.nonrecursive_step`:
    the ``w`` states integrate ``z_0 - f``, in which the known part cancels.

    Parameters
    ----------
    x : sequence of float
        ``w_1(k), ..., w_nf(k), z_0(k), ..., z_nd(k)``.
    f : float
        The sample ``f(t_k)``.
    tau : float
        ``t_{k+1} - t_k > 0``.
    k : sequence of float
        :func:`filtering_gains`.
    nf : int
        ``n_f >= 1``.
    c : sequence of float or None
        ``c[j] = tau^j / j!``, ``j = 0..n_d``, or None for explicit Euler.
    w : float
        The known input over the step (0: none, the arithmetic of no input).
    b : sequence of float or None
        Its weights on ``z_0..``; None: ``zoh_weights(tau, n_d + 1, n_d)``.

    Returns
    -------
    list of float
        ``x(k+1)``.
    """
    n = len(x) - 1
    e = x[0]
    if e > 0.0:
        s = 1.0
    elif e < 0.0:
        s = -1.0
    else:
        s = 0.0
    r = rpow(abs(e), 1, n + 1)
    new = [0.0] * (n + 1)
    new[n] = x[n] - tau * k[n] * s
    a = r * s  # |w_1|^((n-m)/(n+1)) sign(w_1), starting at m = n-1
    for m in range(n - 1, -1, -1):
        nxt = x[m + 1] - f if m == nf - 1 else x[m + 1]
        xm = x[m] + tau * (nxt - k[m] * a)
        if c is not None and m >= nf:
            for j in range(2, n - m + 1):
                xm += c[j] * x[m + j]
        new[m] = xm
        a *= r
    if w:
        if b is None:
            b = ki.zoh_weights(tau, n - nf + 1, n - nf)
        for i in range(len(b)):
            new[nf + i] += w * b[i]
    return new


def filtering_implicit_step(x, f, h, lt, lipschitz, nf, w=0.0):
    """One implicit-Euler step of the filtering differentiator (pure function).

    The step from ``t_{k-1}`` to ``t_k = t_{k-1} + h`` evaluates (F1)-(F3) at the new state,
    the new sample and the set-valued sign of ``e = w_1(k)``. Given ``e`` the system is
    triangular (from ``z_nd`` down to ``w_1``); substituting it into the ``w_1`` equation
    leaves, with ``P = sum_j h^j x_j(k-1) - h^nf f(t_k)``, ``e = s L h^(n+1) rho^(n+1)`` and
    ``q = |P| / (L h^(n+1))``, the scalar equation ``s G(rho) = P / (L h^(n+1))`` of
    :func:`hosm_core.implicit_differentiator.implicit_step` with its ``G`` of order ``n = n_d + n_f``:

    * ``q <= lt_0``: ``e = 0`` and ``s = P / (lt_0 L h^(n+1))`` (dead zone);
    * otherwise ``s = sign(P)`` and ``rho`` is the root of ``G(rho) = q``
      (:func:`hosm_core.implicit_differentiator.implicit_root`).

    Then ``x_n(k) = x_n(k-1) + h w - s lt_0 L h`` and, for ``m = n - i = 1..n``,
    ``x_i(k) = x_i(k-1) + h (x_(i+1)(k) [- f(t_k) if i = nf - 1]) - s lt_m L h^(m+1) rho^m``
    (derivation: docs/literature.md). A known input ``w`` (as in
    :func:`hosm_core.implicit_differentiator.implicit_step`, of order ``n_d``) enters as
    ``x_n(k-1) + h w`` in ``P`` and in ``x_n(k)``: the ``w`` states see ``z_0 - f``, in which
    the known part cancels, so ``G`` and the uniqueness of the root are unchanged.

    Parameters
    ----------
    x : sequence of float
        ``w_1(k-1), ..., w_nf(k-1), z_0(k-1), ..., z_nd(k-1)``.
    f : float
        The sample ``f(t_k)``.
    h : float
        ``t_k - t_{k-1} > 0``.
    lt : sequence of float
        ``lt_0..lt_n`` (:data:`GAINS`, unscaled).
    lipschitz : float
        ``L > 0``.
    nf : int
        ``n_f >= 1``.
    w : float
        The known input over the step (0: none, the arithmetic of no input).

    Returns
    -------
    list of float
        ``x(k)``.
    """
    n = len(x) - 1
    xn = x[n] + h * w if w else x[n]
    p = xn
    for j in range(n - 1, -1, -1):  # Horner: sum_j h^j x_j(k-1), minus h^nf f(t_k)
        p = p * h + x[j]
        if j == nf:
            p -= f
    scale = lipschitz * ipow(h, n + 1)
    q = abs(p) / scale
    if q <= lt[0]:
        s = p / (lt[0] * scale)
        rho = 0.0
    else:
        s = 1.0 if p > 0.0 else -1.0
        rho = diff.implicit_root(q, lt)
    new = [0.0] * (n + 1)
    a = s * lipschitz * h  # s L h^(m+1) rho^m, m = 0 first
    new[n] = xn - lt[0] * a
    hr = h * rho
    for m in range(1, n + 1):
        a *= hr
        i = n - m
        nxt = new[i + 1] - f if i == nf - 1 else new[i + 1]
        new[i] = x[i] + h * nxt - lt[m] * a
    return new


class FilteringDifferentiator(ki.SplitStep):
    """Filtering differentiator of differentiation order n_d (1..7) and filtering order n_f
    (1..3), Levant & Livne [LL20], equations (F1)-(F3) of the module docstring.

    ``z_i`` estimates ``f^(i)``, ``i = 0..n_d``; ``w_1..w_nf`` are internal. Without noise the
    estimates are exact in continuous time after a finite transient, with sampling step
    ``tau`` and the Taylor terms their error is of order ``L tau^(n_d+1-i)`` (measured in
    ``tests/test_filtering.py``); noise is rejected through its ``n_f``-fold integral.

    Parameters
    ----------
    order : int
        ``n_d``, 1..7.
    lipschitz : float
        ``L > 0``, a bound on ``|f^(n_d+1)|``.
    filtering_order : int
        ``n_f``, 1..3 (``n_f = 0`` is
        :class:`hosm_core.differentiators.RobustExactDifferentiator`).
    discretization : {TAYLOR, EULER, IMPLICIT, "taylor", "euler", "implicit"}
        As :class:`hosm_core.differentiators.RobustExactDifferentiator`: Taylor (default) and
        Euler explicit (:func:`filtering_step`), implicit (:func:`filtering_implicit_step`,
        outputs :func:`hosm_core.implicit_differentiator.implicit_outputs` of the ``z`` states; its
        estimates at ``t_k`` use ``f(t_k)``).
    gains : sequence of float, optional
        ``lt_0..lt_n``, ``n = n_d + n_f`` (n + 1 positive numbers); default ``GAINS[n]``.
    input_degree : int or None
        ``m`` in 1..n_d+1: a known input ``w``, the known part of ``f^(m)`` held over each
        step, enters the ``z`` states as in
        :class:`hosm_core.differentiators.RobustExactDifferentiator` (order ``n_d``); None or
        0 (default): none.

    References
    ----------
    .. [LL20] A. Levant, M. Livne, European Journal of Control, 2020,
       doi:10.1016/j.ejcon.2019.08.006.
    """

    def __init__(self, order, lipschitz, filtering_order=1, discretization=TAYLOR, gains=None,
                 input_degree=None):
        nd = as_int("order", order, 1, MAX_ORDER)
        nf = as_int("filtering_order", filtering_order, 1, MAX_FILTERING_ORDER)
        lip = as_positive("lipschitz", lipschitz)
        code = diff.discretization_code(discretization)
        n = nd + nf
        lt = GAINS[n] if gains is None else positive_vector("gains", gains, n + 1)
        self.order = nd
        self.filtering_order = nf
        self.lipschitz = lip
        self.discretization = code
        self.gains = tuple(float(g) for g in lt)
        self.input_degree = ki.input_degree_of(input_degree, nd)
        self._known = (None if self.input_degree is None else
                       ki.KnownInput(nd, self.input_degree))
        self._k = filtering_gains(self.gains, lip, n)
        self._tau = None
        self._c = None
        self._w = None
        self.reset()

    def reset(self):
        """Forget the state: the next update sets ``z_0 = f`` and every other state to 0."""
        self._x = [0.0] * (self.order + self.filtering_order + 1)
        self._h = 0.0  # IMPLICIT: the step to the next sample, given with the last one
        self._initialised = False
        self._pending = None  # (f, tau) between estimate() and hold()
        if self._known is not None:
            self._known.reset()

    def retune(self, lipschitz, name="lipschitz"):
        """A new ``L`` between two samples: the gains :func:`filtering_gains` for it, the
        state kept; checked before anything changes, as
        :meth:`hosm_core.differentiators.RobustExactDifferentiator.retune`.

        Parameters
        ----------
        lipschitz : float
            The new ``L`` (finite, > 0).
        name : str
            The parameter the message names.
        """
        lip = as_positive(name, lipschitz)
        n = self.order + self.filtering_order
        h = self._h if self.discretization == IMPLICIT else 0.0
        if h > 0.0:
            try:
                scale = lip * _pow(h, n + 1)
            except OverflowError:
                scale = _INF
            if not 1e-300 < scale < 1e300:
                _fail(name, lip, f"1e-300 < L tau^(n+1) < 1e300 for the implicit scheme at the "
                                 f"current step (tau = {h!r}, n = n_d + n_f = {n})")
        self._k = filtering_gains(self.gains, lip, n)
        self.lipschitz = lip

    def _first(self, f):
        self._x = [0.0] * self.filtering_order + [f] + [0.0] * self.order
        self._initialised = True
        return self._x

    def _check_implicit_step(self, tau):
        """The implicit step divides by ``L tau^(n+1)``: it must be a normal positive float."""
        n = self.order + self.filtering_order
        try:
            scale = self.lipschitz * _pow(tau, n + 1)
        except OverflowError:
            scale = _INF
        if not 1e-300 < scale < 1e300:
            _fail("tau", tau, f"a step with 1e-300 < L tau^(n+1) < 1e300 for the implicit "
                              f"scheme (L = {self.lipschitz!r}, n = n_d + n_f = {n})")

    def _weights(self, h):
        if h != self._tau:
            self._tau = h
            a = diff.implicit_output_weights(self.order)
            self._w = [[float(a[i][j]) * _pow(h, j - i) if j >= i else 0.0
                        for j in range(self.order + 1)] for i in range(self.order + 1)]
        return self._w

    def _taylor(self, tau):
        if tau != self._tau:
            self._tau = tau
            if self.discretization == TAYLOR and self.order >= 2:
                self._c = [_pow(tau, j) / math.factorial(j) for j in range(self.order + 1)]
            else:
                self._c = None
        return self._c

    def update(self, f, tau, w=0.0):
        """Absorb the sample ``f(t_k)``, hold the known input ``w`` over the step and advance
        to ``t_{k+1} = t_k + tau``.

        Returns the estimates of ``f, ..., f^(n_d)`` at ``t_k``: ``z(k)`` before the step
        (Euler, Taylor), or the implicit outputs after the step from ``t_{k-1}`` to ``t_k``
        (which uses the previous call's ``tau``). Raises as
        :meth:`hosm_core.differentiators.RobustExactDifferentiator.update`, before anything
        is changed.

        Parameters
        ----------
        f : float
            The sample ``f(t_k)``.
        tau : float
            ``t_{k+1} - t_k`` [s], > 0.
        w : float
            The known part of ``f^(m)`` over ``[t_k, t_k + tau)`` (0 without a known input).
        """
        f, tau = check_sample(f, tau)
        w = ki.check_input(w, self.input_degree)
        return self.advance(f, tau, w)

    def estimate(self, f, tau):
        """Absorb ``f(t_k)`` and return the estimates at ``t_k``; :meth:`hold` must follow
        (as :meth:`hosm_core.differentiators.RobustExactDifferentiator.estimate`).

        Parameters
        ----------
        f : float
            The sample ``f(t_k)``, finite.
        tau : float
            ``t_{k+1} - t_k`` [s], > 0.
        """
        ki.check_turn(self._pending, f)
        nf = self.filtering_order
        if self.discretization == IMPLICIT:
            if tau != self._h:
                self._check_implicit_step(tau)
            known = None
            if self._initialised:
                h = self._h
                big_w = 0.0
                if self._known is not None:
                    big_w, known = self._known.implicit_terms(h)
                x = filtering_implicit_step(self._x, f, h, self.gains, self.lipschitz, nf,
                                            big_w)
            else:
                h = tau
                x = self._first(f)
            self._x = x
            self._h = tau
            self._pending = (f, tau)
            return diff.implicit_outputs(x[nf:], self._weights(h), known)
        x = self._x if self._initialised else self._first(f)
        self._pending = (f, tau)
        return tuple(x[nf:])

    def hold(self, w=0.0):
        """Hold the known input ``w`` over the step begun by :meth:`estimate` and advance to
        the next sample (as :meth:`hosm_core.differentiators.RobustExactDifferentiator.hold`).

        Parameters
        ----------
        w : float
            The known part of ``f^(m)`` over ``[t_k, t_k + tau)`` (0 without a known input).
        """
        known = self._known
        f, tau = ki.hold_input(self._pending, known, w)
        self._pending = None
        if self.discretization == IMPLICIT:
            return
        dw, b = known.zoh(tau) if known is not None else (0.0, None)
        self._x = filtering_step(self._x, f, tau, self._k, self.filtering_order,
                                 self._c if tau == self._tau else self._taylor(tau), dw, b)

    @property
    def z(self):
        """``z_0..z_nd`` (a copy)."""
        return self._x[self.filtering_order:]

    @property
    def state(self):
        """A copy of the state: ``[z_0..z_nd, w_1..w_nf, (tau,) initialised]``.

        ``tau`` (the step given with the last sample) only for the implicit scheme, and the
        held known inputs ``v_0..v_(n_d)`` with a known input, before the flag, as
        :attr:`hosm_core.differentiators.RobustExactDifferentiator.state`.
        """
        if self._pending is not None:
            raise SimulationError("state between estimate() and hold(): expected the sample "
                                  "held first")
        nf = self.filtering_order
        extra = [self._h] if self.discretization == IMPLICIT else []
        held = [] if self._known is None else list(self._known.values)
        return np.array(self._x[nf:] + self._x[:nf] + extra + held +
                        [1.0 if self._initialised else 0.0], dtype=float)

    def set_state(self, state):
        """Restore a state returned by :attr:`state` (exactly, bit for bit).

        Parameters
        ----------
        state : dict
            What :attr:`state` returned (of a differentiator of the same orders and
            discretization).
        """
        nd, nf = self.order, self.filtering_order
        size = nd + nf + 1
        held = 0 if self._known is None else nd + 1
        what = ", the held inputs v_0..v_nd" if held else ""
        if self.discretization == IMPLICIT:
            values = state_vector(state, size + 2 + held,
                                        f"z_0..z_nd, w_1..w_nf, the step tau{what} and the flag")
            if values[-1] == 1.0 and not values[size] > 0.0:
                _fail(f"state[{size}]", values[size], "the step tau > 0 of an initialised state")
            self._h = values[size]
        else:
            values = state_vector(state, size + 1 + held,
                                        f"z_0..z_nd, w_1..w_nf{what} and the flag")
        self._x = values[nd + 1:size] + values[:nd + 1]
        if held:
            self._known.values = values[-1 - held:-1]
        self._initialised = values[-1] == 1.0
        self._pending = None

    def __repr__(self):
        return (f"FilteringDifferentiator(order={self.order}, lipschitz={self.lipschitz!r}, "
                f"filtering_order={self.filtering_order}, "
                f"discretization={diff.DISCRETIZATION_NAMES[self.discretization]}, "
                f"gains={self.gains!r}"
                + ("" if self.input_degree is None else f", input_degree={self.input_degree}")
                + ")")


def make_differentiator(order, lipschitz, filtering_order=0, discretization=TAYLOR,
                        input_degree=None):
    """The standard differentiator for ``filtering_order = 0``, the filtering one otherwise.

    Parameters
    ----------
    order : int
        The differentiation order n_d, 1..7.
    lipschitz : float
        L > 0.
    filtering_order : int
        n_f, 0..3 (0: the standard differentiator).
    discretization : int
        Euler, Taylor or implicit (:mod:`hosm_core.differentiators`).
    input_degree : int or None
        The known input's degree ``m`` (1..order+1), or None / 0: none.
    """
    nf = as_int("filtering_order", filtering_order, 0, MAX_FILTERING_ORDER)
    if nf == 0:
        return diff.RobustExactDifferentiator(order, lipschitz, discretization,
                                              input_degree=input_degree)
    return FilteringDifferentiator(order, lipschitz, nf, discretization,
                                   input_degree=input_degree)


__all__ = ["EULER", "TAYLOR", "IMPLICIT", "GAINS", "MAX_FILTERING_ORDER", "filtering_gains",
           "filtering_step", "filtering_implicit_step", "FilteringDifferentiator",
           "make_differentiator"]
