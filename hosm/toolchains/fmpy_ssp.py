"""fmpy's SSP runner, ``fmpy.ssp.simulation.simulate_ssp``, as a master: a fixed step in
Jacobi order on an accumulated float time.

Its semantics differ from the other masters' in three ways, each accounted for by
:func:`hosm.toolchains.compare.compare_fmpy_ssp`: it ignores the SSP's ParameterBindings
(the start values go in as its ``parameter_set``), starts every connector at 0.0 (no initial
transfer), and reports no sample at t = 0, labelling the values after step ``k`` with the
accumulated ``t_(k-1)``; it loops ``while time < stop``, so it may take one step more
(:func:`fmpy_ssp_steps`).
"""
import tempfile
from pathlib import Path

import numpy as np

from .common import Master, ToolchainError
from .ssp import write_system_ssp

__all__ = ["fmpy_ssp_steps", "fmpy_parameter_set", "run", "MASTER"]


def fmpy_ssp_steps(tau, stop):
    """How many steps ``fmpy.ssp.simulate_ssp`` takes: it loops ``while time < stop`` on an
    accumulated float, so one more than ``stop / tau`` when the sum lands just below.

    Parameters
    ----------
    tau, stop : float
        The communication step and the stop time [s].
    """
    t, m = 0.0, 0
    while t < stop:
        t += tau
        m += 1
    return m


def fmpy_parameter_set(start_values):
    """Start values as the ``parameter_set`` of ``fmpy.ssp.simulate_ssp`` (names
    ``inst.var``, Python values), which ignores the SSP's own bindings.

    Parameters
    ----------
    start_values : dict
        Instance -> variable -> value (a scenario's ``parameters``).
    """
    from fmpy.ssp.ssd import Parameter, ParameterSet
    return ParameterSet(parameters=[Parameter(name=f"{inst}.{var}", value=value)
                                    for inst, values in start_values.items()
                                    for var, value in values.items()])


def run(system, tau, stop, *, out_dir=None, ssp_path=None, env=None):
    """Run a checked system with ``simulate_ssp``: the :class:`~hosm.toolchains.common.Master`
    entry (``env`` is not used).

    ``ssp_path`` is the file it runs, by default one written from the system into ``out_dir``
    (a temporary folder without it); the system's start values are passed as its
    ``parameter_set`` either way.

    Returns
    -------
    dict of str to numpy.ndarray
        ``"time"`` = ``k tau`` for ``k = 1 .. m`` (``m = fmpy_ssp_steps(tau, stop)``) and
        ``"inst.var"`` of every record entry, each a connector of the SSP.
    """
    from fmpy.ssp.simulation import simulate_ssp

    with tempfile.TemporaryDirectory(prefix="hosm_ssp_") as tmp:
        if ssp_path is None:
            ssp_path = write_system_ssp(system, Path(out_dir or tmp) / f"{system.name}.ssp",
                                        stop, tau)
        rows = simulate_ssp(str(ssp_path), start_time=0.0, stop_time=stop, step_size=tau,
                            parameter_set=fmpy_parameter_set(system.start_values))
    m = fmpy_ssp_steps(tau, stop)
    if len(rows) != m:
        raise ToolchainError(f"fmpy simulate_ssp: expected {m} rows, got {len(rows)}")
    out = {"time": np.arange(1, m + 1) * float(tau)}
    for inst, var in system.record:
        name = f"{inst}.{var}"
        if name not in rows.dtype.names:
            raise ToolchainError(f"fmpy simulate_ssp reports connectors only: {name} is not "
                                 f"one (declare it with write_ssp(record=...))")
        out[name] = np.asarray(rows[name], dtype=float)
    return out


#: the registry's entry (:data:`hosm.toolchains.registry.MASTERS`)
MASTER = Master("fmpy-ssp", "fmpy-ssp", run,
                "fmpy.ssp.simulate_ssp (Jacobi, connectors start at 0, bindings ignored)")
