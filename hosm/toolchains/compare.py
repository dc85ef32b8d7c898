"""Tool chains: the project's FMUs in masters, formats and hosts that we did not write.

An FMU is only as good as its behaviour in tools we did not write. This module runs the
project's systems there and says, to the last bit, why the numbers differ:

- **Independent masters.** :func:`run_system` runs a scenario in Jacobi order under
  ``hosm.master`` (ours), libcosim (libcosimpy), Ecos (ecospy's Python API and its C++
  command-line tool on an SSP file) or ``fmpy.ssp.simulate_ssp``;
  :func:`compare_masters` and :func:`compare_fmpy_ssp` give the largest difference of every
  recorded output against our master.
- **Their time arithmetic, reproduced.** Each tool passes its own floating-point
  ``(currentCommunicationPoint, communicationStepSize)`` to ``fmi2DoStep``
  (:data:`TIME_CONVENTIONS`, :func:`step_times`). :func:`jacobi_in_process` runs the same
  Jacobi loop on the ``hosm_core`` components (the code every FMU bundles) with a tool's
  times, so a tool's result can be reproduced exactly and a difference explained.
- **SSP 1.0.** :func:`write_car3_ssp` writes ``build/Car3.ssp`` (the two FMUs, their
  connections and the scenario's parameters), called by the build through
  :func:`build_extras`.
- **The FMI cross-check package.** :func:`write_cross_check` lays out every FMU as an FMI
  cross-check test FMU with a reference result computed in process on a defined input
  signal (the ``[crosscheck]`` of each model's ``model.toml``).
- **Commands.** ``hosm crosscheck`` and ``hosm ssp`` (:func:`crosscheck`,
  :func:`scenario_ssp`; their options are defined in :mod:`hosm.cli`).

Time conventions
----------------
With ``tau`` the communication step and ``k = 0, 1, ...`` the step number, ``fmi2DoStep``
receives (measured on a probe FMU that echoes its arguments; every convention below is
bit-exact):

========== ============================================= ===================================
convention ``currentCommunicationPoint`` t_k             ``communicationStepSize`` h_k
========== ============================================= ===================================
hosm       ``k * tau``                                   ``tau``
libcosim   ``(k * tau_ns) / 1e9`` (integer nanoseconds)  ``t_{k+1} - t_k`` (varies by ulps)
ecos       ``t_{k-1} + tau`` (accumulated float)         ``tau``
fmpy-ssp   ``t_{k-1} + tau`` (accumulated float)         ``tau``
fmpy       ``k * tau`` (``fmpy.simulate_fmu``)           ``(k + 1) * tau - k * tau``
========== ============================================= ===================================

The kinematic car integrates with ``h_k`` (explicit Euler), so libcosim's ulp-varying step
moves sigma by 4.4e-11 over 10 s (car3, tau = 1e-3); the integrator chain evaluates its
reference z(t) at ``t_k + h_k``, so Ecos's accumulated time moves sigma by about z'(t) times
the time error (5.7e-13 over 12 s, chain4, tau = 1e-2). The controller uses ``t_k`` only
for ``t_enable``, with a tolerance of ``1e-9 tau``. Nothing else in the FMUs depends on the
tool.

References
----------
A. Levant, "Universal single-input-single-output (SISO) sliding-mode controllers with
finite-time convergence", IEEE Trans. Automat. Contr. 46(9):1447-1451, 2001 (the systems).
Modelica Association, "System Structure and Parameterization (SSP) 1.0", 2019.
Modelica Association, "FMI Cross-Check Rules" (the vendor-tree layout).
"""
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from hosm_core.closed_loop import simulate, step_count
from hosm_core.errors import HosmError

from . import masters as em
from .crosscheck import run_cross_check, write_cross_check_tree
from .ssp import write_ssp
from .. import models, scenario as sc

__all__ = [
    "ToolchainError", "TIME_CONVENTIONS", "TOOLS", "CROSS_MASTER_CASES", "cross_check_models",
    "step_times", "fmpy_ssp_steps", "printed", "jacobi_in_process", "cross_master_scenario",
    "run_system", "Comparison", "compare_masters", "compare_fmpy_ssp", "ssp_name",
    "write_scenario_ssp", "write_car3_ssp", "fmpy_parameter_set", "native_host_env", "build_extras",
    "cross_check_reference", "write_cross_check",
]



