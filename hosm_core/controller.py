"""A sampled r-sliding controller: the laws of :mod:`hosm_core.laws` plus the state they need.

The state is the previous sample of sigma^(r-2) (for eq. (4)) and the k integrators of the
relative-degree augmentation. Everything numerical is delegated to the pure laws.

With ``law_discretization = 1`` the law is the implicit one of :mod:`hosm_core.implicit`
(the prediction with the nominal input gain ``input_gain``), and the state also holds the
law's output of the previous sample (for the implicit form of eq. (4)).

References
----------
.. [L01] A. Levant, IEEE TAC 46(9), 2001: eq. (3) (nested law), eq. (4) (discrete
   measurements), Section II remarks (time scaling, relative degree < r, chattering removal).
.. [L05] A. Levant, IEEE TAC 50(11), 2005 (quasi-continuous law).
"""
import math

import numpy as np

from . import implicit, laws
from .errors import ParameterError
from .validation import as_int, as_positive, finite_measurements
from .zoh import chain_mean, chain_step


def applied_magnitude(alpha, time_scale, r):
    """The magnitude the law applies: ``lambda^r alpha`` (pure function).

    Parameters
    ----------
    alpha : float
        The control magnitude of eq. (3), nonzero.
    time_scale : float
        lambda > 0.
    r : int
        The sliding order.

    The time scaling of [L01], Section II: with sigma^(j) -> lambda^{-j} sigma^(j), the
    controller of eq. (3) for lambda is the one for 1 with alpha -> lambda^r alpha.

    References
    ----------
    .. [L01] A. Levant, IEEE TAC 46(9), 2001, Section II (time scaling).
    """
    return time_scale ** r * alpha


