"""The implicit (backward) discretization of Levant's nested and quasi-continuous laws.

The sampled law of [L01] applies ``u_k = -alpha sign(phi(x_k))``: in the steady state it
switches between +alpha and -alpha at the sampling rate. Here ``u_k`` solves the law at the
state it produces instead: with the nominal chain sigma^(r) = g_n u stepped exactly over tau
from the derivatives the law is given (exact or estimated), u held,

    x^(u) = base + slope u,   base_j = sum_{m>=j} d_m tau^(m-j)/(m-j)!,
                              slope_j = g_n tau^(r-j)/(r-j)!,

the control is the solution of the inclusion ``u in -alpha Sign(psi(x^(u)))`` (nested law) or
of ``u = -alpha sat(Psi(x^(u)))`` (quasi-continuous law). With k control integrators the law's
output is u^(k) and ``d`` holds sigma .. sigma^(r-1) of the augmented plant; the prediction is
the same chain with sigma^(r) = g_n u^(k) (docs/design/implicit-law.md, "Control integrators").

The inner layers (docs/design/implicit-law.md, "Inner layers"). Evaluated at x^(u) as in
eq. (3), the inner signs make psi jump wherever x^(u) crosses an inner surface, the solution
sits on that jump, and u rings at the sampling rate for r >= 3 (a one-step inversion of a
sliding variable of relative degree 2 or more). Each inner layer here is discretized
implicitly in its own right: the term beta_i N_i sign(phi_{i-1}) is the virtual control of
the chain below it, and its backward-Euler step lands phi_{i-1} on zero within the reach
tau / c_i::

    psi_0 = x_0,   psi_i = x_i + clamp(c_i psi_{i-1} / tau, -beta_i N_i, beta_i N_i).

As tau -> 0 the clamp is beta_i N_i sign(phi_{i-1}) again (eq. (3)); near the origin it is
linear, and the reach factors c_i (:func:`reach_factors`) put the r - 1 poles of the motion on
the last surface at ``zero`` (1/2 by default) in that linear regime. The bounds beta_i N_i
are taken at the current sample (the set-valued part, the clamps and the outer sign, is
implicit; the gains are explicit, as in a semi-implicit scheme), so psi(x^(u)) is continuous,
piecewise affine and strictly increasing in u: the solution exists, is unique, and the walk
of :func:`implicit_nested_solve` finds it exactly in at most 2r - 1 affine pieces.

The quasi-continuous law [L05] gets the same step: its inner terms w_i Psi_{i-1} become
phi_{i-1} min(w_i / N_{i-1}, c_i / tau), with the multipliers and N_{r-1} taken at the
current sample, so Psi(x^(u)) is affine in u and the solution is closed-form.

Eq. (4) needs no difference quotient in this form: its backward difference of sigma^(r-2)
over the coming step is the predicted increment x^_{r-2}(u) - sigma^(r-2), a quantity of the
prediction. What the prediction needs is sigma^(r-1)(t_k); when the law is given sigma ..
sigma^(r-2) only (``discrete_delta``), :func:`reconstructed_top` rebuilds it from the
previous sample through the same nominal chain (exact for it).

Every function is pure and uses plain IEEE arithmetic and the powers of
:mod:`hosm_core.powers`, in the order of its C twin ``fmu_src/native/hosm_implicit.c``, so
the two are equal bit for bit (tests/test_implicit_native.py).

References
----------
.. [L01] A. Levant, "Universal single-input-single-output (SISO) sliding-mode controllers with
   finite-time convergence", IEEE Trans. Automat. Contr. 46(9):1447-1451, 2001. Eqs. (3), (4).
.. [L05] A. Levant, "Quasi-continuous high-order sliding-mode controllers", IEEE Trans.
   Automat. Contr. 50(11):1812-1816, 2005.
.. [AB10] V. Acary, B. Brogliato, "Implicit Euler numerical scheme and chattering-free
   implementation of sliding mode systems", Systems & Control Letters 59(5):284-293, 2010.
"""
import math
from fractions import Fraction
from functools import lru_cache

from . import laws
from .errors import ParameterError
from .powers import ipow
from .validation import as_real, positive_vector

