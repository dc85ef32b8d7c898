"""Each independent master's run of a scenario against our master, and the difference
explained to the last bit.

An FMU is only as good as its behaviour in tools we did not write. :func:`compare_masters`
and :func:`compare_fmpy_ssp` run a scenario in Jacobi order under a master of
:data:`hosm.toolchains.registry.MASTERS` and under ``hosm.master`` and give the largest
difference of every recorded output. Each tool passes its own floating-point
``(currentCommunicationPoint, communicationStepSize)`` to ``fmi2DoStep`` (its time
convention, :mod:`hosm.toolchains.common`); :func:`jacobi_in_process` runs the same Jacobi
loop on the ``hosm_core`` components (the code every FMU bundles) with a tool's times, so a
tool's result is reproduced exactly and a difference explained.

References
----------
A. Levant, "Universal single-input-single-output (SISO) sliding-mode controllers with
finite-time convergence", IEEE Trans. Automat. Contr. 46(9):1447-1451, 2001 (the systems).
"""
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from hosm_core.closed_loop import simulate, step_count

from .. import scenario as sc
from .common import ToolchainError, step_times
from .registry import MASTERS, run_system

__all__ = [
    "CROSS_MASTER_CASES", "cross_master_scenario", "printed", "jacobi_in_process",
    "Comparison", "compare_masters", "compare_fmpy_ssp", "compare_scenario",
    "format_comparison",
]

#: the cross-master runs of the tests and of ``hosm crosscheck --masters``: scenario ->
#: (tau, stop). car3 over 10 s (10 000 steps) covers the switch-on at t_enable = 0.5 s and
#: the convergence of |sigma| from 5 m to about 1e-2 m in Jacobi order; chain4 runs the
#: paper's 12 s (1 200 steps, sliding from t of about 7 s).
CROSS_MASTER_CASES = {"car3": (1e-3, 10.0), "chain4": (1e-2, 12.0)}


def printed(values):
    """What the Ecos command-line tool's CSV writer (C's ``%f``) makes of Real values."""
    return np.array([float(f"{x:f}") for x in np.asarray(values, dtype=float)])


def jacobi_in_process(scenario, *, times="hosm", initial_transfer=True, steps=None,
                      record=None):
    """The Jacobi loop of :func:`hosm.master.cosimulate` on the ``hosm_core`` components:
    :func:`hosm_core.closed_loop.simulate` (the one coupling schedule) with a tool's times.

    With ``times="hosm"`` and ``initial_transfer=True`` it equals our master in Jacobi
    order bit for bit (the FMUs run the same ``hosm_core``; the tests check it). Other
    arguments reproduce what another tool does with the same FMUs.

    Parameters
    ----------
    scenario : hosm.scenario.Scenario
        The system; its ``ordering`` is ignored (always Jacobi).
    times : str or (array-like, array-like), optional
        The tool's time arithmetic: a time convention
        (:data:`hosm.toolchains.common.TIME_CONVENTIONS`), a master's name (its convention,
        :data:`hosm.toolchains.registry.MASTERS`), or the ``(t_k, h_k)`` themselves
        (length ``steps`` each).
    initial_transfer : bool, optional
        Copy the outputs after initialization to the inputs before the first step (our
        master, libcosim, Ecos). False: every connected input is 0.0 during the first step
        (``fmpy.ssp.simulate_ssp``).
    steps : int, optional
        Number of steps, by default ``stop / tau``.
    record : sequence of (instance, var), optional
        Outputs to record, by default ``scenario.record``.

    Returns
    -------
    numpy.ndarray
        Structured array with ``time = k tau`` (``k = 0 .. steps``) and ``"inst.var"``;
        sample ``k`` holds the outputs after step ``k`` (sample 0: after initialization).
    """
    n = step_count(scenario.tau, scenario.stop) if steps is None else int(steps)
    if isinstance(times, str):
        convention = MASTERS[times].time_convention if times in MASTERS else times
        t, h = step_times(convention, scenario.tau, n)
    else:
        t, h = (np.asarray(x, dtype=float) for x in times)
        if t.shape != (n,) or h.shape != (n,):
            raise ToolchainError(f"times: expected two arrays of {n} steps, got shapes "
                                 f"{t.shape} and {h.shape}")
    comps = scenario.components()
    return simulate(comps, scenario.connections, scenario.tau, None, ordering="jacobi",
                    order=list(comps), record=list(scenario.record if record is None
                                                    else record),
                    times=(t, h), initial_transfer=initial_transfer)


