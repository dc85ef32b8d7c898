"""Smoke test of the independent masters (hosm.toolchains.libcosim, .ecos, .ssp) on two
trivial pythonfmu FMUs.

A plain Jacobi loop on fmpy.fmi2.FMU2Slave is the reference. libcosim, Ecos (Python API),
the Ecos command-line tool on an SSP file and fmpy's simulate_ssp must agree with it to
1e-12, each with its documented offsets (see the module docstrings of hosm.toolchains.libcosim,
.ecos and .fmpy_ssp). libcosimpy and ecospy are installed by `make test`
(tools/install_external_masters.sh); where they are missing these tests fail, naming the
install script.
"""
import math
import subprocess
import sys
import textwrap
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[1]

from hosm.toolchains import crosscheck, ssp as ssp_writer  # noqa: E402
from hosm.toolchains import common, ecos, libcosim  # noqa: E402

pytestmark = [pytest.mark.fmus, pytest.mark.tools,  # libcosim, Ecos
              pytest.mark.xdist_group("external_smoke")]  # one worker: the module fixtures once (conftest)

ATOL = 1e-12
TAU = 0.1
STOP = 1.7  # 17 steps: the Ecos CLI alone would stop after 16 (accumulated float time)
N = 17
START_VALUES = {"src": {"amp": 1.5, "n0": 3}, "g": {"k": 2, "negate": True}}
CONNECTIONS = [("src", "y", "g", "u")]
RECORD = [("src", "y"), ("src", "count"), ("g", "u"), ("g", "y")]
OUTPUTS = ["src.y", "src.count", "g.y"]
INSTALL_HINT = "run tools/install_external_masters.sh"

SOURCE = '''
import math
from pythonfmu import Fmi2Slave, Fmi2Causality, Fmi2Variability, Fmi2Initial, Real, Integer


class hosm_xm_source(Fmi2Slave):
    """y = amp * (n0 + count) + 0.25 * sin(t_end); count = number of steps taken."""

    author = "hosm"
    description = "trivial counter source for the external-master smoke test"

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.amp = 1.0
        self.n0 = 0
        self.count = 0
        self.y = 0.0
        self.register_variable(Real("amp", causality=Fmi2Causality.parameter,
                                    variability=Fmi2Variability.tunable))
        self.register_variable(Integer("n0", causality=Fmi2Causality.parameter,
                                       variability=Fmi2Variability.fixed))
        self.register_variable(Real("y", causality=Fmi2Causality.output,
                                    initial=Fmi2Initial.exact))
        self.register_variable(Integer("count", causality=Fmi2Causality.output,
                                       variability=Fmi2Variability.discrete,
                                       initial=Fmi2Initial.exact))

    def exit_initialization_mode(self):
        self.y = self.amp * self.n0

    def do_step(self, current_time, step_size):
        self.count += 1
        self.y = self.amp * (self.n0 + self.count) + 0.25 * math.sin(current_time + step_size)
        return True
'''

GAIN = '''
from pythonfmu import Fmi2Slave, Fmi2Causality, Fmi2Variability, Fmi2Initial, Real, Boolean


class hosm_xm_gain(Fmi2Slave):
    """y = k * u (-k * u if negate), computed in do_step from the input held over the step."""

    author = "hosm"
    description = "trivial gain for the external-master smoke test"

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.k = 2.0
        self.negate = False
        self.u = 0.0
        self.y = 0.0
        self.register_variable(Real("k", causality=Fmi2Causality.parameter,
                                    variability=Fmi2Variability.tunable))
        self.register_variable(Boolean("negate", causality=Fmi2Causality.parameter,
                                       variability=Fmi2Variability.fixed))
        self.register_variable(Real("u", causality=Fmi2Causality.input))
        self.register_variable(Real("y", causality=Fmi2Causality.output,
                                    initial=Fmi2Initial.exact))

    def _gain(self):
        return -self.k if self.negate else self.k

    def exit_initialization_mode(self):
        self.y = self._gain() * self.u

    def do_step(self, current_time, step_size):
        self.y = self._gain() * self.u
        return True
'''


