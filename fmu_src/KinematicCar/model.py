"""KinematicCar in Python: the paper's kinematic car, with the seeded noise on sigma_measured.

The component the pythonfmu FMU runs and the in-process loop couples (the native FMU is
``model.c`` beside this file, held equal to it bit for bit). The equations are
:mod:`hosm_core.plants` (:func:`~hosm_core.plants.car_step`,
:func:`~hosm_core.plants.car_sigma`) and the noise :mod:`hosm_core.noise`.

References
----------
.. [L01] A. Levant, IEEE TAC 46(9):1447-1451, 2001, Section III (the kinematic car).
"""
from hosm_core import plants
from hosm_core.component import Component
from hosm_core.interface import table_beside
from hosm_core.noise import UniformNoise


class KinematicCar(Component, table=table_beside(__file__)):
    """The paper's kinematic car (the ``KinematicCar`` FMU): x' = v cos phi, y' = v sin phi,
    phi' = v / l tan theta, theta' = u, sigma = y - g(x), g(x) = A sin(w x) + c.

    Outputs at the end of each step: the state, sigma and its first three derivatives (the
    third with the held u), and ``sigma_measured`` = sigma + the uniform noise of that sample.

    Parameters
    ----------
    **params
        The FMU's parameters (``fmu_src/KinematicCar/interface.csv``), by name.
    """

    def setup(self, p):
        """The car and its noise generator; the outputs of the initial state.

        Parameters
        ----------
        p : dict
            Every parameter, checked against the table.
        """
        p = dict(p)
        self.noise = UniformNoise(p.pop("noise_amplitude"), p.pop("noise_seed"))
        self.car = plants.KinematicCar(**p)
        self._params = (self.car.v, self.car.l, *self.car.path)  # fixed: read once
        self._noisy = self.noise.amplitude != 0.0
        self._n = self.noise.draw()  # the noise on the sample published at t = 0
        self._publish(self.car.x)

    def _publish(self, state):
        """Write the outputs of ``state`` (and the car's last u) into the output dict."""
        v, l, amplitude, wavenumber, offset = self._params
        s0, s1, s2, s3 = plants.car_sigma(state, v, l, amplitude, wavenumber, offset,
                                          self.car.u)
        out = self._out
        out["x"], out["y"], out["phi"], out["theta"] = state
        out["sigma"] = s0
        out["sigma_measured"] = s0 + self._n
        out["sigma_d1"] = s1
        out["sigma_d2"] = s2
        out["sigma_d3"] = s3

    def step(self, t, tau, inputs):
        """Advance over [t, t + tau) with ``u`` held and publish the outputs at t + tau.

        Parameters
        ----------
        t : float
            The communication point t_i [s].
        tau : float
            The communication step [s], > 0.
        inputs : dict
            ``{"u": steering rate}``, the input set for ``t``.
        """
        state = self.car.advance(inputs["u"], tau)
        if self._noisy:
            self._n = self.noise.draw()
        self._publish(state)
