"""The project's FMUs in tools we did not write (hosm.toolchains; docs/guides/toolchains.md).

1. car3 and chain4 under libcosim (libcosimpy) and Ecos (ecospy) against hosm.master, all in
   Jacobi order: max |sigma difference| over the run <= 1e-9. Every difference that is not
   zero is reproduced bit for bit by the in-process loop with the tool's own time arithmetic
   (measured on a probe FMU that echoes what fmi2DoStep receives).
2. build/Car3.ssp, written by the build, in fmpy.ssp.simulate_ssp (its bindings ignored and
   its connectors at 0, both accounted for) and in the Ecos command-line tool.
3. The FMI cross-check tree of every FMU passes fmpy's cross-check validation.
4. The Ecos command-line tool, a C++ host, runs car3 with libpython preloaded, PYTHONHOME and
   PYTHONPATH set; without the preload it crashes, and numpy comes from PYTHONPATH.
5. The native (C) FMUs (build/native, hosm.backends): 1 to 3 again for them (the tests
   parametrized over the backend), with the Ecos command-line tool run from a clean
   environment (PATH only, `env -i PATH=/usr/bin:/bin`) on build/native/Car3.ssp and a chain4
   SSP; `fmpy validate` reports nothing for each; and both backends' cross-check folders
   pass together in one tree.

Recording offsets, each accounted for where it applies: libcosim's recorded *inputs* lag one
sample (only outputs are compared here, which it records at the same k as ours); the Ecos
CLI prints six decimals; simulate_ssp has no sample at t = 0, labels the values after step k
with t_(k-1) and may take one extra step. libcosimpy and ecospy are installed by `make test`
(tools/install_external_masters.sh); where they are missing these tests fail.
"""
import importlib.metadata
import os
import subprocess
import sys
import sysconfig
import textwrap
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[1]

from hosm.toolchains import crosscheck, ssp as ssp_writer  # noqa: E402
from hosm.toolchains import common, ecos, fmpy_ssp, libcosim, registry  # noqa: E402
from hosm import backends, builder, cli, scenario as sc  # noqa: E402
from hosm.toolchains import compare as tc  # noqa: E402

pytestmark = [pytest.mark.fmus, pytest.mark.tools,  # libcosim, Ecos
              pytest.mark.xdist_group("toolchains")]  # one worker: the module fixtures once (conftest)

TOL = 1e-9            # the bound on max |sigma difference| between masters
PRINTED = 5e-7        # half a unit of the Ecos CLI's sixth decimal
SYSTEMS = list(tc.CROSS_MASTER_CASES)
MODELS = crosscheck.cross_check_models("python")
NATIVE_MODELS = crosscheck.cross_check_models("native")
#: the whole environment of a host that has no Python: `env -i PATH=/usr/bin:/bin`
CLEAN_ENV = ecos.native_host_env()
#: backend -> (the cross-check tree's tool/version folder, the models in it)
CROSS_CHECK_FOLDERS = {
    "python": ("PythonFMU/0.7.0", MODELS),
    "native": (f"hosm.native/{importlib.metadata.version('hosm')}", NATIVE_MODELS),
}


@pytest.fixture(scope="module")
def build_dir(tmp_path_factory):
    """The project FMUs (pythonfmu and native) and both Car3.ssp, made as `hosm build`
    makes them."""
    dest = tmp_path_factory.mktemp("toolchain_build")
    builder.build(dest, quiet=True, platforms="host")  # the tool chains run them here
    ssp_writer.build_extras(dest)
    return dest


@pytest.fixture(scope="module", params=backends.BACKENDS)
def backend(request):
    return request.param


@pytest.fixture(scope="module")
def fmu_dir(build_dir, backend):
    """The folder of the backend's FMUs: build_dir or build_dir/native."""
    return backends.fmu_dir(build_dir, backend)


@pytest.fixture(scope="module")
def systems():
    return {name: tc.cross_master_scenario(name) for name in SYSTEMS}


@pytest.fixture(scope="module")
def ours(fmu_dir, systems):
    """hosm.master.cosimulate in Jacobi order, per system."""
    return {name: registry.run_system("hosm", s, fmu_dir) for name, s in systems.items()}


@pytest.fixture(scope="module")
def comparisons(fmu_dir, systems, ours):
    """libcosim and Ecos (Python API) against our master, per system."""
    return {name: tc.compare_masters(s, fmu_dir, tools=("libcosim", "ecos"),
                                     reference=ours[name])
            for name, s in systems.items()}


