"""RobustDifferentiator in Python: the arbitrary-order robust exact differentiator alone (or
the filtering one).

The component the pythonfmu FMU runs (the native FMU is ``model.c`` beside this file, held
equal to it bit for bit). The equations are
:class:`hosm_core.differentiators.RobustExactDifferentiator` (Levant 2003, non-recursive
form) and :class:`hosm_core.filtering.FilteringDifferentiator` (Levant & Livne 2020), the
same the HosmController runs.

References
----------
.. [L03] A. Levant, Int. J. Control 76(9/10):924-941, 2003.
.. [LL20] A. Levant, M. Livne, European Journal of Control, 2020.
"""
from hosm_core import differentiators as diff
from hosm_core import filtering
from hosm_core.component import Component
from hosm_core.interface import table_beside
from hosm_core.known_input import zoh_weights
from hosm_core.zoh import predict

_Z = tuple(f"z_{i}" for i in range(8))


class RobustDifferentiator(Component, table=table_beside(__file__)):
    """The differentiator alone (the ``RobustDifferentiator`` FMU).

    ``do_step(t_k, tau, {"f": f(t_k), "w": w_k})`` absorbs the sample, holds the known input
    ``w_k`` (the known part of ``f^(n+1)``) over ``[t_k, t_k + tau)`` and publishes the
    estimates of ``f^(i)(t_k + tau)`` from the samples up to ``t_k``, for every
    discretization:

    * Euler, Taylor: ``z_i(k+1)``, the differentiator's state after the step, whose zero-order
      hold adds ``w_k tau^(n+1-i)/(n+1-i)!`` to ``z_i``
      (:meth:`~hosm_core.differentiators.RobustExactDifferentiator.hold`);
    * implicit: the implicit step absorbs ``f(t_k)`` (and the inputs held before ``t_k``,
      inside its solve) and gives the estimates ``y_i(k)`` of ``f^(i)(t_k)``; they are
      carried to ``t_k + tau`` by the Taylor polynomial of degree ``n``
      (:func:`hosm_core.zoh.predict`), exact on polynomials of degree ``<= n``, plus the same
      ``w_k tau^(n+1-i)/(n+1-i)!`` when ``w_k != 0``.

    The differentiator always takes the known input at degree ``n + 1``
    (docs/design/known-input.md); with ``w = 0`` at every step every output is the double of
    the differentiator without one.

    With ``filtering_order = n_f > 0`` the differentiator is the filtering one, the same way:
    its ``n_f`` filtering states are internal, the outputs are its ``z_i``. Before the first
    step every output is 0; outputs ``z_i`` with ``i > order`` stay 0.

    Parameters
    ----------
    **params
        The FMU's parameters (``order``, ``L``, ``discretization``, ``filtering_order``), by
        name.
    """

    def setup(self, p):
        """The differentiator of ``p`` (:func:`hosm_core.filtering.make_differentiator`).

        Parameters
        ----------
        p : dict
            Every parameter, checked against the table.
        """
        n = p["order"]
        self.differentiator = filtering.make_differentiator(
            n, p["L"], p["filtering_order"], p["discretization"], input_degree=n + 1)
        self._outputs = _Z[:n + 1]
        self._implicit = p["discretization"] == diff.IMPLICIT

    def step(self, t, tau, inputs):
        """Absorb ``f(t)``, hold ``w`` over the step and publish the estimates at ``t + tau``.

        Parameters
        ----------
        t : float
            The sampling instant t_k [s].
        tau : float
            The sampling step [s], > 0.
        inputs : dict
            ``{"f": f(t_k), "w": w_k}``, both finite (the table's checks).
        """
        d = self.differentiator
        w = inputs["w"]
        y = d.advance(inputs["f"], tau, w)
        if not self._implicit:
            # the explicit schemes' estimates at t + tau: z_0..z_n, the state after the step
            self._out.update(zip(self._outputs, d.state.tolist()))
            return
        z = predict(y, tau)
        if w:
            # w held over [t_k, t_k + tau): its exact contribution to f^(i)(t_k + tau)
            z = [zi + w * b for zi, b in zip(z, zoh_weights(tau, d.order + 1, d.order))]
        self._out.update(zip(self._outputs, z))
