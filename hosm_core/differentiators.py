"""Robust exact differentiators: Levant's first-order one, eq. (5), and the arbitrary-order one.

Two objects, each a thin stateful wrapper around a pure step function:

* :class:`RobustExactDifferentiator` -- the arbitrary-order differentiator of order ``n``
  (1..7) in its non-recursive form (Levant 2003), discretized by explicit Euler or by the
  Taylor-corrected scheme of Livne & Levant (2014) (step function :func:`nonrecursive_step`),
  or by implicit Euler with bias-free outputs (step function :func:`implicit_step`, outputs
  :func:`implicit_outputs`, root finder :func:`implicit_root`; after Seeber 2024).
* :class:`CascadeDifferentiator` -- ``k`` first-order differentiators eq. (5) in cascade, as
  in the paper's kinematic-car example (gains (7, 15) then (15, 50)); step function
  :func:`cascade_step` (one stage: :func:`first_order_step`).

Both take one sample ``f(t_k)`` and the step ``tau = t_{k+1} - t_k`` per call and return the
estimates at ``t_k``. The explicit schemes return the state predicted from the samples up to
``t_{k-1}`` and then advance it to ``t_{k+1}``; the implicit scheme first absorbs ``f(t_k)``
(the step from ``t_{k-1}`` to ``t_k``, with the previous call's ``tau``), so its estimates at
``t_k`` use the sample of ``t_k``. The per-sample path works on
plain Python floats with :mod:`math`; numpy appears only in :attr:`state`.

Accuracy (Levant 1998, 2003) under noise and sampling, and what each discretization keeps of
it: docs/guides/output-feedback.md (the documentation's "Output feedback and the
differentiators").

References
----------
.. [1] A. Levant, "Robust exact differentiation via sliding mode technique",
   Automatica 34(3):379-384, 1998 (eq. (5) of [2]).
.. [2] A. Levant, "Universal single-input-single-output (SISO) sliding-mode controllers with
   finite-time convergence", IEEE Trans. Automatic Control 46(9):1447-1451, 2001.
.. [3] A. Levant, "Higher-order sliding modes, differentiation and output-feedback control",
   Int. J. Control 76(9/10):924-941, 2003.
.. [4] M. Livne and A. Levant, "Proper discretization of homogeneous differentiators",
   Automatica 50(8):2007-2014, 2014.
.. [5] R. Seeber, "Proper implicit discretization of arbitrary-order robust exact
   differentiators", arXiv:2404.02770, 2024.
.. [6] V. Acary and B. Brogliato, "Implicit Euler numerical scheme and chattering-free
   implementation of sliding mode systems", Systems & Control Letters 59(5):284-293, 2010.
"""
import math
from fractions import Fraction

import numpy as np

from .errors import ParameterError
from .gains import first_order_gains, implicit_scale, nonrecursive_gains  # noqa: F401
from .powers import ipow, rpow
from .validation import (
    as_choice,
    as_int,
    as_positive,
    check_sample,
    positive_vector,
    state_vector,
)

EULER = 0
"""Explicit Euler: ``z_i(k+1) = z_i(k) + tau v_i(k)``."""
TAYLOR = 1
"""Livne & Levant (2014): Euler plus the Taylor terms ``sum_{j=2}^{n-i} tau^j/j! z_{i+j}(k)``."""

IMPLICIT = 2
"""Implicit Euler with bias-free outputs (:func:`implicit_step`, :func:`implicit_outputs`)."""

_DISCRETIZATIONS = (EULER, TAYLOR, IMPLICIT, "euler", "taylor", "implicit")
_CODES = {EULER: EULER, TAYLOR: TAYLOR, IMPLICIT: IMPLICIT, "euler": EULER, "taylor": TAYLOR,
          "implicit": IMPLICIT}
#: discretization code -> its name
DISCRETIZATION_NAMES = {EULER: "EULER", TAYLOR: "TAYLOR", IMPLICIT: "IMPLICIT"}

IMPLICIT_MAX_ITER = 50
"""Cap on the Newton iterations of :func:`implicit_root`. Measured: at most 9 evaluations of
``G`` per root over n = 1..7, q from lt_0 (1 + 1e-16) to 1e40 (tests/test_implicit_differentiator.py)."""

