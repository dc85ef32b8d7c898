"""IntegratorChain in Python: x^(n) = u + d(t), sigma = x - z(t), with the seeded noise on
sigma_measured.

The component the pythonfmu FMU runs and the in-process loop couples (the native FMU is
``model.c`` beside this file, held equal to it bit for bit). The equations are
:class:`hosm_core.plants.IntegratorChain` (exact under the zero-order hold,
:mod:`hosm_core.zoh`) and the noise :mod:`hosm_core.noise`.

References
----------
.. [L01] A. Levant, IEEE TAC 46(9):1447-1451, 2001, Section III (x'''' = u + d).
"""
from hosm_core import plants
from hosm_core.component import Component
from hosm_core.errors import ParameterError
from hosm_core.interface import table_beside
from hosm_core.noise import UniformNoise

_DERIVATIVES = tuple(f"sigma_d{j}" for j in range(1, 8))


class IntegratorChain(Component, table=table_beside(__file__)):
    """x^(n) = u + a cos(w t), sigma = x - z(t) (the ``IntegratorChain`` FMU).

    Outputs at the end of each step: sigma, its derivatives up to the (n-1)-th (0 beyond)
    and ``sigma_measured`` = sigma + the uniform noise of that sample.

    Parameters
    ----------
    **params
        The FMU's parameters (``fmu_src/IntegratorChain/interface.csv``), by name.
    """

    def setup(self, p):
        """The chain and its noise generator; the outputs of the initial state. The initial
        values beyond the chain's length must be 0.

        Parameters
        ----------
        p : dict
            Every parameter, checked against the table.
        """
        n = p["n"]
        for j in range(n, 8):
            if p[f"x0_{j}"] != 0.0:
                raise ParameterError(f"x0_{j} = {p[f'x0_{j}']}: expected 0 for a chain of "
                                     f"length n = {n} (initial values x0_0..x0_{n - 1})")
        self.chain = plants.IntegratorChain(n, [p[f"x0_{j}"] for j in range(n)], p["reference"],
                                            p["disturbance_amplitude"],
                                            p["disturbance_frequency"])
        self.noise = UniformNoise(p["noise_amplitude"], p["noise_seed"])
        self._noisy = self.noise.amplitude != 0.0
        self._n = self.noise.draw()  # the noise on the sample published at t = 0
        self._publish()

    def _publish(self):
        s = self.chain.sigma()
        out = self._out
        out["sigma"] = s[0]
        out["sigma_measured"] = s[0] + self._n
        out.update(zip(_DERIVATIVES, s[1:]))  # sigma_d{j}, j >= n, stay 0

    def step(self, t, tau, inputs):
        """Advance over [t, t + tau) with ``u`` held and publish the outputs at t + tau.

        Parameters
        ----------
        t : float
            The communication point t_i [s].
        tau : float
            The communication step [s], > 0.
        inputs : dict
            ``{"u": control}``, the input set for ``t``.
        """
        self.chain.advance(inputs["u"], tau, t)
        if self._noisy:
            self._n = self.noise.draw()
        self._publish()
