"""The native FMI 3.0 co-simulation FMUs (``<build>/native/fmi3``), beside the FMI 2.0 ones
of tests/test_native_fmi.py:

- the binary (binaries/x86_64-linux) exports the 75 fmi3 functions and nothing else, and
  links libc and libm only;
- ``fmpy validate`` finds nothing; the variables are the FMI 2.0 FMU's (names, value
  references, causality, the types as FMI 3.0 names them, parameters' variability and
  start), outputs are initial="calculated" and listed as Output and InitialUnknown, time is
  the independent variable after them; sources/buildDescription.xml lists all.c; the
  instantiation token is the content digest, and the build is reproducible;
- misuse through fmpy's FMU3Slave fails with fmi3Error and one logged line, and leaves the
  instance in Terminated with NaN outputs until fmi3Reset; a Get after a Set in Step Mode
  reads the last step's outputs (a Set changes no output);
- FMU state get/set and serialize/deserialize continue bit for bit; corrupt bytes rejected;
- fmpy's own simulate_fmu runs them, with the FMI 2.0 FMU's results bit for bit.
The closed loops through hosm.master (FMI 3.0 = FMI 2.0 = hosm_core) are in
tests/test_native_equal.py, the sanitizer driver and the random call sequences in
tests/test_native_fmi.py.
"""
import math
import subprocess
import zipfile
from pathlib import Path

import numpy as np
import pytest
from fmpy import read_model_description, simulate_fmu
from fmpy.fmi1 import FMICallException


from helpers.harness import (LOG, NativeComponent, logger3,  # noqa: E402
                             rebuilt_from_sources, same_bits)

from hosm import models  # noqa: E402
from hosm.builder import native  # noqa: E402

pytestmark = [pytest.mark.fmus, pytest.mark.tools]  # gcc (ASan, UBSan), Ecos

MODELS = models.names("native")
HEADER = Path(native.fmi_headers_dir()) / "fmi3Functions.h"


def _fmi3_functions():
    """The names fmi3Functions.h declares with FMI3_Export."""
    import re
    return set(re.findall(r"FMI3_Export\s+\w+TYPE\s+(fmi3\w+);", HEADER.read_text()))


@pytest.fixture(scope="module")
def fmi3_dir(fmu_dir):
    return fmu_dir / "native" / "fmi3"


@pytest.mark.parametrize("model", MODELS)
def test_exports_fmi3_only_and_libc_libm(model, fmi3_dir, tmp_path):
    with zipfile.ZipFile(fmi3_dir / f"{model}.fmu") as z:
        z.extract(f"binaries/x86_64-linux/{model}.so", tmp_path)
    so = tmp_path / "binaries" / "x86_64-linux" / f"{model}.so"
    nm = subprocess.run(["nm", "-D", "--defined-only", str(so)], capture_output=True,
                        text=True, check=True).stdout
    exported = {line.split()[-1] for line in nm.splitlines() if line.strip()}
    assert len(_fmi3_functions()) == 75
    assert exported == _fmi3_functions()
    ldd = subprocess.run(["ldd", str(so)], capture_output=True, text=True, check=True).stdout
    libs = {line.split()[0].rsplit("/", 1)[-1].split(".so")[0] for line in ldd.splitlines()
            if line.strip()}
    assert libs <= {"linux-vdso", "libc", "libm", "ld-linux-x86-64"}, ldd


@pytest.mark.parametrize("model", MODELS)
def test_model_description(model, fmi3_dir, fmu_dir):
    from fmpy.validation import validate_fmu
    path = fmi3_dir / f"{model}.fmu"
    assert validate_fmu(str(path)) == []
    md = read_model_description(str(path))
    assert md.fmiVersion == "3.0"
    assert md.guid == native.guid(model, fmi=3) != native.guid(model, fmi=2)
    cs = md.coSimulation
    assert cs.canGetAndSetFMUstate and cs.canSerializeFMUstate and not cs.needsExecutionTool
    with zipfile.ZipFile(path) as z:
        names = set(z.namelist())
        build = z.read("sources/buildDescription.xml").decode()
    assert {"sources/all.c", "sources/model.c", "sources/hosm_cosim.c", "sources/hosm_fmi3.c",
            "sources/fmi3Functions.h", "modelDescription.xml",
            f"binaries/x86_64-linux/{model}.so"} <= names
    assert '<SourceFile name="all.c"' in build and 'language="C99"' in build
    # the FMI 2.0 FMU's variables, then time
    two = read_model_description(str(fmu_dir / "native" / f"{model}.fmu")).modelVariables
    three = md.modelVariables
    assert len(three) == len(two) + 1
    types = {"Real": "Float64", "Integer": "Int32", "Boolean": "Boolean"}
    for a, b in zip(two, three):
        assert (b.name, b.valueReference, b.causality, b.type) == \
               (a.name, a.valueReference, a.causality, types[a.type])
        if a.causality == "output":
            assert (b.variability, b.initial, b.start) == ("continuous", "calculated", None)
        else:
            assert b.variability == a.variability and str(b.start) == str(a.start), b.name
    time = three[-1]
    assert (time.name, time.causality, time.valueReference) == ("time", "independent",
                                                                  len(two))
    outputs = [v for v in three if v.causality == "output"]
    assert [u.variable for u in md.outputs] == outputs
    assert [u.variable for u in md.initialUnknowns] == outputs