def _usable(module):
    """True if the project's own loader (:func:`hosm.toolchains.common.import_optional`,
    the way every master is loaded) imports ``module``."""
    try:
        common.import_optional(module, module, "(any)")
    except common.ExternalMasterUnavailable:
        return False
    return True


def _require(module, what):
    """A marker that fails (never skips) the test when ``module`` cannot be imported."""
    def mark(fn):
        def wrapper(*args, **kwargs):
            if not _usable(module):
                pytest.fail(f"{what} is not installed: {INSTALL_HINT}")
            return fn(*args, **kwargs)
        import functools
        return functools.wraps(fn)(wrapper)
    return mark


needs_libcosim = _require("libcosimpy", "libcosimpy")
needs_ecos = _require("ecospy", "ecospy (with PyPI's tbb)")


@pytest.fixture(scope="module")
def fmus(tmp_path_factory):
    """Build the two FMUs with `python -m pythonfmu build -f script.py -d dir`."""
    work = tmp_path_factory.mktemp("xm_fmus")
    out = {}
    for inst, (name, text) in {"src": ("hosm_xm_source", SOURCE),
                               "g": ("hosm_xm_gain", GAIN)}.items():
        script = work / f"{name}.py"
        script.write_text(textwrap.dedent(text))
        subprocess.run([sys.executable, "-m", "pythonfmu", "build", "-f", str(script),
                        "-d", str(work)], check=True, capture_output=True, timeout=120)
        out[inst] = str(work / f"{name}.fmu")
        assert Path(out[inst]).is_file()
    return out


def jacobi_reference(fmus, connections, start_values, tau, n, record, initial_transfer=True):
    """Plain Jacobi loop on FMU2Slave: every FMU steps from t_k, then outputs go to inputs.

    Sample 0 is read after initialization (and after the initial transfer when
    ``initial_transfer``), sample k + 1 after the k-th step and its transfer.
    """
    from fmpy import extract, read_model_description
    from fmpy.fmi2 import FMU2Slave

    slaves, variables, dirs = {}, {}, []
    for inst, path in fmus.items():
        md = read_model_description(path)
        dirs.append(extract(path))
        slaves[inst] = FMU2Slave(guid=md.guid, unzipDirectory=dirs[-1],
                                 modelIdentifier=md.coSimulation.modelIdentifier,
                                 instanceName=inst)
        variables[inst] = {v.name: v for v in md.modelVariables}

    def get(inst, var):
        v = variables[inst][var]
        fn = {"Real": slaves[inst].getReal, "Integer": slaves[inst].getInteger,
              "Boolean": slaves[inst].getBoolean}[v.type]
        return fn([v.valueReference])[0]

    def put(inst, var, value):
        v = variables[inst][var]
        fn = {"Real": slaves[inst].setReal, "Integer": slaves[inst].setInteger,
              "Boolean": slaves[inst].setBoolean}[v.type]
        fn([v.valueReference], [value])

    def transfer():
        values = [get(si, sv) for si, sv, _, _ in connections]
        for (_, _, di, dv), value in zip(connections, values):
            put(di, dv, value)

    for inst, slave in slaves.items():
        slave.instantiate()
        slave.setupExperiment(startTime=0.0)
        for var, value in start_values.get(inst, {}).items():
            kind = variables[inst][var].type
            put(inst, var, float(value) if kind == "Real" else value)
        slave.enterInitializationMode()
    for slave in slaves.values():
        slave.exitInitializationMode()
    if initial_transfer:
        transfer()
    out = {f"{i}.{v}": [get(i, v)] for i, v in record}
    for k in range(n):
        for slave in slaves.values():
            slave.doStep(currentCommunicationPoint=k * tau, communicationStepSize=tau)
        transfer()
        for i, v in record:
            out[f"{i}.{v}"].append(get(i, v))
    for slave in slaves.values():
        slave.terminate()
        slave.freeInstance()
    result = {"time": np.arange(n + 1) * tau}
    result.update({k: np.array(v) for k, v in out.items()})
    return result