class ToolchainError(HosmError, ValueError):
    """An unknown tool, time convention or model name, or an inconsistent tool result."""


#: convention -> what fmi2DoStep receives (see the module docstring)
TIME_CONVENTIONS = {
    "hosm": "t_k = k tau, h_k = tau (hosm.master, hosm_core.closed_loop)",
    "libcosim": "t_k = (k tau_ns) / 1e9 s, h_k = t_(k+1) - t_k (integer nanoseconds)",
    "ecos": "t_(k+1) = t_k + tau (accumulated float), h_k = tau",
    "fmpy-ssp": "t_(k+1) = t_k + tau (accumulated float), h_k = tau",
    "fmpy": "t_k = k tau, h_k = (k + 1) tau - k tau (fmpy.simulate_fmu)",
}

#: tool -> its time convention
TOOLS = {"hosm": "hosm", "libcosim": "libcosim", "ecos": "ecos", "ecos-cli": "ecos",
         "fmpy-ssp": "fmpy-ssp"}

#: the cross-master runs of the tests and of ``hosm crosscheck --masters``: scenario ->
#: (tau, stop). car3 over 10 s (10 000 steps) covers the switch-on at t_enable = 0.5 s and
#: the convergence of |sigma| from 5 m to about 1e-2 m in Jacobi order; chain4 runs the
#: paper's 12 s (1 200 steps, sliding from t of about 7 s).
CROSS_MASTER_CASES = {"car3": (1e-3, 10.0), "chain4": (1e-2, 12.0)}


def _check_tool(tool):
    if tool not in TOOLS:
        raise ToolchainError(f"tool = {tool!r}: expected one of {', '.join(TOOLS)}")
    return tool


# --------------------------------------------------------------------------------------
# time arithmetic of each tool, and the Jacobi loop in process
# --------------------------------------------------------------------------------------

def step_times(convention, tau, n):
    """The ``(t_k, h_k)`` that a tool passes to ``fmi2DoStep`` for steps ``k = 0 .. n-1``.

    Parameters
    ----------
    convention : str
        A key of :data:`TIME_CONVENTIONS` (or a key of :data:`TOOLS`).
    tau : float
        Communication step [s]; for ``"libcosim"`` a whole number of nanoseconds.
    n : int
        Number of steps.

    Returns
    -------
    t, h : numpy.ndarray
        Communication points and step sizes [s], float64, length ``n``.
    """
    convention = TOOLS.get(convention, convention)
    tau = float(tau)
    k = np.arange(n + 1)
    if convention == "hosm":
        t = k * tau
        return t[:-1], np.full(n, tau)
    if convention == "libcosim":
        tau_ns = round(tau * 1e9)
        if abs(tau_ns - tau * 1e9) > 1e-3:
            raise ToolchainError(f"tau = {tau!r}: libcosim counts time in integer nanoseconds")
        # int * int is exact, int / float rounds once: C++'s duration<double> conversion
        t = np.array([(int(i) * tau_ns) / 1e9 for i in k])
        return t[:-1], np.diff(t)
    if convention in ("ecos", "fmpy-ssp"):
        t = np.empty(n + 1)
        acc = 0.0
        for i in range(n + 1):
            t[i] = acc
            acc += tau
        return t[:-1], np.full(n, tau)
    if convention == "fmpy":
        t = k * tau
        return t[:-1], np.diff(t)
    raise ToolchainError(f"time convention {convention!r}: expected one of "
                         f"{', '.join(TIME_CONVENTIONS)}")


def fmpy_ssp_steps(tau, stop):
    """How many steps ``fmpy.ssp.simulate_ssp`` takes: it loops ``while time < stop`` on an
    accumulated float, so one more than ``stop / tau`` when the sum lands just below."""
    t, m = 0.0, 0
    while t < stop:
        t += tau
        m += 1
    return m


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
        The tool's time arithmetic, a key of :data:`TIME_CONVENTIONS` or :data:`TOOLS`, or
        the ``(t_k, h_k)`` themselves (length ``steps`` each).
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
        t, h = step_times(times, scenario.tau, n)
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


# --------------------------------------------------------------------------------------
# running a system under each tool
# --------------------------------------------------------------------------------------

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