# --- 1. independent masters -------------------------------------------------------------

@pytest.mark.parametrize("name", SYSTEMS)
def test_in_process_loop_is_our_master_bit_for_bit(systems, ours, name):
    again = tc.jacobi_in_process(systems[name])
    for field in again.dtype.names:
        np.testing.assert_array_equal(again[field], ours[name][field], err_msg=field)


@pytest.mark.importer(lambda p: p["tool"], backend="python", what="the scenario in Jacobi "
                       "order: max |sigma difference| to hosm.master <= 1e-9")
@pytest.mark.parametrize("tool", ["libcosim", "ecos"])
@pytest.mark.parametrize("name", SYSTEMS)
def test_master_matches_ours_in_jacobi_order(comparisons, systems, name, tool):
    c = comparisons[name][tool]
    s = systems[name]
    assert c.samples == round(s.stop / s.tau) + 1
    assert c.sigma == "plant.sigma"
    assert c.sigma_diff <= TOL, c.max_diff
    assert max(c.max_diff.values()) <= TOL, c.max_diff
    assert c.max_diff["controller.u"] == 0.0  # not one switching decision differs


@pytest.mark.parametrize("tool", ["libcosim", "ecos"])
@pytest.mark.parametrize("name", SYSTEMS)
def test_every_difference_is_the_tools_time_arithmetic(comparisons, name, tool):
    """The in-process loop fed the tool's (t_k, h_k) reproduces the tool to the last bit."""
    c = comparisons[name][tool]
    assert all(v == 0.0 for v in c.reproduced_diff.values()), c.reproduced_diff


def test_what_each_difference_comes_from(comparisons):
    # car3 uses t only for t_enable (tolerant by 1e-9 tau), so Ecos's accumulated time
    # changes nothing; libcosim's ulp-varying step moves the Euler-integrated car
    assert comparisons["car3"]["ecos"].sigma_diff == 0.0
    assert 0.0 < comparisons["car3"]["libcosim"].sigma_diff < 1e-10
    # the chain evaluates its reference z at t_k + h_k: both tools' times move sigma a little
    assert 0.0 < comparisons["chain4"]["ecos"].sigma_diff < 1e-11
    assert 0.0 < comparisons["chain4"]["libcosim"].sigma_diff < 1e-10


def test_the_step_sizes_alone_explain_libcosim_on_car3(systems, comparisons):
    s = systems["car3"]
    n = round(s.stop / s.tau)
    t_lc, h_lc = common.step_times("libcosim", s.tau, n)
    t_ours, h_ours = common.step_times("hosm", s.tau, n)
    ulp = np.spacing(s.stop)  # 1.8e-15 s at t = 10 s
    assert np.max(np.abs(t_lc - t_ours)) <= ulp and np.max(np.abs(h_lc - h_ours)) <= ulp
    assert len(np.unique(h_lc)) > 1  # t_(k+1) - t_k is not the same double at every k
    # the loop with our times and libcosim's step sizes already gives libcosim's car
    again = tc.jacobi_in_process(s, times=(t_ours, h_lc))
    for name, values in comparisons["car3"]["libcosim"].result.items():
        np.testing.assert_array_equal(again[name], values, err_msg=name)


PROBE = '''
from pythonfmu import Fmi2Slave, Fmi2Causality, Fmi2Initial, Real


class hosm_tc_probe(Fmi2Slave):
    """Outputs the currentCommunicationPoint and communicationStepSize of the last step."""

    author = "hosm"
    description = "echoes what fmi2DoStep receives"

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.t = -1.0
        self.h = -1.0
        self.register_variable(Real("t", causality=Fmi2Causality.output,
                                    initial=Fmi2Initial.exact))
        self.register_variable(Real("h", causality=Fmi2Causality.output,
                                    initial=Fmi2Initial.exact))

    def do_step(self, current_time, step_size):
        self.t = current_time
        self.h = step_size
        return True
'''


@pytest.fixture(scope="module")
def probe(tmp_path_factory):
    work = tmp_path_factory.mktemp("probe")
    script = work / "hosm_tc_probe.py"
    script.write_text(textwrap.dedent(PROBE))
    subprocess.run([sys.executable, "-m", "pythonfmu", "build", "-f", str(script), "-d",
                    str(work)], check=True, capture_output=True, timeout=120)
    return work / "hosm_tc_probe.fmu"


