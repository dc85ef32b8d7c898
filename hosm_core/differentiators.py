"""Robust exact differentiators: Levant's first-order one, eq. (5), and the arbitrary-order one.

Two objects, each a thin stateful wrapper around a pure step function:

* :class:`RobustExactDifferentiator` -- the arbitrary-order differentiator of order ``n``
  (1..7) in its non-recursive form (Levant 2003), discretized by explicit Euler or by the
  Taylor-corrected scheme of Livne & Levant (2014) (step function :func:`nonrecursive_step`),
  or by implicit Euler with bias-free outputs (:mod:`hosm_core.implicit_differentiator`: step function
  :func:`~hosm_core.implicit_differentiator.implicit_step`, outputs :func:`~hosm_core.implicit_differentiator.implicit_outputs`,
  root finder :func:`~hosm_core.implicit_differentiator.implicit_root`; after Seeber 2024); optionally with a
  known input ``w`` (:mod:`hosm_core.known_input`).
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

import numpy as np

from .errors import ParameterError, SimulationError
from .gains import (  # noqa: F401
    DEFAULT_GAINS,
    MAX_ORDER,
    first_order_gains,
    implicit_scale,
    nonrecursive_gains,
)
from .implicit_differentiator import (  # noqa: F401
    IMPLICIT_MAX_ITER,
    implicit_output_weights,
    implicit_outputs,
    implicit_root,
    implicit_step,
)
from .known_input import (  # noqa: F401
    KnownInput,
    SplitStep,
    check_input,
    check_turn,
    hold_input,
    input_degree_of,
    known_input_terms,
    known_input_weights,
    zoh_weights,
)
from .powers import rpow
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
"""Implicit Euler with bias-free outputs (:func:`~hosm_core.implicit_differentiator.implicit_step`,
:func:`~hosm_core.implicit_differentiator.implicit_outputs`)."""

_DISCRETIZATIONS = (EULER, TAYLOR, IMPLICIT, "euler", "taylor", "implicit")
_CODES = {EULER: EULER, TAYLOR: TAYLOR, IMPLICIT: IMPLICIT, "euler": EULER, "taylor": TAYLOR,
          "implicit": IMPLICIT}
#: discretization code -> its name
DISCRETIZATION_NAMES = {EULER: "EULER", TAYLOR: "TAYLOR", IMPLICIT: "IMPLICIT"}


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




def nonrecursive_step(z, f, tau, k, c=None, w=0.0, b=None):
    """One step of the non-recursive arbitrary-order differentiator (pure function).

    With ``e = z_0 - f`` (Levant 2003 [3], non-recursive form)::

        v_i = -k_i |e|^((n-i)/(n+1)) sign(e) + z_{i+1},   i = 0..n-1
        v_n = -k_n sign(e) + w

    and ``k_i = lt_{n-i} L^((i+1)/(n+1))``. Explicit Euler sets
    ``z_i(k+1) = z_i(k) + tau v_i(k)``; the Livne-Levant scheme [4] adds
    ``sum_{j=2}^{n-i} tau^j / j! z_{i+j}(k)``. A known input ``w``, the known part of
    ``f^(n+1)`` held over the step, is integrated exactly (zero-order hold): it adds
    ``w b_i`` with ``b_i = tau^(n+1-i) / (n+1-i)!`` to each ``z_i``
    (:func:`~hosm_core.known_input.zoh_weights`), the
    last operation on each ``z_i``. A known part of a lower derivative ``f^(m)``, ``m <= n``,
    held over each step, enters as its jump at the step's start: ``w`` is then that jump and
    ``b = zoh_weights(tau, m, n)`` (``b_i = tau^(m-i) / (m-i)!``, ``i = 0..m``).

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
    w : float
        The known input over the step (0: none, and the arithmetic is that of no input).
    b : sequence of float or None
        Its weights, :func:`~hosm_core.known_input.zoh_weights`; None:
        ``zoh_weights(tau, n + 1, n)``.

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
    a = r * s  # |e|^((n-i)/(n+1)) sign(e), starting at i = n-1
    for i in range(n - 1, -1, -1):
        zi = z[i] + tau * (z[i + 1] - k[i] * a)
        if c is not None:
            for j in range(2, n - i + 1):
                zi += c[j] * z[i + j]
        new[i] = zi
        a *= r
    if w:
        if b is None:
            b = zoh_weights(tau, n + 1, n)
        for i in range(len(b)):
            new[i] += w * b[i]
    return new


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