@pytest.fixture(scope="module")
def reference(fmus):
    return jacobi_reference(fmus, CONNECTIONS, START_VALUES, TAU, N, RECORD)


def _close(actual, expected):
    np.testing.assert_allclose(np.asarray(actual, dtype=float), np.asarray(expected, dtype=float),
                               rtol=0, atol=ATOL)


def test_reference_loop_is_the_documented_jacobi_loop(reference):
    k = np.arange(N + 1)
    amp, n0, gain = 1.5, 3, -2.0
    y = amp * (n0 + k) + 0.25 * np.sin(k * TAU)
    y[0] = amp * n0
    _close(reference["src.y"], y)
    np.testing.assert_array_equal(reference["src.count"], k)
    _close(reference["g.u"], y)                      # copied right after each step
    _close(reference["g.y"][1:], gain * y[:-1])      # one step of Jacobi delay
    assert reference["g.y"][0] == 0.0                # exitInitializationMode saw u = 0
    _close(reference["time"], k * TAU)


@needs_libcosim
def test_libcosim_matches_reference(fmus, reference):
    res = libcosim.run_libcosim(fmus, CONNECTIONS, START_VALUES, TAU, STOP, RECORD)
    assert set(res) == {"time"} | {f"{i}.{v}" for i, v in RECORD}
    np.testing.assert_array_equal(res["time"], np.arange(N + 1) * TAU)
    for name in OUTPUTS:
        _close(res[name], reference[name])
    assert res["src.count"].dtype == np.int64
    # inputs: the value the FMU held during the step that ended at t_k
    assert res["g.u"][0] == 0.0                      # the input's start value
    _close(res["g.u"][1:], reference["g.u"][:-1])


@needs_ecos
def test_ecos_matches_reference(fmus, reference):
    res = ecos.run_ecos(fmus, CONNECTIONS, START_VALUES, TAU, STOP, RECORD)
    np.testing.assert_array_equal(res["time"], np.arange(N + 1) * TAU)
    for name, _ in reference.items():
        _close(res[name], reference[name])


def _six_decimals(values):
    """What the Ecos CLI's CSV writer (C's %f) makes of a Real value."""
    return np.array([float(f"{x:f}") for x in values])


@needs_ecos
@pytest.mark.parametrize("parameters", ["ssv", "inline"])
def test_ecos_cli_on_ssp_matches_reference(fmus, reference, tmp_path, parameters):
    ssp = ssp_writer.write_ssp(tmp_path / "xm.ssp", fmus, CONNECTIONS, START_VALUES, record=RECORD,
                       parameters=parameters, start=0.0, stop=STOP)
    for stop in (STOP, 0.5):  # 0.5: fewer than 10 steps, which the bare CLI dies on
        n = round(stop / TAU)
        res = ecos.run_ecos_cli_ssp(ssp, TAU, stop, tmp_path / f"out_{n}", RECORD)
        np.testing.assert_array_equal(res["time"], np.arange(n + 1) * TAU)
        for name in ("src.y", "g.u", "g.y"):
            _close(res[name], _six_decimals(reference[name][: n + 1]))
        np.testing.assert_array_equal(res["src.count"], reference["src.count"][: n + 1])


