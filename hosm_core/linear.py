"""A linear plant x' = A x + B (u + d(t)), y = C x, exact under a zero-order hold of u.

Pure functions on plain floats (lists and tuples, no numpy in any path that a step takes),
written so that the C version (``fmu_src/LinearPlant/model.c``) performs the same IEEE
operations in the same order and gives the same doubles:

- :func:`expm`: the matrix exponential by scaling and squaring with a fixed Taylor degree;
- :func:`augmented_matrix`, :func:`zoh_rows`: the sampled-data transition over one step
  ``tau`` of the state, the held ``u`` and the sine terms of the disturbance, one exponential
  of an augmented matrix;
- :func:`output_rows`: the relative degree and the rows ``C A^j`` that give ``sigma^(j)``;
- :func:`sine_sum`: a sum of sines and its time derivatives (the disturbance, the reference);
- :func:`zoh_step`: one step;
- :class:`LinearPlant`: the stateful wrapper (the checks, the state, the step-size cache).

Every sum is an explicit loop that starts from ``0.0`` and adds in index order (never
``sum()``, which CPython 3.12 compensates), and every product is written in the order the
C code writes it.

References
----------
.. [H05] N. J. Higham, "The scaling and squaring method for the matrix exponential
   revisited", SIAM J. Matrix Anal. Appl. 26(4):1179-1193, 2005 (scaling and squaring).
.. [VL78] C. Van Loan, "Computing integrals involving the matrix exponential", IEEE Trans.
   Automat. Contr. 23(3):395-404, 1978 (integrals of e^(A s) from one augmented exponential).
.. [L01] A. Levant, IEEE Trans. Automat. Contr. 46(9):1447-1451, 2001 (the relative degree r
   of sigma and the r-sliding controllers that act on it).
"""
import math

from .errors import ParameterError, SimulationError
from .validation import as_int, as_nonnegative, as_real

MAX_ORDER = 8
"""The largest state dimension n."""
MAX_TERMS = 3
"""Sine terms in the disturbance and in the reference."""
TAYLOR_DEGREE = 18
"""Degree m of the Taylor polynomial of e^X used once ``||X||_1 <= 1`` (see :func:`expm`)."""
RELATIVE_DEGREE_RTOL = 1e-12
"""``C A^(j-1) B`` counts as zero when ``|C A^(j-1) B| <= RTOL |C| |A|^(j-1) |B|``."""
CACHED_STEPS = 8
"""Step sizes whose transition rows are kept (see :class:`LinearPlant`)."""


# --- small dense linear algebra on lists ------------------------------------------------------

def matmul(X, Y):
    """``X Y`` for square lists of rows; each entry summed over k = 0.. from 0.0.

    Parameters
    ----------
    X, Y : list of list of float
        Square matrices of one size, as lists of rows.
    """
    n = len(X)
    cols = [[Y[k][j] for k in range(n)] for j in range(n)]
    out = []
    for row in X:
        r = []
        for col in cols:
            acc = 0.0
            for a, b in zip(row, col):
                acc += a * b
            r.append(acc)
        out.append(r)
    return out


def one_norm(X):
    """``max_j sum_i |X_ij|`` (each column summed over i = 0.. from 0.0).

    Parameters
    ----------
    X : list of list of float
        A square matrix as a list of rows.
    """
    n = len(X)
    best = 0.0
    for j in range(n):
        acc = 0.0
        for i in range(n):
            acc += abs(X[i][j])
        if acc > best or acc != acc:
            best = acc
    return best


def row_times(c, A):
    """The row vector ``c A`` (entry k summed over i = 0.. from 0.0): the rows ``C A^j`` of
    the relative degree and of the observability bound are built by it, in this order of
    summation (the C model's ``lp_row_times`` sums alike, so both find the same degree).

    Parameters
    ----------
    c : list of float
        A row vector of length n.
    A : list of list of float
        An n x n matrix as a list of rows.
    """
    n = len(c)
    out = []
    for k in range(n):
        acc = 0.0
        for i in range(n):
            acc += c[i] * A[i][k]
        out.append(acc)
    return out


def dot(a, b):
    """``sum_i a_i b_i`` from 0.0 in index order.

    Parameters
    ----------
    a, b : sequence of float
        Vectors of one length.
    """
    acc = 0.0
    for p, q in zip(a, b):
        acc += p * q
    return acc


