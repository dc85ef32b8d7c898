"""The native FMUs as FMI 2.0 components: what a C or C++ tool chain relies on.

- the binary exports the fmi2 co-simulation functions and nothing else, and links libc and
  libm only (no libpython);
- ``fmpy validate`` finds nothing; the variables (names, value references, causality,
  variability, type, start) are the pythonfmu FMU's; source-code FMU flags and files;
- the build is reproducible (two builds are byte-identical), and an FMU is rebuilt only when
  it is stale or lacks a platform asked for;
- misuse through fmpy fails with fmi2Error and one logged line; FMU state get/set and
  serialize/deserialize give bitwise equal continuations; corrupt bytes are rejected;
- ``fmpy compile`` rebuilds each FMU from its sources alone, with the same results;
- the C life-cycle driver (tests/native/driver.c, compiled once per FMI version) runs every
  path under AddressSanitizer and UndefinedBehaviorSanitizer with no report, FMI 2.0 and
  FMI 3.0, and 1e7 steps of float-accumulated and integer-nanosecond time pass the
  communication-point check;
- the seeded random call sequences (tests/native/fuzz.c), both FMI versions, under the
  sanitizers: no crash, no report, every rejection logged as one line.
"""
import math
import re
import subprocess
import zipfile
from pathlib import Path

import numpy as np
import pytest
from fmpy import read_model_description
from fmpy.fmi1 import FMICallException


from helpers.native_cases import FMI2_CS
from helpers.harness import (LOG, NativeComponent, rebuilt_from_sources,  # noqa: E402
                     same_bits)

from hosm import models  # noqa: E402
from hosm.builder import native  # noqa: E402

pytestmark = [pytest.mark.fmus, pytest.mark.tools]  # gcc (ASan, UBSan), Ecos, libcosim

MODELS = models.names("native")
DRIVER = Path(__file__).resolve().parent / "native" / "driver.c"


@pytest.fixture(scope="module")
def native_dir(fmu_dir):
    return fmu_dir / "native"


def _binary(native_dir, model, tmp_path):
    with zipfile.ZipFile(native_dir / f"{model}.fmu") as z:
        z.extract(f"binaries/linux64/{model}.so", tmp_path)
    return tmp_path / "binaries" / "linux64" / f"{model}.so"


@pytest.mark.parametrize("model", MODELS)
def test_exports_fmi2_only_and_no_libpython(model, native_dir, tmp_path):
    so = _binary(native_dir, model, tmp_path)
    nm = subprocess.run(["nm", "-D", "--defined-only", str(so)], capture_output=True,
                        text=True, check=True).stdout
    exported = {line.split()[-1] for line in nm.splitlines() if line.strip()}
    assert exported == FMI2_CS
    ldd = subprocess.run(["ldd", str(so)], capture_output=True, text=True, check=True).stdout
    libs = {line.split()[0] for line in ldd.splitlines() if line.strip()}
    assert not any("python" in lib for lib in libs), ldd
    assert all(lib.split(".so")[0].rsplit("/", 1)[-1] in ("linux-vdso", "libc", "libm",
                                                          "ld-linux-x86-64")
               for lib in libs), ldd


@pytest.mark.parametrize("model", MODELS)
def test_model_description(model, native_dir, fmu_dir):
    from fmpy.validation import validate_fmu
    path = native_dir / f"{model}.fmu"
    assert validate_fmu(str(path)) == []
    md = read_model_description(str(path))
    cs = md.coSimulation
    assert cs.canGetAndSetFMUstate and cs.canSerializeFMUstate
    assert not cs.needsExecutionTool
    assert md.buildConfigurations[0].sourceFileSets[0].sourceFiles == ["all.c"]
    with zipfile.ZipFile(path) as z:
        names = set(z.namelist())
    assert {"sources/all.c", "sources/model.c", "sources/variables.h", "sources/hosm_fmi2.c",
            "sources/hosm_powers.c", "sources/hosm_laws.h",
            "sources/fmi2Functions.h", f"binaries/linux64/{model}.so",
            "modelDescription.xml"} <= names
    # one interface, two backends: the pythonfmu FMU's variables, references and starts
    py = read_model_description(str(fmu_dir / f"{model}.fmu"))
    assert [(v.name, v.valueReference, v.causality, v.variability, v.type)
            for v in md.modelVariables] == [
        (v.name, v.valueReference, v.causality, v.variability, v.type)
        for v in py.modelVariables]
    for a, b in zip(md.modelVariables, py.modelVariables):
        sa, sb = a.start, b.start
        if a.type == "Boolean":
            assert str(sa).lower() == str(sb).lower(), a.name
        else:
            assert float(sa) == pytest.approx(float(sb), rel=1e-6, abs=1e-12), a.name


