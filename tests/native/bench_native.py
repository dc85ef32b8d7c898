"""Per-step cost of the native FMUs against the pythonfmu FMUs (a measurement, not a test).

    .venv/bin/python tests/native/bench_native.py       (after `hosm build`)

1. Through fmpy's FMU2Slave: setReal (one input) + doStep + getReal (one output) per step,
   default parameters, 20000 steps of 1e-3 s, best of 3, FMUs from build/ and build/native/.
2. Under the C master (hosm/cmaster/cmaster.c, which dlopens the FMU's binary): the same
   three calls, 2e6 steps: what a C master (libcosim, Ecos) pays per FMU.
"""
import math
import sys
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
REPO = HERE.parent.parent
sys.path.insert(0, str(HERE.parent))  # a script: the tests' helpers package
sys.path.insert(0, str(REPO))

from fmpy import extract, read_model_description  # noqa: E402
from fmpy.fmi2 import FMU2Slave  # noqa: E402
from helpers.harness import NativeComponent  # noqa: E402

from hosm import cmaster  # noqa: E402

CASES = [("TrivialFloor", "u", "y"), ("HosmController", "sigma", "u"),
         ("KinematicCar", "u", "sigma"), ("IntegratorChain", "u", "sigma"),
         ("RobustDifferentiator", "f", "z_1")]


def _python_fmu(path):
    md = read_model_description(str(path))
    f = FMU2Slave(guid=md.guid, unzipDirectory=extract(str(path)),
                  modelIdentifier=md.coSimulation.modelIdentifier, instanceName="c")
    f.instantiate()
    f.setupExperiment(startTime=0.0)
    f.enterInitializationMode()
    f.exitInitializationMode()
    return f, {v.name: v.valueReference for v in md.modelVariables}


def _native_fmu(path):
    c = NativeComponent(path, {})
    return c.fmu, {v.name: v.valueReference for v in c.md.modelVariables}


def per_step(fmu, vrs, inp, out, n=20000):
    i, o = [vrs[inp]], [vrs[out]]
    best = math.inf
    for rep in range(3):
        t0 = time.perf_counter()
        for k in range(n):
            t = (rep * n + k) * 1e-3
            fmu.setReal(i, [0.01 * math.sin(t)])
            fmu.doStep(t, 1e-3)
            fmu.getReal(o)
        best = min(best, (time.perf_counter() - t0) / n * 1e6)
    return best


def c_loop(path, inp, out):
    """us per step of the FMU under the C master (setReal + doStep + getReal)."""
    return cmaster.single_fmu_us(path, inp, out)


def main():
    build = REPO / "build"
    print(f"{'model':22s} {'pythonfmu/fmpy':>15s} {'native/fmpy':>12s} {'ratio':>6s} "
          f"{'native in C':>12s}   (us per setReal + doStep + getReal)")
    for model, inp, out in CASES:
        p = per_step(*_python_fmu(build / f"{model}.fmu"), inp, out)
        q = per_step(*_native_fmu(build / "native" / f"{model}.fmu"), inp, out)
        c = c_loop(build / "native" / f"{model}.fmu", inp, out)
        print(f"{model:22s} {p:15.2f} {q:12.2f} {p / q:6.1f} {c:12.3f}")


if __name__ == "__main__":
    main()
