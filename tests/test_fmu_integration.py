"""Integration tier: build the FMUs once per session and run them with fmpy.

Every comparison is against the in-process hosm_core component on the same samples, at the same
communication points ``t_k = k h`` with ``h`` a power of two (so every time and step is exact in
binary and fmpy's ``start + (n + 1) * output_interval`` gives the same steps as ``k h``).
"""
import json
import math
import os
import shutil
import subprocess
import sys
import textwrap
import zipfile

import numpy as np
import pytest
from fmpy import read_model_description, simulate_fmu
from fmpy.fmi1 import FMICallException
from fmpy.validation import validate_fmu

import hosm_core
from hosm import builder, models

from helpers.fmu_cases import ADAPTER_MODELS as MODELS, CASES  # shared with the other FMU test tier
from helpers.fmu_run import (FATAL, H, Log, read_outputs, reference, run_steps, setup,
                             slave, stepwise_input)

pytestmark = pytest.mark.fmus

REPO = builder.REPO


@pytest.fixture(scope="session")
def fmus(fmu_dir):
    """model name -> path, from the session's build (tests/conftest.py)."""
    return builder.ensure(fmu_dir)


# --- build ---------------------------------------------------------------------------------

def test_build_produces_valid_up_to_date_fmus(fmus):
    assert sorted(fmus) == models.names()
    for name, path in fmus.items():
        assert validate_fmu(str(path)) == [], name
        md = read_model_description(str(path))
        assert md.coSimulation.canGetAndSetFMUstate
        assert md.guid == builder.pythonfmu.guid(name)
        for v in md.modelVariables:
            if v.causality == "output":
                assert v.initial == "exact" and v.start is not None, v.name
            if v.type in ("Integer", "Boolean"):
                assert v.variability in ("fixed", "discrete"), v.name
    mtimes = {n: p.stat().st_mtime_ns for n, p in fmus.items()}
    again = builder.ensure(next(iter(fmus.values())).parent)
    assert again == fmus
    assert {n: p.stat().st_mtime_ns for n, p in again.items()} == mtimes  # nothing rebuilt


def test_build_is_reproducible(fmus, tmp_path):
    path = builder.build(tmp_path, names=["IntegratorChain"], backends=("python",), force=True,
                       quiet=True)["python"]["IntegratorChain"]
    assert path.read_bytes() == fmus["IntegratorChain"].read_bytes()
    with zipfile.ZipFile(path) as z:
        names = z.namelist()
    assert "resources/hosm_core/component.py" in names
    assert "resources/hosm_fmu_adapter.py" in names
    assert "resources/fmu_src/IntegratorChain/interface.csv" in names
    assert "resources/fmu_src/IntegratorChain/model.py" in names


def _relative_imports(path):
    """The sibling modules ``path`` imports relatively (``from . import x``, ``from .x``)."""
    import ast
    found = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.ImportFrom) and node.level == 1:
            found.update([node.module] if node.module else [a.name for a in node.names])
    return found


def test_controller_fmu_bundles_only_what_it_runs(fmus):
    with zipfile.ZipFile(fmus["HosmController"]) as z:
        resources = sorted(n for n in z.namelist() if n.startswith("resources/"))
    core = sorted(f"resources/hosm_core/{p.name}" for p in (REPO / "hosm_core").glob("*.py"))
    assert [n for n in resources if n.startswith("resources/hosm_core/")] == core
    for research in ("gain_search", "accuracy", "car_study", "sweep", "studies"):
        assert not any(research in n for n in resources), research
    assert "resources/fmu_src/HosmController/interface.csv" in resources
    # the fmu_src files beside the script: exactly builder.pythonfmu.bundle's list, which holds every
    # module the adapter's files import from each other (the adapter and its parts, and
    # pythonfmu's workarounds)
    top = {n.split("/", 1)[1] for n in resources if n.count("/") == 1 and n.endswith(".py")}
    listed = {rel for _, rel in builder.pythonfmu.bundle("HosmController") if "/" not in rel}
    assert top == listed | {"hosm_controller_fmu.py"}
    for rel in listed:
        assert {f"{m}.py" for m in _relative_imports(builder.FMU_SRC / rel)} <= listed, rel
    with zipfile.ZipFile(fmus["TrivialFloor"]) as z:
        floor = sorted(n for n in z.namelist() if n.startswith("resources/")
                       and not n.startswith("resources/pythonfmu/"))
    assert floor == ["resources/pythonfmu_workarounds.py", "resources/slavemodule.txt",
                     "resources/trivial_floor_fmu.py"]