def run_system(tool, scenario, build_dir, *, record=None, out_dir=None, ssp_path=None,
               cli_env=None):
    """Run ``scenario``'s FMUs under ``tool`` in Jacobi order.

    Parameters
    ----------
    tool : {"hosm", "libcosim", "ecos", "ecos-cli", "fmpy-ssp"}
        ``hosm``: :func:`hosm.master.cosimulate` with ``ordering="jacobi"``;
        ``libcosim``/``ecos``: :func:`hosm.toolchains.masters.run_libcosim` / ``run_ecos``;
        ``ecos-cli``: the Ecos command-line tool on an SSP file
        (:func:`hosm.toolchains.masters.run_ecos_cli_ssp`); ``fmpy-ssp``:
        ``fmpy.ssp.simulation.simulate_ssp`` with the scenario's parameters passed as its
        ``parameter_set`` (it ignores the SSP's bindings).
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
        fmpy-ssp: connectors start at 0.0); see :mod:`hosm.toolchains.masters`.
    """
    _check_tool(tool)
    fmus = scenario.fmus(build_dir)
    record = [tuple(r) for r in (scenario.record if record is None else record)]
    conns, params = list(scenario.connections), scenario.parameters
    if tool == "hosm":
        from ..master import cosimulate
        return _as_dict(cosimulate(fmus, conns, scenario.tau, scenario.stop,
                                   start_values=params, ordering="jacobi",
                                   order=scenario.order, record=record))
    if tool == "libcosim":
        return em.run_libcosim(fmus, conns, params, scenario.tau, scenario.stop, record)
    if tool == "ecos":
        return em.run_ecos(fmus, conns, params, scenario.tau, scenario.stop, record)
    if tool == "ecos-cli":
        if out_dir is None:
            raise ToolchainError("tool 'ecos-cli': expected out_dir for its CSV")
        out_dir = Path(out_dir)
        if ssp_path is None:
            ssp_path = write_scenario_ssp(scenario, build_dir,
                                          out_dir / f"{ssp_name(scenario.name)}.ssp")
        return em.run_ecos_cli_ssp(ssp_path, scenario.tau, scenario.stop, out_dir, record,
                                   env=cli_env)
    return _run_fmpy_ssp(scenario, build_dir, record, out_dir, ssp_path)


def _run_fmpy_ssp(scenario, build_dir, record, out_dir, ssp_path):
    import tempfile

    from fmpy.ssp.simulation import simulate_ssp

    with tempfile.TemporaryDirectory(prefix="hosm_ssp_") as tmp:
        if ssp_path is None:
            ssp_path = write_scenario_ssp(scenario, build_dir, Path(out_dir or tmp)
                                          / f"{ssp_name(scenario.name)}.ssp")
        rows = simulate_ssp(str(ssp_path), start_time=0.0, stop_time=scenario.stop,
                            step_size=scenario.tau, parameter_set=fmpy_parameter_set(scenario))
    m = fmpy_ssp_steps(scenario.tau, scenario.stop)
    if len(rows) != m:
        raise ToolchainError(f"fmpy simulate_ssp: expected {m} rows, got {len(rows)}")
    out = {"time": np.arange(1, m + 1) * float(scenario.tau)}
    for inst, var in record:
        name = f"{inst}.{var}"
        if name not in rows.dtype.names:
            raise ToolchainError(f"fmpy simulate_ssp reports connectors only: {name} is not "
                                 f"one (declare it with write_ssp(record=...))")
        out[name] = np.asarray(rows[name], dtype=float)
    return out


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
        tool's :data:`TIME_CONVENTIONS`. ``ecos-cli`` prints six decimals: its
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
        convention = TOOLS[tool]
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


# --------------------------------------------------------------------------------------
# SSP
# --------------------------------------------------------------------------------------

def ssp_name(scenario_name):
    """``car3`` -> ``Car3``: the SSP's system name and file stem."""
    return scenario_name[:1].upper() + scenario_name[1:]


