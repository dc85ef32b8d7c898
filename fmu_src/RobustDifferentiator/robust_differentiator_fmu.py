"""RobustDifferentiator FMU: the arbitrary-order robust exact differentiator (Levant 2003) alone.

No equations here: the FMU is :class:`hosm_core.components.DifferentiatorCore` behind FMI 2.0
co-simulation (plumbing in ``hosm_fmu_adapter.py``). Variables, equations and a reference
result: ``README.md`` next to this file; the variables
are declared in ``interface.csv``.

References
----------
A. Levant, Int. J. Control 76(9/10):924-941, 2003 (the non-recursive differentiator).
M. Livne, A. Levant, Automatica 50(8):2007-2014, 2014 (the Taylor discretization).
"""
import pathlib as _pathlib
import runpy as _runpy

# the one loader (fmu_src/hosm_fmu_loader.py) gives this FMU its private copy of the shared
# adapter; it is found at the first execution only (pythonfmu re-executes this file with a
# __file__ that may no longer exist)
if "_hosm_fmu_load" not in globals():
    _here = _pathlib.Path(__file__).resolve().parent
    _loader = next(p for p in (_here, _here.parent) if (p / "hosm_fmu_loader.py").is_file())
    _hosm_fmu_load = _runpy.run_path(str(_loader / "hosm_fmu_loader.py"))["load"]
_fmu = _hosm_fmu_load(globals(), locals())


class RobustDifferentiator(_fmu.CoreSlave):
    """FMI 2.0 co-simulation slave of ``DifferentiatorCore`` (see README.md)."""

    component = "RobustDifferentiator"
    description = "Arbitrary-order robust exact differentiator (Levant 2003), orders 1..7"