EXPLICIT = 0
IMPLICIT = 1
DISCRETIZATION_NAMES = {EXPLICIT: "explicit", IMPLICIT: "implicit"}

#: The default pole of the linear regime near the origin (:func:`reach_factors`).
DEFAULT_ZERO = Fraction(1, 2)

def max_evaluations(r):
    """The evaluation budget of :func:`implicit_nested_solve`: 2 r + 1 (exact arithmetic needs
    at most 2 r - 1, one per affine piece; the two more absorb rounding at a piece's end).

    Parameters
    ----------
    r : int
        The relative degree, 1..8.
    """
    return 2 * r + 1


def _poly_mul(a, b):
    out = [Fraction(0)] * (len(a) + len(b) - 1)
    for i, x in enumerate(a):
        for j, y in enumerate(b):
            out[i + j] += x * y
    return out


def _poly_add(a, b):
    n = max(len(a), len(b))
    return [(a[i] if i < len(a) else 0) + (b[i] if i < len(b) else 0) for i in range(n)]


def _poly_pow(a, n):
    out = [Fraction(1)]
    for _ in range(n):
        out = _poly_mul(out, a)
    return out


def chain_numerators(r):
    """The numerators N_j(z) of x_j / u for the chain x^(r) = u under a zero-order hold with
    tau = 1: x_j(z) = N_j(z) / (z - 1)^r u(z), j = 0..r-1, exact (coefficients of z^0, z^1, ...
    as Fractions).

    Parameters
    ----------
    r : int
        The chain's length.
    """
    r = laws.check_order(r)
    zm1 = [Fraction(-1), Fraction(1)]  # z - 1
    q = [None] * r  # q_j = (z - 1)^(r - j) y_j, y = (zI - A)^-1 B
    for j in range(r - 1, -1, -1):
        acc = [Fraction(1, math.factorial(r - j))]
        acc = _poly_mul(acc, _poly_pow(zm1, r - j - 1))
        for m in range(j + 1, r):
            acc = _poly_add(acc, _poly_mul([Fraction(1, math.factorial(m - j))],
                                           _poly_mul(q[m], _poly_pow(zm1, m - j - 1))))
        q[j] = acc
    return [_poly_mul(_poly_pow(zm1, j), q[j]) for j in range(r)]


def _solve_exact(rows, rhs):
    """Gaussian elimination in Fractions (the systems here are small and regular)."""
    n = len(rhs)
    m = [list(row) + [b] for row, b in zip(rows, rhs)]
    for c in range(n):
        piv = next(i for i in range(c, n) if m[i][c] != 0)
        m[c], m[piv] = m[piv], m[c]
        for i in range(n):
            if i != c and m[i][c] != 0:
                f = m[i][c] / m[c][c]
                m[i] = [x - f * y for x, y in zip(m[i], m[c])]
    return [m[i][n] / m[i][i] for i in range(n)]


@lru_cache(maxsize=None)
def surface_coefficients(r, zero=DEFAULT_ZERO):
    """The linear sliding variable a_0 x_0 + ... + a_{r-1} x_{r-1} (a_{r-1} = 1, tau = 1) whose
    motion under the chain's zero-order hold has its r - 1 poles at ``zero``: the a with
    sum_j a_j N_j(z) proportional to (z - zero)^(r - 1) (:func:`chain_numerators`), exact.

    Parameters
    ----------
    r : int
        The relative degree.
    zero : Fraction or int
        The pole, in [0, 1).

    Returns
    -------
    tuple of Fraction
        (a_0, ..., a_{r-1}).
    """
    r = laws.check_order(r)
    zero = Fraction(zero)
    if not 0 <= zero < 1:
        raise ParameterError(f"zero = {zero}: expected a pole in [0, 1)")
    if r == 1:
        return (Fraction(1),)
    nums = chain_numerators(r)
    target = _poly_pow([-zero, Fraction(1)], r - 1)
    # unknowns a_0..a_{r-2}, lam: sum_{j<r-1} a_j N_j - lam target = -N_{r-1}, per power of z
    rows, rhs = [], []
    def coef(poly, k):
        return poly[k] if k < len(poly) else Fraction(0)

    for k in range(r):
        rows.append([coef(nums[j], k) for j in range(r - 1)] + [-coef(target, k)])
        rhs.append(-coef(nums[r - 1], k))
    sol = _solve_exact(rows, rhs)
    return tuple(sol[:r - 1]) + (Fraction(1),)