class RobustExactDifferentiator(SplitStep):
    """Arbitrary-order robust exact differentiator of order n (1..7), non-recursive form.

    Dynamics (Levant 2003 [3]), with ``e = z_0 - f`` and ``L`` a Lipschitz constant of
    ``f^(n)``::

        z_i' = -lt_{n-i} L^((i+1)/(n+1)) |e|^((n-i)/(n+1)) sign(e) + z_{i+1},  i = 0..n-1
        z_n' = -lt_0 L sign(e) + w

    ``z_i`` estimates ``f^(i)``. Without noise the estimates are exact after a finite time in
    continuous time; with sampling step ``tau`` the Taylor scheme [4] gives
    ``|z_i - f^(i)| <= nu_i L tau^(n+1-i)`` and with noise ``|f - f_0| <= eps``
    ``|z_i - f_0^(i)| <= mu_i L^(i/(n+1)) eps^((n+1-i)/(n+1))``.

    **A known input** (``input_degree = m``): ``w``, the known part of ``f^(m)``, held over each
    step (for ``m = n + 1``, the default of a controller's differentiator of order ``r - 1``,
    it is the ``w`` of the last equation above; for ``m <= n`` it enters ``z_m`` as a jump at
    each step's start). Then ``L`` needs to bound only the unknown part of ``f^(n+1)``
    (docs/design/known-input.md). Each scheme integrates ``w`` exactly: the explicit ones by
    the zero-order hold (:func:`~hosm_core.known_input.zoh_weights`), the implicit one in its
    solve and its outputs (:func:`~hosm_core.known_input.known_input_weights`). With ``w = 0``
    every double is the one without an input.

    Parameters
    ----------
    order : int
        ``n``, 1..7.
    lipschitz : float
        ``L > 0``, a bound on ``|f^(n+1)|`` (units of f per s^(n+1)); with a known input, on
        its unknown part.
    discretization : {TAYLOR, EULER, IMPLICIT, "taylor", "euler", "implicit"}
        ``TAYLOR`` (default) is the Livne-Levant scheme that keeps the ``tau^(n+1-i)`` law;
        ``EULER`` is explicit Euler, whose ``z_i`` (``1 <= i <= n-1``) carry an ``O(tau)``
        bias of about ``i tau/2 f^(i+1)``. ``IMPLICIT`` is implicit Euler
        (:func:`~hosm_core.implicit_differentiator.implicit_step`) with the outputs
        ``y_i = sum_j A_ij tau^(j-i) z_j`` (:func:`~hosm_core.implicit_differentiator.implicit_outputs`): it
        keeps the ``tau^(n+1-i)`` law, and on signals with
        ``|f^(n+1)| <= lt_0 L`` it stays on the sliding set once there, so the outputs are
        the derivatives of the polynomial through the last ``n + 1`` samples, with no
        switching: exact on polynomials of degree ``<= n`` (Seeber 2024 [5]). Its estimates
        at ``t_k`` use ``f(t_k)``; it assumes a constant step for that exactness.
    gains : sequence of float, optional
        ``lt_0, ..., lt_n`` (n+1 positive numbers); default ``DEFAULT_GAINS[order]``.
    input_degree : int or None
        ``m`` in 1..n+1: the differentiator takes a known input ``w``, the known part of
        ``f^(m)`` (:meth:`hold`); None or 0 (default): none.

    Attributes
    ----------
    order : int
    lipschitz : float
    discretization : int
        ``EULER``, ``TAYLOR`` or ``IMPLICIT``.
    gains : tuple of float
        ``lt_0, ..., lt_n``.
    input_degree : int or None
        ``m``, or None without a known input.

    References
    ----------
    .. [3] A. Levant, Int. J. Control 76(9/10):924-941, 2003.
    .. [4] M. Livne and A. Levant, Automatica 50(8):2007-2014, 2014.
    .. [5] R. Seeber, arXiv:2404.02770, 2024.
    """

    def __init__(self, order, lipschitz, discretization=TAYLOR, gains=None, input_degree=None):
        n = as_int("order", order, 1, MAX_ORDER)
        lip = as_positive("lipschitz", lipschitz)
        code = discretization_code(discretization)
        lt = DEFAULT_GAINS[n] if gains is None else positive_vector("gains", gains, n + 1)
        degree = input_degree_of(input_degree, n)
        self.order = n
        self.lipschitz = lip
        self.discretization = code
        self.gains = tuple(float(g) for g in lt)
        self.input_degree = degree
        self._known = None if degree is None else KnownInput(n, degree)
        self._k = nonrecursive_gains(lt, lip)
        self._tau = None
        self._c = None
        self._w = None
        self.reset()

    def reset(self):
        """Forget the state: the next :meth:`update` sets ``z_0 = f`` and ``z_i = 0``; no
        known input held."""
        self._z = [0.0] * (self.order + 1)
        self._h = 0.0  # IMPLICIT: the step to the next sample, given with the last one
        self._initialised = False
        self._pending = None  # (f, tau) between estimate() and hold()
        if self._known is not None:
            self._known.reset()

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

    def update(self, f, tau, w=0.0):
        """Absorb the sample ``f(t_k)``, hold the known input ``w`` over the step and advance
        to ``t_{k+1} = t_k + tau``.

        Parameters
        ----------
        f : float
            The (noisy) measurement at ``t_k``; must be finite.
        tau : float
            Step to the next sample, ``> 0`` (s).
        w : float
            The known part of ``f^(m)`` held over ``[t_k, t_k + tau)`` (``m`` =
            :attr:`input_degree`); must be finite, and 0 without a known input.

        Returns
        -------
        tuple of float
            The estimates of ``f, f', ..., f^(n)`` at ``t_k``, which do not depend on this
            ``w`` (:meth:`estimate`). ``EULER``, ``TAYLOR``: ``(z_0(k), ..., z_n(k))``, the
            state before this sample is absorbed. ``IMPLICIT``: the outputs ``y_i(k)`` of the
            state after the implicit step from ``t_{k-1}`` to ``t_k``, which absorbs
            ``f(t_k)`` with the step ``tau`` of the previous call. On the first call after
            :meth:`reset`, ``z_0(k)`` is first set to ``f`` (and the other states to 0).

        Raises
        ------
        MeasurementError
            If ``f`` or ``w`` is NaN or infinite (the state is left unchanged).
        ParameterError
            If ``tau`` is not a finite number ``> 0``, or ``w != 0`` without a known input
            (the state is left unchanged).
        """
        f, tau = check_sample(f, tau)
        w = check_input(w, self.input_degree)
        return self.advance(f, tau, w)

    def estimate(self, f, tau):
        """The first half of :meth:`advance`: absorb ``f(t_k)`` and return the estimates at
        ``t_k``; :meth:`hold` must follow before the next sample.

        For a caller whose known input over the coming step depends on these estimates (a
        controller feeding back ``g_n u``): the estimates use the known input up to ``t_k``,
        never the one held next. Trusted arguments, as :meth:`advance`.

        Parameters
        ----------
        f : float
            The sample f(t_k), finite.
        tau : float
            The step to the next sample [s], > 0.

        Returns
        -------
        tuple of float
            The estimates of ``f, ..., f^(n)`` at ``t_k`` (see :meth:`update`).

        Raises
        ------
        SimulationError
            If the previous sample was not held (:meth:`hold`).
        """
        check_turn(self._pending, f)
        if self.discretization == IMPLICIT:
            if tau != self._h:
                self._check_implicit_step(tau)
            known = None
            if self._initialised:
                h = self._h
                big_w = 0.0
                if self._known is not None:
                    big_w, known = self._known.implicit_terms(h)
                z = implicit_step(self._z, f, h, self.gains, self.lipschitz, big_w)
            else:
                h = tau
                z = [f] + [0.0] * self.order
                self._initialised = True
            self._z = z
            self._h = tau
            self._pending = (f, tau)
            return implicit_outputs(z, self._weights(h), known)
        if not self._initialised:
            self._z = [f] + [0.0] * self.order
            self._initialised = True
        self._pending = (f, tau)
        return tuple(self._z)

    def hold(self, w=0.0):
        """The second half of :meth:`advance`: hold the known input ``w`` over the step begun
        by :meth:`estimate` and advance the state to the next sample.

        Explicit schemes: :func:`nonrecursive_step` from ``z(k)`` with ``f(t_k)`` and ``w``
        (its zero-order hold). Implicit: ``w`` is kept for the next implicit step (which
        integrates over the step it is held). Trusted argument.

        Parameters
        ----------
        w : float
            The known part of ``f^(m)`` over ``[t_k, t_k + tau)``, finite (0 without a known
            input).

        Raises
        ------
        SimulationError
            If no sample awaits its hold (:meth:`estimate` first).
        ParameterError
            If ``w != 0`` and the differentiator takes no known input.
        """
        known = self._known
        f, tau = hold_input(self._pending, known, w)
        self._pending = None
        if self.discretization == IMPLICIT:
            return
        dw, b = known.zoh(tau) if known is not None else (0.0, None)
        self._z = nonrecursive_step(self._z, f, tau, self._k,
                                    self._c if tau == self._tau else self._taylor(tau), dw, b)

    def _held(self):
        return [] if self._known is None else list(self._known.values)

    @property
    def state(self):
        """A copy of the state: ``[z_0, ..., z_n, initialised]`` (the flag as 0.0 or 1.0).

        ``IMPLICIT`` keeps one more value before the flag: ``[z_0, ..., z_n, tau, flag]``,
        ``tau`` being the step given with the last sample (0.0 before the first). With a known
        input the held values ``v_0..v_n`` (:class:`~hosm_core.known_input.KnownInput`) come
        before the flag:
        ``[z_0, ..., z_n, (tau,) v_0, ..., v_n, flag]``. Between :meth:`estimate` and
        :meth:`hold` there is no state to save (SimulationError).
        """
        if self._pending is not None:
            raise SimulationError("state between estimate() and hold(): expected the sample "
                                  "held first")
        extra = [self._h] if self.discretization == IMPLICIT else []
        return np.array(self._z + extra + self._held() + [1.0 if self._initialised else 0.0],
                        dtype=float)

    def set_state(self, state):
        """Restore a state returned by :attr:`state` (exactly, bit for bit).

        Parameters
        ----------
        state : numpy.ndarray
            A value of :attr:`state`.
        """
        n = self.order
        held = 0 if self._known is None else n + 1
        what = " and the held inputs v_0..v_n" if held else ""
        if self.discretization == IMPLICIT:
            values = state_vector(state, n + 3 + held,
                                   f"z_0..z_n, the step tau{what} and the flag")
            if values[-1] == 1.0 and not values[n + 1] > 0.0:
                _fail(f"state[{n + 1}]", values[n + 1],
                      "the step tau > 0 of an initialised state")
            self._h = values[n + 1]
        else:
            values = state_vector(state, n + 2 + held, f"z_0..z_n{what} and the 'initialised' "
                                                        "flag")
        self._z = values[:n + 1]
        if held:
            self._known.values = values[-1 - held:-1]
        self._initialised = values[-1] == 1.0
        self._pending = None

    def __repr__(self):
        name = DISCRETIZATION_NAMES[self.discretization]
        extra = "" if self.input_degree is None else f", input_degree={self.input_degree}"
        return (
            f"RobustExactDifferentiator(order={self.order}, lipschitz={self.lipschitz!r}, "
            f"discretization={name}, gains={self.gains!r}{extra})"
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
