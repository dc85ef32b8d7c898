"""HosmController in Python: Levant's r-sliding controller plus a robust exact differentiator.

The component the pythonfmu FMU runs and the in-process loop couples (the native FMU is
``model.c`` beside this file, held equal to it bit for bit). The equations are in
``hosm_core``: the laws (:mod:`hosm_core.laws`, eqs. (3), (4) of [L01]), the sampled
controller (:class:`hosm_core.controller.SlidingController`), the differentiators
(:mod:`hosm_core.differentiators`, :mod:`hosm_core.filtering`). This file maps the table's
parameters onto them and feeds the law the differentiator's estimates.

References
----------
.. [L01] A. Levant, IEEE TAC 46(9):1447-1451, 2001: eqs. (3), (4), (5), Section II.
"""
from hosm_core import differentiators as diff
from hosm_core import filtering, implicit, laws
from hosm_core.component import Component, measurement
from hosm_core.controller import SlidingController
from hosm_core.errors import ParameterError
from hosm_core.gains import cascade_gains
from hosm_core.interface import table_beside

#: derivative_source
INTERNAL, MEASURED = 0, 1
#: differentiator
CASCADE, ARBITRARY, FILTERING = 0, 1, 2

_MEASURED = ("sigma",) + tuple(f"sigma_d{j}" for j in range(1, 8))
_ESTIMATES = tuple(f"sigma_hat_{j}" for j in range(8))


