"""Levant's r-sliding control laws as pure functions of the derivative vector.

``d`` is always the tuple ``(sigma, sigma', ..., sigma^(r-1))`` of plain floats; the relative
degree ``r`` is ``len(d)`` for the continuous laws. Every function here is pure: no state, no
side effects, plain ``math`` on Python floats (the per-sample path of the FMU runs through them).
The fractional and integer powers are those of :mod:`hosm_core.powers` (square and cube roots
and multiplications where the exponent allows, ``x ** y`` otherwise), looked up once per
(r, p) in :func:`nested_powers` and :func:`qc_powers`.

References
----------
.. [L01] A. Levant, "Universal single-input-single-output (SISO) sliding-mode controllers with
   finite-time convergence", IEEE Trans. Automat. Contr. 46(9):1447-1451, 2001. Eqs. (3), (4).
.. [L05] A. Levant, "Quasi-continuous high-order sliding-mode controllers", IEEE Trans.
   Automat. Contr. 50(11):1812-1816, 2005.
"""
import math

from .errors import ParameterError
from .powers import power
from .validation import as_int, as_nonzero, as_positive, positive_vector

MAX_ORDER = 8

NESTED = 0
QUASI_CONTINUOUS = 1
LAW_NAMES = {NESTED: "nested", QUASI_CONTINUOUS: "quasi-continuous"}

#: Default beta_1..beta_{r-1} of the nested law, eq. (3). r = 2, 3, 4 are the paper's
#: tested controllers [L01]. r >= 5 (the paper gives none) come from this project's gain
#: search, ``python -m hosm.studies.gain_search``, on x^(r) = u + d, |d| <= 1, from the
#: homogeneous unit sphere of initial states (alpha scales with the bound of d):
#: r = 5 converged at alpha = 50..1000 (suggested 100; alpha = 30 diverges);
#: r = 6 at alpha = 300 and 1000 (suggested 1000; convergence takes 40 to 90 s);
#: r = 7: ratios beta_{i+1}/beta_i = 1.5, 3, 6, 12, 24 (doubling) from beta_1 = 0.05, and
#: alpha = 300 beta_6 (suggested 1.2e5 for |d| <= 1; 32/32 starts at 8e4 and 1.2e5,
#: 4e4 diverges); geometric beta (equal ratios) never converged at r = 7.
#: r = 8 is an unverified placeholder: no tested gain converged at a usable alpha (use the
#: quasi-continuous law there). docs/design/accuracy.md, "Gains for r >= 5".
NESTED_BETA = {
    1: (),
    2: (1.0,),
    3: (1.0, 2.0),
    4: (0.5, 1.0, 3.0),
    5: (0.3, 0.5, 1.5, 7.5),
    6: (0.2, 0.3, 0.5, 2.0, 10.0),
    7: (0.05, 0.075, 0.225, 1.35, 16.2, 388.8),
    8: (0.05, 0.1, 0.2, 0.3, 0.5, 2.5, 15.0),
}

#: Default beta_1..beta_{r-1} of the quasi-continuous law [L05]: r <= 4 as in
#: ``docs/literature.md`` (the paper's r = 2, 3, 4 numbers); r >= 5 from the gain search, all
#: geometric beta_i = b q^(i-1): r = 5 b = 0.25, q = 2 (converged at alpha = 10..1000,
#: suggested 50); r = 6 b = 0.15, q = 2 (alpha = 20..200, suggested 100); r = 7 b = 0.15,
#: q = 1.75 (alpha = 50..1000, suggested 300); r = 8 b = 0.1, q = 1.85 (alpha = 300..3000,
#: suggested 1000). ``hosm.studies.gain_search.SUGGESTED_ALPHA`` holds the suggestions.
QC_BETA = {
    1: (),
    2: (1.0,),
    3: (1.0, 2.0),
    4: (0.5, 1.0, 3.0),
    5: (0.25, 0.5, 1.0, 2.0),
    6: (0.15, 0.3, 0.6, 1.2, 2.4),
    7: (0.15, 0.2625, 0.4594, 0.8039, 1.4070, 2.4622),
    8: (0.1, 0.185, 0.3423, 0.6332, 1.1714, 2.1671, 4.0092),
}