def test_fmpy_simulate_ssp_matches_reference_with_its_offsets(fmus, tmp_path):
    from fmpy.ssp.simulation import simulate_ssp
    from fmpy.ssp.ssd import Parameter, ParameterSet, read_ssd

    ssp = ssp_writer.write_ssp(tmp_path / "xm.ssp", fmus, CONNECTIONS, START_VALUES, record=RECORD)
    ssd = read_ssd(str(ssp))  # validates against fmpy's SSP 1.0 schema
    bound = {c.name: {p.name: p.value for b in c.parameterBindings for s in b.parameterValues
                      for p in s.parameters} for c in ssd.system.elements}
    assert bound == {"src": {"amp": "1.5", "n0": "3"}, "g": {"k": "2.0", "negate": "true"}}

    # offset 1: simulate_ssp ignores ParameterBindings, so pass the values explicitly
    pset = ParameterSet(parameters=[Parameter(name=f"{i}.{v}", value=x)
                                    for i, d in START_VALUES.items() for v, x in d.items()])
    res = simulate_ssp(str(ssp), start_time=0.0, stop_time=STOP, step_size=TAU,
                       parameter_set=pset)
    # offset 2: `while time < stop` on an accumulated float may take one extra step
    t, m = 0.0, 0
    while t < STOP:
        t += TAU
        m += 1
    assert len(res) == m and m in (N, N + 1)
    # offset 3: connectors start at 0.0 (no initial transfer), and row i, labelled t_i,
    # holds the values after the step that ends at t_{i+1}
    ref = jacobi_reference(fmus, CONNECTIONS, START_VALUES, TAU, m, RECORD,
                           initial_transfer=False)
    _close(res["time"], ref["time"][:m])
    for name in ("src.y", "src.count", "g.u", "g.y"):
        _close(res[name], ref[name][1:])

    # without parameter_set the bound values are not applied (defaults amp=1, n0=0, k=2)
    plain = simulate_ssp(str(ssp), start_time=0.0, stop_time=0.3, step_size=TAU)
    _close(plain["src.y"][:1], [1.0 + 0.25 * math.sin(TAU)])


def test_cross_check_tree_passes(fmus, tmp_path):
    n, tau = 20, 0.1
    src = jacobi_reference({"src": fmus["src"]}, [], {}, tau, n, [("src", "y"), ("src", "count")])
    crosscheck.write_cross_check_tree(tmp_path, "PythonFMU", "0.7.0", "hosm_xm_source", fmus["src"],
                              {"time": src["time"], "y": src["src.y"], "count": src["src.count"]},
                              0.0, n * tau, tau)
    t = np.arange(n + 1) * tau
    u = np.sin(t)
    y = 2.0 * np.concatenate([u[:1], u[:-1]])  # y(t_{k+1}) = 2 u(t_k); y(0) = 2 u(0)
    model_dir = crosscheck.write_cross_check_tree(tmp_path, "PythonFMU", "0.7.0", "hosm_xm_gain",
                                          fmus["g"], {"time": t, "y": y}, 0.0, n * tau, tau,
                                          inputs={"time": t, "u": u})
    assert model_dir == tmp_path / "fmus/2.0/cs/linux64/PythonFMU/0.7.0/hosm_xm_gain"
    assert sorted(p.name for p in model_dir.iterdir()) == [
        "ReadMe.md", "hosm_xm_gain.fmu", "hosm_xm_gain_in.csv", "hosm_xm_gain_ref.csv",
        "hosm_xm_gain_ref.opt"]
    report = crosscheck.run_cross_check(tmp_path)
    assert set(report) == {"hosm_xm_source", "hosm_xm_gain"}
    for model, entry in report.items():
        assert entry["passed"], (model, entry["messages"])

    # fmpy's own walker finds both test FMUs and no problem
    from fmpy.cross_check.validate_vendor_repo import validate_repo
    assert validate_repo(str(tmp_path)) == (2, 0, [])

    # a wrong reference fails the band test
    crosscheck.write_cross_check_tree(tmp_path, "PythonFMU", "0.7.0", "hosm_xm_gain", fmus["g"],
                              {"time": t, "y": y + 10.0 * np.cos(5.0 * t)}, 0.0, n * tau, tau,
                              inputs={"time": t, "u": u})
    bad = crosscheck.run_cross_check(tmp_path)["hosm_xm_gain"]
    assert not bad["passed"] and "epsilon band" in bad["messages"][0]