def test_pythonfmu_failure_raises_build_error_with_its_output(tmp_path, monkeypatch):
    src = tmp_path / "fmu_src"
    shutil.copytree(builder.FMU_SRC / "TrivialFloor", src / "Broken")
    for f in (src / "Broken").iterdir():
        f.write_text(f.read_text().replace("TrivialFloor", "Broken"))
    (src / "Broken" / "trivial_floor_fmu.py").write_text(
        "raise RuntimeError('this script is broken on purpose')\n")
    # the registry's folders: this one (hosm.models is the one module that knows where)
    monkeypatch.setattr(models, "_ROOT", src)
    monkeypatch.setattr(models, "_NAMES", [])
    monkeypatch.setattr(models, "_MODELS", {})
    with pytest.raises(builder.BuildError, match="(?s)pythonfmu failed to build Broken.*broken on purpose"):
        builder.build(tmp_path / "out", backends=("python",), quiet=True)
    with pytest.raises(builder.BuildError, match="unknown model name"):
        builder.build(tmp_path / "out", names=["Nope"], quiet=True)


# --- simulate_fmu equals the core ------------------------------------------------------------

@pytest.mark.importer("fmpy", backend="python", what="simulate_fmu on the cross-check "
                       "input: the outputs equal the Python core's")
@pytest.mark.parametrize("model", MODELS)
def test_simulate_fmu_equals_the_core(fmus, model):
    params, input_name, signal = CASES[model]
    n = 256
    values = [signal(k * H) for k in range(n)]
    log = Log()
    result = simulate_fmu(str(fmus[model]), start_time=0.0, stop_time=n * H, output_interval=H,
                          start_values=params, input=stepwise_input(model, input_name, values),
                          output=list(models.component(model).OUTPUTS), debug_logging=True, logger=log)
    assert log.errors() == []
    expected = reference(model, params, input_name, values)
    assert len(result) == n + 1
    assert np.array_equal(result["time"], np.arange(n + 1) * H)
    for name in models.component(model).OUTPUTS:
        want = np.array([row[name] for row in expected])
        assert np.max(np.abs(result[name] - want)) <= 1e-12, name


def test_trivial_floor_runs(fmus):
    with slave(fmus["TrivialFloor"]) as fmu:
        fmu.setReal([0], [1.5])
        fmu.doStep(0.0, H)
        assert fmu.getReal([1]) == [1.5]


# --- FMU state, reset, two instances ---------------------------------------------------------

@pytest.mark.parametrize("model", MODELS)
def test_restoring_a_saved_state_is_bitwise(fmus, model):
    params, input_name, signal = CASES[model]
    values = [signal(k * H) for k in range(120)]
    with slave(fmus[model], params) as fmu:
        run_steps(fmu, model, input_name, values[:40])
        state = fmu.getFMUstate()
        try:
            first = run_steps(fmu, model, input_name, values[40:], k0=40)
            fmu.setFMUstate(state)
            assert read_outputs(fmu, model) != first[-1]
            second = run_steps(fmu, model, input_name, values[40:], k0=40)
        finally:
            fmu.freeFMUstate(state)
    assert first == second
    assert first == reference(model, params, input_name, values)[41:]


