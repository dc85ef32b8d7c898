"""The co-simulation masters, one :class:`~hosm.toolchains.common.Master` record each, and
:func:`run_system`, which runs a scenario under any of them.

A new master is one module (a ``run(system, tau, stop, *, out_dir, ssp_path, env)`` and its
``Master`` record) and one entry in :data:`MASTERS`.
"""
from . import ecos, fmpy_ssp, hosm_master, libcosim
from .common import ToolchainError, check_fmus
from .ssp import ssp_name

__all__ = ["MASTERS", "master", "run_system"]

#: name -> Master: ours first, then the independent masters
MASTERS = {m.name: m for m in (hosm_master.MASTER, libcosim.MASTER, ecos.API, ecos.CLI,
                               fmpy_ssp.MASTER)}


def master(name):
    """The :class:`~hosm.toolchains.common.Master` called ``name`` (ToolchainError naming
    the known ones otherwise).

    Parameters
    ----------
    name : str
        A key of :data:`MASTERS`.
    """
    if name not in MASTERS:
        raise ToolchainError(f"tool = {name!r}: expected one of {', '.join(MASTERS)}")
    return MASTERS[name]


def run_system(tool, scenario, build_dir, *, record=None, out_dir=None, ssp_path=None,
               cli_env=None):
    """Run ``scenario``'s FMUs under ``tool`` in Jacobi order.

    Parameters
    ----------
    tool : str
        A key of :data:`MASTERS`: ``hosm`` (:func:`hosm.master.cosimulate`), ``libcosim``
        (:func:`hosm.toolchains.libcosim.run_libcosim`), ``ecos``
        (:func:`hosm.toolchains.ecos.run_ecos`), ``ecos-cli`` (the Ecos command-line tool
        on an SSP file, :func:`hosm.toolchains.ecos.run_ecos_cli_ssp`) or ``fmpy-ssp``
        (``fmpy.ssp.simulation.simulate_ssp`` with the scenario's parameters passed as its
        ``parameter_set``: it ignores the SSP's bindings).
    scenario : hosm.scenario.Scenario
        The system, tau and stop (its ordering is ignored: every tool here steps Jacobi).
    build_dir : path-like
        Folder of the FMUs.
    record : sequence of (instance, var), optional
        Variables to return, by default ``scenario.record``.
    out_dir : path-like, optional
        Working folder of ``ecos-cli`` (its CSV; the SSP when ``ssp_path`` is None);
        required for that tool.
    ssp_path : path-like, optional
        The SSP file for ``ecos-cli`` and ``fmpy-ssp``; by default one is written from the
        scenario (into ``out_dir`` or, for ``fmpy-ssp`` without ``out_dir``, a temporary
        folder). ``ecos-cli`` applies the file's own parameters, ``fmpy-ssp`` the
        scenario's (it ignores the file's): pass a file written from the same scenario.
    cli_env : dict, optional
        The whole environment of ``ecos-cli`` (by default the embedded-Python one that
        pythonfmu FMUs need; the native FMUs run with ``{"PATH": "/usr/bin:/bin"}``).

    Returns
    -------
    dict of str to numpy.ndarray
        ``"time"`` and ``"inst.var"``. ``time = k tau``: ``k = 0 .. n`` for every tool but
        ``fmpy-ssp``, whose rows are ``k = 1 .. m`` (it reports no sample at t = 0, labels
        the values after step ``k`` with the accumulated ``t_(k-1)``, and takes
        ``m = fmpy_ssp_steps(tau, stop)``, ``n`` or ``n + 1``, steps). Each tool's own
        recording semantics hold (libcosim: inputs lag one sample; Ecos CLI: six decimals;
        fmpy-ssp: connectors start at 0.0); see each master's module.
    """
    run = master(tool).run
    system = check_fmus(scenario.fmus(build_dir), scenario.connections, scenario.parameters,
                        scenario.record if record is None else record, order=scenario.order,
                        name=ssp_name(scenario.name))
    return run(system, scenario.tau, scenario.stop, out_dir=out_dir, ssp_path=ssp_path,
               env=cli_env)