def cross_master_scenario(name, tau=None, stop=None, sets=()):
    """The scenario ``name`` in Jacobi order with the horizon of :data:`CROSS_MASTER_CASES`
    (or ``tau``/``stop``), its window widened to the whole run."""
    default_tau, default_stop = CROSS_MASTER_CASES.get(name, (None, None))
    s = sc.load(name)
    tau = tau or default_tau or s.tau
    stop = stop or default_stop or s.stop
    return s.with_overrides(tau=tau, stop=stop,
                            sets=["ordering=jacobi", f"window=0:{stop!r}", *sets])


def _as_dict(array):
    return {name: np.asarray(array[name]) for name in array.dtype.names}


@dataclass
class Comparison:
    """One tool against our master on one system (see :func:`compare_masters`).

    ``max_diff`` maps every recorded output to max_k |tool - ours| over the run, after the
    tool's documented alignment; ``reproduced_diff`` to max_k |tool - in-process loop with
    the tool's own time arithmetic| (0.0: the difference is fully explained).
    """

    tool: str
    scenario: str
    tau: float
    stop: float
    samples: int
    sigma: str
    max_diff: dict
    reproduced_diff: dict
    printed_diff: dict = field(default_factory=dict)
    result: dict = field(default_factory=dict, repr=False)
    reference: dict = field(default_factory=dict, repr=False)

    @property
    def sigma_diff(self):
        """max_k |sigma_tool - sigma_ours| over the run."""
        return self.max_diff[self.sigma]


def _max_abs(a, b):
    a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    if a.shape != b.shape:
        raise ToolchainError(f"results of different lengths: {a.shape} and {b.shape}")
    return float(np.max(np.abs(a - b))) if a.size else 0.0


def compare_masters(scenario, build_dir, tools=("libcosim", "ecos", "ecos-cli"), *,
                    out_dir=None, reference=None, ssp_path=None, cli_env=None):
    """Run ``scenario`` under each tool and under our master, both in Jacobi order.

    Parameters
    ----------
    scenario : hosm.scenario.Scenario
        The system (see :func:`cross_master_scenario`).
    build_dir : path-like
        Folder of the FMUs.
    tools : sequence of str, optional
        Among ``"libcosim"``, ``"ecos"``, ``"ecos-cli"`` (default: all three).
    out_dir : path-like, optional
        Working folder of ``ecos-cli`` (required for it).
    reference : dict, optional
        Our master's result, if already computed (``run_system("hosm", ...)``).
    ssp_path : path-like, optional
        The SSP file that ``ecos-cli`` runs (by default one written from the scenario).
    cli_env : dict, optional
        The environment of ``ecos-cli`` (see :func:`run_system`).

    Returns
    -------
    dict of str to Comparison
        For every output recorded by ``scenario.record``: ``max_diff`` over ``k = 0 .. n``
        against our master; ``reproduced_diff`` against :func:`jacobi_in_process` with the
        tool's time convention (:data:`hosm.toolchains.common.TIME_CONVENTIONS`). ``ecos-cli``
        prints six decimals: its
        ``printed_diff`` compares with :func:`printed` of our values.
    """
    outputs = [r for r in scenario.record]
    ours = reference if reference is not None else run_system("hosm", scenario, build_dir,
                                                              record=outputs)
    report = {}
    reproductions = {}
    twin = not scenario.user_fmus()  # a user's FMU has no in-process twin
    for tool in tools:
        if tool not in ("libcosim", "ecos", "ecos-cli"):
            raise ToolchainError(f"tool = {tool!r}: expected libcosim, ecos or ecos-cli "
                                 f"(fmpy-ssp: compare_fmpy_ssp)")
        theirs = run_system(tool, scenario, build_dir, record=outputs, ssp_path=ssp_path,
                            out_dir=None if out_dir is None else Path(out_dir) / tool,
                            cli_env=cli_env)
        convention = MASTERS[tool].time_convention
        if convention not in reproductions and twin:
            reproductions[convention] = _as_dict(jacobi_in_process(scenario, times=convention,
                                                                   record=outputs))
        again = reproductions.get(convention)
        names = [f"{i}.{v}" for i, v in outputs]
        np.testing.assert_array_equal(theirs["time"], ours["time"])
        cmp = Comparison(
            tool=tool, scenario=scenario.name, tau=scenario.tau, stop=scenario.stop,
            samples=len(ours["time"]), sigma=scenario.metrics[0],
            max_diff={k: _max_abs(theirs[k], ours[k]) for k in names},
            reproduced_diff={} if again is None else {
                k: _max_abs(theirs[k], printed(again[k]) if tool == "ecos-cli" else again[k])
                for k in names},
            result=theirs, reference=ours)
        if tool == "ecos-cli":
            cmp.printed_diff = {k: _max_abs(theirs[k], printed(ours[k])) for k in names}
        report[tool] = cmp
    return report


