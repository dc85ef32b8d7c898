"""TrivialFloor in Python: y = u, the benchmark floor's equation.

Its pythonfmu FMU is bare pythonfmu (``trivial_floor_fmu.py`` beside this file, no
hosm_core inside: the floor cost of the FMI boundary); this component is the model's
equation for the in-process loop, the native build's start values and the docs.
"""
from hosm_core.component import Component
from hosm_core.interface import table_beside


class TrivialFloor(Component, table=table_beside(__file__)):
    """y = u: the input of ``t`` copied to the output (no parameters, no checks).

    Parameters
    ----------
    **params
        None (the model has no parameters).
    """

    def setup(self, p):
        """Nothing to build: ``y = 0`` before the first step.

        Parameters
        ----------
        p : dict
            Empty.
        """

    def step(self, t, tau, inputs):
        """``y = u``.

        Parameters
        ----------
        t : float
            The communication point (unused).
        tau : float
            The communication step (unused).
        inputs : dict
            ``{"u": value}``.
        """
        self._out["y"] = inputs["u"]