@pytest.mark.parametrize("tau, stop", [(1e-3, 10.0), (1e-2, 12.0)])
def test_time_conventions_are_what_the_tools_pass_to_do_step(probe, tmp_path, tau, stop):
    from fmpy import simulate_fmu
    from fmpy.ssp.simulation import simulate_ssp

    n = round(stop / tau)
    fmus, rec = {"p": str(probe)}, [("p", "t"), ("p", "h")]
    runs = {"libcosim": libcosim.run_libcosim(fmus, [], {}, tau, stop, rec),
            "ecos": ecos.run_ecos(fmus, [], {}, tau, stop, rec)}
    fmpy = simulate_fmu(str(probe), stop_time=stop, output_interval=tau, output=["t", "h"])
    runs["fmpy"] = {"p.t": fmpy["t"], "p.h": fmpy["h"]}
    for tool, res in runs.items():  # sample k + 1 holds what step k received
        t, h = common.step_times(tool, tau, n)
        np.testing.assert_array_equal(res["p.t"][1:], t, err_msg=tool)
        np.testing.assert_array_equal(res["p.h"][1:], h, err_msg=tool)
    ssp = ssp_writer.write_ssp(tmp_path / "probe.ssp", fmus, [], {}, record=rec)
    rows = simulate_ssp(str(ssp), stop_time=stop, step_size=tau)
    m = fmpy_ssp.fmpy_ssp_steps(tau, stop)
    t, h = common.step_times("fmpy-ssp", tau, m)
    assert len(rows) == m == n + 1  # one extra step: the accumulated sum lands below stop
    np.testing.assert_array_equal(rows["p.t"], t)
    np.testing.assert_array_equal(rows["time"], t)  # and it labels row k with t_k
    np.testing.assert_array_equal(rows["p.h"], h)
    # how far each tool's time is from k * tau at the end
    t_ours = np.arange(n) * tau
    assert 0 < np.max(np.abs(common.step_times("ecos", tau, n)[0] - t_ours)) < 1e-11
    assert np.max(np.abs(common.step_times("libcosim", tau, n)[0] - t_ours)) <= 2e-15


# --- 2. the SSP file ------------------------------------------------------------------------

def test_the_build_writes_car3_ssp_with_fmus_connections_and_parameters(build_dir, fmu_dir):
    import zipfile
    from fmpy.ssp.ssd import read_ssd

    path = fmu_dir / "Car3.ssp"  # build/Car3.ssp, build/native/Car3.ssp (and native/fmi3)
    assert ssp_writer.build_extras(build_dir) == [build_dir / "Car3.ssp",
                                          build_dir / "native" / "Car3.ssp",
                                          build_dir / "native" / "fmi3" / "Car3.ssp"]
    assert path.is_file()
    s = sc.load("car3")
    with zipfile.ZipFile(path) as z:
        names = set(z.namelist())
        assert {"SystemStructure.ssd", "resources/HosmController.fmu",
                "resources/KinematicCar.fmu"} <= names
        for model in ("HosmController", "KinematicCar"):  # the backend's own FMUs
            assert z.read(f"resources/{model}.fmu") == (fmu_dir / f"{model}.fmu").read_bytes()
    ssd = read_ssd(str(path))  # validates against fmpy's SSP 1.0 schema
    assert ssd.version == "1.0" and ssd.name == "Car3"
    comps = {c.name: c for c in ssd.system.elements}
    assert {n: c.source for n, c in comps.items()} == {
        "controller": "resources/HosmController.fmu", "plant": "resources/KinematicCar.fmu"}
    conns = {(c.startElement, c.startConnector, c.endElement, c.endConnector)
             for c in ssd.system.connections}
    assert conns == set(s.connections)
    for inst, params in s.parameters.items():
        bound = {p.name: p for b in comps[inst].parameterBindings
                 for ps in b.parameterValues for p in ps.parameters}
        assert set(bound) == set(params)
        for var, value in params.items():
            kind = bound[var].type
            got = {"Real": float, "Integer": int}.get(kind, lambda v: v == "true")(bound[var].value)
            assert got == value, (inst, var, kind, bound[var].value)
    import xml.etree.ElementTree as ET
    with zipfile.ZipFile(path) as z:
        ssd_text = z.read("SystemStructure.ssd").decode()
    assert "<ssd:DefaultExperiment " in ssd_text  # Ecos matches the literal ssd: prefix
    (exp,) = ET.fromstring(ssd_text).iter(f"{{{ssp_writer.SSP_NS['ssd']}}}DefaultExperiment")
    assert exp.attrib == {"startTime": "0.0", "stopTime": repr(s.stop)}
    for ssp in ssp_writer.build_extras(build_dir):  # OMSimulator's annotation, in all three
        _check_oms_annotation(ssp_writer.ssd_text(ssp), s.tau)