class SlidingController:
    """The r-sliding controller of [L01] / [L05] with sampling step tau and zero-order hold.

    Parameters
    ----------
    r : int
        Sliding order, 1..8 (the relative degree of the augmented plant).
    alpha : float
        Control magnitude, nonzero; negative where d sigma^(r)/du < 0.
    law : int or str
        0 / "nested" (eq. (3)), 1 / "quasi-continuous" ([L05]).
    beta : sequence of float, optional
        beta_1..beta_{r-1} > 0; default :func:`hosm_core.laws.default_beta`.
    p : float, optional
        Exponent parameter of eq. (3), default lcm(1..r). Ignored by the quasi-continuous law.
    time_scale : float
        lambda > 0 of the time scaling in [L01]: sigma^(j) -> lambda^{-j} sigma^(j),
        alpha -> lambda^r alpha, tau -> lambda tau. Convergence is about lambda times faster.
    discrete : bool
        Use the discrete-measurement modification eq. (4) (nested law only, r >= 2): it needs
        sigma..sigma^(r-2) and the previous sample of sigma^(r-2).
    control_integrators : int
        k in 0..r-1: the law's output is u^(k) and u is obtained through k integrators, so the
        r-sliding law controls a plant of relative degree r - k with a (k-1)-smooth u.
        Over a step the law's output is held; the applied u (held by the zero-order hold of
        the co-simulation) is the mean of the integrated u over the step, which transfers to
        the plant exactly the impulse the continuous integrators would.
    law_discretization : int or str
        0 / "explicit": the law at the sample (eq. (3), (4), [L05]); 1 / "implicit": the law
        solved at the predicted state (:mod:`hosm_core.implicit`).
    input_gain : float
        g_n, the nominal |d sigma^(r) / du| of the implicit law's prediction (its sign is
        that of alpha): > 0 with the implicit law; 0 (the default, not given) or more with
        the explicit law, which does not use it.
    reach : sequence of float, optional
        c_1..c_{r-1} > 0 of the implicit inner layers (default
        :func:`hosm_core.implicit.default_reach`).
    pole : float, optional
        The pole in [0, 1) of the implicit law's linear regime, instead of ``reach``: the
        reach factors :func:`hosm_core.implicit.reach_of_pole` (the FMU's ``implicit_pole``).
    relaxation : float
        kappa in (0, 1] of the implicit law (1: the predicted sliding variable lands on 0).
    """

    def __init__(self, r, alpha, law=laws.NESTED, beta=None, p=None, time_scale=1.0,
                 discrete=False, control_integrators=0, law_discretization=implicit.EXPLICIT,
                 input_gain=0.0, reach=None, relaxation=1.0, pole=None):
        self.r = laws.check_order(r)
        self.law = laws.check_law(law)
        self.alpha = laws.check_alpha(alpha)
        self.beta = laws.check_beta(beta, self.r, self.law)
        self.p = laws.check_p(p, self.r)
        self.time_scale = as_positive("lambda_time", time_scale)
        self.discrete = bool(discrete)
        if self.discrete and self.r < 2:
            raise ParameterError(f"discrete_delta = True with r = {self.r}: eq. (4) needs r >= 2")
        if self.discrete and self.law != laws.NESTED:
            raise ParameterError("discrete_delta = True with law = quasi-continuous: eq. (4) "
                                 "is defined for the nested law (law = 0) only")
        self.control_integrators = as_int("control_integrators", control_integrators,
                                          0, self.r - 1)
        self.law_discretization = implicit.check_discretization(law_discretization)
        self.input_gain = implicit.check_input_gain(input_gain, self.law_discretization)
        if pole is not None and reach is not None:
            raise ParameterError(f"reach = {reach!r} and pole = {pole!r}: expected one of them")
        self.reach = (implicit.check_reach(reach, self.r) if pole is None
                      else implicit.reach_of_pole(self.r, pole))
        self.relaxation = implicit.check_relaxation(relaxation)
        self._implicit = self.law_discretization == implicit.IMPLICIT
        # derived: the applied magnitude lambda^r alpha (retuned with alpha, see retune) and
        # the weights lambda^{-j} of the scaled derivatives (fixed per instance)
        self._magnitude = applied_magnitude(self.alpha, self.time_scale, self.r)
        self._weights = tuple(self.time_scale ** -j for j in range(self.r))
        self._unscaled = all(w == 1.0 for w in self._weights)
        # the implicit law's prediction in the scaled coordinates: s^(r) = lambda^-r g_n u
        # (lambda = 1 tested directly: for r = 1 the weights are all 1.0 whatever lambda)
        self.retune_input_gain(self.input_gain)
        self._needed = self.needed_derivatives
        # the common case, decided once: the continuous nested law, lambda = 1, no eq. (4),
        # no control integrators (then step() is one call of nested_law)
        self._plain_nested = (self.law == laws.NESTED and self._unscaled
                              and not self.discrete and not self.control_integrators
                              and not self._implicit)
        self.reset()

    def retune(self, alpha):
        """Change alpha between two samples; the next :meth:`step` uses it.

        Only the magnitude of eq. (3) changes (``lambda^r alpha``, :func:`applied_magnitude`);
        the held sample of eq. (4) and the control integrators are kept. ``alpha`` is checked
        as in the constructor (:func:`hosm_core.laws.check_alpha`) before anything changes.

        Parameters
        ----------
        alpha : float
            The new control magnitude, nonzero and finite.
        """
        alpha = laws.check_alpha(alpha)
        self._magnitude = applied_magnitude(alpha, self.time_scale, self.r)
        self.alpha = alpha

    def retune_input_gain(self, input_gain):
        """Change g_n between two samples (the implicit law's prediction); checked as in the
        constructor (:func:`hosm_core.implicit.check_input_gain`) before anything changes.

        Parameters
        ----------
        input_gain : float
            The new g_n: > 0 with the implicit law, >= 0 with the explicit one.
        """
        gain = implicit.check_input_gain(input_gain, self.law_discretization)
        self.input_gain = gain
        self._gain = gain if self.time_scale == 1.0 else gain * self.time_scale ** -self.r

    @property
    def held_output(self):
        """The law's output ``w = u^(k)`` held over the last step (0 where it was disabled),
        as :meth:`step` left it; with ``control_integrators = 0`` it is the applied ``u``
        only when the law is not the plain nested one (read the returned ``u`` there)."""
        return self._prev_w

    @property
    def needed_derivatives(self):
        """How many of sigma, sigma', ... the law reads: r, or r - 1 with eq. (4)."""
        return self.r - 1 if self.discrete else self.r

    def reset(self):
        """Forget the previous sample and set the control integrators to 0."""
        self._prev_top = math.nan
        self._prev_w = 0.0
        self._integrators = [0.0] * self.control_integrators

    @property
    def _state_size(self):
        return 1 + self.control_integrators + (1 if self._implicit else 0)

    @property
    def state(self):
        """A copy of the internal state: [previous sigma^(r-2) (NaN: none), integrators...,
        and with the implicit law the previous output w]."""
        extra = [self._prev_w] if self._implicit else []
        return np.array([self._prev_top] + self._integrators + extra, dtype=float)

    def set_state(self, state):
        """Restore a state saved from :attr:`state`: the previous top sample of eq. (4) and the
        control integrators.

        Parameters
        ----------
        state : array_like
            ``1 + control_integrators`` floats (one more with the implicit law).

        Raises
        ------
        ParameterError
            A state of another shape.
        """
        state = np.asarray(state, dtype=float)
        size = self._state_size
        if state.shape != (size,):
            raise ParameterError(f"controller state of shape {state.shape}: expected "
                                 f"({size},)")
        self._prev_top = float(state[0])
        self._integrators = [float(v) for v in state[1:1 + self.control_integrators]]
        if self._implicit:
            self._prev_w = float(state[-1])

    def law_output(self, d, tau):
        """The discontinuous (or quasi-continuous) law's value for the sample ``d``.

        ``d`` holds at least :attr:`needed_derivatives` finite floats (sigma, sigma', ...),
        ``tau > 0``: trusted, checked by the caller (:meth:`update` or the component).
        Returns (w, phi): the law's output w = u^(k) and the last sliding variable phi,
        through the public laws (:func:`~hosm_core.laws.nested_law`,
        :func:`~hosm_core.laws.nested_discrete_law`,
        :func:`~hosm_core.laws.quasi_continuous_law`). Updates the held previous sample
        (eq. (4)).

        Parameters
        ----------
        d : sequence of float
            The sample (sigma, sigma', ...).
        tau : float
            The sampling step [s], > 0.
        """
        m = self._needed
        if self._unscaled:  # lambda = 1: the weights are 1.0 and d[j] * 1.0 == d[j]
            ds = d[:m]
        else:
            ds = [d[j] * self._weights[j] for j in range(m)]
        if self._implicit:
            return self._implicit_output(ds, tau)
        if self.discrete:
            prev = self._prev_top
            if prev != prev:  # first sample: no difference yet, Delta = 0
                prev = ds[-1]
            w, phi = laws.nested_discrete_law(ds, prev, self.time_scale * tau,
                                              self._magnitude, self.beta, self.p)
            self._prev_top = ds[-1]
        elif self.law == laws.NESTED:
            w, phi = laws.nested_law(ds, self._magnitude, self.beta, self.p)
        else:
            w, phi = laws.quasi_continuous_law(ds, self._magnitude, self.beta)
        return w, phi

    def _implicit_output(self, ds, tau):
        """law_output of the implicit law (:mod:`hosm_core.implicit`) on the scaled sample."""
        tau = self.time_scale * tau
        if self.discrete:  # eq. (4): sigma^(r-1) rebuilt from the previous sample
            prev = self._prev_top
            if prev != prev:
                prev = ds[-1]
            gain = self._gain if self._magnitude > 0.0 else -self._gain
            top = implicit.reconstructed_top(ds, prev, self._prev_w, tau, gain)
            self._prev_top = ds[-1]
            ds = list(ds) + [top]
        if self.law == laws.NESTED:
            return implicit.implicit_nested_law(ds, tau, self._magnitude, self.beta, self.p,
                                                self._gain, self.reach, self.relaxation)
        return implicit.implicit_qc_law(ds, tau, self._magnitude, self.beta, self._gain,
                                        self.reach, self.relaxation)

    def integrate(self, w, tau):
        """Apply w = u^(k) over one step: return the applied (held) u and advance the integrators.

        With k = 0 the applied u is w. Otherwise, with c_m = u^(m)(t_i), the exact solution
        u(t_i + s) = sum_m c_m s^m/m! + w s^k/k! gives the mean over the step
        sum_m c_m tau^m/(m+1)! + w tau^k/(k+1)!, and the new c_j = sum_{m>=j} c_m tau^{m-j}/(m-j)!
        + w tau^{k-j}/(k-j)!.

        Parameters
        ----------
        w : float
            The law's output u^(k), held over the step.
        tau : float
            The step [s].
        """
        if not self.control_integrators:
            return w
        mean = chain_mean(self._integrators, w, tau)
        self._integrators = list(chain_step(self._integrators, w, tau))
        return mean

    def update(self, d, tau, enabled=True):
        """One sample: the held control over [t_i, t_i + tau) and phi.

        Parameters
        ----------
        d : sequence of float
            sigma^(j)(t_i), at least :attr:`needed_derivatives` values.
        tau : float
            The step to the next sample (> 0).
        enabled : bool
            False holds the law's output at 0 (the paper's u = 0 for t < 0.5 s); the
            previous sample of eq. (4) is still tracked.

        Checks ``d`` and ``tau``, then runs :meth:`step`.
        """
        tau = as_positive("tau", tau)
        d = finite_measurements("sigma_hat", d[: self.needed_derivatives])
        return self.step(d, tau, enabled)

    def step(self, d, tau, enabled=True):
        """:meth:`update` on trusted arguments (finite floats, tau > 0): the per-sample
        path of the component, which checks its inputs once per step.

        Parameters
        ----------
        d : sequence of float
            The sample (sigma, sigma', ...), finite.
        tau : float
            The sampling step [s], > 0.
        enabled : bool
            False: the law's value is replaced by 0 (the memory of eq. (4) is still updated).
        """
        if self._plain_nested:  # law_output and integrate reduced to what they do here
            w, phi = laws.nested_law(d[:self._needed], self._magnitude, self.beta, self.p)
            return (w if enabled else 0.0), phi
        w, phi = self.law_output(d, tau)
        if not enabled:
            w = 0.0
        self._prev_w = w  # the output held over the step (the implicit eq. (4) reads it)
        if not self.control_integrators:
            return w, phi
        return self.integrate(w, tau), phi
