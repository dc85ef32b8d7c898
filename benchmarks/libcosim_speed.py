"""car3 under libcosim (libcosimpy's C++ master): steps per second, native FMUs against the
pythonfmu FMUs, measured in one run.

``python -m benchmarks.libcosim_speed [--steps N] [--repeats R] [--build-dir DIR]``

For each backend (:mod:`hosm.backends`) the car3 scenario's two FMUs go into one libcosim
execution (fixed step tau = 1e-3 s, Jacobi, the scenario's parameters as initial values, the
two connections, no observer), and only ``execution.step(N)`` is timed: the C++ master's loop
of getReal / setReal / doStep over both FMUs, nothing of Python but what the pythonfmu FMUs
run inside. Each repeat is a new execution from t = 0 (loading and initialization are not
timed); the best of the repeats is reported. A benchmark, not a test: the machine is shared,
so read the ratio of one run.
"""
import argparse
import time
from pathlib import Path


def _execution(fmus, scenario):
    from libcosimpy.CosimExecution import CosimExecution
    from libcosimpy.CosimLogging import CosimLogLevel, log_output_level
    from libcosimpy.CosimSlave import CosimLocalSlave

    from hosm.toolchains.common import check_fmus

    log_output_level(CosimLogLevel.WARNING)
    desc = check_fmus(fmus, scenario.connections, scenario.parameters,
                      scenario.record).variables
    execution = CosimExecution.from_step_size(round(scenario.tau * 1e9))
    slaves, index, refs = [], {}, {}
    for inst, path in fmus.items():
        slave = CosimLocalSlave(fmu_path=str(Path(path).resolve()), instance_name=inst)
        slaves.append(slave)
        index[inst] = execution.add_local_slave(slave)
        refs[inst] = {v.name.decode(): v.reference for v in execution.slave_variables(index[inst])}
    setters = {"Real": execution.real_initial_value, "Integer": execution.integer_initial_value,
               "Boolean": execution.boolean_initial_value}
    for inst, values in scenario.parameters.items():
        for var, value in values.items():
            if not setters[desc[inst][var].type](index[inst], refs[inst][var], value):
                raise RuntimeError(f"libcosim: initial value {inst}.{var} = {value!r} failed")
    for si, sv, di, dv in scenario.connections:
        execution.connect_real_variables(index[si], refs[si][sv], index[di], refs[di][dv])
    return execution, slaves


def steps_per_second(fmus, scenario, steps, repeats):
    best = float("inf")
    for _ in range(repeats):
        execution, _slaves = _execution(fmus, scenario)
        t0 = time.perf_counter()
        if not execution.step(steps):
            raise RuntimeError("libcosim: stepping failed")
        best = min(best, time.perf_counter() - t0)
        del execution
    return steps / best


def main(argv=None):
    from hosm import backends
    from hosm import scenario as sc

    p = argparse.ArgumentParser(prog="python -m benchmarks.libcosim_speed",
                                description=__doc__.split("\n")[0])
    p.add_argument("--steps", type=int, default=20_000)
    p.add_argument("--repeats", type=int, default=3)
    p.add_argument("--build-dir", default=None)
    args = p.parse_args(argv)
    s = sc.load("car3")
    rates = {}
    for backend in backends.BACKENDS:
        backends.ensure(args.build_dir, backend, quiet=True)
        rates[backend] = steps_per_second(s.fmus(args.build_dir, backend), s, args.steps,
                                          args.repeats)
    print(f"car3 under libcosim: {args.steps} steps of tau = {s.tau:g} s from t = 0, "
          f"Jacobi, no observer, best of {args.repeats}")
    print(f"{'backend':<8} {'steps/s':>12} {'us/step':>9}")
    for backend, rate in rates.items():
        print(f"{backend:<8} {rate:>12,.0f} {1e6 / rate:>9.2f}")
    print(f"native / python: {rates['native'] / rates['python']:.1f}x the steps per second")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
