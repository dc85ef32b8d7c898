"""hosm_core: Levant's arbitrary-order sliding-mode controllers, robust exact differentiators,
plant models and the in-process sampled-data loop. Imports numpy and the standard library only.

References
----------
A. Levant, "Universal single-input-single-output (SISO) sliding-mode controllers with
finite-time convergence", IEEE Trans. Automat. Contr. 46(9):1447-1451, 2001.
"""
from .errors import HosmError, MeasurementError, ParameterError, ScenarioError, SimulationError

__all__ = ["HosmError", "MeasurementError", "ParameterError", "ScenarioError", "SimulationError"]

__version__ = "0.1.0"