@needs_libcosim
@needs_ecos
def test_failing_fmu_is_an_error_not_a_crash(fmus, tmp_path):
    # a gain whose do_step raises (fmi2Fatal) after t = 0.25
    script = tmp_path / "hosm_xm_raising.py"
    script.write_text(textwrap.dedent(GAIN).replace("hosm_xm_gain", "hosm_xm_raising").replace(
        "        self.y = self._gain() * self.u\n        return True",
        "        if current_time > 0.25:\n"
        # give back the references pythonfmu 0.7.0's exception handler drops, so the host
        # process survives the failure (the workarounds file is bundled below)
        "            from pythonfmu_workarounds import repair_failed_call\n"
        "            repair_failed_call(self)\n"
        "            raise RuntimeError('boom')\n"
        "        self.y = self._gain() * self.u\n        return True"))
    from hosm.pythonfmu_support import build_args
    subprocess.run(build_args(script, tmp_path), check=True, capture_output=True, timeout=120)
    bad = {"src": fmus["src"], "g": str(tmp_path / "hosm_xm_raising.fmu")}
    with pytest.raises(common.ExternalMasterError, match="boom"):
        libcosim.run_libcosim(bad, CONNECTIONS, {}, TAU, 1.0, [("g", "y")], log_level="fatal")
    # Ecos's behaviour, not ours: it ignores the fmi2Fatal of doStep and keeps stepping, so
    # the failed FMU's output stops changing. (Without the reference give-back above, the
    # pythonfmu bug made the process crash instead.)
    res = ecos.run_ecos(bad, CONNECTIONS, {}, TAU, 1.0, [("g", "y")])
    after = res["g.y"][res["time"] > 0.25 + 2 * TAU]
    assert len(after) > 5 and np.all(after == after[0])


def test_missing_package_raises_clear_error(fmus, monkeypatch):
    from hosm_core.errors import HosmError

    monkeypatch.setitem(sys.modules, "libcosimpy", None)
    with pytest.raises(common.ExternalMasterUnavailable,
                       match="libcosimpy.*install_external_masters"):
        libcosim.run_libcosim(fmus, CONNECTIONS, START_VALUES, TAU, STOP, RECORD)
    monkeypatch.setitem(sys.modules, "ecospy", None)
    with pytest.raises(HosmError, match="ecospy.*libtbb.so.12.*install_external_masters"):
        ecos.run_ecos(fmus, CONNECTIONS, START_VALUES, TAU, STOP, RECORD)
    assert issubclass(common.ExternalMasterUnavailable, RuntimeError)


def test_invalid_arguments_are_rejected_before_running(fmus):
    with pytest.raises(common.ExternalMasterError, match="nanoseconds"):
        libcosim.run_libcosim(fmus, CONNECTIONS, START_VALUES, 1.0 / 3.0, 1.0, RECORD)
    with pytest.raises(common.ExternalMasterError, match="divides the horizon"):
        ecos.run_ecos(fmus, CONNECTIONS, START_VALUES, 0.1, 0.25, RECORD)
    with pytest.raises(common.ExternalMasterError, match="unknown variable"):
        ecos.run_ecos(fmus, [("src", "nope", "g", "u")], {}, TAU, STOP, RECORD)
    with pytest.raises(common.ExternalMasterError, match="expected an output to an input"):
        libcosim.run_libcosim(fmus, [("src", "y", "g", "y")], {}, TAU, STOP, RECORD)
    with pytest.raises(common.ExternalMasterError, match="expected an integer"):
        ecos.run_ecos(fmus, CONNECTIONS, {"src": {"n0": 1.5}}, TAU, STOP, RECORD)