@lru_cache(maxsize=None)
def reach_factors(r, zero=DEFAULT_ZERO):
    """The reach factors c_1..c_{r-1} of the implicit inner layers: c_i = a_{i-1} / a_i of
    :func:`surface_coefficients`, as floats (each the double nearest the exact ratio).

    With every clamp inside its bounds, psi_{r-1} = sum_j (c_{j+1} ... c_{r-1}) x_j /
    tau^(r-1-j): the linear sliding variable whose motion has its r - 1 poles at ``zero``.

    Parameters
    ----------
    r : int
        The relative degree.
    zero : Fraction or int
        The pole, in [0, 1) (default 1/2).
    """
    a = surface_coefficients(r, zero)
    out = tuple(float(a[i - 1] / a[i]) for i in range(1, r))
    if not all(c > 0.0 for c in out):
        raise ParameterError(f"zero = {zero}: the reach factors {out} are not all positive "
                             f"for r = {r}")
    return out


def default_reach(r):
    """:func:`reach_factors` (r) at the default pole 1/2.

    Parameters
    ----------
    r : int
        The relative degree.
    """
    return reach_factors(laws.check_order(r))


@lru_cache(maxsize=None)
def shifted_numerators(r):
    """The numerators of :func:`chain_numerators` in powers of w = z - 1, scaled:
    S_j(w) = r! N_j(w + 1) / w^j, j = 0..r-1 (N_j has the factor (z - 1)^j), each with its
    r - j coefficients of w^0, w^1, ... as integer-valued floats (exact: every one is a
    positive integer below 2^53, and S_j(0) = r!), the table the C twin holds.

    Parameters
    ----------
    r : int
        The chain's length.
    """
    scale = math.factorial(r)
    out = []
    for j, poly in enumerate(chain_numerators(r)):
        shifted = [sum((c * math.comb(n, k) for n, c in enumerate(poly) if n >= k), Fraction(0))
                   for k in range(len(poly))]
        row = [c * scale for c in shifted[j:]] + [Fraction(0)] * (r - len(poly))
        if any(c != 0 for c in shifted[:j]) or len(row) != r - j or any(
                c.denominator != 1 or not 0 < c < 2 ** 53 for c in row):
            raise AssertionError(f"r! N_j(w + 1) / w^j is not exact for r = {r}, j = {j}")
        out.append(tuple(float(c) for c in row))
    return tuple(out)


def check_pole(pole):
    """The pole of the implicit law's linear regime: a finite number in [0, 1).

    Parameters
    ----------
    pole : float
    """
    pole = as_real("implicit_pole", pole)
    if not 0.0 <= pole < 1.0:
        raise ParameterError(f"implicit_pole = {pole!r}: expected a number in [0, 1) (the "
                             "pole of the implicit law's linear regime)")
    return pole


def reach_of_pole(r, pole):
    """The reach factors c_1..c_{r-1} that put the linear regime's r - 1 poles at ``pole``,
    in floating point: :func:`default_reach` at 1/2, elsewhere the condition of
    :func:`surface_coefficients` in powers of w = z - 1, which is triangular. With d = 1 - pole,
    ``sum_j a_j w^j S_j(w) = (w + d)^(r-1)`` (:func:`shifted_numerators`) gives, for
    k = 0..r-1, ``a_k = (C(r-1, k) d^(r-1-k) - sum_{j<k} a_j S_j[k-j]) / S_k[0]`` (a up to a
    factor, which the ratios drop), and ``c_i = a_{i-1} / a_i``. The C twin
    (``hosm_implicit_reach_of_pole``) does the same operations in the same order. Within
    4e-14 (relative) of :func:`reach_factors` for every pole k / 1000 in [0, 1), r <= 8.

    Parameters
    ----------
    r : int
        The relative degree, 1..8.
    pole : float
        In [0, 1) (:func:`check_pole`).
    """
    r = laws.check_order(r)
    pole = check_pole(pole)
    if pole == 0.5 or r == 1:
        return default_reach(r)
    s = shifted_numerators(r)
    d = 1.0 - pole
    dp = [1.0]
    for _ in range(1, r):
        dp.append(dp[-1] * d)
    a = []
    for k in range(r):
        acc = float(math.comb(r - 1, k)) * dp[r - 1 - k]
        for j in range(k):
            acc = acc - a[j] * s[j][k - j]
        a.append(acc / s[k][0])
    return tuple(a[i - 1] / a[i] for i in range(1, r))