def test_reset_starts_from_the_defaults(fmus):
    model = "HosmController"
    params, input_name, signal = CASES[model]
    other = {**params, "alpha": 4.0, "law": 1}
    values = [signal(k * H) for k in range(60)]
    with slave(fmus[model], params) as fmu:
        first = run_steps(fmu, model, input_name, values)
        fmu.reset()
        setup(fmu, {})  # values are read from initialization mode on (FMI 2.0)
        assert fmu.getReal([fmu.variables["alpha"].valueReference]) == [1.0]  # the default
        fmu.reset()
        setup(fmu, other)
        fmu.exitInitializationMode()
        second = run_steps(fmu, model, input_name, values)
        fmu.reset()
        setup(fmu, params)
        fmu.exitInitializationMode()
        third = run_steps(fmu, model, input_name, values)
    assert second == reference(model, other, input_name, values)[1:]
    assert first == third == reference(model, params, input_name, values)[1:]


def test_two_instances_and_two_models_in_one_process(fmus):
    pc, _, sc = CASES["HosmController"]
    pk, _, sk = CASES["KinematicCar"]
    pc2 = {**pc, "alpha": 5.0}
    n = 80
    with slave(fmus["HosmController"], pc, name="a") as a, \
            slave(fmus["HosmController"], pc2, name="b") as b, \
            slave(fmus["KinematicCar"], pk, name="car") as car:
        rows = {"a": [], "b": [], "car": []}
        for k in range(n):  # interleaved, each with its own input
            for fmu, key, name, v in ((a, "a", "sigma", sc(k * H)), (b, "b", "sigma", -sc(k * H)),
                                      (car, "car", "u", sk(k * H))):
                rows[key] += run_steps(fmu, "KinematicCar" if key == "car" else "HosmController",
                                       name, [v], k0=k)
    assert rows["a"] == reference("HosmController", pc, "sigma", [sc(k * H) for k in range(n)])[1:]
    assert rows["b"] == reference("HosmController", pc2, "sigma",
                                  [-sc(k * H) for k in range(n)])[1:]
    assert rows["car"] == reference("KinematicCar", pk, "u", [sk(k * H) for k in range(n)])[1:]


# --- bad input: one logged line, the FMI call raises in fmpy, the process survives ----------

BAD_PARAMETERS = [
    ("HosmController", dict(r=9), "r = 9: expected an integer in 1..8"),
    ("HosmController", dict(r=0), "r = 0: expected an integer in 1..8"),
    ("HosmController", dict(alpha=0.0), "alpha = 0.0: expected a finite nonzero number"),
    ("HosmController", dict(differentiator_gain=-1.0),
     "differentiator_gain = -1.0: expected a finite positive number"),
    ("IntegratorChain", dict(n=0), "n = 0: expected an integer in 1..8"),
    ("IntegratorChain", dict(n=9), "n = 9: expected an integer in 1..8"),
    ("KinematicCar", dict(l=-1.0), "l = -1.0: expected a finite positive number"),
    ("LinearPlant", dict(n=0), "n = 0: expected an integer in 1..8"),
    ("LinearPlant", dict(A_1_2=0.0), "C A^(j-1) B = 0 for j = 1..2: u does not reach y"),
]


def assert_poisoned(fmu, model, log):
    """Outputs NaN, and a further doStep fails again with exactly one more line."""
    assert all(math.isnan(v) for v in read_outputs(fmu, model).values())
    with pytest.raises(FMICallException) as e:
        fmu.doStep(1.0, H)
    assert e.value.status == FATAL
    lines = log.errors()
    assert len(lines) == 1
    assert "called in state error: expected state stepComplete (the instance failed" in lines[0]


@pytest.mark.parametrize("model,params,expected", BAD_PARAMETERS,
                         ids=[f"{m}-{next(iter(p))}={next(iter(p.values()))}"
                              for m, p, _ in BAD_PARAMETERS])