MAX_ORDER = 7

DEFAULT_GAINS = {
    1: (1.1, 1.5),
    2: (1.1, 2.12, 2.0),
    3: (1.1, 3.06, 4.16, 3.0),
    4: (1.1, 4.57, 9.30, 10.03, 5.0),
    5: (1.1, 6.75, 20.26, 32.24, 23.72, 7.0),
    6: (1.1, 9.91, 43.65, 101.96, 110.08, 47.69, 10.0),
    7: (1.1, 14.13, 88.78, 295.74, 455.40, 281.37, 84.14, 12.0),
}
"""Non-recursive gains ``(lt_0, ..., lt_n)`` per order ``n`` (Levant 2003 [3]).

``lt_0`` multiplies the last equation (``z_n' = -lt_0 L sign(z_0 - f)``) and ``lt_n`` the
first, so for ``n = 2`` the ``z_0`` equation uses 2 and the ``z_1`` equation 2.12.
"""


def _fail(name, value, allowed):
    raise ParameterError(f"{name} = {value!r}: expected {allowed}")


def discretization_code(value):
    """The code (:data:`EULER`, :data:`TAYLOR` or :data:`IMPLICIT`) of a discretization given
    by its code or its name, in any case (ParameterError for anything else).

    Parameters
    ----------
    value : int or str
        A code, or ``"euler"``, ``"taylor"``, ``"implicit"``.
    """
    if isinstance(value, str):
        value = value.lower()
    return _CODES[as_choice("discretization", value, _DISCRETIZATIONS)]


def nonrecursive_step(z, f, tau, k, c=None):
    """One step of the non-recursive arbitrary-order differentiator (pure function).

    With ``e = z_0 - f`` (Levant 2003 [3], non-recursive form)::

        v_i = -k_i |e|^((n-i)/(n+1)) sign(e) + z_{i+1},   i = 0..n-1
        v_n = -k_n sign(e)

    and ``k_i = lt_{n-i} L^((i+1)/(n+1))``. Explicit Euler sets
    ``z_i(k+1) = z_i(k) + tau v_i(k)``; the Livne-Levant scheme [4] adds
    ``sum_{j=2}^{n-i} tau^j / j! z_{i+j}(k)``.

    Parameters
    ----------
    z : sequence of float
        ``z_0(k), ..., z_n(k)``.
    f : float
        The sample ``f(t_k)``.
    tau : float
        ``t_{k+1} - t_k > 0``.
    k : sequence of float
        ``k_0, ..., k_n`` as above.
    c : sequence of float or None
        Taylor coefficients ``c[j] = tau^j / j!`` for ``j = 0..n`` (Livne-Levant), or None
        for explicit Euler.

    Returns
    -------
    list of float
        ``z_0(k+1), ..., z_n(k+1)``.
    """
    n = len(z) - 1
    e = z[0] - f
    if e > 0.0:
        s = 1.0
    elif e < 0.0:
        s = -1.0
    else:
        s = 0.0
    # |e|^((n-i)/(n+1)) = r^(n-i) with r = |e|^(1/(n+1)): one root per step, then products.
    r = rpow(abs(e), 1, n + 1)
    new = [0.0] * (n + 1)
    new[n] = z[n] - tau * k[n] * s
    w = r * s  # |e|^((n-i)/(n+1)) sign(e), starting at i = n-1
    for i in range(n - 1, -1, -1):
        zi = z[i] + tau * (z[i + 1] - k[i] * w)
        if c is not None:
            for j in range(2, n - i + 1):
                zi += c[j] * z[i + j]
        new[i] = zi
        w *= r
    return new