class HosmController(Component, table=table_beside(__file__)):
    """Controller plus differentiator (the ``HosmController`` FMU).

    Parameters are those of the table (see ``fmu_src/HosmController/README.md``); a zero in
    ``beta_j``, ``p``, ``cascade_lambda_j``, ``cascade_mu_j`` or ``differentiator_order``
    means the default. ``differentiator = 2`` is the filtering differentiator of
    :mod:`hosm_core.filtering` (filtering order ``filtering_order``; 0 gives the
    arbitrary-order one).

    Every differentiator's ``advance(sigma, tau)`` returns one shape: the estimates of
    sigma, sigma', ..., at the sample's instant. The law takes them as they are, but for
    the arbitrary-order differentiator, whose ``z_0`` it replaces by the measured sigma (the
    cascade's first value is the measured sigma itself; the filtering differentiator's
    filtered ``z_0`` is what it filters for).

    Parameters
    ----------
    **params
        The FMU's parameters (``fmu_src/HosmController/interface.csv``), by name.
    """

    INTERNAL, MEASURED = INTERNAL, MEASURED
    CASCADE, ARBITRARY, FILTERING = CASCADE, ARBITRARY, FILTERING

    def setup(self, p):
        """The controller and the differentiator of ``p``; the rules that relate parameters
        (eq. (4) needs r >= 2 and the nested law, control_integrators <= r - 1, the implicit
        scheme is not the cascade's, a differentiator order for r).

        Parameters
        ----------
        p : dict
            Every parameter, checked against the table.
        """
        r, law = p["r"], p["law"]
        defaults = laws.default_beta(r, law)
        beta = [p[f"beta_{j}"] or defaults[j - 1] for j in range(1, r)]
        self.controller = SlidingController(
            r, p["alpha"], law=law, beta=beta, p=p["p"] or None, time_scale=p["lambda_time"],
            discrete=p["discrete_delta"], control_integrators=p["control_integrators"],
            law_discretization=p["law_discretization"], input_gain=p["input_gain"],
            pole=p["implicit_pole"])
        self.derivative_source = p["derivative_source"]
        self.t_enable = p["t_enable"]
        self.used = self.controller.needed_derivatives  # sigma .. sigma^(used-1)
        self.differentiator = None
        self._known_degree = None
        kind, disc = p["differentiator"], p["discretization"]
        self._kind = kind
        if disc == diff.IMPLICIT and kind == CASCADE:
            raise ParameterError(f"discretization = {disc}: expected 0 or 1 with differentiator "
                                 "= 0 (the cascade); the implicit scheme (2) is for "
                                 "differentiator = 1 or 2")
        gain = self.differentiator_gain = p["differentiator_gain"]
        self._stage_gains = ()  # the cascade's (lambda_j, mu_j) as given (0: from L)
        order = p["differentiator_order"]
        if self.derivative_source == INTERNAL and self.used > 1:
            needed = self.used - 1
            if order and order < needed:
                raise ParameterError(f"differentiator_order = {order}: expected 0 (automatic) "
                                     f"or at least {needed} for r = {r}")
            order = order or needed
            if kind == CASCADE:
                self._stage_gains = tuple((p[f"cascade_lambda_{j}"], p[f"cascade_mu_{j}"])
                                          for j in range(1, order + 1))
                self.differentiator = diff.CascadeDifferentiator(
                    cascade_gains(self._stage_gains, gain), disc)
            else:
                # the known input g_n v enters sigma^(r) = f^(m), m = r <= order + 1
                # (docs/design/known-input.md, "Control integrators"); a differentiator fed
                # w = 0 gives the doubles of one without an input
                self._known_degree = r if r <= order + 1 else None
                self.differentiator = filtering.make_differentiator(
                    order, gain, p["filtering_order"] if kind == FILTERING else 0, disc,
                    input_degree=self._known_degree)
        self._cascade = isinstance(self.differentiator, diff.CascadeDifferentiator)
        # estimate(sigma, tau) before the law, hold(w) after it (arbitrary order, filtering)
        self._split = self.differentiator is not None and not self._cascade
        # the arbitrary-order differentiator's z_0 gives way to the measured sigma
        self._measured_sigma = isinstance(self.differentiator, diff.RobustExactDifferentiator)

    def tune(self, values):
        """New ``alpha``, ``differentiator_gain`` and/or ``input_gain`` between two steps; the
        state (the differentiator's z, the held sample of eq. (4), the control integrators,
        the implicit law's previous output) is kept.

        What follows from them is recomputed as in :meth:`setup`: the magnitude
        ``lambda^r alpha`` of eq. (3) (:meth:`SlidingController.retune`), the gains ``k_i``
        of the arbitrary-order and filtering differentiators (their ``retune``), and the
        cascade's default gains ``1.5 L^(1/2)``, ``1.1 L`` of eq. (5) where
        ``cascade_lambda_j`` / ``cascade_mu_j`` are 0 (:func:`hosm_core.gains.cascade_gains`).
        With measured derivatives (no differentiator) ``L`` is kept and not used. A refusal
        comes before anything changes.

        Parameters
        ----------
        values : dict
            ``alpha`` and/or ``differentiator_gain``, checked against the table.
        """
        if "input_gain" in values:  # checked first: a refusal changes nothing
            implicit.check_input_gain(values["input_gain"], self.controller.law_discretization)
        gain = values.get("differentiator_gain", self.differentiator_gain)
        d = self.differentiator
        if gain != self.differentiator_gain and d is not None:
            if self._cascade:
                d.gains = cascade_gains(self._stage_gains, gain)
            else:
                d.retune(gain, name="differentiator_gain")
        self.differentiator_gain = gain
        if "alpha" in values:
            self.controller.retune(values["alpha"])
        if "input_gain" in values:
            self.controller.retune_input_gain(values["input_gain"])

    def known_input(self, u):
        """The known part ``w`` of ``sigma^(r)`` over the coming step, fed to the
        differentiator's ``hold`` (docs/design/known-input.md, "Control integrators").

        ``sigma^(r) = h + g v`` with ``v = u^(k)`` the law's output (``u`` itself without
        control integrators), so ``w = g_n v``, signed as ``alpha`` (the sign of
        ``d sigma^(r)/du``). 0 with ``input_gain = 0``, and where ``sigma^(r)`` is not the
        differentiator's ``f^(m)`` for some ``m <= n + 1`` (its order ``n < r - 1``).

        Parameters
        ----------
        u : float
            The control applied over the coming step (the controller's output).
        """
        c = self.controller
        gain = c.input_gain
        if not gain or self._known_degree is None:
            return 0.0
        return (gain if c.alpha > 0.0 else -gain) * self.law_value(u)

    def law_value(self, u):
        """The law's output ``v = u^(k)`` held over the coming step (the ``law_output`` of
        the table): the controller's held output with ``k`` control integrators, the applied
        ``u`` itself without them (where the plain nested law does not store it).

        Parameters
        ----------
        u : float
            The control applied over the coming step (the controller's output).
        """
        c = self.controller
        return c.held_output if c.control_integrators else u

    def step(self, t, tau, inputs):
        """Read the sample at ``t`` and publish the control held over [t, t + tau).

        Parameters
        ----------
        t : float
            The sampling instant t_i [s].
        tau : float
            The communication step [s], > 0.
        inputs : dict
            ``sigma`` and, with ``derivative_source = 1``, ``sigma_d1 ..``: the sample of
            ``t``.
        """
        sigma = inputs["sigma"]
        differentiator = self.differentiator
        if self.derivative_source == MEASURED:
            d = [sigma]
            for name in _MEASURED[1:self.used]:
                d.append(measurement(name, inputs[name], t))
        elif differentiator is None:
            d = (sigma,)
        elif self._measured_sigma:
            d = (sigma, *differentiator.estimate(sigma, tau)[1:])
        elif self._split:
            d = differentiator.estimate(sigma, tau)
        else:
            d = differentiator.advance(sigma, tau)
        u, phi = self.controller.step(d, tau, t + 1e-9 * tau >= self.t_enable)
        if self._split:
            differentiator.hold(self.known_input(u))
        out = self._out
        out["u"] = u
        out["law_output"] = self.law_value(u)
        out["phi"] = phi
        # d[j] -> sigma_hat_j; the unused estimates stay 0. Unpacked into the dict for the
        # usual lengths (a zip costs more than the stores).
        n = len(d)
        if n == 3:
            out["sigma_hat_0"], out["sigma_hat_1"], out["sigma_hat_2"] = d
        elif n == 4:
            out["sigma_hat_0"], out["sigma_hat_1"], out["sigma_hat_2"], out["sigma_hat_3"] = d
        elif n == 2:
            out["sigma_hat_0"], out["sigma_hat_1"] = d
        else:
            for name, v in zip(_ESTIMATES, d):
                out[name] = v
