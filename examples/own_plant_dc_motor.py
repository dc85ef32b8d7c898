"""Your own plant: a DC motor lifting an arm, written as a pythonfmu FMU, tracked from sigma alone.

Run after `hosm build` (which writes build/HosmController.fmu):

    python examples/own_plant_dc_motor.py [--taus 1e-3,1e-4] [--stop 10] [--out out/own_plant]

This file is both the example and the plant's FMU script: the class DcMotorArm below is the
plant, and main() builds it with `pythonfmu build` into OUT/DcMotorArm.fmu (bundling
hosm.pythonfmu_support.WORKAROUNDS, which the script's one keep_alive call uses), derives r, alpha
and the differentiator's L from the plant's bounds with hosm.tuning.suggest, couples
the plant to HosmController.fmu (Gauss-Seidel, controller first, as
examples/car3_plain_fmpy.py), prints sup |sigma|, sup |sigma'| over the second half of the
horizon at each tau and writes OUT/own_plant.png.

The plant, voltage u [V] in, arm angle theta [rad] out (armature inductance neglected):

    J theta'' = (K/R) (u - K theta') - b theta' - M g l sin(theta) - d0 sin(2 t)

tracking theta_ref(t) = sin t from theta(0) = 0.5 rad at rest: sigma = theta - theta_ref.
"""
import math

import numpy as np
from pythonfmu import Fmi2Causality, Fmi2Slave, Fmi2Variability, Real

# pythonfmu 0.7.0's runtime drops a reference to this script's namespace at every
# instantiation and crashes C hosts at exit; the workarounds are one call (see
# hosm.pythonfmu_support). main() bundles the workarounds file into the FMU, so it also runs
# where hosm is not installed.
try:  # inside the FMU: the copy bundled in resources/
    from pythonfmu_workarounds import keep_alive
except ImportError:  # building the FMU, or running this file as a program
    from hosm.pythonfmu_support import keep_alive
keep_alive(globals(), locals())

PLANT = dict(J=0.02, K=0.3, R=1.5, b=0.01, Mgl=0.5, d0=0.1)   # SI units
W = 2.0                   # the operating region we design for: |theta'| <= W rad/s


class DcMotorArm(Fmi2Slave):
    """The plant above, RK4 with 4 substeps per communication step, u held over the step."""

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        for name, value in {**PLANT, "theta0": 0.5}.items():
            setattr(self, name, value)
            self.register_variable(Real(name, causality=Fmi2Causality.parameter,
                                        variability=Fmi2Variability.fixed))
        self.u = 0.0
        self.register_variable(Real("u", causality=Fmi2Causality.input))
        self.theta, self.omega, self.sigma, self.sigma_d1 = 0.5, 0.0, 0.5, -1.0
        for name in ("theta", "omega", "sigma", "sigma_d1"):
            self.register_variable(Real(name, causality=Fmi2Causality.output))

    def exit_initialization_mode(self):
        self.theta, self.omega = self.theta0, 0.0
        self.publish(0.0)

    def rhs(self, t, x):
        theta, omega = x
        torque = self.K / self.R * (self.u - self.K * omega) - self.b * omega
        return np.array([omega, (torque - self.Mgl * math.sin(theta)
                                 - self.d0 * math.sin(2 * t)) / self.J])

    def publish(self, t):
        self.sigma, self.sigma_d1 = self.theta - math.sin(t), self.omega - math.cos(t)

    def do_step(self, current_time, step_size):
        h, x = step_size / 4, np.array([self.theta, self.omega])
        for i in range(4):
            t = current_time + i * h
            k1 = self.rhs(t, x)
            k2 = self.rhs(t + h / 2, x + h / 2 * k1)
            k3 = self.rhs(t + h / 2, x + h / 2 * k2)
            x = x + h / 6 * (k1 + 2 * k2 + 2 * k3 + self.rhs(t + h, x + h * k3))
        self.theta, self.omega = float(x[0]), float(x[1])
        self.publish(current_time + step_size)
        return True


def tuning():
    """r, then the bounds of sigma^(r) = h + g u in the operating region, then the rule."""
    from hosm.tuning import suggest
    p = PLANT
    # sigma' = theta' - cos t has no u; sigma'' = theta'' + sin t has: r = 2, and
    # sigma'' = h + g u with g = K / (J R) and
    # h = -(K^2/R + b)/J theta' - (M g l/J) sin(theta) - (d0/J) sin(2t) + sin t.
    g = p["K"] / (p["J"] * p["R"])
    C = (p["K"] ** 2 / p["R"] + p["b"]) / p["J"] * W + (p["Mgl"] + p["d0"]) / p["J"] + 1.0
    # K, R and J known to 10% each: g within about -20% .. +20% of the nominal
    return suggest(r=2, C=C, Km=0.8 * g, KM=1.2 * g)