def implicit_root(q, lt, max_iter=IMPLICIT_MAX_ITER):
    """The root ``rho > 0`` of ``G(rho) = q`` for the implicit step (pure function).

    ``G(rho) = rho^(n+1) + lt_n rho^n + ... + lt_1 rho + lt_0`` has positive coefficients, so
    it is increasing and convex on ``rho >= 0``; for ``q > lt_0`` the root is unique and
    positive. Newton's method started at an upper bound of the root then decreases
    monotonically to it (convexity: every tangent lies below ``G``), and never needs a
    bracket from below.

    Start: each term alone is at most ``q - lt_0`` at the root, so
    ``rho <= min(((q - lt_0)/lt_m)^(1/m), (q - lt_0)^(1/(n+1)))``, and that bound is at most
    ``n + 1`` times the root. Stopping rule: stop when ``G(rho) - q <= 0`` (the iterate is on
    or, by round-off, just below the root), when a Newton step no longer decreases ``rho``
    (round-off reached), or after ``max_iter`` steps. Each iteration evaluates ``G`` and
    ``G'`` by Horner's rule; the arithmetic is plain floats in a fixed order.

    Parameters
    ----------
    q : float
        Right-hand side, ``> lt_0``.
    lt : sequence of float
        ``lt_0, ..., lt_n`` (positive).
    max_iter : int
        Iteration cap.

    Returns
    -------
    float
        ``rho``, within a few units in the last place of the root.
    """
    n = len(lt) - 1
    c = q - lt[0]
    rho = rpow(c, 1, n + 1)
    for m in range(1, n + 1):
        bound = rpow(c / lt[m], 1, m)
        if bound < rho:
            rho = bound
    for _ in range(max_iter):
        g = 1.0  # Horner, leading coefficient 1
        d = 0.0
        for m in range(n, -1, -1):
            d = d * rho + g
            g = g * rho + lt[m]
        g -= q
        if g <= 0.0:
            break
        nxt = rho - g / d
        if not nxt < rho:
            break
        rho = nxt
    return rho


def implicit_step(z, f, h, lt, lipschitz):
    """One implicit-Euler step of the non-recursive differentiator (pure function).

    The step from ``t_{k-1}`` to ``t_k = t_{k-1} + h`` evaluates the right-hand side at the
    new state and the new sample ``f = f(t_k)`` (Acary & Brogliato 2010 [6]; Seeber 2024
    [5])::

        z_i(k) = z_i(k-1) + h z_{i+1}(k) - h k_i |e|^((n-i)/(n+1)) s,   i = 0..n-1
        z_n(k) = z_n(k-1) - h k_n s,     s in Sign(e),   e = z_0(k) - f(k)

    with ``k_i = lt_{n-i} L^((i+1)/(n+1))`` as in :func:`nonrecursive_step` and ``Sign`` the
    set-valued sign (``[-1, 1]`` at 0). Given ``e`` the system is triangular. Substituting
    it into the ``z_0`` equation leaves one scalar equation: with the prediction error
    ``P = sum_j h^j z_j(k-1) - f(k)``, ``e = s L h^(n+1) rho^(n+1)`` and
    ``q = |P| / (L h^(n+1))``,

        s G(rho) = P / (L h^(n+1)),   G(rho) = rho^(n+1) + lt_n rho^n + ... + lt_1 rho + lt_0.

    * ``q <= lt_0``: the solution is ``e = 0`` (``rho = 0``) with ``s = P / (lt_0 L h^(n+1))``
      inside ``[-1, 1]``: the step lands on the sliding set (dead zone);
    * otherwise ``s = sign(P)`` and ``rho`` is the unique root of ``G(rho) = q``
      (:func:`implicit_root`).

    Then, with ``m = n - i``, the corrections are ``h k_i |e|^(m/(n+1)) s = s lt_m L h^(m+1)
    rho^m``, and the ``z_i`` follow from ``z_n`` down to ``z_0``.

    Parameters
    ----------
    z : sequence of float
        ``z_0(k-1), ..., z_n(k-1)``.
    f : float
        The sample ``f(t_k)``.
    h : float
        ``t_k - t_{k-1} > 0``.
    lt : sequence of float
        ``lt_0, ..., lt_n``, the gains of :data:`DEFAULT_GAINS` (unscaled).
    lipschitz : float
        ``L > 0``.

    Returns
    -------
    list of float
        ``z_0(k), ..., z_n(k)``.
    """
    n = len(z) - 1
    p = z[n]
    for j in range(n - 1, -1, -1):  # Horner: sum_j h^j z_j(k-1)
        p = p * h + z[j]
    p -= f
    scale = lipschitz * ipow(h, n + 1)
    q = abs(p) / scale
    if q <= lt[0]:
        s = p / (lt[0] * scale)
        rho = 0.0
    else:
        s = 1.0 if p > 0.0 else -1.0
        rho = implicit_root(q, lt)
    new = [0.0] * (n + 1)
    w = s * lipschitz * h  # s L h^(m+1) rho^m, m = 0 first
    new[n] = z[n] - lt[0] * w
    hr = h * rho
    for m in range(1, n + 1):
        w *= hr
        i = n - m
        new[i] = z[i] + h * new[i + 1] - lt[m] * w
    return new