def check_order(r):
    """``r`` as an int in 1..MAX_ORDER.

    Parameters
    ----------
    r : int
        The sliding order (relative degree).

    Raises
    ------
    ParameterError
        ``r`` outside 1..MAX_ORDER, naming it.
    """
    return as_int("r", r, 1, MAX_ORDER)


def check_law(law):
    """The law code: 0 nested (eq. (3) of [L01]), 1 quasi-continuous [L05].

    Parameters
    ----------
    law : int or str
        0, 1, or a name of :data:`LAWS`.
    """
    if isinstance(law, str):
        for code, name in LAW_NAMES.items():
            if law.lower().replace("_", "-") in (name, name.split("-")[0]):
                return code
        raise ParameterError(f"law = {law!r}: expected 0 / 'nested' or 1 / 'quasi-continuous'")
    return as_int("law", law, 0, 1)


def default_p(r):
    """The paper's default p = lcm(1, ..., r) for eq. (3) of [L01].

    Parameters
    ----------
    r : int
        The sliding order.
    """
    return math.lcm(*range(1, check_order(r) + 1))


def default_beta(r, law=NESTED):
    """Default beta_1..beta_{r-1} for relative degree ``r`` and ``law``: the paper's for r <= 4, the
    gain search's for r >= 5 (:mod:`hosm.studies.gain_search`).

    Parameters
    ----------
    r : int
        The sliding order.
    law : int
        0 nested, 1 quasi-continuous.
    """
    r = check_order(r)
    return (NESTED_BETA if check_law(law) == NESTED else QC_BETA)[r]


def check_beta(beta, r, law=NESTED):
    """``beta`` as a tuple of r - 1 positive floats (None or all-zero: the default).

    Parameters
    ----------
    beta : sequence of float or None
        beta_1 .. beta_{r-1}.
    r : int
        The sliding order.
    law : int
        0 nested, 1 quasi-continuous (chooses the default).
    """
    r = check_order(r)
    if beta is None:
        return default_beta(r, law)
    return positive_vector("beta", beta, r - 1)


def sign(x):
    """sign(x) as a float: 1.0, -1.0, or 0.0 at 0 (and for NaN).

    Parameters
    ----------
    x : float
    """
    return 1.0 if x > 0.0 else (-1.0 if x < 0.0 else 0.0)


_NESTED_POWERS = {}
_QC_POWERS = {}


def nested_powers(r, p):
    """The powers of eq. (3) for relative degree ``r`` and exponent ``p``, from
    :func:`hosm_core.powers.power` (computed once per (r, p)).

    Returns ``(b^p, rows)``: the function b -> b^p of the N-sums, and ``rows[i]`` for
    i = 1..r-1 the functions x -> x^(1/(r-i+1)) (of |sigma^(i-1)|), M -> M^(r-i) (None
    for M^1 = M, which needs no call) and S -> S^((r-i)/p) (``rows[0]`` is unused); eq. (4)
    adds x^(1/2) and S^(1/p), which are ``rows[r-1]``'s first entry and ``power(1, p)``.

    Parameters
    ----------
    r : int
        The relative degree.
    p : float
        The exponent parameter of eq. (3).
    """
    key = (r, p)
    found = _NESTED_POWERS.get(key)
    if found is None:
        rows = [None] + [(power(1, r - i + 1), power(r - i, 1) if r - i > 1 else None,
                          power(r - i, p)) for i in range(1, r)]
        found = _NESTED_POWERS[key] = (power(p, 1), rows)
    return found


def qc_powers(r):
    """x -> x^((r-i)/(r-i+1)) for i = 1..r-1 (index i; 0 unused), the powers of the
    quasi-continuous law [L05], from :func:`hosm_core.powers.power`.

    Parameters
    ----------
    r : int
        The relative degree.
    """
    found = _QC_POWERS.get(r)
    if found is None:
        found = _QC_POWERS[r] = [None] + [power(r - i, r - i + 1) for i in range(1, r)]
    return found