def run(build_dir, plant_fmu, tau, stop, rec):
    from fmpy import extract, read_model_description
    from fmpy.fmi2 import FMU2Slave
    controller = dict(r=rec["r"], alpha=rec["alpha"], derivative_source=0, differentiator=1,
                      differentiator_order=rec["order"], differentiator_gain=rec["L"])
    fmus, refs, trace = [], [], []     # trace: t, sigma, sigma', theta' after each step
    try:
        for path, params in ((f"{build_dir}/HosmController.fmu", controller), (plant_fmu, {})):
            md = read_model_description(path)
            fmu = FMU2Slave(guid=md.guid, unzipDirectory=extract(path),
                            instanceName=md.modelName,
                            modelIdentifier=md.coSimulation.modelIdentifier)
            fmu.instantiate()
            fmus.append(fmu)
            vr = {v.name: v.valueReference for v in md.modelVariables}
            refs.append(vr)
            fmu.setupExperiment(startTime=0.0)
            fmu.enterInitializationMode()
            for name, value in params.items():     # r and differentiator* are Integers
                (fmu.setInteger if isinstance(value, int) else fmu.setReal)([vr[name]], [value])
            fmu.exitInitializationMode()
        (ctrl, plant), (cv, pv) = fmus, refs
        outs = [pv[n] for n in ("sigma", "sigma_d1", "omega")]
        s = plant.getReal(outs)
        for i in range(round(stop / tau)):
            ctrl.setReal([cv["sigma"]], [s[0]])     # sigma alone: no derivatives measured
            ctrl.doStep(i * tau, tau)               # controller first: no extra delay
            plant.setReal([pv["u"]], ctrl.getReal([cv["u"]]))
            plant.doStep(i * tau, tau)
            s = plant.getReal(outs)
            trace.append(((i + 1) * tau, *s))
        for fmu in fmus:
            fmu.terminate()
    finally:
        for fmu in fmus:
            fmu.freeInstance()
    return trace


def main():
    import argparse
    import subprocess
    import sys
    from pathlib import Path

    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--taus", default="1e-3,1e-4", help="comma-separated steps [s]")
    ap.add_argument("--stop", type=float, default=10.0, help="horizon [s]")
    ap.add_argument("--build-dir", default="build", help="where HosmController.fmu is")
    ap.add_argument("--out", default=str(Path("out") / "own_plant"),
                    help="for DcMotorArm.fmu and the figure (default %(default)s)")
    args = ap.parse_args()
    out = Path(args.out)
    from hosm.pythonfmu_support import build_args
    # python -m pythonfmu build -f this_file -d OUT <the workarounds file>; this very script is
    # the plant's FMU script (sys.argv[0]: also when a docs gallery runs it)
    built = subprocess.run(build_args(sys.argv[0], out), capture_output=True, text=True)
    if built.returncode:
        raise SystemExit(f"pythonfmu build failed:\n{built.stdout}{built.stderr}")
    rec = tuning()
    print(f"r = {rec['r']}; sigma'' = h + g u with |h| <= C = {rec['C']:.3g}, "
          f"{rec['Km']:.3g} <= g <= {rec['KM']:.3g}, for |theta'| <= {W:g} rad/s")
    print(f"alpha = {rec['alpha']:.4g} V (minimum {rec['alpha_min']:.4g}), differentiator "
          f"order {rec['order']}, L = {rec['margin']:g} (C + K_M alpha) = {rec['L']:.4g}")
    taus, sups = [float(x) for x in args.taus.split(",")], []
    for tau in taus:
        trace = np.array(run(args.build_dir, out / "DcMotorArm.fmu", tau, args.stop, rec))
        late = trace[:, 0] >= args.stop / 2
        sups.append(sup := np.max(np.abs(trace[late, 1:3]), axis=0))
        print(f"tau = {tau:g}: sup over [{args.stop / 2:g}, {args.stop:g}] s: "
              f"|sigma| {sup[0]:.3g} rad  |sigma'| {sup[1]:.3g} rad/s  "
              f"(max |theta'| over the run {np.max(np.abs(trace[:, 3])):.3g} rad/s)")
        plt.semilogy(trace[::10, 0], np.abs(trace[::10, 1]), lw=0.7, label=f"tau = {tau:g}")
    if len(taus) >= 2:   # Levant (2001): sup |sigma^(j)| ~ tau^(r - j)
        slopes = np.polyfit(np.log(taus), np.log(sups), 1)[0]
        print(f"log-log slopes against tau: sigma {slopes[0]:.2f} (r = {rec['r']}), "
              f"sigma' {slopes[1]:.2f} (r - 1 = {rec['r'] - 1})")
    plt.axvspan(args.stop / 2, args.stop, color="0.9", zorder=0,
                label=f"window of the sups [{args.stop / 2:g}, {args.stop:g}] s")
    plt.xlabel("t [s]")
    plt.ylabel("|sigma| = |theta - sin t| [rad]")
    plt.legend()
    plt.title("DC motor and arm, HosmController from sigma alone")
    plt.savefig(out / "own_plant.png", dpi=100)
    print(f"wrote {out / 'own_plant.png'}")


if __name__ == "__main__":
    main()