def write_scenario_ssp(scenario, build_dir, path=None):
    """Write the scenario's system as an SSP 1.0 file.

    The SSP holds the scenario's FMUs (``resources/<Model>.fmu``), its connections, its
    parameters (ParameterBindings to ``resources/<instance>.ssv``, ParameterSet
    ``initialValues``) and ``DefaultExperiment`` 0 .. stop; every recorded output is a
    connector, so ``fmpy.ssp.simulate_ssp`` reports it.

    Parameters
    ----------
    scenario : hosm.scenario.Scenario
    build_dir : path-like
        Folder of the FMUs.
    path : path-like, optional
        The file, by default ``<build_dir>/<Name>.ssp``.

    Returns
    -------
    pathlib.Path
    """
    build_dir = Path(build_dir)
    path = Path(path) if path is not None else build_dir / f"{ssp_name(scenario.name)}.ssp"
    return write_ssp(path, scenario.fmus(build_dir), list(scenario.connections),
                        scenario.parameters, record=scenario.record,
                        system_name=ssp_name(scenario.name), start=0.0, stop=scenario.stop)


def write_car3_ssp(build_dir, scenario_name="car3"):
    """Write ``<build_dir>/Car3.ssp`` from the car3 scenario (see :func:`write_scenario_ssp`).

    ``build_dir`` resolved as ``hosm build`` does (:func:`hosm.builder.resolve_dest`).
    """
    from ..builder import resolve_dest
    build_dir = resolve_dest(build_dir)
    s = sc.load(scenario_name)
    return write_scenario_ssp(s, build_dir, build_dir / f"{ssp_name(s.name)}.ssp")


def fmpy_parameter_set(scenario):
    """The scenario's parameters as the ``parameter_set`` of ``fmpy.ssp.simulate_ssp``
    (names ``inst.var``, Python values), which ignores the SSP's own bindings."""
    from fmpy.ssp.ssd import Parameter, ParameterSet
    return ParameterSet(parameters=[Parameter(name=f"{inst}.{var}", value=value)
                                    for inst, values in scenario.parameters.items()
                                    for var, value in values.items()])


def native_host_env():
    """The whole environment in which the Ecos command-line tool runs the native FMUs:
    ``PATH=/usr/bin:/bin`` and nothing else (``env -i PATH=/usr/bin:/bin``): no Python
    variables, no ``LD_LIBRARY_PATH``. The ``ecos`` binary finds its own ``libtbb.so.12``
    through the run path ``tools/install_external_masters.sh`` gives it; the FMUs need
    nothing."""
    return {"PATH": "/usr/bin:/bin"}


def build_extras(build_dir, quiet=True, backends=("python", "native")):
    """What the build writes after the FMUs: ``Car3.ssp`` beside each backend's FMUs,
    ``<build_dir>/Car3.ssp`` (pythonfmu), ``<build_dir>/native/Car3.ssp`` (native) and
    ``<build_dir>/native/fmi3/Car3.ssp`` (native FMI 3.0, which Ecos runs), by the same
    writer. Returns the paths."""
    from ..backends import fmu_dir
    dirs = [fmu_dir(build_dir, b) for b in backends]
    if "native" in backends:
        dirs.append(fmu_dir(build_dir, "native", 3))
    paths = [write_car3_ssp(d) for d in dirs]
    if not quiet:
        for path in paths:
            print(f"Car3.ssp: written {path}")
    return paths


# --------------------------------------------------------------------------------------
# FMI cross-check package
# --------------------------------------------------------------------------------------

def cross_check_models(backend="python"):
    """The models that declare a cross-check experiment (``[crosscheck]`` in their
    ``model.toml``) and have an FMU in ``backend``."""
    return [m for m in models.names(backend) if models.get(m).crosscheck is not None]


def _tool_of(fmu_path):
    """``("PythonFMU", "0.7.0")`` from the FMU's generationTool."""
    from fmpy import read_model_description
    tool = read_model_description(str(fmu_path), validate=False).generationTool or "unknown"
    name, _, version = tool.rpartition(" ")
    return (name or version or "unknown").replace(" ", "_"), (version if name else "unknown")