def implicit_output_weights(order):
    """The rational weights ``A_ij`` of the outputs of the implicit scheme.

    ``A_ij = i! c(j, i) / j!`` for ``0 <= i <= j <= n``, zero below the diagonal, with
    ``c(j, i)`` the unsigned Stirling numbers of the first kind, so that
    ``B_j(s) = s (s+1) ... (s+j-1) / j! = sum_i A_ij s^i / i!``: ``A_ij`` is the i-th
    derivative at ``s = 0`` of the Newton backward-difference basis polynomial ``B_j``.
    Row 1 is ``1/j`` (the classical ``f'(t_k) = h^-1 sum_j nabla^j f(t_k) / j``); the
    diagonal is 1.

    Parameters
    ----------
    order : int
        ``n``, 1..7.

    Returns
    -------
    tuple of tuple of fractions.Fraction
        ``A[i][j]``, ``(n+1) x (n+1)``, upper triangular.
    """
    n = as_int("order", order, 1, MAX_ORDER)
    stirling = [[1]]  # c(j, i): row j, i = 0..j
    for j in range(1, n + 1):
        prev = stirling[-1] + [0]
        stirling.append([(prev[i - 1] if i else 0) + (j - 1) * prev[i] for i in range(j + 1)])
    return tuple(
        tuple(Fraction(math.factorial(i) * stirling[j][i], math.factorial(j)) if j >= i else
              Fraction(0) for j in range(n + 1))
        for i in range(n + 1))


def implicit_outputs(z, w):
    """The outputs of the implicit scheme: ``y_i = sum_{j>=i} w[i][j] z_j`` (pure function).

    With ``w[i][j] = A_ij h^(j-i)`` (:func:`implicit_output_weights`). On the sliding set
    (every step in the dead zone), ``z_j = nabla^j f(t_k) / h^j``: the states are backward
    differences, biased by about ``j h f^(j+1) / 2``. Newton's backward-difference formula
    ``f(t_k + s h) = sum_j B_j(s) nabla^j f(t_k)``, differentiated ``i`` times at ``s = 0``,
    turns them into the derivatives of the polynomial through the last ``n + 1`` samples:
    exact for polynomials of degree ``<= n``, and ``O(h^(n+1-i))`` otherwise.

    Parameters
    ----------
    z : sequence of float
        ``z_0(k), ..., z_n(k)``.
    w : sequence of sequence of float
        ``w[i][j]`` for ``j >= i``.

    Returns
    -------
    tuple of float
        ``y_0(k), ..., y_n(k)``, the estimates of ``f(t_k), ..., f^(n)(t_k)``.
    """
    n = len(z) - 1
    out = [0.0] * (n + 1)
    for i in range(n + 1):
        row = w[i]
        acc = z[n] * row[n]
        for j in range(n - 1, i - 1, -1):
            acc += row[j] * z[j]
        out[i] = acc
    return tuple(out)


def first_order_step(z, z1, x, tau, lam, mu):
    """One explicit-Euler step of the first-order differentiator eq. (5) (pure function).

    ``v = z1 - lam |z - x|^(1/2) sign(z - x)``, ``z' = v``, ``z1' = -mu sign(z - x)``
    (Levant 1998 [1]; eq. (5) of [2]). For a first-order stage the Livne-Levant Taylor terms
    vanish, so this is also its Taylor discretization.

    Parameters
    ----------
    z, z1 : float
        The stage's state at ``t_k``.
    x : float
        The stage's input at ``t_k``.
    tau : float
        ``t_{k+1} - t_k > 0``.
    lam, mu : float
        Gains of eq. (5).

    Returns
    -------
    (float, float, float)
        ``(v, z(k+1), z1(k+1))`` where ``v`` is the derivative estimate at ``t_k``.
    """
    est, new = cascade_step((z, z1), x, tau, ((lam, mu),))
    return est[1], new[0], new[1]