def check_discretization(value):
    """The law's discretization: 0 explicit (eq. (3) / (4) as sampled), 1 implicit.

    Parameters
    ----------
    value : int or str
        0, 1, "explicit" or "implicit".
    """
    if isinstance(value, str):
        for code, name in DISCRETIZATION_NAMES.items():
            if value.lower() == name:
                return code
        raise ParameterError(f"law_discretization = {value!r}: expected 0 / 'explicit' or "
                             "1 / 'implicit'")
    if isinstance(value, bool) or value not in (EXPLICIT, IMPLICIT):
        raise ParameterError(f"law_discretization = {value!r}: expected 0 (explicit) or 1 "
                             "(implicit)")
    return int(value)


def check_input_gain(gain, discretization=IMPLICIT):
    """g_n, the nominal |d sigma^(r) / du| of the prediction: finite and >= 0, and > 0 for
    the implicit law (0 means "not given", which only the explicit law accepts).

    Parameters
    ----------
    gain : float
    discretization : int
        The law's discretization (:func:`check_discretization`).
    """
    gain = as_real("input_gain", gain)
    if discretization == IMPLICIT and not gain > 0.0:
        raise ParameterError(f"input_gain = {gain!r}: the implicit law (law_discretization = 1) "
                             "needs the nominal gain g_n > 0")
    if gain < 0.0:
        raise ParameterError(f"input_gain = {gain!r}: expected g_n >= 0 (0: not given)")
    return gain


def check_reach(reach, r):
    """c_1..c_{r-1} as a tuple of positive floats (None: :func:`default_reach`).

    Parameters
    ----------
    reach : sequence of float or None
    r : int
        The relative degree.
    """
    if reach is None:
        return default_reach(r)
    return positive_vector("reach", reach, r - 1)


def check_relaxation(kappa):
    """kappa in (0, 1]: the outer layer's landing psi(x^) = (1 - kappa) psi(x) (1: exact).

    Parameters
    ----------
    kappa : float
    """
    kappa = as_real("relaxation", kappa)
    if not 0.0 < kappa <= 1.0:
        raise ParameterError(f"relaxation = {kappa!r}: expected a number in (0, 1]")
    return kappa


# --- the prediction ----------------------------------------------------------------------------

def prediction(d, tau, gain):
    """The nominal chain sigma^(r) = g_n u stepped exactly over tau from ``d``, u held:
    ``(base, slope)`` with x^(u) = base + slope u.

    Parameters
    ----------
    d : sequence of float
        (sigma, ..., sigma^(r-1)) at t_k.
    tau : float
        The step [s], > 0.
    gain : float
        g_n > 0.

    Returns
    -------
    tuple of tuple
        base_j = d_j + sum_{m>j} d_m coef_{m-j}, slope_j = g_n coef_{r-j}, with
        coef_k = tau^k / k! (:func:`hosm_core.powers.ipow`, then the division).
    """
    r = len(d)
    coef = [ipow(tau, k) / math.factorial(k) for k in range(r + 1)]
    base = []
    for j in range(r):
        acc = d[j]
        for m in range(j + 1, r):
            acc += d[m] * coef[m - j]
        base.append(acc)
    return tuple(base), tuple(gain * coef[r - j] for j in range(r))