def test_bad_parameter_fails_exit_initialization(fmus, model, params, expected):
    log = Log()
    with slave(fmus[model], log=log, initialize=False) as fmu:
        setup(fmu, params)
        with pytest.raises(FMICallException) as e:
            fmu.exitInitializationMode()
        assert e.value.function == "fmi2ExitInitializationMode" and e.value.status == FATAL
        lines = log.errors()
        assert len(lines) == 1 and "\n" not in lines[0]
        assert expected in lines[0] and "fmi2ExitInitializationMode failed" in lines[0]
        assert_poisoned(fmu, model, log)


BAD_STEPS = [
    ("HosmController", "sigma", math.nan, H, "sigma = nan at t = 0.0078125: expected a finite measurement"),
    ("KinematicCar", "u", math.inf, H, "u = inf at t = 0.0078125: expected a finite measurement"),
    ("IntegratorChain", "u", -math.inf, H, "u = -inf at t = 0.0078125: expected a finite measurement"),
    ("HosmController", "sigma", 0.1, 0.0, "communicationStepSize = 0.0: expected a finite number > 0"),
    ("KinematicCar", "u", 0.1, -H, "communicationStepSize = -0.0078125: expected a finite number > 0"),
    ("IntegratorChain", "u", 0.1, 0.0, "communicationStepSize = 0.0: expected a finite number > 0"),
    ("LinearPlant", "u", math.nan, H, "u = nan at t = 0.0078125: expected a finite measurement"),
]


@pytest.mark.parametrize("model,input_name,value,tau,expected", BAD_STEPS,
                         ids=[f"{m}-{i}={v}-tau={t}" for m, i, v, t, _ in BAD_STEPS])
def test_bad_input_or_step_fails_do_step(fmus, model, input_name, value, tau, expected):
    log = Log()
    with slave(fmus[model], log=log) as fmu:
        run_steps(fmu, model, input_name, [0.1])
        fmu.setReal([fmu.variables[input_name].valueReference], [value])
        with pytest.raises(FMICallException) as e:
            fmu.doStep(H, tau)
        assert e.value.function == "fmi2DoStep" and e.value.status == FATAL
        lines = log.errors()
        assert len(lines) == 1 and expected in lines[0]
        assert_poisoned(fmu, model, log)


def test_simulate_fmu_raises_on_a_bad_parameter(fmus):
    log = Log()
    with pytest.raises(FMICallException, match="fmi2ExitInitializationMode"):
        simulate_fmu(str(fmus["HosmController"]), stop_time=10 * H, output_interval=H,
                     start_values={"alpha": 0.0}, debug_logging=True, logger=log)
    lines = log.errors()
    assert len(lines) == 1 and "alpha = 0.0: expected a finite nonzero number" in lines[0]


@pytest.mark.parametrize("model", models.names())
def test_many_instances_in_one_process(fmus, model):
    # pythonfmu 0.7.0 drops a reference to the script's globals per instantiation; the scripts
    # give it back (without that, HosmController crashes the host at the third instance)
    import gc
    for i in range(25):
        with slave(fmus[model], name=f"n{i}") as fmu:
            fmu.doStep(0.0, H)
        gc.collect()
    module = sys.modules[builder.pythonfmu.script_name(model)[:-3]]
    assert sys.getrefcount(module.__dict__) >= 3


def test_many_failures_then_normal_use_keep_the_process_alive(fmus):
    # pythonfmu 0.7.0 drops references on every failure; the adapter gives them back
    log = Log()
    for i in range(20):
        with slave(fmus["IntegratorChain"], log=log, name=f"i{i}") as fmu:
            with pytest.raises(FMICallException):
                fmu.doStep(0.0, 0.0)
            with pytest.raises(FMICallException):
                fmu.doStep(0.0, H)
            fmu.reset()  # a fresh Python object: usable again
            setup(fmu, {"n": 2})
            fmu.exitInitializationMode()
            assert run_steps(fmu, "IntegratorChain", "u", [1.0])[-1]["sigma"] == H * H / 2
    assert len(log.errors()) == 40