def cascade_step(z, f, tau, gains):
    """One explicit-Euler step of ``k`` cascaded first-order differentiators eq. (5) (pure
    function; :func:`first_order_step` is its one-stage case).

    Stage ``j`` differentiates ``x_j`` (``x_1 = f``, ``x_j = v_{j-1}``)::

        v_j = z1_j - lam_j |z_j - x_j|^(1/2) sign(z_j - x_j)
        z_j(k+1) = z_j + tau v_j,   z1_j(k+1) = z1_j - tau mu_j sign(z_j - x_j)

    (Levant 1998 [1]; eq. (5) of [2]); where ``z_j = x_j`` the stage holds
    ``v_j = z1_j``.

    Parameters
    ----------
    z : sequence of float
        ``z_1, z1_1, ..., z_k, z1_k`` at ``t_k``.
    f : float
        The sample ``f(t_k)``.
    tau : float
        ``t_{k+1} - t_k > 0``.
    gains : sequence of (float, float)
        ``(lam_j, mu_j)``, one pair per stage.

    Returns
    -------
    (tuple of float, list of float)
        ``(f, v_1, ..., v_k)`` at ``t_k`` and the state at ``t_{k+1}`` (same layout as ``z``).
    """
    sqrt = math.sqrt
    out = [f]
    new = []
    x = f
    i = 0
    for lam, mu in gains:
        zj = z[i]
        z1 = z[i + 1]
        e = zj - x
        if e > 0.0:
            x = z1 - lam * sqrt(e)
            new.append(zj + tau * x)
            new.append(z1 - tau * mu)
        elif e < 0.0:
            x = z1 + lam * sqrt(-e)
            new.append(zj + tau * x)
            new.append(z1 + tau * mu)
        else:
            x = z1
            new.append(zj + tau * z1)
            new.append(z1)
        out.append(x)
        i += 2
    return tuple(out), new