def test_reproducible_build(tmp_path):
    a = native.build(tmp_path / "a", names=["IntegratorChain"], quiet=True, fmi=3,
                     platforms="host")
    b = native.build(tmp_path / "b", names=["IntegratorChain"], quiet=True, fmi=3,
                     platforms="host", force=True)  # afresh, not from the FMU cache
    assert a["IntegratorChain"].read_bytes() == b["IntegratorChain"].read_bytes()
    assert a["IntegratorChain"].parent == tmp_path / "a" / "native" / "fmi3"


def test_misuse_fails_with_one_logged_line(fmi3_dir):
    """Each case: fmi3Error, one line naming the call, outputs NaN, fmi3Reset recovers."""
    path = fmi3_dir / "HosmController.fmu"
    vr = {v.name: v.valueReference for v in read_model_description(str(path)).modelVariables}
    cases = {
        "set an output": (lambda f: f.setFloat64([vr["u"]], [5.0]),
                          f"fmi3SetFloat64 failed: u (value reference {vr['u']}) is an output"),
        "unknown value reference": (lambda f: f.setFloat64([99999], [1.0]),
                                    f"value reference 99999: expected one of 0..{vr['time']}"),
        "Int32 on a Float64": (lambda f: f.setInt32([vr["alpha"]], [3]),
                               "alpha (value reference 2) is a Float64 variable: expected an "
                               "Int32 variable"),
        "set time": (lambda f: f.setFloat64([vr["time"]], [1.0]),
                     f"time (value reference {vr['time']}) is the independent variable"),
        "fixed parameter in Step Mode": (lambda f: f.setInt32([vr["r"]], [3]),
                                         "r = 3: expected no change after "
                                         "fmi3ExitInitializationMode"),
        "zero step": (lambda f: f.doStep(0.0, 0.0),
                      "communicationStepSize = 0.0: expected a finite number > 0"),
        "skipped step": (lambda f: (f.doStep(0.0, 1e-3), f.doStep(2e-3, 1e-3)),
                         "currentCommunicationPoint = 0.002: expected 0.001"),
        "event mode": (lambda f: f.enterEventMode(), "fmi3EnterEventMode failed: not allowed "
                                                     "in state Step Mode"),
        "after terminate": (lambda f: (f.terminate(), f.doStep(0.0, 1e-3)),
                            "fmi3DoStep failed: not allowed in state Terminated"),
        "enter init twice": (lambda f: f.enterInitializationMode(),
                             "fmi3EnterInitializationMode failed: not allowed in state Step "
                             "Mode (FMI 3.0 allows it in: Instantiated)"),
    }
    for name, (call, text) in cases.items():
        c = NativeComponent(path, {})
        before = len(LOG)
        with pytest.raises(FMICallException, match="status 3"):
            call(c.fmu)
        lines = [m for s, m in LOG[before:] if s == 3]
        assert len(LOG) - before == 1 and len(lines) == 1, (name, LOG[before:])
        assert lines[0].startswith("HosmController 'c': fmi3") and text in lines[0], \
            (name, lines[0])
        assert math.isnan(c.fmu.getFloat64([vr["u"]])[0])  # Terminated after the error
        c.fmu.reset()
        c.fmu.enterInitializationMode(startTime=0.0)
        c.fmu.exitInitializationMode()
        c.fmu.setFloat64([vr["sigma"]], [1.0])
        c.fmu.doStep(0.0, 1e-3)
        assert c.fmu.getFloat64([vr["u"]]) == [-1.0]
        c.close()


def test_get_after_set_reads_the_last_step(fmi3_dir):
    c = NativeComponent(fmi3_dir / "HosmController.fmu", {})
    vr = {name: v.valueReference for name, v in c.vars.items()}
    c.fmu.setFloat64([vr["sigma"]], [1.0])
    c.fmu.doStep(0.0, 1e-3)
    c.fmu.setFloat64([vr["sigma"]], [-1.0])
    assert c.fmu.getFloat64([vr["u"], vr["sigma"]]) == [-1.0, -1.0]  # u of sigma = 1
    c.fmu.doStep(1e-3, 1e-3)
    assert c.fmu.getFloat64([vr["u"], vr["time"]]) == [1.0, 2e-3]
    c.close()


