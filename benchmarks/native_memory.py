"""Does a native FMU's memory grow with the horizon? ``python -m benchmarks.native_memory``.

The car3 controller and car as native FMUs (build/native/), stepped N times (default 1e6, tau
= 1e-3, Gauss-Seidel) by a bare loop on fmpy's FMU2Slave that keeps nothing: no recording,
no metrics, so any growth of the process's resident set is the FMUs'. RSS (VmRSS) is read
after 1 % of the steps and after the last one.
"""
import argparse
import sys

from fmpy import extract, read_model_description
from fmpy.fmi2 import FMU2Slave


def rss_kib():
    with open("/proc/self/status") as f:
        for line in f:
            if line.startswith("VmRSS:"):
                return int(line.split()[1])
    raise RuntimeError("VmRSS not found")


def open_fmu(path, name, params):
    md = read_model_description(path)
    fmu = FMU2Slave(guid=md.guid, unzipDirectory=extract(path), instanceName=name,
                    modelIdentifier=md.coSimulation.modelIdentifier)
    fmu.instantiate()
    fmu.setupExperiment(startTime=0.0)
    fmu.enterInitializationMode()
    vr = {v.name: (v.valueReference, v.type) for v in md.modelVariables}
    for k, value in params.items():
        ref, kind = vr[k]
        (fmu.setReal if kind == "Real" else fmu.setInteger)([ref], [value])
    fmu.exitInitializationMode()
    return fmu, {k: v[0] for k, v in vr.items()}


def main(argv=None):
    ap = argparse.ArgumentParser(prog="python -m benchmarks.native_memory")
    ap.add_argument("--steps", type=float, default=1e6)
    ap.add_argument("--build-dir", default=None)
    args = ap.parse_args(argv)
    from hosm.backends import ensure
    paths = ensure(args.build_dir, "native", names=["HosmController", "KinematicCar"])
    ctrl, cv = open_fmu(str(paths["HosmController"]), "controller",
                        dict(r=3, alpha=20.0, t_enable=0.5, cascade_lambda_1=7.0,
                             cascade_mu_1=15.0, cascade_lambda_2=15.0, cascade_mu_2=50.0))
    car, pv = open_fmu(str(paths["KinematicCar"]), "car", {})
    n, tau = int(args.steps), 1e-3
    sigma, u_out, u_in = [cv["sigma"]], [cv["u"]], [pv["u"]]
    out = [pv["sigma"]]
    s = car.getReal(out)
    start = None
    for i in range(n):
        if i == n // 100:
            start = rss_kib()
        t = i * tau
        ctrl.setReal(sigma, s)
        ctrl.doStep(t, tau)
        car.setReal(u_in, ctrl.getReal(u_out))
        car.doStep(t, tau)
        s = car.getReal(out)
    end = rss_kib()
    for fmu in (ctrl, car):
        fmu.terminate()
        fmu.freeInstance()
    print(f"native car3, {n:.3g} steps of tau = {tau:g} s: RSS {start} KiB after 1 %, {end} KiB "
          f"after the last step, growth {end - start} KiB; final |sigma| = {abs(s[0]):.3g}")
    return 0 if end - start < 1024 else 1


if __name__ == "__main__":
    sys.exit(main())