def reconstructed_top(d, prev_top, prev_w, tau, gain):
    """sigma^(r-1)(t_k) from sigma^(r-2) at t_k and t_{k-1} and the control held in between,
    through the nominal chain: Delta / tau + g_n w_{k-1} tau / 2 (exact for the chain
    sigma^(r) = g_n w; with sigma^(r) = h + g w the error is (h + (g - g_n) w) tau / 2).

    The implicit form of eq. (4) (``discrete_delta``): the law is given sigma .. sigma^(r-2).

    Parameters
    ----------
    d : sequence of float
        (sigma, ..., sigma^(r-2)) at t_k, r - 1 values.
    prev_top : float
        sigma^(r-2)(t_{k-1}) (the current value at the first sample: Delta = 0).
    prev_w : float
        The law's output held over [t_{k-1}, t_k) (0 at the first sample).
    tau, gain : float
        The step and g_n (signed: g_n sign(alpha)).
    """
    return (d[-1] - prev_top) / tau + 0.5 * (gain * prev_w) * tau


# --- the nested law ----------------------------------------------------------------------------

def nested_bounds(d, beta, p):
    """beta_i N_{i,r}(d), i = 1..r-1, of eq. (3): the bounds of the implicit inner layers,
    at the current sample.

    The sums are accumulated by :func:`hosm_core.laws.accumulate_n_sum` (M^p S with M the
    largest |sigma^(j)|^{1/(r-j)}), the operations of :func:`hosm_core.laws.nested_phi`, so
    N_{i,r} is the same double.

    Parameters
    ----------
    d : sequence of float
        (sigma, ..., sigma^(r-1)).
    beta : sequence of float
        beta_1..beta_{r-1} > 0.
    p : float
        The exponent parameter of eq. (3).
    """
    r = len(d)
    ppow, rows = laws.nested_powers(r, p)
    m = s = 0.0
    out = []
    for i in range(1, r):
        root, mpow, spow = rows[i]
        m, s = laws.accumulate_n_sum(m, s, root(abs(d[i - 1])), ppow)
        n = (m if mpow is None else mpow(m)) * spow(s) if m > 0.0 else 0.0
        out.append(beta[i - 1] * n)
    return tuple(out)


def nested_piece(base, slope, v, bounds, gains):
    """psi_{r-1}(x^(v)) of the implicit nested law, its slope in v and the affine piece around v.

    psi_0 = x_0, psi_i = x_i + clamp(k_i psi_{i-1}, -b_i, b_i) with x = base + slope v,
    k_i = c_i / tau, b_i = beta_i N_{i,r} at the current sample.

    Parameters
    ----------
    base, slope : sequence of float
        The prediction (:func:`prediction`).
    v : float
        The control, in the units of the prediction.
    bounds : sequence of float
        b_1..b_{r-1} >= 0 (:func:`nested_bounds`).
    gains : sequence of float
        k_1..k_{r-1} > 0.

    Returns
    -------
    tuple of float
        ``(psi, dpsi, left, right)``: psi_{r-1}, d psi_{r-1} / dv (>= slope_{r-1} > 0), and
        the interval [left, right] (+-inf where open) on which no clamp changes state, as
        computed from the affine forms at v.
    """
    psi = base[0] + slope[0] * v
    dpsi = slope[0]
    left, right = -math.inf, math.inf
    for i in range(1, len(base)):
        b = bounds[i - 1]
        k = gains[i - 1]
        y = k * psi
        dy = k * dpsi
        if not b > 0.0:  # clamp(y, 0, 0): 0 whatever y
            term = 0.0
            dterm = 0.0
        elif y > b:
            term = b
            dterm = 0.0
            if dy > 0.0:
                t = v - (y - b) / dy
                if t > left:
                    left = t
        elif y < -b:
            term = -b
            dterm = 0.0
            if dy > 0.0:
                t = v + (-b - y) / dy
                if t < right:
                    right = t
        else:
            term = y
            dterm = dy
            if dy > 0.0:
                t = v + (b - y) / dy
                if t < right:
                    right = t
                t = v - (y + b) / dy
                if t > left:
                    left = t
        psi = (base[i] + slope[i] * v) + term
        dpsi = slope[i] + dterm
    return psi, dpsi, left, right