def cross_check_reference(model):
    """The cross-check reference of ``model``, computed in process on ``hosm_core``.

    The component (the code the FMU bundles) with its default parameters steps from
    ``t_k = k h`` by ``h_k = (k + 1) h - k h`` (what ``fmpy.simulate_fmu`` passes) with
    the inputs sampled at ``t_k``: the FMU run by ``fmpy.simulate_fmu`` on the
    ``_in.csv`` gives the same numbers bit for bit (the tests check it).

    Returns
    -------
    ref, inputs : dict of str to numpy.ndarray
        ``"time"`` plus the outputs of the model's ``[crosscheck]`` (``k = 0 .. n``, sample 0
        after initialization) and ``"time"`` plus every input of the model.
    opts : dict
        ``start``, ``stop``, ``step``.
    """
    from hosm_core.components import COMPONENTS
    if model not in cross_check_models():
        raise ToolchainError(f"model {model!r}: expected one of "
                             f"{', '.join(cross_check_models())}")
    case = models.get(model).crosscheck
    n = step_count(case["step"], case["stop"])
    t = np.arange(n + 1) * case["step"]
    tk, hk = step_times("fmpy", case["step"], n)
    signals = models.get(model).input_signals(t)
    comp = COMPONENTS[model]()
    missing = set(comp.INPUTS) - set(signals)
    if missing:
        raise ToolchainError(f"{model}: the cross-check inputs lack {sorted(missing)}")
    ref = {"time": t, **{name: np.empty(n + 1) for name in case["outputs"]}}
    outputs = comp.outputs()
    for name in case["outputs"]:
        ref[name][0] = outputs[name]
    for k in range(n):
        outputs = comp.do_step(float(tk[k]), float(hk[k]),
                               {name: float(signals[name][k]) for name in comp.INPUTS})
        for name in case["outputs"]:
            ref[name][k + 1] = outputs[name]
    return ref, {"time": t, **signals}, {"start": 0.0, "stop": case["stop"], "step": case["step"]}


#: what a host needs to run each backend's FMU (the cross-check ReadMe's last section)
_RUNNING = {
    "python": "pythonfmu FMUs run Python inside the importer: the host needs CPython 3.11 "
              "(libpython3.11 preloaded in a non-Python importer, PYTHONHOME and PYTHONPATH "
              "set) and numpy >= 1.26 importable; pythonfmu's runtime is bundled in "
              "resources/. See the README of the hosm project, section Independent masters "
              "and tool chains.\n",
    "native": "A C source-code FMU: the host needs nothing but the FMU (the linux64 binary "
              "links libc and libm only). sources/ holds all.c and what it includes, listed "
              "under <SourceFiles> in the modelDescription, so `fmpy compile` (or any tool "
              "that builds source FMUs) makes the binary for another platform. Its numbers "
              "equal those of the pythonfmu FMU of the same name bit for bit.\n",
}


def _cross_check_readme(model, tool, version, opts, backend="python"):
    case = models.get(model).crosscheck
    inputs = ", ".join(sorted(case["inputs"]))
    return (f"# {model}\n\n"
            f"FMI 2.0 co-simulation FMU of the hosm project (Levant's sliding-mode control, "
            f"IEEE TAC 46(9), 2001), exported by {tool} {version} for linux64.\n\n"
            f"## Experiment\n\n{case['text']}\n\n"
            f"- Default parameters (the cross-check sets none); StartTime {opts['start']:g}, "
            f"StopTime {opts['stop']:g}, fixed communication step {opts['step']:g} s.\n"
            f"- `{model}_in.csv`: {inputs}, sampled at every communication point; the FMU "
            f"cannot interpolate inputs (canInterpolateInputs = false), so each sample is held "
            f"over its step.\n"
            f"- `{model}_ref.csv`: {', '.join(case['outputs'])} at every communication point "
            f"(the row at t holds the outputs after the step that ended at t; t = 0: after "
            f"initialization), computed by the FMU's own numerical core in process and equal "
            f"to `fmpy.simulate_fmu` (output_interval = StepSize) bit for bit.\n\n"
            f"## Running it\n\n" + _RUNNING[backend])