def _run(c, t0, n, tau=1e-3):
    inputs = [v.name for v in c.md.modelVariables if v.causality == "input"]
    return np.array([list(c.do_step(t0 + k * tau, tau, {name: math.sin(3 * (t0 + k * tau) + j)
                                                        for j, name in enumerate(inputs)})
                          .values()) for k in range(n)])


@pytest.mark.importer("fmpy", backend="native", fmi=3, what="FMU3Slave: FMU state get/set "
                       "and serialize/deserialize continue bit for bit")
@pytest.mark.parametrize("model", MODELS)
def test_fmu_state_round_trips(model, fmi3_dir):
    """get/set and serialize/deserialize (into another instance) continue bit for bit;
    flipped and truncated bytes are rejected with one line."""
    a = NativeComponent(fmi3_dir / f"{model}.fmu", {}, name="c")
    b = NativeComponent(fmi3_dir / f"{model}.fmu", {}, name="c")
    _run(a, 0.0, 300)
    state = a.fmu.getFMUState()
    first = _run(a, 0.3, 300)
    a.fmu.setFMUState(state)
    assert same_bits(_run(a, 0.3, 300), first)
    blob = a.fmu.serializeFMUState(state)
    b.fmu.setFMUState(b.fmu.deserializeFMUState(blob))
    assert same_bits(_run(b, 0.3, 300), first)
    bad = bytearray(blob)
    bad[-1] ^= 0x01
    for blob_, text in ((bytes(bad), "checksum mismatch"), (blob[:-3], "bytes: expected")):
        before = len(LOG)
        with pytest.raises(FMICallException):
            b.fmu.deserializeFMUState(blob_)
        lines = [m for _, m in LOG[before:]]
        assert len(lines) == 1 and "fmi3DeserializeFMUState failed: serialized FMU state" \
            in lines[0] and text in lines[0], lines
        b.fmu.reset()
    a.close()
    b.close()


@pytest.mark.importer("fmpy", backend="native", fmi=3, what="FMU3Slave with an "
                       "intermediateUpdate callback and the outputs as "
                       "requiredIntermediateVariables: one update at the end of each step")
@pytest.mark.parametrize("model", MODELS)
def test_intermediate_update_through_fmpy(model, fmi3_dir):
    """fmpy's FMU3Slave asks for the outputs in intermediate updates (what fmusim's
    --record-intermediate-values does): the FMU calls back once at the end of each step, with
    the Reference FMUs' flags, and the outputs read there are the step's; a required
    variable that is not an output is refused at instantiation, in one line."""
    from fmpy import extract
    from fmpy.fmi3 import FMU3Slave
    path = fmi3_dir / f"{model}.fmu"
    md = read_model_description(str(path))
    outputs = [v.valueReference for v in md.modelVariables if v.causality == "output"]
    inputs = [v.valueReference for v in md.modelVariables if v.causality == "input"]
    seen = []
    fmu = FMU3Slave(guid=md.guid, unzipDirectory=extract(str(path)),
                    modelIdentifier=model, instanceName="c")

    def update(env, time, set_requested, get_allowed, finished, can_return_early,
               early_requested, early_time):
        seen.append((time, set_requested, get_allowed, finished, can_return_early,
                     fmu.getFloat64(outputs)))
        early_requested[0] = False

    fmu.instantiate(logMessage=logger3, intermediateUpdate=update,
                    requiredIntermediateVariables=outputs)
    fmu.enterInitializationMode(startTime=0.0)
    fmu.exitInitializationMode()
    assert seen == []
    after = []
    for k in range(5):
        fmu.setFloat64(inputs, [math.sin(k + j) for j in range(len(inputs))])
        fmu.doStep(k * 1e-2, 1e-2)
        after.append(fmu.getFloat64(outputs))
    assert [s[0] for s in seen] == [k * 1e-2 + 1e-2 for k in range(5)]
    assert all(s[1:5] == (False, True, True, False) for s in seen)
    assert [s[5] for s in seen] == after
    fmu.terminate()
    fmu.freeInstance()
    before = len(LOG)
    parameter_or_input = next(v.valueReference for v in md.modelVariables
                              if v.causality in ("parameter", "input"))
    with pytest.raises(Exception, match="Failed to instantiate"):
        FMU3Slave(guid=md.guid, unzipDirectory=extract(str(path)), modelIdentifier=model,
                  instanceName="c").instantiate(
            logMessage=logger3, intermediateUpdate=update,
            requiredIntermediateVariables=[outputs[0], parameter_or_input])
    assert [m for _, m in LOG[before:]] == [
        f"{model}: fmi3InstantiateCoSimulation failed: requiredIntermediateVariables[1] = "
        f"{parameter_or_input}: expected the value reference of an output (the variables "
        f"with intermediateUpdate = true)"]