def accumulate_n_sum(m, s, b, ppow):
    """Add b^p to the sum M^p * S, kept as (M, S) with M = max b so that nothing overflows
    (|sigma^(j)|^{p/(r-j)} with p = 840 would overflow a float long before sigma does).

    Parameters
    ----------
    m, s : float
        The running maximum M and the scaled sum S (0, 0 before the first term).
    b : float
        The next term's base |sigma^(j)|^{1/(r-j)}, >= 0.
    ppow : callable
        x -> x^p.

    Returns
    -------
    tuple of float
        The updated (M, S).
    """
    if b > m:
        s = (s * ppow(m / b) if m > 0.0 else 0.0) + 1.0
        m = b
    elif m > 0.0:
        s += ppow(b / m)
    return m, s


def _nested_chain(d, beta, p, r):
    """phi_{len(d)-1,r} of eq. (3) and the running (M, S) of the N-sums (the steps of
    :func:`accumulate_n_sum` written inline: this runs at every sample)."""
    ppow, rows = _NESTED_POWERS.get((r, p)) or nested_powers(r, p)
    phi = d[0]
    m = s = 0.0
    for i in range(1, len(d)):
        root, mpow, spow = rows[i]
        b = root(abs(d[i - 1]))
        if b > m:
            s = (s * ppow(m / b) if m > 0.0 else 0.0) + 1.0
            m = b
        elif m > 0.0:
            s += ppow(b / m)
        n = (m if mpow is None else mpow(m)) * spow(s) if m > 0.0 else 0.0
        phi = d[i] + beta[i - 1] * n * (1.0 if phi > 0.0 else (-1.0 if phi < 0.0 else 0.0))
    return phi, m, s


def nested_phi(d, beta, p):
    """The last sliding variable phi_{r-1,r} of the nested law, eq. (3) of [L01].

    Parameters
    ----------
    d : sequence of float
        (sigma, sigma', ..., sigma^(r-1)), r = len(d) >= 1.
    beta : sequence of float
        beta_1 .. beta_{r-1} > 0.
    p : float
        Positive exponent parameter (the paper: lcm(1..r)).

    Returns
    -------
    float
        phi_{r-1,r}, where phi_{0,r} = sigma, phi_{i,r} = sigma^(i) + beta_i N_{i,r}
        sign(phi_{i-1,r}) and N_{i,r} = (sum_{j<i} |sigma^(j)|^{p/(r-j)})^{(r-i)/p}.
        The sums are evaluated as M^p S with M the largest |sigma^(j)|^{1/(r-j)}, so large
        p and large arguments do not overflow.
    """
    return _nested_chain(d, beta, p, len(d))[0]


def nested_law(d, alpha, beta, p):
    """The nested r-sliding controller, eq. (3) of [L01]: ``(u, phi)`` with
    u = -alpha sign(phi_{r-1,r}) and phi = phi_{r-1,r} (:func:`nested_phi`).

    Parameters
    ----------
    d : sequence of float
        (sigma, sigma', ..., sigma^(r-1)), r = len(d).
    alpha : float
        The control magnitude, nonzero.
    beta : sequence of float
        beta_1 .. beta_{r-1} > 0.
    p : float
        The exponent parameter, > 0.

    Returns
    -------
    tuple of float
        (u, phi).
    """
    phi = _nested_chain(d, beta, p, len(d))[0]
    return -alpha * (1.0 if phi > 0.0 else (-1.0 if phi < 0.0 else 0.0)), phi


def nested_control(d, alpha, beta, p):
    """The nested r-sliding controller u = -alpha sign(phi_{r-1,r}), eq. (3) of [L01].

    Parameters
    ----------
    d, alpha, beta, p
        As in :func:`nested_law`.

    Returns
    -------
    float
        u.
    """
    return nested_law(d, alpha, beta, p)[0]


def nested_discrete_phi(d, prev_top, tau, beta, p):
    """The switching function of the discrete-measurement modification, eq. (4) of [L01].

    Parameters
    ----------
    d : sequence of float
        (sigma_i, ..., sigma_i^(r-2)) at t_i: r - 1 values, r >= 2.
    prev_top : float
        sigma^(r-2) at the previous sample t_{i-1}.
    tau : float
        Sampling step (> 0).
    beta, p
        As in :func:`nested_phi` (beta has r - 1 entries).

    Returns
    -------
    float
        Delta sigma_i^(r-2) + beta_{r-1} tau N_{r-1,r}(d) sign(phi_{r-2,r}(d)).
    """
    r = len(d) + 1
    phi, m, s = _nested_chain(d, beta, p, r)
    ppow, rows = nested_powers(r, p)
    m, s = accumulate_n_sum(m, s, rows[r - 1][0](abs(d[r - 2])), ppow)
    n = m * power(1, p)(s) if m > 0.0 else 0.0
    return (d[r - 2] - prev_top) + beta[r - 2] * tau * n * sign(phi)