def write_cross_check(out_root, build_dir, backend="python"):
    """Write the FMI cross-check tree of every project FMU of ``backend``.

    For each model with a cross-check experiment (:func:`cross_check_models`) this writes
    ``<out_root>/fmus/2.0/cs/linux64/<tool>/<version>/<Model>/`` (tool and version from
    the FMU's generationTool, e.g. ``PythonFMU/0.7.0``) with ``<Model>.fmu``,
    ``<Model>_ref.csv`` (:func:`cross_check_reference`), ``<Model>_ref.opt``,
    ``<Model>_in.csv`` and ``ReadMe.md``. The native FMUs (``backend="native"``, tool
    ``hosm.native``, version the project's) go beside the pythonfmu ones in the same tree,
    with the same references.

    Parameters
    ----------
    out_root : path-like
        Root of the vendor tree (it gets ``fmus/``).
    build_dir : path-like
        The build folder: the FMUs are ``<build_dir>/<Model>.fmu`` (python) or
        ``<build_dir>/native/<Model>.fmu`` (native; :func:`hosm.backends.fmu_dir`).
    backend : {"python", "native"}

    Returns
    -------
    dict of str to pathlib.Path
        Model name -> its folder.
    """
    from ..backends import fmu_dir
    build_dir = fmu_dir(build_dir, backend)
    written = {}
    for model in cross_check_models(backend):
        fmu = build_dir / f"{model}.fmu"
        if not fmu.is_file():
            raise ToolchainError(f"{fmu}: no such FMU (build it with `hosm build`)")
        tool, version = _tool_of(fmu)
        if version == "unknown" and tool == "hosm.native":  # its generationTool has no version
            import importlib.metadata
            version = importlib.metadata.version("hosm")
        ref, inputs, opts = cross_check_reference(model)
        written[model] = write_cross_check_tree(
            out_root, tool, version, model, fmu, ref, opts["start"], opts["stop"],
            opts["step"], inputs, readme=_cross_check_readme(model, tool, version, opts,
                                                             backend))
    return written


# --------------------------------------------------------------------------------------
# commands
# --------------------------------------------------------------------------------------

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


def crosscheck(out, build_dir=None, backend="python", validate=True, masters=False,
               scenarios=(), quiet=True):
    """``hosm crosscheck``: write the FMI cross-check tree of the project's FMUs of ``backend``
    and validate it with fmpy (unless ``validate`` is False); with ``masters``, run car3 and
    chain4 under every tool (:func:`compare_scenario`). With ``scenarios`` (names or scenario
    files, a user's FMU allowed), run those under every tool instead of writing the tree.
    ``--backend native``: the native FMUs, and the Ecos CLI in a clean environment (PATH
    only). Returns the exit status: 0 when every FMU passed."""
    from .. import backends
    paths = backends.ensure(build_dir, backend, quiet=quiet)
    fmus = Path(next(iter(paths.values()))).parent  # the backend's FMUs
    base_dir = fmus.parent if backend == "native" else fmus
    cli_env = native_host_env() if backend == "native" else None
    out = Path(out)
    ok = True
    if not scenarios:
        written = write_cross_check(out, base_dir, backend)
        if not validate:
            for model, folder in written.items():
                print(f"{model:<16} {folder}")
        else:
            report = {Path(e["path"]).resolve(): e for e in run_cross_check(out).values()}
            for model, folder in written.items():
                entry = report[Path(folder).resolve()]
                ok &= entry["passed"]
                print(f"{model:<16} {'passed' if entry['passed'] else 'FAILED'}  {folder}")
                for message in entry["messages"]:
                    print(f"    {message}")
    if masters or scenarios:
        print(f"{backend} FMUs: max over the run of |output(tool) - output(hosm.master)|, "
              "both Jacobi; reproduced: against the in-process loop with the tool's own time "
              "arithmetic" + (f"; the Ecos CLI with only {', '.join(sorted(cli_env))} set"
                              if cli_env else ""))
        for name in scenarios or CROSS_MASTER_CASES:
            s = cross_master_scenario(name)
            for c in compare_scenario(s, fmus, out / "masters" / backend / s.name, cli_env):
                print(format_comparison(s.name, s, c))
    return 0 if ok else 1


def scenario_ssp(scenario, out=None, tau=None, stop=None, sets=(), backend="python",
                 build_dir=None, quiet=True):
    """``hosm ssp``: write a scenario's SSP 1.0 file (the ``backend``'s FMUs, and a user's
    FMU as it is); return its path (default ``out/<Scenario>.ssp``)."""
    from ..backends import ensure
    s = sc.load(scenario)
    sets = list(sets or ())
    if stop is not None and s.window[1] > stop:  # the SSP has no window
        sets.append(f"window=0:{stop!r}")
    s = s.with_overrides(tau=tau, stop=stop, sets=sets)
    paths = ensure(build_dir, backend, quiet=quiet)
    fmus = Path(next(iter(paths.values()))).parent
    path = Path(out) if out else Path("out") / f"{ssp_name(s.name)}.ssp"
    return write_scenario_ssp(s, fmus, path)
