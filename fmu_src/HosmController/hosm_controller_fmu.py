"""HosmController FMU: Levant's r-sliding controller plus a robust exact differentiator.

No equations here: the FMU is :class:`hosm_core.components.ControllerCore` behind FMI 2.0
co-simulation (plumbing in ``hosm_fmu_adapter.py``). Variables, equations and a reference
result: ``README.md`` next to this file; the variables
are declared in ``interface.csv``.

References
----------
A. Levant, "Universal single-input-single-output (SISO) sliding-mode controllers with
finite-time convergence", IEEE Trans. Automat. Contr. 46(9):1447-1451, 2001, eqs. (3)-(5).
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


class HosmController(_fmu.CoreSlave):
    """FMI 2.0 co-simulation slave of ``ControllerCore`` (see README.md)."""

    component = "HosmController"
    description = "Levant's r-sliding controller with a robust exact differentiator (sampled)"