class RobustExactDifferentiator:
    """Arbitrary-order robust exact differentiator of order n (1..7), non-recursive form.

    Dynamics (Levant 2003 [3]), with ``e = z_0 - f`` and ``L`` a Lipschitz constant of
    ``f^(n)``::

        z_i' = -lt_{n-i} L^((i+1)/(n+1)) |e|^((n-i)/(n+1)) sign(e) + z_{i+1},  i = 0..n-1
        z_n' = -lt_0 L sign(e)

    ``z_i`` estimates ``f^(i)``. Without noise the estimates are exact after a finite time in
    continuous time; with sampling step ``tau`` the Taylor scheme [4] gives
    ``|z_i - f^(i)| <= nu_i L tau^(n+1-i)`` and with noise ``|f - f_0| <= eps``
    ``|z_i - f_0^(i)| <= mu_i L^(i/(n+1)) eps^((n+1-i)/(n+1))``.

    Parameters
    ----------
    order : int
        ``n``, 1..7.
    lipschitz : float
        ``L > 0``, a bound on ``|f^(n+1)|`` (units of f per s^(n+1)).
    discretization : {TAYLOR, EULER, IMPLICIT, "taylor", "euler", "implicit"}
        ``TAYLOR`` (default) is the Livne-Levant scheme that keeps the ``tau^(n+1-i)`` law;
        ``EULER`` is explicit Euler, whose ``z_i`` (``1 <= i <= n-1``) carry an ``O(tau)``
        bias of about ``i tau/2 f^(i+1)``. ``IMPLICIT`` is implicit Euler
        (:func:`implicit_step`) with the outputs ``y_i = sum_j A_ij tau^(j-i) z_j``
        (:func:`implicit_outputs`): it keeps the ``tau^(n+1-i)`` law, and on signals with
        ``|f^(n+1)| <= lt_0 L`` it stays on the sliding set once there, so the outputs are
        the derivatives of the polynomial through the last ``n + 1`` samples, with no
        switching: exact on polynomials of degree ``<= n`` (Seeber 2024 [5]). Its estimates
        at ``t_k`` use ``f(t_k)``; it assumes a constant step for that exactness.
    gains : sequence of float, optional
        ``lt_0, ..., lt_n`` (n+1 positive numbers); default ``DEFAULT_GAINS[order]``.

    Attributes
    ----------
    order : int
    lipschitz : float
    discretization : int
        ``EULER``, ``TAYLOR`` or ``IMPLICIT``.
    gains : tuple of float
        ``lt_0, ..., lt_n``.

    References
    ----------
    .. [3] A. Levant, Int. J. Control 76(9/10):924-941, 2003.
    .. [4] M. Livne and A. Levant, Automatica 50(8):2007-2014, 2014.
    .. [5] R. Seeber, arXiv:2404.02770, 2024.
    """

    def __init__(self, order, lipschitz, discretization=TAYLOR, gains=None):
        n = as_int("order", order, 1, MAX_ORDER)
        lip = as_positive("lipschitz", lipschitz)
        code = discretization_code(discretization)
        lt = DEFAULT_GAINS[n] if gains is None else positive_vector("gains", gains, n + 1)
        self.order = n
        self.lipschitz = lip
        self.discretization = code
        self.gains = tuple(float(g) for g in lt)
        self._k = nonrecursive_gains(lt, lip)
        self._tau = None
        self._c = None
        self._w = None
        self.reset()

    def reset(self):
        """Forget the state: the next :meth:`update` sets ``z_0 = f`` and ``z_i = 0``."""
        self._z = [0.0] * (self.order + 1)
        self._h = 0.0  # IMPLICIT: the step to the next sample, given with the last one
        self._initialised = False

    def retune(self, lipschitz, name="lipschitz"):
        """A new ``L`` between two samples (the gains :func:`nonrecursive_gains`; ``z`` is
        kept), checked before anything changes (ParameterError naming ``name``): finite and
        > 0, and for ``IMPLICIT`` with a step held, ``1e-300 < L tau^(n+1) < 1e300`` at it.

        Parameters
        ----------
        lipschitz : float
            The new ``L``.
        name : str
            The parameter the message names.
        """
        lip = as_positive(name, lipschitz)
        h = self._h if self.discretization == IMPLICIT else 0.0
        if h > 0.0 and not 1e-300 < implicit_scale(lip, h, self.order) < 1e300:
            _fail(name, lip, f"1e-300 < L tau^(n+1) < 1e300 for the implicit scheme at the "
                             f"current step (tau = {h!r}, n = {self.order})")
        self._k = nonrecursive_gains(self.gains, lip)
        self.lipschitz = lip

    def _check_implicit_step(self, tau):
        """The implicit step divides by ``L tau^(n+1)``: it must be a normal positive float."""
        if not 1e-300 < implicit_scale(self.lipschitz, tau, self.order) < 1e300:
            _fail("tau", tau, f"a step with 1e-300 < L tau^(n+1) < 1e300 for the implicit "
                              f"scheme (L = {self.lipschitz!r}, n = {self.order})")

    def _weights(self, h):
        if h != self._tau:
            self._tau = h
            a = implicit_output_weights(self.order)
            self._w = [[float(a[i][j]) * h ** (j - i) if j >= i else 0.0
                        for j in range(self.order + 1)] for i in range(self.order + 1)]
        return self._w

    def _taylor(self, tau):
        if tau != self._tau:
            self._tau = tau
            if self.discretization == TAYLOR and self.order >= 2:
                self._c = [tau**j / math.factorial(j) for j in range(self.order + 1)]
            else:
                self._c = None  # no Taylor term exists for n = 1
        return self._c

    def update(self, f, tau):
        """Absorb the sample ``f(t_k)`` and advance to ``t_{k+1} = t_k + tau``.

        Parameters
        ----------
        f : float
            The (noisy) measurement at ``t_k``; must be finite.
        tau : float
            Step to the next sample, ``> 0`` (s).

        Returns
        -------
        tuple of float
            The estimates of ``f, f', ..., f^(n)`` at ``t_k``. ``EULER``, ``TAYLOR``:
            ``(z_0(k), ..., z_n(k))``, the state before this sample is absorbed. ``IMPLICIT``:
            the outputs ``y_i(k)`` of the state after the implicit step from ``t_{k-1}`` to
            ``t_k``, which absorbs ``f(t_k)`` with the step ``tau`` of the previous call.
            On the first call after :meth:`reset`, ``z_0(k)`` is first set to ``f`` (and
            the other states to 0).

        Raises
        ------
        MeasurementError
            If ``f`` is NaN or infinite (the state is left unchanged).
        ParameterError
            If ``tau`` is not a finite number ``> 0`` (the state is left unchanged).
        """
        f, tau = check_sample(f, tau)
        return self.advance(f, tau)

    def advance(self, f, tau):
        """:meth:`update` on trusted arguments: ``f`` a finite float, ``tau`` a float > 0.

        The per-sample path of a component that has checked its inputs once at its own
        boundary (:class:`hosm_core.component.Component`). Same arithmetic as
        :meth:`update`, which calls it after the checks.

        Parameters
        ----------
        f : float
            The sample f(t_k), finite.
        tau : float
            The step to the next sample [s], > 0.
        """
        if self.discretization == IMPLICIT:
            if tau != self._h:
                self._check_implicit_step(tau)
            if self._initialised:
                h = self._h
                z = implicit_step(self._z, f, h, self.gains, self.lipschitz)
            else:
                h = tau
                z = [f] + [0.0] * self.order
                self._initialised = True
            self._z = z
            self._h = tau
            return implicit_outputs(z, self._weights(h))
        z = self._z
        if not self._initialised:
            z = [f] + [0.0] * self.order
            self._initialised = True
        out = tuple(z)
        self._z = nonrecursive_step(z, f, tau, self._k,
                                    self._c if tau == self._tau else self._taylor(tau))
        return out

    @property
    def state(self):
        """A copy of the state: ``[z_0, ..., z_n, initialised]`` (the flag as 0.0 or 1.0).

        ``IMPLICIT`` keeps one more value before the flag: ``[z_0, ..., z_n, tau, flag]``,
        ``tau`` being the step given with the last sample (0.0 before the first).
        """
        extra = [self._h] if self.discretization == IMPLICIT else []
        return np.array(self._z + extra + [1.0 if self._initialised else 0.0], dtype=float)

    def set_state(self, state):
        """Restore a state returned by :attr:`state` (exactly, bit for bit).

        Parameters
        ----------
        state : numpy.ndarray
            A value of :attr:`state`.
        """
        n = self.order
        if self.discretization == IMPLICIT:
            values = state_vector(state, n + 3, "z_0..z_n, the step tau and the flag")
            if values[-1] == 1.0 and not values[-2] > 0.0:
                _fail(f"state[{n + 1}]", values[-2], "the step tau > 0 of an initialised state")
            self._h = values[-2]
        else:
            values = state_vector(state, n + 2, "z_0..z_n and the 'initialised' flag")
        self._z = values[:n + 1]
        self._initialised = values[-1] == 1.0

    def __repr__(self):
        name = DISCRETIZATION_NAMES[self.discretization]
        return (
            f"RobustExactDifferentiator(order={self.order}, lipschitz={self.lipschitz!r}, "
            f"discretization={name}, gains={self.gains!r})"
        )