def expm(X):
    """The matrix exponential e^X by scaling and squaring with a Taylor polynomial.

    With ``s >= 0`` the least integer such that ``||X||_1 2^-s <= 1`` and ``Y = 2^-s X``
    (``math.ldexp``, exact), the Taylor polynomial of degree ``m = 18`` in Horner form,
    ``T <- I + Y T / k`` for ``k = m, m-1, ..., 1`` from ``T = I``, is squared ``s`` times.
    The truncation error for ``||Y||_1 <= 1`` is at most ``e / 19! = 2.2e-17`` relative, below
    the rounding unit; the rounding errors are those of the ``m + s`` matrix products ([H05]
    analyses the same scheme with a Pade approximant instead: the degree there saves products,
    the accuracy is the same). ``tests/test_linear_plant.py`` holds it to scipy.linalg.expm.

    Parameters
    ----------
    X : list of list of float
        A square matrix with finite entries (N <= 15 in use).

    Returns
    -------
    list of list of float

    Raises
    ------
    ValueError
        If ``||X||_1`` is not finite.
    """
    n = len(X)
    norm = one_norm(X)
    if not norm - norm == 0.0:
        raise ValueError(f"||X||_1 = {norm!r}: expected a finite norm")
    s = 0
    while norm > 1.0:
        norm = norm * 0.5
        s += 1
    Y = [[math.ldexp(x, -s) for x in row] for row in X]
    T = [[1.0 if i == j else 0.0 for j in range(n)] for i in range(n)]
    for k in range(TAYLOR_DEGREE, 0, -1):
        P = matmul(Y, T)
        T = [[P[i][j] / k + (1.0 if i == j else 0.0) for j in range(n)] for i in range(n)]
    for _ in range(s):
        T = matmul(T, T)
    return T


# --- the sampled-data system -------------------------------------------------------------------

def augmented_matrix(A, B, frequencies, tau):
    """``M tau`` for the augmented state ``z = (x, u, p_1, q_1, ..., p_m, q_m)``.

    ``x' = A x + B u + B (p_1 + ... + p_m)``, ``u' = 0`` (held), and each sine term of the
    disturbance an oscillator ``p' = w q``, ``q' = -w p``, so that ``p(t) = a sin(w t + phi)``
    when ``p = a sin(theta)``, ``q = a cos(theta)`` at the step's start (``theta = w t +
    phi``). Over one step ``z(t + tau) = e^(M tau) z(t)`` exactly ([VL78]): the top rows of
    the exponential hold ``Phi = e^(A tau)``, ``Gamma = int_0^tau e^(A s) ds B`` and the forced
    responses to the two oscillator components.

    Parameters
    ----------
    A : list of list of float
        n x n.
    B : sequence of float
        n.
    frequencies : sequence of float
        ``w_k`` of the disturbance terms that are present (amplitude != 0).
    tau : float
        The step (s).

    Returns
    -------
    list of list of float
        ``N x N`` with ``N = n + 1 + 2 m``, each entry ``M_ij * tau``.
    """
    n, m = len(A), len(frequencies)
    N = n + 1 + 2 * m
    M = [[0.0] * N for _ in range(N)]
    for i in range(n):
        for j in range(n):
            M[i][j] = A[i][j]
        M[i][n] = B[i]
        for k in range(m):
            M[i][n + 1 + 2 * k] = B[i]
    for k, w in enumerate(frequencies):
        p = n + 1 + 2 * k
        M[p][p + 1] = w
        M[p + 1][p] = -w
    return [[M[i][j] * tau for j in range(N)] for i in range(N)]


def zoh_rows(A, B, frequencies, tau):
    """The first n rows of ``e^(M tau)`` (:func:`augmented_matrix`): ``x(t + tau) = E z(t)``.

    Parameters
    ----------
    A : sequence of sequence of float
        The n x n system matrix.
    B : sequence of float
        The input vector (n entries).
    frequencies : sequence of float
        The angular frequencies ``w_k >= 0`` of the disturbance's sine terms.
    tau : float
        The step [s], > 0.

    Raises
    ------
    SimulationError
        If ``M tau`` has a non-finite norm or its exponential overflows.
    """
    Mt = augmented_matrix(A, B, frequencies, tau)
    norm = one_norm(Mt)
    if not norm - norm == 0.0:
        raise SimulationError(f"tau = {tau!r}: ||[A, B; 0, 0]|| tau = {norm!r}: expected a "
                              "finite norm (a smaller step)")
    E = expm(Mt)
    n = len(A)
    rows = tuple(tuple(E[i]) for i in range(n))
    for row in rows:
        for e in row:
            if not e - e == 0.0:
                raise SimulationError(f"tau = {tau!r}: e^(A tau) overflows (the plant grows by "
                                      "more than 1e308 over one step): expected a smaller step")
    return rows


