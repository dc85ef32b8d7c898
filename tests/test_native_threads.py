"""Thread safety: many instances of one FMU stepped at once on several threads of one process.

- Native FMUs, from C: ``tests/native/threads.c`` runs 8 instances of each model on 8
  pthreads (HosmController: 8 controller + plant closed loops of ``random_config``; the
  others: each driven by its own signal u = A sin(w t) with its own parameters), each thread
  stepping its own loop, and compares every thread's output (each row's doubles in bits,
  each status and log line) with the same script run alone. Built with gcc
  -fsanitize=thread (driver and model libraries): ThreadSanitizer reports nothing. Built
  with -O2 on the FMUs' shipped linux64 binaries: the same equality.
- pythonfmu FMUs, from Python: 8 threads, each with its own controller + plant instances of
  the pythonfmu FMUs (one library per FMU, loaded once, shared by the threads, as a C host
  would) through fmpy, against the same loop run alone.
"""
import subprocess
import threading
from pathlib import Path

import numpy as np
import pytest
from fmpy import extract, read_model_description
from fmpy.fmi2 import FMU2Slave


from helpers import cross
from helpers.harness import random_config, same_bits  # noqa: E402

from hosm import models  # noqa: E402
from hosm.builder import native  # noqa: E402

pytestmark = [pytest.mark.fmus, pytest.mark.tools]  # gcc (TSan), wine, qemu

N_THREADS = 8
STEPS = 3000
MODELS = models.names("native")

#: per model driven by a signal: (input, parameters of thread i)
DRIVEN = {
    "KinematicCar": ("u", lambda i: {"solver": i % 2, "substeps": 1 + i % 3,
                                     "y0": 0.25 * i, "noise_amplitude": 1e-4 * (i % 2),
                                     "noise_seed": i}),
    "IntegratorChain": ("u", lambda i: {"n": 1 + i, "reference": i % 2,
                                        "disturbance_amplitude": 0.5,
                                        "disturbance_frequency": 1.0 + i}),
    "RobustDifferentiator": ("f", lambda i: {"order": 1 + i % 7, "discretization": i % 3,
                                             "L": 1.0 + i}),
    "TrivialFloor": ("u", lambda i: {}),
    "LinearPlant": ("u", lambda i: {"x0_1": 0.1 * i, "d_amplitude_1": 0.5,
                                    "d_frequency_1": 1.0 + i}),
}


def _outputs(model):
    return [v.name for v, _ in native.rows(model) if v.causality == "output"]


def _scripts(model, binaries, folder):
    """The 8 scripts of ``model``, one per thread."""
    out = []
    for i in range(N_THREADS):
        script = cross.Script("x86_64-linux", binaries)
        if model == "HosmController":
            ctrl, plant, pp, connections, tau, _ = random_config(100 + i)
            mods = {"controller": model, "plant": plant}
            record = [("controller", o) for o in _outputs(model)][:20] + \
                [("plant", o) for o in _outputs(plant)][:12]
            cross.closed_loop(script, mods, {"controller": ctrl, "plant": pp}, connections,
                              ["controller", "plant"], record, tau, STEPS)
        else:
            name, params = DRIVEN[model]
            cross.closed_loop(script, {"m": model}, {"m": params(i)}, [], ["m"],
                              [("m", o) for o in _outputs(model)], 1e-3, 0)
            script.lines.pop()  # the loop: the drive goes first
            script.add("drive", "m", script.vr("m", name), cross.bits(1.0 + 0.5 * i),
                       cross.bits(2.0 + i))
            script.add("loop", cross.bits(1e-3), STEPS)
        out.append(script.write(Path(folder) / f"{model}-{i}.txt"))
    return out


def _gcc(args, cwd=None):
    proc = subprocess.run(["gcc", *args], capture_output=True, text=True, cwd=cwd)
    assert proc.returncode == 0, proc.stderr[-3000:]


def _driver(tmp_path, flags):
    exe = tmp_path / "threads"
    _gcc(["-std=c99", *flags, "-Wall", "-Wextra", "-Werror", "-pedantic", "-I",
          str(cross.HOST_LIBRARY), "-I", str(native.fmi_headers_dir()), "-o", str(exe),
          str(cross.THREADS), "-ldl",
          "-lpthread", "-lm"])
    return exe


def _run(exe, scripts, env=None):
    proc = subprocess.run([str(exe), *map(str, scripts)], capture_output=True, text=True,
                          env=env, timeout=900)
    return proc


def _check(proc, model):
    print(f"\n{model}:\n{proc.stdout.strip()}")
    assert proc.returncode == 0, proc.stdout[-3000:] + proc.stderr[-5000:]
    assert f"{N_THREADS} of {N_THREADS} threaded runs equal to their lone runs" in proc.stdout
    assert proc.stdout.count(f"{STEPS + 1} rows") == N_THREADS  # every loop ran to its end