def test_fmpy_simulate_fmu_runs_them(fmu_dir):
    """A third master: fmpy's simulate_fmu (its FMI 3.0 co-simulation loop) gives the FMI
    2.0 FMU's results bit for bit (HosmController fed sigma = sin t, 10 s at 1e-2 s)."""
    t = np.arange(0.0, 10.0 + 1e-9, 1e-2)
    signal = np.array(list(zip(t, np.sin(t))), dtype=[("time", float), ("sigma", float)])
    runs = [simulate_fmu(str(fmu_dir / sub / "HosmController.fmu"), stop_time=10.0,
                         output_interval=1e-2, input=signal,
                         output=["u", "sigma_hat_1", "sigma_hat_2"])
            for sub in ("native", "native/fmi3")]
    assert len(runs[0]) == len(runs[1]) == 1001
    for name in ("u", "sigma_hat_1", "sigma_hat_2"):
        assert same_bits(runs[0][name], runs[1][name]), name
    assert np.abs(runs[1]["sigma_hat_1"][600:] - np.cos(t[600:] - 1e-2)).max() < 0.05


def test_ecos_runs_them(fmu_dir, tmp_path):
    """Ecos 0.7.2 (its FMI library reads FMI 3.0): through its Python API, car3 with the FMI
    3.0 FMUs is hosm.master's Jacobi run bit for bit (tau = 1e-3 s, 2 s); its command-line
    tool, in a bare environment, on native/fmi3/Car3.ssp writes the CSV it writes for the
    FMI 2.0 native/Car3.ssp, but for the time columns FMI 3.0 adds (1 s)."""
    from hosm import scenario as sc
    from hosm.toolchains import ecos
    from hosm.toolchains.ssp import write_car3_ssp
    s = sc.load("car3").with_overrides(stop=2.0, sets=["window=0:2", "ordering=jacobi"])
    rec = [("plant", "sigma"), ("plant", "sigma_d1"), ("controller", "u")]
    fmus = s.fmus(fmu_dir, "native", 3)
    theirs = ecos.run_ecos(fmus, s.connections, s.parameters, s.tau, s.stop, rec)
    ours = sc.run_fmus(s, fmu_dir, backend="native", fmi=3)
    for inst, var in rec:
        assert same_bits(theirs[f"{inst}.{var}"], ours[f"{inst}.{var}"]), var
    csv = {}
    for label, folder in (("fmi2", fmu_dir / "native"), ("fmi3", fmu_dir / "native" / "fmi3")):
        out = tmp_path / label
        out.mkdir()
        write_car3_ssp(folder)
        cmd = ["env", "-i", "PATH=/usr/bin:/bin", str(ecos.ecos_executable()), "simulate",
               "--path", str(folder / "Car3.ssp"), "--stepSize", "0.001", "--startTime", "0",
               "--stopTime", "1.0005", "--parameterSet", "initialValues", "--noParallel"]
        proc = subprocess.run(cmd, cwd=out, stdin=subprocess.DEVNULL, capture_output=True,
                              text=True, timeout=300)
        assert proc.returncode == 0, proc.stdout + proc.stderr
        lines = (out / "Car3.csv").read_text().splitlines()
        header = [h.strip() for h in lines[0].split(",")]
        columns = {h: [row.split(",")[i] for row in lines[1:]] for i, h in enumerate(header)}
        csv[label] = columns
    assert set(csv["fmi3"]) - set(csv["fmi2"]) == {"plant::time[REAL]",
                                                   "controller::time[REAL]"}
    assert len(csv["fmi2"]["time"]) == 1001
    for name, values in csv["fmi2"].items():
        assert csv["fmi3"][name] == values, name


def test_fmpy_compile_rebuilds_from_sources(fmi3_dir, tmp_path):
    """fmpy's build_platform_binary (`fmpy compile`) makes the binary from sources/ alone
    (buildDescription.xml): all.c undefines the FMI3_FUNCTION_PREFIX fmpy's CMake passes, so
    the plain fmi3 names are exported; the results are the same bits."""
    src = fmi3_dir / "HosmController.fmu"
    unzipdir, rebuilt = rebuilt_from_sources(src, tmp_path)
    so = unzipdir / "binaries" / "x86_64-linux" / "HosmController.so"
    nm = subprocess.run(["nm", "-D", "--defined-only", str(so)], capture_output=True,
                        text=True, check=True).stdout
    assert {line.split()[-1] for line in nm.splitlines() if line.strip()} == _fmi3_functions()
    runs = []
    for path in (src, rebuilt):
        c = NativeComponent(path, {"r": 5, "law": 1})
        runs.append(_run(c, 0.0, 500))
        c.close()
    assert same_bits(runs[0], runs[1])