def _check_oms_annotation(text, tau):
    """The system's last child is OMSimulator's vendor annotation of a fixed-step master at
    ``tau``, in the shape OMSimulator exports (SSP 1.0 puts ssd:Annotations last)."""
    import xml.etree.ElementTree as ET
    ns = ssp_writer.SSP_NS
    system = ET.fromstring(text).find(f"{{{ns['ssd']}}}System")
    assert [c.tag.split("}")[1] for c in system] == ["Elements", "Connections", "Annotations"]
    (annotation,) = system[-1]
    assert annotation.tag == f"{{{ns['ssc']}}}Annotation"
    assert annotation.attrib == {"type": "org.openmodelica"}
    master = annotation.find(f"{{{ns['oms']}}}Annotations/{{{ns['oms']}}}SimulationInformation/"
                             f"{{{ns['oms']}}}FixedStepMaster")
    assert master.attrib == {"description": "oms-ma", "stepSize": repr(tau),
                             "absoluteTolerance": "0.0001", "relativeTolerance": "0.0001"}
    assert 'xmlns:oms="https://raw.githubusercontent.com/OpenModelica/OMSimulator/master/' \
           'schema/oms.xsd"' in text


@pytest.mark.importer("fmpy-ssp", backend="python", scenario="car3", what="simulate_ssp on "
                       "build/Car3.ssp against hosm.master, its offsets accounted for")
def test_car3_ssp_in_fmpy_simulate_ssp(fmu_dir, systems, ours):
    s = systems["car3"]
    c = tc.compare_fmpy_ssp(s, fmu_dir, ssp_path=fmu_dir / "Car3.ssp",
                            reference=ours["car3"])
    assert c.samples == fmpy_ssp.fmpy_ssp_steps(s.tau, s.stop) == round(s.stop / s.tau) + 1
    # accounted: parameters passed as parameter_set, connectors at 0 (no initial
    # transfer), row k - 1 = after step k, accumulated time: every bit agrees
    assert all(v == 0.0 for v in c.reproduced_diff.values()), c.reproduced_diff
    # unaccounted, the controller's first sample of sigma is 0 instead of -5 m: another run
    assert c.sigma_diff > 1.0


def test_fmpy_simulate_ssp_ignores_the_parameter_bindings(fmu_dir):
    from fmpy.ssp.simulation import simulate_ssp

    ssp = str(fmu_dir / "Car3.ssp")
    s = sc.load("car3")
    bound = simulate_ssp(ssp, stop_time=0.05, step_size=s.tau,
                         parameter_set=fmpy_ssp.fmpy_parameter_set(s.parameters))
    plain = simulate_ssp(ssp, stop_time=0.05, step_size=s.tau)
    assert np.all(bound["controller.u"] == 0.0)  # t_enable = 0.5 s, as bound in the SSP
    assert np.any(plain["controller.u"] != 0.0)  # the FMU's default t_enable = 0 ran


@pytest.mark.importer("ecos-cli", what="ecos simulate on the scenario's SSP: within the "
                       "CLI's six decimals of hosm.master")
@pytest.mark.parametrize("name", SYSTEMS)
def test_ssp_in_the_ecos_cli(fmu_dir, backend, systems, ours, tmp_path, name):
    """car3 on build[/native]/Car3.ssp, chain4 on an SSP written from its scenario; the
    pythonfmu FMUs with the embedded-Python environment, the native ones with PATH only."""
    s = systems[name]
    c = tc.compare_masters(s, fmu_dir, tools=("ecos-cli",), out_dir=tmp_path,
                           reference=ours[name],
                           ssp_path=fmu_dir / "Car3.ssp" if name == "car3" else None,
                           cli_env=CLEAN_ENV if backend == "native" else None)["ecos-cli"]
    assert c.samples == round(s.stop / s.tau) + 1  # 10 001 and 1 201
    assert all(v == 0.0 for v in c.printed_diff.values()), c.printed_diff  # every digit
    assert c.sigma_diff <= PRINTED + 1e-12 and max(c.max_diff.values()) <= PRINTED + 1e-12
    assert all(v == 0.0 for v in c.reproduced_diff.values()), c.reproduced_diff


# --- 3. FMI cross-check ----------------------------------------------------------------------

