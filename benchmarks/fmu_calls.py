"""Microseconds per doStep of each FMU, and of the trivial FMU y = u, in one run.

``python -m benchmarks.fmu_calls [--steps N] [--repeats R] [--dest DIR]``

Each FMU runs alone under ``fmpy.fmi2.FMU2Slave``: instantiate, set up, set its parameters,
initialize, then N times ``setReal(inputs)`` + ``doStep``; the time of the loop over N is the
cost per step, best of R repeats. TrivialFloor (y = u, bare pythonfmu) measured the same way is
the floor that the FMI boundary (fmpy -> C wrapper -> Python) costs by itself; the column
"core" is the same component's ``do_step`` called in process, without FMI. A benchmark, not a
test: compare the columns of one run, not runs on different machines.
"""
import argparse
import math
import shutil
import sys
import time

from fmpy import extract, read_model_description
from fmpy.fmi2 import FMU2Slave


from hosm import builder, models

TAU = 1e-3

#: label -> (model, parameters, input name, input signal u_k = f(t_k))
CASES = {
    "HosmController (r=3, cascade differentiator)": (
        "HosmController", dict(r=3, alpha=2.0, differentiator=0, cascade_lambda_1=7.0,
                               cascade_mu_1=15.0, cascade_lambda_2=15.0, cascade_mu_2=50.0),
        "sigma", lambda t: math.sin(t)),
    "KinematicCar (Euler)": ("KinematicCar", {}, "u", lambda t: 0.1 * math.sin(t)),
    "IntegratorChain (n=4)": ("IntegratorChain", dict(n=4), "u", lambda t: math.sin(t)),
    "LinearPlant (linear3's n=3 plant)": ("LinearPlant", dict(
        n=3, A_1_2=1.0, A_2_1=0.0, A_2_2=0.0, A_2_3=1.0, A_3_1=2.0, A_3_2=-3.9, A_3_3=0.3,
        B_2=0.0, B_3=1.0, d_amplitude_1=0.5, d_frequency_1=3.0, ref_amplitude_1=1.0), "u",
        lambda t: math.sin(t)),
    "TrivialFloor (y = u)": ("TrivialFloor", {}, "u", lambda t: math.sin(t)),
}


def _best(fn, repeats):
    best = math.inf
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        best = min(best, time.perf_counter() - t0)
    return best


def fmu_us_per_step(path, parameters, input_name, signal, steps, repeats):
    """us per (setReal + doStep) of the FMU at ``path``, best of ``repeats`` runs of ``steps``."""
    md = read_model_description(str(path))
    variables = {v.name: v for v in md.modelVariables}
    unzipdir = extract(str(path))
    values = [signal(k * TAU) for k in range(steps)]
    vr = [variables[input_name].valueReference]
    fmu = None
    try:
        fmu = FMU2Slave(guid=md.guid, unzipDirectory=unzipdir,
                        modelIdentifier=md.coSimulation.modelIdentifier, instanceName="bench")
        fmu.instantiate()

        def run():
            fmu.reset()
            fmu.setupExperiment(startTime=0.0)
            for name, value in parameters.items():
                v = variables[name]
                setter = {"Real": fmu.setReal, "Integer": fmu.setInteger,
                          "Boolean": fmu.setBoolean}[v.type]
                setter([v.valueReference], [value])
            fmu.enterInitializationMode()
            fmu.exitInitializationMode()
            set_real, do_step = fmu.setReal, fmu.doStep
            t0 = time.perf_counter()
            for k in range(steps):
                set_real(vr, [values[k]])
                do_step(k * TAU, TAU)
            return time.perf_counter() - t0

        best = min(run() for _ in range(repeats))
        fmu.terminate()
        return best / steps * 1e6
    finally:
        if fmu is not None:
            fmu.freeInstance()
        shutil.rmtree(unzipdir, ignore_errors=True)


def core_us_per_step(model, parameters, input_name, signal, steps, repeats):
    """us per ``do_step`` of the model's component in process."""
    cls = models.component(model)
    values = [signal(k * TAU) for k in range(steps)]

    def run():
        core = cls(**parameters)
        inputs = dict.fromkeys(cls.INPUTS, 0.0)
        for k in range(steps):
            inputs[input_name] = values[k]
            core.do_step(k * TAU, TAU, inputs)

    return _best(run, repeats) / steps * 1e6


def main(argv=None):
    parser = argparse.ArgumentParser(prog="python -m benchmarks.fmu_calls",
                                     description=__doc__.split("\n")[0])
    parser.add_argument("--steps", type=int, default=20_000)
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--dest", default=None, help="build folder (default: <repo>/build)")
    args = parser.parse_args(argv)
    fmus = builder.ensure(args.dest)
    rows = []
    for label, (model, params, input_name, signal) in CASES.items():
        us = fmu_us_per_step(fmus[model], params, input_name, signal, args.steps, args.repeats)
        core = core_us_per_step(model, params, input_name, signal, args.steps, args.repeats)
        rows.append((label, us, core))
    floor = rows[-1][1]
    print(f"us per setReal + doStep, {args.steps} steps of tau = {TAU} s, best of "
          f"{args.repeats} (fmpy FMU2Slave, Python {sys.version.split()[0]})")
    print(f"{'FMU':<46} {'us/step':>8} {'- floor':>8} {'core':>8}")
    for label, us, core in rows:
        core_s = "" if core is None else f"{core:8.2f}"
        print(f"{label:<46} {us:8.2f} {us - floor:8.2f} {core_s:>8}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