def nested_value(base, slope, v, bounds, gains):
    """psi_{r-1}(x^(v)) alone (:func:`nested_piece`).

    Parameters
    ----------
    base, slope, v, bounds, gains
        As in :func:`nested_piece`.
    """
    return nested_piece(base, slope, v, bounds, gains)[0]


def implicit_nested_solve(d, tau, alpha, beta, p, gain, reach=None, relaxation=1.0):
    """The implicit nested law: ``(u, phi, evaluations)``.

    u solves u in -alpha Sign(psi(x^(u)) - (1 - kappa) psi(d)), psi of :func:`nested_piece`
    at the prediction of :func:`prediction` with the input g_n sign(alpha) u.

    The solver walks the affine pieces of the strictly increasing, continuous, piecewise
    affine F(v) = psi(x^(v)) - offset on v = u sign(alpha) in [-|alpha|, |alpha|], from v = 0:
    at each evaluated v it takes the root v* of the piece's affine form; if v* lies in the
    piece, that is the solution (clipped to +-|alpha| where F keeps its sign up to the end),
    else the piece is dropped from the bracket and the next v is v* (or the bracket's midpoint
    when v* is outside it). Deterministic, no tolerance: the answer is the root of the affine
    piece it lies in. At most :func:`max_evaluations` evaluations (2 r + 1); in exact
    arithmetic at most 2 r - 1, one per piece (each of the r - 1 clamps switches at most
    twice along v, its argument being nondecreasing in v).

    Parameters
    ----------
    d : sequence of float
        (sigma, ..., sigma^(r-1)) at t_k, finite.
    tau : float
        The step [s], > 0.
    alpha : float
        The control magnitude, nonzero (negative: d sigma^(r) / du < 0).
    beta : sequence of float
        beta_1..beta_{r-1} > 0.
    p : float
        The exponent parameter of eq. (3).
    gain : float
        g_n = |d sigma^(r) / du| of the prediction, > 0.
    reach : sequence of float, optional
        c_1..c_{r-1} > 0 (default :func:`default_reach`).
    relaxation : float
        kappa in (0, 1] (1: the predicted sliding variable lands on zero).

    Returns
    -------
    tuple
        (u, phi, evaluations): the control, psi_{r-1} at the predicted state x^(u), and the
        number of evaluations of psi the walk made.
    """
    r = len(d)
    reach = default_reach(r) if reach is None else reach
    mag = alpha if alpha > 0.0 else -alpha
    sgn = 1.0 if alpha > 0.0 else -1.0
    base, slope = prediction(d, tau, gain)
    bounds = nested_bounds(d, beta, p)
    gains = [c / tau for c in reach]
    offset = 0.0
    if relaxation != 1.0:
        offset = (1.0 - relaxation) * nested_piece(d, (0.0,) * r, 0.0, bounds, gains)[0]
    v, phi, n = _walk(base, slope, bounds, gains, offset, mag, max_evaluations(r))
    return sgn * v, phi, n


def _walk(base, slope, bounds, gains, offset, mag, budget):
    """The piece walk of :func:`implicit_nested_solve`: (v, psi at v, evaluations)."""
    lo, hi = -mag, mag
    v = 0.0
    n = 0
    while True:
        psi, dpsi, left, right = nested_piece(base, slope, v, bounds, gains)
        n += 1
        f = psi - offset
        if f == 0.0:
            return v, psi, n
        w = v - f / dpsi  # the root of this piece's affine form
        if f < 0.0:
            if w <= right:  # the root is in this piece (w > v >= left)
                if w >= mag:
                    return mag, psi + dpsi * (mag - v), n
                return w, psi + dpsi * (w - v), n
            if right >= mag:  # F < 0 up to the end
                return mag, psi + dpsi * (mag - v), n
            lo = right if right > lo else v
        else:
            if w >= left:
                if w <= -mag:
                    return -mag, psi + dpsi * (-mag - v), n
                return w, psi + dpsi * (w - v), n
            if left <= -mag:
                return -mag, psi + dpsi * (-mag - v), n
            hi = left if left < hi else v
        if n >= budget or not lo < hi:
            # rounding at a piece's end: the affine root, kept in the bracket
            w = lo if w < lo else (hi if w > hi else w)
            return w, psi + dpsi * (w - v), n
        v = w if lo < w < hi else 0.5 * (lo + hi)