def compare_fmpy_ssp(scenario, build_dir, *, ssp_path=None, reference=None):
    """Run the scenario's SSP in ``fmpy.ssp.simulate_ssp`` and account for its semantics.

    fmpy ignores the SSP's ParameterBindings (the scenario's parameters go in as its
    ``parameter_set``), starts every connector at 0.0 (no initial transfer: the
    controller's first sample of sigma is 0, not sigma(0)), reports row ``k - 1`` for the
    values after step ``k`` and steps on an accumulated float time.

    Returns
    -------
    Comparison
        ``reproduced_diff``: against :func:`jacobi_in_process` without the initial transfer
        and with fmpy's time (the accounted comparison); ``max_diff``: against our master
        at the same ``k`` without that accounting (how much the missing initial transfer
        matters), over the ``k = 1 .. n`` both have.
    """
    outputs = list(scenario.record)
    names = [f"{i}.{v}" for i, v in outputs]
    theirs = run_system("fmpy-ssp", scenario, build_dir, record=outputs, ssp_path=ssp_path)
    m = len(theirs["time"])
    again = None if scenario.user_fmus() else _as_dict(jacobi_in_process(
        scenario, times="fmpy-ssp", initial_transfer=False, steps=m, record=outputs))
    ours = reference if reference is not None else run_system("hosm", scenario, build_dir,
                                                              record=outputs)
    n = len(ours["time"]) - 1
    return Comparison(
        tool="fmpy-ssp", scenario=scenario.name, tau=scenario.tau, stop=scenario.stop,
        samples=m, sigma=scenario.metrics[0],
        max_diff={k: _max_abs(theirs[k][:n], ours[k][1:n + 1]) for k in names},
        reproduced_diff={} if again is None else {k: _max_abs(theirs[k], again[k][1:])
                                                  for k in names},
        result=theirs, reference=again or {})


def _fmt(x):
    return f"{x:.2e}" if x else "0"


def compare_scenario(s, build_dir, out_dir, cli_env=None):
    """Every tool on the scenario ``s`` against our master, both Jacobi: the
    :class:`Comparison` of libcosim, Ecos (API and CLI) and fmpy's ``simulate_ssp``."""
    ours = run_system("hosm", s, build_dir)
    rows = list(compare_masters(s, build_dir, out_dir=out_dir, reference=ours,
                                cli_env=cli_env).values())
    rows.append(compare_fmpy_ssp(s, build_dir, reference=ours))
    return rows


def format_comparison(name, s, c):
    """One line of ``hosm crosscheck --masters``."""
    if c.tool == "ecos-cli":
        note = f" (prints six decimals; ours printed alike: {_fmt(c.printed_diff[c.sigma])})"
    elif c.tool == "fmpy-ssp":
        note = " (its connectors start at 0: another run)"
    else:
        note = ""
    again = (_fmt(max(c.reproduced_diff.values())) if c.reproduced_diff else
             "- (a user's FMU has no in-process twin)")
    return (f"  {name:<7} tau={s.tau:<6g} stop={s.stop:<3g} {c.tool:<9} {c.sigma} "
            f"{_fmt(c.sigma_diff):>8}{note}; reproduced {again}")