def nested_discrete_law(d, prev_top, tau, alpha, beta, p):
    """The nested controller with discrete measurements, eq. (4) of [L01]: ``(u, phi)``
    with u = -alpha sign(phi) and phi = :func:`nested_discrete_phi`.

    Parameters
    ----------
    d : sequence of float
        (sigma_i, ..., sigma_i^(r-2)) at t_i.
    prev_top : float
        sigma^(r-2) at the previous sample.
    tau : float
        The sampling step, > 0.
    alpha, beta, p
        As in :func:`nested_law`.

    Returns
    -------
    tuple of float
        (u, phi).
    """
    phi = nested_discrete_phi(d, prev_top, tau, beta, p)
    return -alpha * (1.0 if phi > 0.0 else (-1.0 if phi < 0.0 else 0.0)), phi


def qc_phi_n(d, beta):
    """(phi_{r-1}, N_{r-1}) of the quasi-continuous law [L05].

    phi_0 = sigma, N_0 = |sigma|, Psi_i = phi_i / N_i (0 where N_i = 0),
    phi_i = sigma^(i) + beta_i N_{i-1}^{(r-i)/(r-i+1)} Psi_{i-1},
    N_i = |sigma^(i)| + beta_i N_{i-1}^{(r-i)/(r-i+1)}.

    Parameters
    ----------
    d : sequence of float
        (sigma, sigma', ..., sigma^(r-1)).
    beta : sequence of float
        beta_1 .. beta_{r-1} > 0.

    Returns
    -------
    tuple of float
        (phi_{r-1}, N_{r-1}).
    """
    r = len(d)
    pw = _QC_POWERS.get(r) or qc_powers(r)
    phi = d[0]
    n = abs(phi)
    for i in range(1, r):
        w = beta[i - 1] * pw[i](n)
        psi = phi / n if n > 0.0 else 0.0
        phi = d[i] + w * psi
        n = abs(d[i]) + w
    return phi, n


def quasi_continuous_law(d, alpha, beta):
    """The quasi-continuous r-sliding controller [L05]: ``(u, phi_{r-1})`` with
    u = -alpha phi_{r-1}/N_{r-1}.

    Continuous everywhere except on the r-sliding set sigma = ... = sigma^(r-1) = 0, where
    u is defined here as 0.

    Parameters
    ----------
    d : sequence of float
        (sigma, sigma', ..., sigma^(r-1)).
    alpha : float
        The control magnitude, nonzero.
    beta : sequence of float
        beta_1 .. beta_{r-1} > 0.

    Returns
    -------
    tuple of float
        (u, phi_{r-1}).
    """
    phi, n = qc_phi_n(d, beta)
    return (-alpha * phi / n if n > 0.0 else 0.0), phi


def quasi_continuous_control(d, alpha, beta):
    """The quasi-continuous r-sliding controller u = -alpha phi_{r-1}/N_{r-1} [L05]
    (:func:`quasi_continuous_law`).

    Parameters
    ----------
    d, alpha, beta
        As in :func:`quasi_continuous_law`.

    Returns
    -------
    float
        u.
    """
    return quasi_continuous_law(d, alpha, beta)[0]


def check_alpha(alpha):
    """alpha, checked: finite and nonzero (negative where d sigma^(r)/du < 0).

    Parameters
    ----------
    alpha : float
        The control magnitude.
    """
    return as_nonzero("alpha", alpha)


def check_p(p, r):
    """p, checked: > 0 (None: lcm(1..r)).

    Parameters
    ----------
    p : float or None
        The exponent parameter of eq. (3).
    r : int
        The sliding order.
    """
    return float(default_p(r)) if p is None else as_positive("p", p)
