"""The implicit-Euler discretization of the non-recursive arbitrary-order differentiator, as
pure functions: the step (:func:`implicit_step`), its scalar root (:func:`implicit_root`) and
the bias-free outputs (:func:`implicit_output_weights`, :func:`implicit_outputs`).

The stateful wrappers are :class:`hosm_core.differentiators.RobustExactDifferentiator` and
:class:`hosm_core.filtering.FilteringDifferentiator` with ``discretization = IMPLICIT``; both
modules re-export these names. A known input enters the step's last equation and the outputs
(:mod:`hosm_core.known_input`; derivation: docs/design/known-input.md).

References
----------
.. [3] A. Levant, "Higher-order sliding modes, differentiation and output-feedback control",
   Int. J. Control 76(9/10):924-941, 2003.
.. [5] R. Seeber, "Proper implicit discretization of arbitrary-order robust exact
   differentiators", arXiv:2404.02770, 2024.
.. [6] V. Acary and B. Brogliato, "Implicit Euler numerical scheme and chattering-free
   implementation of sliding mode systems", Systems & Control Letters 59(5):284-293, 2010.
"""
import math
from fractions import Fraction

from .gains import MAX_ORDER
from .powers import ipow, rpow
from .validation import as_int

IMPLICIT_MAX_ITER = 50
"""Cap on the Newton iterations of :func:`implicit_root`. Measured: at most 9 evaluations of
``G`` per root over n = 1..7, q from lt_0 (1 + 1e-16) to 1e40
(tests/test_implicit_differentiator.py)."""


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


def implicit_step(z, f, h, lt, lipschitz, w=0.0):
    """One implicit-Euler step of the non-recursive differentiator (pure function).

    The step from ``t_{k-1}`` to ``t_k = t_{k-1} + h`` evaluates the right-hand side at the
    new state and the new sample ``f = f(t_k)`` (Acary & Brogliato 2010 [6]; Seeber 2024
    [5])::

        z_i(k) = z_i(k-1) + h z_{i+1}(k) - h k_i |e|^((n-i)/(n+1)) s,   i = 0..n-1
        z_n(k) = z_n(k-1) + h w - h k_n s,     s in Sign(e),   e = z_0(k) - f(k)

    with ``k_i = lt_{n-i} L^((i+1)/(n+1))`` as in
    :func:`~hosm_core.differentiators.nonrecursive_step`, ``Sign`` the
    set-valued sign (``[-1, 1]`` at 0) and ``w`` a known input: the known part of
    ``f^(n+1)`` as the scheme sees it, ``nabla^(n+1) K(t_k) / h^(n+1)`` for a known part
    ``K`` of f (:func:`~hosm_core.known_input.known_input_weights`; for a ``K^(n+1)`` held
    constant over the last
    ``n + 1`` steps, that constant). Given ``e`` the system is triangular. Substituting it
    into the ``z_0`` equation leaves one scalar equation: with the prediction error
    ``P = sum_{j<n} h^j z_j(k-1) + h^n (z_n(k-1) + h w) - f(k)``,
    ``e = s L h^(n+1) rho^(n+1)`` and ``q = |P| / (L h^(n+1))``,

        s G(rho) = P / (L h^(n+1)),   G(rho) = rho^(n+1) + lt_n rho^n + ... + lt_1 rho + lt_0.

    ``w`` enters only ``P`` (as ``z_n(k-1)`` replaced by ``z_n(k-1) + h w``); ``G`` is
    unchanged, so the solution stays unique for every ``w``:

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
        ``lt_0, ..., lt_n``, the gains of :data:`hosm_core.gains.DEFAULT_GAINS` (unscaled).
    lipschitz : float
        ``L > 0``.
    w : float
        The known input over the step (0: none, and the arithmetic is that of no input).

    Returns
    -------
    list of float
        ``z_0(k), ..., z_n(k)``.
    """
    n = len(z) - 1
    zn = z[n] + h * w if w else z[n]
    p = zn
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
    a = s * lipschitz * h  # s L h^(m+1) rho^m, m = 0 first
    new[n] = zn - lt[0] * a
    hr = h * rho
    for m in range(1, n + 1):
        a *= hr
        i = n - m
        new[i] = z[i] + h * new[i + 1] - lt[m] * a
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


def implicit_outputs(z, w, known=None):
    """The outputs of the implicit scheme: ``y_i = sum_{j>=i} w[i][j] z_j`` (pure function).

    With ``w[i][j] = A_ij h^(j-i)`` (:func:`implicit_output_weights`). On the sliding set
    (every step in the dead zone), ``z_j = nabla^j f(t_k) / h^j``: the states are backward
    differences, biased by about ``j h f^(j+1) / 2``. Newton's backward-difference formula
    ``f(t_k + s h) = sum_j B_j(s) nabla^j f(t_k)``, differentiated ``i`` times at ``s = 0``,
    turns them into the derivatives of the polynomial through the last ``n + 1`` samples:
    exact for polynomials of degree ``<= n``, and ``O(h^(n+1-i))`` otherwise. With a known
    input, ``known[i] = R_i`` (:func:`~hosm_core.known_input.known_input_terms`) is added
    last: the part of the
    known signal's derivative that Newton's formula of degree ``n`` misses.

    Parameters
    ----------
    z : sequence of float
        ``z_0(k), ..., z_n(k)``.
    w : sequence of sequence of float
        ``w[i][j]`` for ``j >= i``.
    known : sequence of float or None
        ``R_0..R_n``, or None (no known input).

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
    if known is not None:
        for i in range(n + 1):
            out[i] += known[i]
    return tuple(out)