def implicit_nested_law(d, tau, alpha, beta, p, gain, reach=None, relaxation=1.0):
    """The implicit nested law: ``(u, phi)`` (:func:`implicit_nested_solve`).

    Parameters
    ----------
    d, tau, alpha, beta, p, gain, reach, relaxation
        As in :func:`implicit_nested_solve`.
    """
    u, phi, _ = implicit_nested_solve(d, tau, alpha, beta, p, gain, reach, relaxation)
    return u, phi


# --- the quasi-continuous law --------------------------------------------------------------------

def qc_affine(d, base, slope, beta, gains):
    """The implicit quasi-continuous law's sliding variable at x^(v) as an affine function of v,
    with the multipliers and N_{r-1} at the current sample: ``(P, Q, N, phi_now)``.

    The recursion of [L05] with Psi_{i-1} w_i = phi_{i-1} w_i / N_{i-1} replaced by
    phi_{i-1} f_i, f_i = min(w_i / N_{i-1}, k_i) (k_i = c_i / tau; f_i = k_i where N_{i-1} = 0),
    w_i = beta_i N_{i-1}^{(r-i)/(r-i+1)}, N_i = |sigma^(i)| + w_i, all from ``d``; then
    phi_{r-1}(x^(v)) = P + Q v and phi_{r-1}(d) = phi_now.

    Parameters
    ----------
    d : sequence of float
        (sigma, ..., sigma^(r-1)).
    base, slope : sequence of float
        The prediction (:func:`prediction`).
    beta : sequence of float
        beta_1..beta_{r-1} > 0.
    gains : sequence of float
        k_1..k_{r-1} > 0.
    """
    r = len(d)
    pw = laws.qc_powers(r)
    now = d[0]
    n = abs(now)
    big_p = base[0]
    big_q = slope[0]
    for i in range(1, r):
        w = beta[i - 1] * pw[i](n)
        k = gains[i - 1]
        if n > 0.0:
            f = w / n
            if f > k:
                f = k
        else:
            f = k
        now = d[i] + f * now
        big_p = base[i] + f * big_p
        big_q = slope[i] + f * big_q
        n = abs(d[i]) + w
    return big_p, big_q, n, now


def implicit_qc_law(d, tau, alpha, beta, gain, reach=None, relaxation=1.0):
    """The implicit quasi-continuous law: ``(u, phi)``.

    u = -alpha sat((P + Q v - (1 - kappa) phi_now) / N), v = u sign(alpha), with the affine
    form of :func:`qc_affine` (Q > 0, N >= 0): the unique solution is closed-form,
    v = clip(-|alpha| (P - offset) / (N + |alpha| Q), -|alpha|, |alpha|); at N = 0 (the origin
    of the current sample) it is the landing P + Q v = offset.

    Parameters
    ----------
    d : sequence of float
        (sigma, ..., sigma^(r-1)) at t_k, finite.
    tau : float
        The step [s], > 0.
    alpha : float
        Nonzero.
    beta : sequence of float
        beta_1..beta_{r-1} > 0.
    gain : float
        g_n > 0.
    reach : sequence of float, optional
        c_1..c_{r-1} > 0 (default :func:`default_reach`).
    relaxation : float
        kappa in (0, 1].

    Returns
    -------
    tuple of float
        (u, phi): the control and phi_{r-1} at the predicted state.
    """
    r = len(d)
    reach = default_reach(r) if reach is None else reach
    mag = alpha if alpha > 0.0 else -alpha
    sgn = 1.0 if alpha > 0.0 else -1.0
    base, slope = prediction(d, tau, gain)
    gains = [c / tau for c in reach]
    big_p, big_q, n, now = qc_affine(d, base, slope, beta, gains)
    offset = (1.0 - relaxation) * now if relaxation != 1.0 else 0.0
    v = -mag * (big_p - offset) / (n + mag * big_q)
    if v > mag:
        v = mag
    elif v < -mag:
        v = -mag
    return sgn * v, big_p + big_q * v
