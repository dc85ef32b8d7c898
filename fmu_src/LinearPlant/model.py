"""LinearPlant in Python: x' = A x + B (u + d(t)), y = C x, sigma = y - y_ref(t), exact under
the zero-order hold of u, n = 1..8.

The component the pythonfmu FMU runs and the in-process loop couples (the native FMU is
``model.c`` beside this file, held equal to it bit for bit). The equations are
:mod:`hosm_core.linear` (:class:`~hosm_core.linear.LinearPlant`: the step by the matrix
exponential of the augmented system, sigma and its derivatives up to the relative degree).

References
----------
.. [VL78] C. Van Loan, "Computing integrals involving the matrix exponential", IEEE TAC
   23(3):395-404, 1978 (the step).
.. [L01] A. Levant, IEEE TAC 46(9):1447-1451, 2001 (sigma and its derivatives).
"""
from hosm_core import linear
from hosm_core.component import Component
from hosm_core.errors import SimulationError
from hosm_core.interface import table_beside

_N = linear.MAX_ORDER
_STATES = tuple(f"x_{i}" for i in range(1, _N + 1))
_SIGMAS = ("sigma",) + tuple(f"sigma_d{j}" for j in range(1, _N + 1))
_CHECKED = ("y",) + _SIGMAS


class LinearPlant(Component, table=table_beside(__file__)):
    """x' = A x + B (u + d(t)), y = C x, sigma = y - y_ref(t) (the ``LinearPlant`` FMU).

    Outputs at the end of each step: ``y``, ``sigma``, ``sigma_d1..sigma_d8`` (``sigma^(j)``
    from the state for ``j < r``; ``sigma^(r)`` with the held u; 0 beyond r),
    ``relative_degree`` r and the state ``x_1..x_n`` (0 beyond n). The entries of A, B, C, x0
    beyond n are not used.

    Parameters
    ----------
    **params
        The FMU's parameters (``fmu_src/LinearPlant/interface.csv``); missing ones take their
        defaults.
    """

    def setup(self, p):
        """The plant of the first n rows and columns; B and C must not vanish and u must
        reach y (a relative degree), as :class:`hosm_core.linear.LinearPlant` checks.

        Parameters
        ----------
        p : dict
            Every parameter, checked against the table.
        """
        n = p["n"]
        idx = range(1, n + 1)
        terms = {kind: [(p[f"{kind}_amplitude_{k}"], p[f"{kind}_frequency_{k}"],
                         p[f"{kind}_phase_{k}"]) for k in range(1, linear.MAX_TERMS + 1)]
                 for kind in ("d", "ref")}
        self.plant = linear.LinearPlant([[p[f"A_{i}_{j}"] for j in idx] for i in idx],
                                        [p[f"B_{i}"] for i in idx], [p[f"C_{i}"] for i in idx],
                                        [p[f"x0_{i}"] for i in idx], terms["d"], terms["ref"])
        self._out["relative_degree"] = float(self.plant.r)
        self._publish()

    def _publish(self):
        p, out = self.plant, self._out
        out["y"] = linear.dot(p.C, p.x)
        out.update(zip(_SIGMAS, p.sigma()))  # sigma .. sigma^(r); beyond r: 0
        out.update(zip(_STATES, p.x))        # x_1 .. x_n; beyond n: 0
        for name in _CHECKED:
            v = out[name]
            if not v - v == 0.0:
                raise SimulationError(f"output {name} = {v!r} at t = {p.t!r}: expected a "
                                      "finite value (the plant or its reference left the "
                                      "doubles)")

    def step(self, t, tau, inputs):
        """Advance over [t, t + tau) with ``u`` held and publish the outputs at t + tau.

        Parameters
        ----------
        t : float
            The communication point t_i [s].
        tau : float
            The communication step [s], > 0.
        inputs : dict
            ``{"u": u}``, the input set for ``t``.
        """
        self.plant.advance(inputs["u"], tau, t)
        self._publish()