def output_rows(A, B, C):
    """The relative degree r of ``y = C x`` and the rows ``C A^j``, ``j = 0..r``.

    ``y^(j) = C A^j x`` for ``j < r`` and ``y^(r) = C A^r x + C A^(r-1) B (u + d)``, where r is
    the least ``j`` with ``C A^(j-1) B != 0`` ([L01]: the derivative of sigma in which u
    appears). A product counts as zero when ``|C A^(j-1) B| <= 1e-12 |C| |A|^(j-1) |B|``
    (absolute values entrywise): the rounding error of the product is below ``8 n eps`` of that
    bound (``1.4e-14`` for n = 8), so exact zeros computed in floating point stay zero, and a
    true coupling below 1e-12 of the bound is treated as none.

    Parameters
    ----------
    A : sequence of sequence of float
        The n x n system matrix.
    B : sequence of float
        The input vector.
    C : sequence of float
        The output row.

    Returns
    -------
    r : int
        1..n.
    rows : tuple of tuple of float
        ``C A^j`` for ``j = 0..r``.
    gain : float
        ``C A^(r-1) B``, the factor of u in ``y^(r)``.

    Raises
    ------
    ParameterError
        If ``C A^(j-1) B`` counts as zero for every ``j = 1..n`` (u does not reach y), or a
        product is not finite.
    """
    n = len(A)
    absA = [[abs(a) for a in row] for row in A]
    absB = [abs(b) for b in B]
    row, arow = list(C), [abs(c) for c in C]
    rows = [tuple(row)]
    for j in range(n):
        g, bound = dot(row, B), dot(arow, absB)
        if not (g - g == 0.0 and bound - bound == 0.0):
            raise ParameterError(f"C A^{j} B = {g!r} (|C| |A|^{j} |B| = {bound!r}): expected "
                                 "finite numbers (the entries of A are too large)")
        row = row_times(row, A)
        rows.append(tuple(row))
        if abs(g) > RELATIVE_DEGREE_RTOL * bound:
            return j + 1, tuple(rows), g
        arow = row_times(arow, absA)
    raise ParameterError(f"C A^(j-1) B = 0 for j = 1..{n}: u does not reach y (the transfer "
                         "function C (sI - A)^-1 B is zero); expected a relative degree in "
                         f"1..{n}")


def sine_sum(terms, t, order):
    """``f^(j)(t)``, ``j = 0..order``, of ``f(t) = sum_k a_k sin(w_k t + phi_k)``.

    ``f^(j) = sum_k a_k w_k^j s_j(w_k t + phi_k)`` with ``s_j`` = sin, cos, -sin, -cos for
    ``j mod 4 = 0, 1, 2, 3`` (no ``j pi / 2`` added to the argument). Terms with ``a_k = 0``
    are skipped; ``w_k^j`` is a running product.

    Parameters
    ----------
    terms : sequence of (float, float, float)
        ``(a_k, w_k, phi_k)``.
    t : float
    order : int

    Returns
    -------
    list of float
    """
    out = [0.0] * (order + 1)
    for a, w, phi in terms:
        if a == 0.0:
            continue
        arg = w * t + phi
        s, c = math.sin(arg), math.cos(arg)
        cycle = (s, c, -s, -c)
        pw = 1.0
        for j in range(order + 1):
            out[j] += a * pw * cycle[j & 3]
            pw *= w
    return out


def zoh_step(E, x, u, terms, t):
    """``x(t + tau) = E z(t)``, ``z = (x, u, a_k sin(theta_k), a_k cos(theta_k), ...)``.

    Parameters
    ----------
    E : sequence of sequence of float
        :func:`zoh_rows` for this step's ``tau`` and the frequencies of ``terms``.
    x : sequence of float
        The state at ``t``.
    u : float
        The input held over ``[t, t + tau)``.
    terms : sequence of (float, float, float)
        The disturbance terms with ``a_k != 0``, ``theta_k = w_k t + phi_k``.
    t : float
        The step's start (s).

    Returns
    -------
    tuple of float
    """
    z = list(x)
    z.append(u)
    for a, w, phi in terms:
        arg = w * t + phi
        z.append(a * math.sin(arg))
        z.append(a * math.cos(arg))
    out = []
    for row in E:
        acc = 0.0
        for e, q in zip(row, z):
            acc += e * q
        out.append(acc)
    return tuple(out)


# --- the stateful plant ------------------------------------------------------------------------

def _terms(kind, terms):
    """Checked ``(amplitude, frequency, phase)`` triples named ``<kind>_amplitude_<k>``..."""
    out = []
    for k, (a, w, phi) in enumerate(terms, start=1):
        a = as_real(f"{kind}_amplitude_{k}", a)
        w = as_nonnegative(f"{kind}_frequency_{k}", w)
        phi = as_real(f"{kind}_phase_{k}", phi)
        out.append((a, w, phi))
    return tuple(out)