def test_reproducible_build(tmp_path):
    """Two quick builds (this machine's binary) are byte-identical (all platforms:
    tests/test_native_platforms.py; the second is built afresh, ``force``, not copied from the
    FMU cache); an FMU with the platforms asked for is not rebuilt, one that lacks one is."""
    a = native.build(tmp_path / "a", names=["IntegratorChain"], quiet=True, platforms="host")
    b = native.build(tmp_path / "b", names=["IntegratorChain"], quiet=True, platforms="host",
                     force=True)
    assert a["IntegratorChain"].read_bytes() == b["IntegratorChain"].read_bytes()
    # up to date: not rebuilt
    stamp = a["IntegratorChain"].stat().st_mtime_ns
    native.build(tmp_path / "a", names=["IntegratorChain"], quiet=True, platforms="host")
    assert a["IntegratorChain"].stat().st_mtime_ns == stamp
    # another platform asked for: rebuilt with both
    native.build(tmp_path / "a", names=["IntegratorChain"], quiet=True,
                 platforms="host,aarch64-linux")
    assert native.platforms_in(a["IntegratorChain"], "IntegratorChain") == {
        "x86_64-linux", "aarch64-linux"}


def _errors_since(mark):
    return [m for s, m in LOG[mark:] if s == 3]


def test_misuse_fails_with_one_logged_line(native_dir):
    """Cases of the FMI abuse reproducer, through fmpy: each is fmi2Error plus one line."""
    path = native_dir / "HosmController.fmu"
    vr = {v.name: v.valueReference for v in read_model_description(str(path)).modelVariables}
    cases = {
        "setReal on an output": lambda f: f.setReal([vr["u"]], [5.0]),
        "unknown value reference": lambda f: f.setReal([99999], [1.0]),
        "getReal unknown": lambda f: f.getReal([99999]),
        "setInteger on a Real": lambda f: f.setInteger([vr["alpha"]], [3]),
        "setReal on an Integer": lambda f: f.setReal([vr["r"]], [2.5]),
        "zero step": lambda f: f.doStep(0.0, 0.0),
        "NaN step": lambda f: f.doStep(0.0, math.nan),
        "NaN time": lambda f: f.doStep(math.nan, 1e-3),
        "time goes back": lambda f: (f.doStep(0.0, 1e-3), f.doStep(-5.0, 1e-3)),
        "skipped step": lambda f: (f.doStep(0.0, 1e-3), f.doStep(2e-3, 1e-3)),
        "after terminate": lambda f: (f.doStep(0.0, 1e-3), f.terminate(),
                                      f.doStep(1e-3, 1e-3)),
        "fixed parameter changed": lambda f: f.setInteger([vr["r"]], [4]),
        "enter init twice": lambda f: f.enterInitializationMode(),
    }
    expected = {
        "setReal on an output": f"fmi2SetReal failed: u (value reference {vr['u']}) is an "
                                "output",
        "zero step": "communicationStepSize = 0.0: expected a finite number > 0",
        "time goes back": "currentCommunicationPoint = -5.0: expected 0.001",
        "fixed parameter changed": "r = 4: expected no change after fmi2ExitInitializationMode",
        "enter init twice": "fmi2EnterInitializationMode failed: not allowed in state step "
                            "complete",
    }
    for name, call in cases.items():
        c = NativeComponent(path, {})
        before = len(LOG)
        with pytest.raises(FMICallException, match="status 3"):
            call(c.fmu)
        lines = _errors_since(before)
        assert len(lines) == 1, (name, lines)
        assert lines[0].startswith("HosmController 'c': fmi2"), lines
        if name in expected:
            assert expected[name] in lines[0], (name, lines[0])
        # the failed instance reads NaN outputs, and fmi2Reset brings it back
        assert math.isnan(c.fmu.getReal([vr["u"]])[0])
        c.fmu.reset()
        c.fmu.setupExperiment(startTime=0.0)
        c.fmu.enterInitializationMode()
        c.fmu.exitInitializationMode()
        c.fmu.setReal([vr["sigma"]], [1.0])
        c.fmu.doStep(0.0, 1e-3)
        assert c.fmu.getReal([vr["u"]]) == [-1.0]
        c.close()