@pytest.mark.importer("fmpy", models=lambda p: crosscheck.cross_check_models(p["backend"]),
                       what="fmpy.cross_check validates the FMI cross-check tree and "
                            "simulates each FMU against its reference")
def test_cross_check_tree_passes_fmpy_cross_check(build_dir, backend, tmp_path):
    from fmpy import simulate_fmu
    from fmpy.cross_check.validate_vendor_repo import read_csv, validate_repo

    tool, models = CROSS_CHECK_FOLDERS[backend]
    written = crosscheck.write_cross_check(tmp_path, build_dir, backend)
    assert set(written) == set(models)
    for model, folder in written.items():
        assert folder == tmp_path / "fmus/2.0/cs/linux64" / tool / model
        assert sorted(p.name for p in folder.iterdir()) == sorted(
            ["ReadMe.md", f"{model}.fmu", f"{model}_in.csv", f"{model}_ref.csv",
             f"{model}_ref.opt"])
    report = crosscheck.run_cross_check(tmp_path)
    assert set(report) == set(models)
    for model, entry in report.items():
        assert entry["passed"], (model, entry["messages"])
    assert validate_repo(str(tmp_path)) == (len(models), 0, [])
    # the in-process reference is what the FMU gives under fmpy.simulate_fmu, bit for bit
    for model, folder in written.items():
        ref = read_csv(str(folder / f"{model}_ref.csv"))
        res = simulate_fmu(str(folder / f"{model}.fmu"), stop_time=ref["time"][-1],
                           output_interval=ref["time"][1],
                           input=read_csv(str(folder / f"{model}_in.csv")),
                           output=list(ref.dtype.names[1:]))
        for name in ref.dtype.names:
            np.testing.assert_array_equal(res[name], ref[name], err_msg=f"{model}.{name}")


def test_both_backends_in_one_cross_check_tree(build_dir, tmp_path):
    for backend in backends.BACKENDS:
        crosscheck.write_cross_check(tmp_path, build_dir, backend)
    report = crosscheck.run_cross_check(tmp_path)
    expected = {f"{tool}/{m}" if m in NATIVE_MODELS else m
                for tool, models in CROSS_CHECK_FOLDERS.values() for m in models}
    assert set(report) == expected
    assert all(e["passed"] for e in report.values()), report
    from fmpy.cross_check.validate_vendor_repo import validate_repo
    assert validate_repo(str(tmp_path)) == (len(MODELS) + len(NATIVE_MODELS), 0, [])


def test_cross_check_and_ssp_commands(build_dir, backend, tmp_path, capsys):
    import zipfile
    out = tmp_path / "cc"
    assert cli.main(["--build-dir", str(build_dir), "-q", "crosscheck", "--out", str(out),
                    "--backend", backend]) == 0
    printed = capsys.readouterr().out
    models = CROSS_CHECK_FOLDERS[backend][1]
    assert all(f"{m}" in printed for m in models) and printed.count("passed") == len(models)
    ssp = tmp_path / "Chain4.ssp"
    assert cli.main(["--build-dir", str(build_dir), "-q", "ssp", "chain4", "--out", str(ssp),
                    "--stop", "2", "--backend", backend]) == 0
    with zipfile.ZipFile(ssp) as z:
        assert z.read("resources/IntegratorChain.fmu") == (
            backends.fmu_dir(build_dir, backend) / "IntegratorChain.fmu").read_bytes()
    assert cli.main(["--build-dir", str(build_dir), "ssp", "nope"]) == 2
    assert "unknown scenario 'nope'" in capsys.readouterr().err


# --- 4. a C++ host -------------------------------------------------------------------------

def _cli(ssp, out_dir, env, steps=20, tau=1e-3):
    out_dir.mkdir(parents=True, exist_ok=True)
    cmd = [str(ecos.ecos_executable()), "simulate", "--path", str(ssp), "--stepSize",
           repr(tau), "--startTime", "0", "--stopTime", repr((steps + 0.5) * tau),
           "--parameterSet", "initialValues", "--noParallel"]
    return subprocess.run(cmd, cwd=out_dir, env=env, stdin=subprocess.DEVNULL,
                          capture_output=True, text=True, timeout=120)