class LinearPlant:
    """``x' = A x + B (u + d(t))``, ``y = C x``, ``sigma = y - y_ref(t)``; exact under ZOH.

    ``d`` and ``y_ref`` are sums of up to :data:`MAX_TERMS` sines ``a sin(w t + phi)``.
    A step from ``t`` over ``tau`` is :func:`zoh_step` with the rows :func:`zoh_rows` of that
    ``tau``, computed at the first step of that size (FMI 2.0 gives the step size only to
    ``fmi2DoStep``) and kept for the last :data:`CACHED_STEPS` sizes, so a master that varies
    the step gets the exact transition of every step it takes; the values never depend on what
    is cached.

    Parameters
    ----------
    A : sequence of sequence of float
        n x n, n = 1..8.
    B, C, x0 : sequence of float
        n each.
    disturbance, reference : sequence of (float, float, float)
        ``(a_k, w_k >= 0, phi_k)``.

    Raises
    ------
    ParameterError
        On a bad order, a non-finite entry, a negative frequency, ``B = 0``, ``C = 0`` or no
        relative degree; each message names the FMU parameter (``A_2_3``, ``B_1``, ...).

    References
    ----------
    [VL78] for the step, [L01] for sigma and its derivatives.
    """

    def __init__(self, A, B, C, x0=None, disturbance=(), reference=()):
        n = as_int("n", len(A), 1, MAX_ORDER)
        self.n = n
        self.A = tuple(tuple(as_real(f"A_{i + 1}_{j + 1}", A[i][j]) for j in range(n))
                       for i in range(n))
        self.B = tuple(as_real(f"B_{i + 1}", B[i]) for i in range(n))
        self.C = tuple(as_real(f"C_{i + 1}", C[i]) for i in range(n))
        x0 = [0.0] * n if x0 is None else x0
        self.x0 = tuple(as_real(f"x0_{i + 1}", x0[i]) for i in range(n))
        dist = _terms("d", disturbance)
        self.reference = _terms("ref", reference)
        if all(b == 0.0 for b in self.B):
            raise ParameterError(f"B = 0 (B_1..B_{n} all zero, n = {n}): expected a nonzero "
                                 "input vector B")
        if all(c == 0.0 for c in self.C):
            raise ParameterError(f"C = 0 (C_1..C_{n} all zero, n = {n}): expected a nonzero "
                                 "output row C")
        self.r, self.rows, self.gain = output_rows(self.A, self.B, self.C)
        self.disturbance = tuple(term for term in dist if term[0] != 0.0)
        self._frequencies = tuple(w for _, w, _ in self.disturbance)
        self._cache = {}
        self.reset()

    def reset(self):
        """Back to ``t = 0``, ``x = x0`` and a held u of 0."""
        self.t = 0.0
        self.x = self.x0
        self.u = 0.0  # the held u of the last step (0 before the first)

    def transition(self, tau):
        """:func:`zoh_rows` of this plant for ``tau`` (cached).

        Parameters
        ----------
        tau : float
            The step [s], > 0.
        """
        E = self._cache.get(tau)
        if E is None:
            E = zoh_rows(self.A, self.B, self._frequencies, tau)
            if len(self._cache) >= CACHED_STEPS:
                del self._cache[next(iter(self._cache))]
            self._cache[tau] = E
        return E

    def advance(self, u, tau, t=None):
        """Advance over ``[t, t + tau)`` with ``u`` held (trusted: a finite float, tau > 0).

        Parameters
        ----------
        u : float
            The input held over the step.
        tau : float
            The step [s].
        t : float, optional
            The start of the step (default: the plant's own time).

        Returns
        -------
        tuple of float
            The state at ``t + tau``.
        """
        t = self.t if t is None else t
        x = zoh_step(self.transition(tau), self.x, u, self.disturbance, t)
        t_end = t + tau
        for q in x:
            if not q - q == 0.0:
                raise SimulationError(f"state x became non-finite at t = {t_end!r} (u = "
                                      f"{u!r}): the plant left the doubles")
        self.x, self.u, self.t = x, u, t_end
        return x

    def sigma(self):
        """``sigma^(j)``, ``j = 0..r``, at the current time: ``C A^j x - y_ref^(j)`` for
        ``j < r`` and ``C A^r x + C A^(r-1) B (u + d) - y_ref^(r)`` with the held u."""
        r, x, t = self.r, self.x, self.t
        ref = sine_sum(self.reference, t, r)
        out = [dot(self.rows[j], x) - ref[j] for j in range(r)]
        d = sine_sum(self.disturbance, t, 0)[0]
        out.append(dot(self.rows[r], x) + self.gain * (self.u + d) - ref[r])
        return out