def _run(c, t0, n, tau=1e-3):
    rows = []
    for k in range(n):
        t = t0 + k * tau
        rows.append(list(c.do_step(t, tau, {n_: math.sin(3 * t + j) for j, n_ in
                                            enumerate(c.inputs)}).values()))
    return np.array(rows)


@pytest.mark.importer("fmpy", backend="native", fmi=2, what="FMU2Slave: FMU state get/set "
                       "and serialize/deserialize continue bit for bit")
@pytest.mark.parametrize("model", MODELS)
def test_fmu_state_round_trips(model, native_dir):
    """get/set and serialize/deserialize (into another instance) continue bit for bit;
    corrupt, truncated and foreign bytes are rejected with one line."""
    params = {"HosmController": {"r": 4, "differentiator": 1, "discretization": 1,
                                 "control_integrators": 1, "discrete_delta": True},
              "IntegratorChain": {"n": 3, "reference": 1, "disturbance_amplitude": 0.5,
                                  "noise_amplitude": 1e-3, "noise_seed": 7},
              "RobustDifferentiator": {"order": 3, "discretization": 2},
              "KinematicCar": {"solver": 1, "noise_amplitude": 1e-3},
              "LinearPlant": {"n": 3, "A_2_3": 1.0, "A_3_1": 0.5, "B_3": 1.0,
                              "d_amplitude_2": 0.3, "ref_amplitude_1": 1.0}
              }.get(model, {})
    a = NativeComponent(native_dir / f"{model}.fmu", params, name="c")
    b = NativeComponent(native_dir / f"{model}.fmu", params, name="c")
    for c in (a, b):
        c.inputs = [v.name for v in c.md.modelVariables if v.causality == "input"]
    _run(a, 0.0, 300)
    state = a.fmu.getFMUstate()
    first = _run(a, 0.3, 300)
    a.fmu.setFMUstate(state)
    again = _run(a, 0.3, 300)
    assert same_bits(first, again)
    blob = a.fmu.serializeFMUstate(state)
    restored = b.fmu.deSerializeFMUstate(blob)
    b.fmu.setFMUstate(restored)
    moved = _run(b, 0.3, 300)
    assert same_bits(first, moved)
    # corrupt bytes: a flipped payload byte, a truncated blob, another model's state
    bad = bytearray(blob)
    bad[-1] ^= 0x01  # in the payload
    other = NativeComponent(native_dir / ("TrivialFloor.fmu" if model != "TrivialFloor"
                                          else "IntegratorChain.fmu"), {}, name="c")
    foreign = other.fmu.serializeFMUstate(other.fmu.getFMUstate())
    for blob_, text in ((bytes(bad), "checksum mismatch (corrupt bytes)"),
                        (blob[:-3], f"bytes: expected {len(blob)}"),
                        (foreign, "")):
        before = len(LOG)
        with pytest.raises(FMICallException):
            b.fmu.deSerializeFMUstate(blob_)
        lines = _errors_since(before)
        assert len(lines) == 1 and "fmi2DeSerializeFMUstate failed: serialized FMU state" \
            in lines[0] and text in lines[0], lines
        b.fmu.reset()
    for c in (a, b, other):
        c.close()