def test_c_host_environment_for_pythonfmu_fmus(build_dir, tmp_path):
    env = common.embedded_python_env()
    libpython = Path(sysconfig.get_config_var("LIBDIR")) / sysconfig.get_config_var("INSTSONAME")
    assert env["LD_PRELOAD"].split(":")[0] == str(libpython) and libpython.is_file()
    assert env["PYTHONHOME"] == sys.base_prefix
    import numpy
    numpy_home = str(Path(numpy.__file__).resolve().parents[1])
    assert numpy_home in env["PYTHONPATH"].split(os.pathsep)
    major, minor = (int(x) for x in importlib.metadata.version("numpy").split(".")[:2])
    assert (major, minor) >= (1, 26)  # the project's requirement, which the FMUs inherit

    ssp = build_dir / "Car3.ssp"
    ok = _cli(ssp, tmp_path / "ok", env)
    assert ok.returncode == 0 and (tmp_path / "ok" / "Car3.csv").is_file(), ok.stderr
    # pythonfmu's binary does not link libpython: a C++ host without the preload dies
    bare = dict(env)
    bare["LD_PRELOAD"] = ":".join(env["LD_PRELOAD"].split(":")[1:])
    assert _cli(ssp, tmp_path / "bare", bare).returncode == -11  # SIGSEGV
    # and the FMUs import numpy from the host's PYTHONPATH (here: a broken one first)
    stub = tmp_path / "stub" / "numpy"
    stub.mkdir(parents=True)
    (stub / "__init__.py").write_text("raise ImportError('not numpy')\n")
    broken = dict(env, PYTHONPATH=os.pathsep.join([str(stub.parent), env["PYTHONPATH"]]))
    assert _cli(ssp, tmp_path / "broken", broken).returncode != 0


# --- 5. the native FMUs in a host without Python -------------------------------------------

@pytest.mark.parametrize("model", NATIVE_MODELS)
def test_fmpy_validate_reports_nothing_for_each_native_fmu(build_dir, model):
    fmpy_cli = Path(sys.executable).parent / "fmpy"
    proc = subprocess.run([str(fmpy_cli), "validate",
                           str(backends.fmu_dir(build_dir, "native") / f"{model}.fmu")],
                          capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0 and proc.stderr == "", proc.stderr
    assert proc.stdout.strip() == "No problems found."


def test_native_car3_ssp_in_the_ecos_cli_from_env_i(build_dir, tmp_path):
    """The README's command: `env -i PATH=/usr/bin:/bin <ecos> simulate` on
    build/native/Car3.ssp (nothing else in the environment); 20 steps,
    every printed digit as our master's."""
    ssp = backends.fmu_dir(build_dir, "native") / "Car3.ssp"
    s = sc.load("car3").with_overrides(stop=0.02, sets=["window=0:0.02", "ordering=jacobi"])
    ours = registry.run_system("hosm", s, backends.fmu_dir(build_dir, "native"))
    out = tmp_path / "env-i"
    out.mkdir()
    # nothing of Python: no LD_PRELOAD, PYTHONHOME or PYTHONPATH
    assert CLEAN_ENV == {"PATH": "/usr/bin:/bin"}
    cmd = ["env", "-i", *(f"{k}={v}" for k, v in CLEAN_ENV.items()),
           str(ecos.ecos_executable()), "simulate", "--path", str(ssp), "--stepSize", "0.001",
           "--startTime", "0", "--stopTime", "0.0205", "--parameterSet", "initialValues",
           "--noParallel"]
    proc = subprocess.run(cmd, cwd=out, stdin=subprocess.DEVNULL, capture_output=True,
                          text=True, timeout=120)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    theirs = ecos.read_ecos_csv(out / "Car3.csv", 20, 1e-3, s.record)
    for name in ("plant.sigma", "plant.sigma_d1", "controller.u"):
        np.testing.assert_array_equal(theirs[name], tc.printed(ours[name]), err_msg=name)
    # no GIL: the tool's default, stepping the two FMUs on threads, gives the same file
    (out / "Car3.csv").rename(out / "serial.csv")
    threaded = subprocess.run([c for c in cmd if c != "--noParallel"], cwd=out,
                              stdin=subprocess.DEVNULL, capture_output=True, text=True,
                              timeout=120)
    assert threaded.returncode == 0, threaded.stdout + threaded.stderr
    assert (out / "Car3.csv").read_bytes() == (out / "serial.csv").read_bytes()
    # the same command on the pythonfmu FMUs' build/Car3.ssp: the clean host cannot run them
    cmd[cmd.index(str(ssp))] = str(build_dir / "Car3.ssp")
    bare = subprocess.run(cmd, cwd=out, stdin=subprocess.DEVNULL, capture_output=True,
                          text=True, timeout=120)
    assert bare.returncode == -11  # SIGSEGV, as the issue reports