# --- bundling: the FMU's own hosm_core runs, from any directory -------------------------------

def test_the_bundled_hosm_core_runs_not_the_hosts(fmus):
    with slave(fmus["HosmController"], CASES["HosmController"][0]) as fmu:
        run_steps(fmu, "HosmController", "sigma", [0.1])
        bundles = [m for name, m in sys.modules.items()
                   if name.startswith("_hosm_core_bundle_") and "." not in name]
        assert bundles
        assert all(m.__file__.endswith(os.path.join("resources", "hosm_core", "__init__.py"))
                   for m in bundles)
    assert sys.modules["hosm_core"] is hosm_core  # the host's copy is left alone


def test_runs_from_another_directory_without_the_repository(fmus, tmp_path):
    params, input_name, signal = CASES["IntegratorChain"]
    values = [signal(k * H) for k in range(32)]
    script = textwrap.dedent(f"""
        import json, sys
        import numpy as np
        from fmpy import simulate_fmu
        rows = []
        for k, v in enumerate({values!r}):
            rows += [(k * {H!r}, v), ((k + 1) * {H!r}, v)]
        signal = np.array(rows, dtype=[("time", float), ("u", float)])
        res = simulate_fmu({str(fmus["IntegratorChain"])!r}, stop_time={len(values) * H!r},
                           output_interval={H!r}, start_values={params!r}, input=signal)
        bundles = [m.__file__ for n, m in sys.modules.items() if n.startswith("_hosm_core_bundle_")]
        print(json.dumps(dict(sigma=res["sigma"].tolist(), host="hosm_core" in sys.modules,
                              bundles=bundles)))
    """)
    env = {k: v for k, v in os.environ.items() if k != "PYTHONPATH"}
    proc = subprocess.run([sys.executable, "-c", script], cwd=tmp_path, env=env,
                          capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, proc.stderr
    out = json.loads(proc.stdout.strip().splitlines()[-1])
    assert out["host"] is False and out["bundles"]
    want = [row["sigma"] for row in reference("IntegratorChain", params, input_name, values)]
    assert np.max(np.abs(np.array(out["sigma"]) - want)) <= 1e-12


def test_two_builds_of_one_model_in_one_process_each_run_their_own_code(fmus, tmp_path):
    """pythonfmu runs every HosmController script in the namespace of the module first
    imported under that name, with that first FMU's ``__file__``. A second build whose
    controller does nothing (its ``do_step`` returns the start outputs, u = 0) must still give
    u = 0 after the real one ran in this process, and the real one u = -alpha after it."""
    src = tmp_path / "src"
    for pkg in (builder.CORE, builder.FMU_SRC, builder.ROOT / "hosm"):
        shutil.copytree(pkg, src / pkg.name, ignore=shutil.ignore_patterns("__pycache__"))
    with open(src / "fmu_src" / "HosmController" / "model.py", "a", encoding="utf-8") as f:
        f.write("\n\nHosmController.do_step = lambda self, t, tau, inputs: self._out\n")
    code = ("from hosm import builder; builder.build(%r, names=['HosmController'], "
            "backends=('python',), quiet=True)" % str(tmp_path / "b"))
    subprocess.run([sys.executable, "-c", code], check=True, cwd=tmp_path,
                   env=dict(os.environ, PYTHONPATH=str(src)))
    variant = tmp_path / "b" / "HosmController.fmu"

    def last_u(path):
        res = simulate_fmu(str(path), stop_time=0.01, step_size=H, output=["u"],
                           start_values={"sigma": 1.0, "t_enable": 0.0, "alpha": 2.0})
        return float(res["u"][-1])

    assert [last_u(p) for p in (fmus["HosmController"], variant, fmus["HosmController"],
                                variant)] == [-2.0, 0.0, -2.0, 0.0]