@pytest.mark.parametrize("model", MODELS)
def test_fmpy_compile_rebuilds_from_sources(model, native_dir, tmp_path):
    """fmpy's build_platform_binary makes the binary from sources/ alone; same results."""
    src = native_dir / f"{model}.fmu"
    unzipdir, rebuilt = rebuilt_from_sources(src, tmp_path)
    assert (unzipdir / "binaries" / "linux64" / f"{model}.so").is_file()
    runs = []
    for path in (src, rebuilt):
        c = NativeComponent(path, {"r": 5, "law": 1} if model == "HosmController" else {})
        c.inputs = [v.name for v in c.md.modelVariables if v.causality == "input"]
        runs.append(_run(c, 0.0, 500))
        c.close()
    assert same_bits(runs[0], runs[1])


SANITIZERS = ["-O1", "-g", "-fsanitize=address,undefined", "-fno-sanitize-recover=all",
              "-fno-omit-frame-pointer"]
SANITIZER_ENV = {"PATH": "/usr/bin:/bin", "ASAN_OPTIONS": "detect_leaks=1:abort_on_error=0",
                 "UBSAN_OPTIONS": "print_stacktrace=1"}


def _driver(model, tmp_path, flags, fmi=2, source=DRIVER):
    """A C driver (tests/native/driver.c or fuzz.c) compiled with the model's sources of FMI
    version ``fmi``."""
    sources = tmp_path / f"{model}-fmi{fmi}"
    native.write_sources(model, sources, fmi=fmi)
    exe = tmp_path / f"{source.stem}_{model}_fmi{fmi}"
    cmd = ["gcc", "-std=c99", *flags, "-Wall", "-Wextra", "-Werror", "-pedantic",
           "-I", str(sources), "-o", str(exe), str(source), "-lm"]
    subprocess.run(cmd, check=True, capture_output=True, text=True)
    return exe


@pytest.mark.importer("c-host", backend="native", what="tests/native/driver.c under ASan "
                       "and UBSan: the life cycle, every bad input, FMU state, the "
                       "intermediate update (FMI 3.0)")
@pytest.mark.parametrize("fmi", [2, 3])
@pytest.mark.parametrize("model", MODELS)
def test_sanitizers_report_nothing(model, fmi, tmp_path):
    """The whole life cycle, every bad-input path, tunable parameters, FMU state and
    serialization under AddressSanitizer (with leak checking) and
    UndefinedBehaviorSanitizer: no report, in both FMI versions."""
    exe = _driver(model, tmp_path, SANITIZERS, fmi)
    proc = subprocess.run([str(exe), "20000"], capture_output=True, text=True,
                          env=SANITIZER_ENV, timeout=600)
    assert proc.returncode == 0, proc.stdout[-3000:] + proc.stderr[-3000:]
    assert proc.stderr == ""
    assert proc.stdout.strip().endswith("long runs of 20000 steps")
    assert f"{model} (FMI {fmi}.0): 0 failed checks" in proc.stdout


def test_communication_point_check_over_1e7_steps(tmp_path):
    """1e7 steps of 1e-3 s with t += h (Ecos, fmpy), t = ns * 1e-9 (libcosim) and 1e7 of
    2e-5 s with t = k h: every doStep is accepted, and the driver's wrong points fail."""
    exe = _driver("TrivialFloor", tmp_path, ["-O2"])
    proc = subprocess.run([str(exe), "10000000"], capture_output=True, text=True, timeout=600)
    assert proc.returncode == 0, proc.stdout[-3000:]
    assert "TrivialFloor (FMI 2.0): 0 failed checks" in proc.stdout


FUZZ = Path(__file__).resolve().parent / "native" / "fuzz.c"
#: sequences per model and FMI version in this test (12 runs, about 40 s with the builds on
#: 2 cores); `fuzz N` runs N (the README gives the time of 1e5 by hand)
FUZZ_SEQUENCES = 2000
_FUZZ_LINE = re.compile(r"(\d+) sequences, (\d+) calls, (\d+) rejections \((\d+) Error, "
                        r"(\d+) Discard\), (\d+) calls on no instance, (\d+) logged lines, "
                        r"(\d+) failed checks")