@pytest.mark.parametrize("model", MODELS)
def test_threads_equal_alone_under_thread_sanitizer(model, tmp_path):
    """8 threads, 8 instances (8 controller + plant pairs for the controller): each equal
    bit for bit to its loop run alone; the driver and the model libraries built with
    -fsanitize=thread, and ThreadSanitizer reports nothing."""
    binaries = {}
    for m in {model, "KinematicCar", "IntegratorChain"}:
        sources = tmp_path / "src" / m
        native.write_sources(m, sources)
        lib = tmp_path / f"{m}.tsan.so"
        _gcc(["-std=c99", "-O1", "-g", "-fsanitize=thread", "-fPIC", "-shared",
              "-ffp-contract=off", "-fvisibility=hidden", "-I", str(sources), "-o", str(lib),
              str(sources / "all.c"), "-lm"])
        binaries[m] = (lib, native.guid(m))
    exe = _driver(tmp_path, ["-O1", "-g", "-fsanitize=thread"])
    scripts = _scripts(model, binaries, tmp_path)
    proc = _run(exe, scripts, env={"PATH": "/usr/bin:/bin",
                                   "TSAN_OPTIONS": "halt_on_error=1 exitcode=66"})
    assert "ThreadSanitizer" not in proc.stderr, proc.stderr[-5000:]
    assert proc.stderr == ""
    _check(proc, model)


def test_threads_equal_alone_shipped_binaries(fmu_dir, tmp_path):
    """The same 8-thread runs on the FMUs' own linux64 binaries (zig-built, -O2), every
    model: each thread's output equals its lone run bit for bit."""
    binaries = cross.extract_binaries(fmu_dir / "native", "x86_64-linux", tmp_path / "bin")
    exe = _driver(tmp_path, ["-O2"])
    for model in MODELS:
        _check(_run(exe, _scripts(model, binaries, tmp_path)), model)


# --- pythonfmu FMUs in threads ---------------------------------------------------------------

class _Loop:
    """One controller + plant loop through fmpy on FMUs extracted once (shared libraries)."""

    def __init__(self, dirs, mds, config, name):
        ctrl, plant, pp, self.connections, self.tau, _ = config
        self.units = {}
        for inst, model, params in (("controller", "HosmController", ctrl),
                                    ("plant", plant, pp)):
            md = mds[model]
            vrs = {v.name: v for v in md.modelVariables}
            fmu = FMU2Slave(guid=md.guid, unzipDirectory=dirs[model], modelIdentifier=model,
                            instanceName=f"{inst}{name}")
            fmu.instantiate(loggingOn=False)
            fmu.setupExperiment(startTime=0.0)
            for k, v in params.items():
                var = vrs[k]
                setter = {"Real": fmu.setReal, "Integer": fmu.setInteger,
                          "Boolean": fmu.setBoolean}[var.type]
                setter([var.valueReference], [{"Real": float, "Integer": int,
                                               "Boolean": bool}[var.type](v)])
            fmu.enterInitializationMode()
            self.units[inst] = (fmu, vrs)
        for inst in ("controller", "plant"):
            self.pull(inst)
        for fmu, _ in self.units.values():
            fmu.exitInitializationMode()

    def pull(self, inst):
        for s, sv, d, dv in self.connections:
            if d == inst:
                (src, svr), (dst, dvr) = self.units[s], self.units[d]
                dst.setReal([dvr[dv].valueReference], src.getReal([svr[sv].valueReference]))

    def run(self, steps):
        rows = []
        (c, cv), (p, pv) = self.units["controller"], self.units["plant"]
        for k in range(steps):
            t = k * self.tau
            for inst in ("controller", "plant"):
                self.pull(inst)
                self.units[inst][0].doStep(t, self.tau)
            rows.append(c.getReal([cv["u"].valueReference]) +
                        p.getReal([pv["sigma"].valueReference]))
        for fmu, _ in self.units.values():
            fmu.terminate()
            fmu.freeInstance()
        return np.array(rows)


def test_pythonfmu_fmus_in_threads_equal_alone(fmu_dir):
    """pythonfmu's library takes the GIL around every call (PyGILState_Ensure), so its
    instances run one call at a time: 8 threads, each with its own controller and plant
    instances of the same pythonfmu FMUs (each library loaded once), give each loop's u and
    sigma bit for bit as the loop run alone."""
    names = ("HosmController", "KinematicCar", "IntegratorChain")
    dirs = {m: extract(str(fmu_dir / f"{m}.fmu")) for m in names}
    mds = {m: read_model_description(str(fmu_dir / f"{m}.fmu")) for m in names}
    configs = [random_config(100 + i) for i in range(N_THREADS)]
    steps = 400
    alone = [_Loop(dirs, mds, c, str(i)).run(steps) for i, c in enumerate(configs)]
    together, errors = [None] * N_THREADS, []
    gate = threading.Barrier(N_THREADS)

    def work(i):
        try:
            loop = _Loop(dirs, mds, configs[i], str(i))
            gate.wait()
            together[i] = loop.run(steps)
        except Exception as exc:  # reported below, with the thread
            errors.append((i, repr(exc)))
            gate.abort()

    threads = [threading.Thread(target=work, args=(i,)) for i in range(N_THREADS)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    assert not errors, errors
    same = [same_bits(a, b) for a, b in zip(alone, together)]
    print(f"\npythonfmu: {sum(same)} of {N_THREADS} threaded loops equal to their lone runs")
    assert all(same)