class CascadeDifferentiator:
    """k cascaded first-order differentiators eq. (5) (the paper's car: gains (7, 15) then (15, 50)).

    Stage 1 differentiates ``f``, stage ``j`` differentiates ``v_{j-1}``, the output of
    stage ``j - 1`` (Levant 2001 [2], eq. (5) and the kinematic-car example)::

        v_j  = z1_j - lam_j |z_j - x_j|^(1/2) sign(z_j - x_j),   x_1 = f, x_j = v_{j-1}
        z_j' = v_j,   z1_j' = -mu_j sign(z_j - x_j)

    integrated by explicit Euler as in the paper. With noise of size ``eps`` on ``f`` the
    ``k``-th derivative has accuracy of order ``eps^(2^-k)``.

    Parameters
    ----------
    gains : sequence of (float, float)
        ``(lam_j, mu_j)`` per stage, 1..7 stages; see :func:`first_order_gains`.
    discretization : {EULER, TAYLOR, "euler", "taylor"}
        Accepted for symmetry with :class:`RobustExactDifferentiator`; a first-order stage
        has no Taylor term, so both give the same result. ``IMPLICIT`` is not implemented
        for the cascade and is rejected.

    Attributes
    ----------
    order : int
        The number of stages ``k``.
    gains : tuple of (float, float)
    discretization : int

    References
    ----------
    .. [1] A. Levant, Automatica 34(3):379-384, 1998.
    .. [2] A. Levant, IEEE Trans. Automatic Control 46(9):1447-1451, 2001.
    """

    def __init__(self, gains, discretization=EULER):
        try:
            pairs = tuple(gains)
        except TypeError:
            _fail("gains", gains, f"a sequence of 1..{MAX_ORDER} (lam, mu) pairs")
        if not 1 <= len(pairs) <= MAX_ORDER:
            _fail("gains", gains, f"1..{MAX_ORDER} (lam, mu) pairs, got {len(pairs)}")
        self.gains = tuple(positive_vector(f"gains[{j}]", p, 2) for j, p in enumerate(pairs))
        if isinstance(discretization, str):
            discretization = discretization.lower()
        self.discretization = _CODES[as_choice("discretization", discretization,
                                               (EULER, TAYLOR, "euler", "taylor"))]
        self.order = len(self.gains)
        self.reset()

    def reset(self):
        """Forget the state: the next :meth:`update` sets each ``z_j`` to its input, ``z1_j = 0``."""
        self._z = [0.0] * (2 * self.order)
        self._initialised = False

    def update(self, f, tau):
        """Absorb the sample ``f(t_k)`` and advance to ``t_{k+1} = t_k + tau``.

        Parameters
        ----------
        f : float
            The measurement at ``t_k``; must be finite.
        tau : float
            Step to the next sample, ``> 0`` (s).

        Returns
        -------
        tuple of float
            ``(f, v_1, ..., v_k)`` at ``t_k``: ``v_j`` estimates ``f^(j)`` and is computed
            from the state at ``t_k`` and the current input of stage ``j``.

        Raises
        ------
        MeasurementError, ParameterError
            As :meth:`RobustExactDifferentiator.update`; the state is left unchanged.
        """
        f, tau = check_sample(f, tau)
        return self.advance(f, tau)

    def advance(self, f, tau):
        """:meth:`update` on trusted arguments: ``f`` a finite float, ``tau`` a float > 0.

        The per-sample path of a component that has checked its inputs once at its own
        boundary; :meth:`update` calls it after the checks. One :func:`cascade_step` (the
        first sample: one :func:`first_order_step` per stage, from ``z_j`` = its input).

        Parameters
        ----------
        f : float
            The sample f(t_k), finite.
        tau : float
            The step to the next sample [s], > 0.
        """
        if not self._initialised:  # each z_j starts at its input, z1_j at 0
            z = self._z
            x = f
            out = [f]
            i = 0
            for lam, mu in self.gains:
                x, z[i], z[i + 1] = first_order_step(x, 0.0, x, tau, lam, mu)
                out.append(x)
                i += 2
            self._initialised = True
            return tuple(out)
        out, self._z = cascade_step(self._z, f, tau, self.gains)
        return out

    @property
    def state(self):
        """A copy of the state: ``[z_1, z1_1, ..., z_k, z1_k, initialised]``."""
        return np.array(self._z + [1.0 if self._initialised else 0.0], dtype=float)

    def set_state(self, state):
        """Restore a state returned by :attr:`state` (exactly, bit for bit).

        Parameters
        ----------
        state : numpy.ndarray
            A value of :attr:`state`.
        """
        values = state_vector(state, 2 * self.order + 1, "(z_j, z1_j) per stage and the flag")
        self._z = values[:-1]
        self._initialised = values[-1] == 1.0

    def __repr__(self):
        return f"CascadeDifferentiator(gains={self.gains!r})"