def _fuzz(exe, sequences, seed=1):
    proc = subprocess.run([str(exe), str(sequences), str(seed)], capture_output=True,
                          text=True, env=SANITIZER_ENV, timeout=600)
    found = _FUZZ_LINE.search(proc.stdout)
    return proc, dict(zip(("sequences", "calls", "rejections", "errors", "discards",
                           "null_calls", "lines", "failed"),
                          map(int, found.groups()))) if found else None


@pytest.mark.parametrize("fmi", [2, 3])
@pytest.mark.parametrize("model", MODELS)
def test_random_call_sequences(model, fmi, tmp_path):
    """Seeded random call sequences (tests/native/fuzz.c) under ASan and UBSan: no crash, no
    report, and every rejection logged: each Error exactly one line, each Discard one line
    with logging on and none with it off, nothing on OK."""
    exe = _driver(model, tmp_path, SANITIZERS, fmi, source=FUZZ)
    proc, counts = _fuzz(exe, FUZZ_SEQUENCES)
    assert proc.returncode == 0 and proc.stderr == "", proc.stdout[-3000:] + proc.stderr[-3000:]
    assert counts is not None and counts["failed"] == 0, proc.stdout[-3000:]
    print(f"\n{proc.stdout.strip()}")
    assert counts["sequences"] == FUZZ_SEQUENCES
    assert counts["calls"] > 40 * FUZZ_SEQUENCES
    # the sequences both move on and get refused, in every way the FMU refuses
    assert counts["errors"] > 0.1 * counts["calls"]
    assert 0.2 * counts["calls"] < counts["calls"] - counts["rejections"]
    # Discard: a rejected tunable value, and FMI 2.0's status queries
    tunable = any(v.variability == "tunable" for v in models.variables(model))
    if fmi == 2 or tunable:
        assert counts["discards"] > 100
    else:
        assert counts["discards"] == 0
    assert counts["errors"] <= counts["lines"] <= counts["rejections"]
    if fmi == 3:  # the intermediate update: outputs read in it, and every misuse refused
        updates, misused = map(int, re.search(r"(\d+) intermediate updates, (\d+) with a "
                                              r"refused call", proc.stdout).groups())
        # at the fixed seeds LinearPlant has the fewest: 909 updates, 87 with a refused call
        assert updates >= 500 and misused >= 50, proc.stdout


#: (file in sources/, text, replacement): a logged line dropped, a state pointer trusted
MUTANTS = {
    "silent discard": ("hosm_cosim.c",
                       '    hosm_emit(c, HOSM_DISCARD, "logStatusDiscard", line);',
                       "    (void)line;"),
    "trusted state": ("hosm_cosim.c",
                      "        if ((const void *)st == p) return st;\n    return NULL;",
                      "        if ((const void *)st == p) return st;\n"
                      "    return p ? (hosm_state *)p : NULL;"),
}


@pytest.mark.parametrize("mutant", MUTANTS)
def test_random_call_sequences_catch_a_broken_fmu(mutant, tmp_path):
    """The same driver on a copy of the sources with one fault put in: it fails (a
    rejection that logs nothing; an FMU state pointer used without the check)."""
    name, text, replacement = MUTANTS[mutant]
    sources = tmp_path / "HosmController-fmi3"
    native.write_sources("HosmController", sources, fmi=3)
    code = (sources / name).read_text()
    assert code.count(text) == 1
    (sources / name).write_text(code.replace(text, replacement))
    exe = tmp_path / "fuzz_mutant"
    subprocess.run(["gcc", "-std=c99", *SANITIZERS, "-I", str(sources), "-o", str(exe),
                    str(FUZZ), "-lm"], check=True, capture_output=True, text=True)
    proc, counts = _fuzz(exe, 300)
    assert proc.returncode != 0
    if mutant == "silent discard":
        assert counts["failed"] > 0 and "logged 0 lines, expected 1" in proc.stdout
    else:
        assert "AddressSanitizer" in proc.stderr
