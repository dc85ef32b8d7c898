"""Your own linear plant from a transfer function: the LinearPlant FMU under HosmController.

Run after `hosm build` (which writes build/LinearPlant.fmu and build/HosmController.fmu, and
the native ones in build/native/)::

    python examples/linear_plant.py [--taus 1e-3,5e-4] [--stop 10] [--native] [--sigma-only]
                                    [--out out/linear_plant]

The plant, unstable (a pole at +0.5), with a lightly damped pair (2 rad/s, damping 0.05) and a
zero at -2, a matched disturbance d(t) = 0.5 sin 3t on the input, tracking y_ref(t) = sin t::

    G(s) = (s + 2) / ((s - 0.5)(s^2 + 0.2 s + 4))

What the script does, as a user would:

1. A, B, C from the transfer function (scipy.signal.tf2ss). From a state-space model of your
   own, pass its A, B, C to plant_parameters() instead; D must be 0.
2. r from the FMU (its output relative_degree; here the pole excess, 3 - 1 = 2) and the gain
   g = C A^(r-1) B of u in sigma^(r) = h + g u.
3. A bound of h on the sliding set: there y = y_ref, so the input that the plant sees is
   G^-1 applied to y_ref, and h = -g u_eq gives |h| <= |g| (|d| + |y_ref| / |G(j w_ref)|).
   Twice that, for the transient, is C; alpha and the differentiator's L from the project's
   rule (hosm.tuning.suggest).
4. The closed loop with fmpy's FMU2Slave, Gauss-Seidel (controller first), the derivatives
   sigma' .. sigma^(r-1) measured from the plant (exact functions of its state), or with
   --sigma-only from sigma alone through the controller's differentiator.
5. sup |sigma^(j)| over the second half of the horizon at each tau, the log-log slopes (Levant:
   r - j), and OUT/linear_plant.png.
"""
import argparse
from pathlib import Path

import numpy as np

NUM = [1.0, 2.0]                                   # s + 2
DEN = np.polymul([1.0, -0.5], [1.0, 0.2, 4.0])     # (s - 0.5)(s^2 + 0.2 s + 4)
DISTURBANCE = (0.5, 3.0)                           # d(t) = 0.5 sin 3t
REFERENCE = (1.0, 1.0)                             # y_ref(t) = sin t


def plant_parameters(A, B, C):
    """The LinearPlant FMU's parameters for x' = A x + B (u + d), y = C x (n <= 8), every
    entry set (zeros included, so no default of the FMU survives), plus d and y_ref."""
    A, B, C = np.atleast_2d(A), np.ravel(B), np.ravel(C)
    n = len(B)
    p = {"n": n}
    for i in range(8):
        for j in range(8):
            p[f"A_{i + 1}_{j + 1}"] = float(A[i, j]) if i < n and j < n else 0.0
        p[f"B_{i + 1}"] = float(B[i]) if i < n else 0.0
        p[f"C_{i + 1}"] = float(C[i]) if i < n else 0.0
    p.update(d_amplitude_1=DISTURBANCE[0], d_frequency_1=DISTURBANCE[1],
             ref_amplitude_1=REFERENCE[0], ref_frequency_1=REFERENCE[1])
    return p


def from_transfer_function(num, den):
    from scipy.signal import tf2ss
    A, B, C, D = tf2ss(num, den)
    if np.any(D != 0):
        raise SystemExit("the transfer function must be strictly proper (D = 0)")
    return A, B, C


class Unit:
    """One FMU2Slave: instantiated, parameters set, initialized; get/set by name."""

    def __init__(self, path, params):
        from fmpy import extract, read_model_description
        from fmpy.fmi2 import FMU2Slave
        md = read_model_description(str(path))
        self.vr = {v.name: v.valueReference for v in md.modelVariables}
        types = {v.name: v.type for v in md.modelVariables}
        self.fmu = FMU2Slave(guid=md.guid, unzipDirectory=extract(str(path)),
                             instanceName=md.modelName,
                             modelIdentifier=md.coSimulation.modelIdentifier)
        self.fmu.instantiate()
        self.fmu.setupExperiment(startTime=0.0)
        self.fmu.enterInitializationMode()
        for name, value in params.items():
            setter = {"Integer": self.fmu.setInteger, "Boolean": self.fmu.setBoolean,
                      "Real": self.fmu.setReal}[types[name]]
            setter([self.vr[name]], [value])
        self.fmu.exitInitializationMode()

    def get(self, names):
        return self.fmu.getReal([self.vr[n] for n in names])

    def set(self, names, values):
        self.fmu.setReal([self.vr[n] for n in names], list(values))

    def close(self):
        self.fmu.terminate()
        self.fmu.freeInstance()


def run(fmu_dir, plant_params, ctrl_params, r, tau, stop, sigma_only):
    """The closed loop; rows (t, sigma, sigma', ..., sigma^(r-1), u) after each step."""
    names = ["sigma"] + [f"sigma_d{j}" for j in range(1, r)]
    fed = names[:1] if sigma_only else names
    units = []
    try:
        units.append(Unit(Path(fmu_dir) / "HosmController.fmu", ctrl_params))
        units.append(Unit(Path(fmu_dir) / "LinearPlant.fmu", plant_params))
        ctrl, plant = units
        s, rows = plant.get(names), []
        for i in range(round(stop / tau)):
            ctrl.set(fed, s[:len(fed)])
            ctrl.fmu.doStep(i * tau, tau)          # controller first: no extra delay
            u = ctrl.get(["u"])
            plant.set(["u"], u)
            plant.fmu.doStep(i * tau, tau)
            s = plant.get(names)
            rows.append(((i + 1) * tau, *s, u[0]))
    finally:
        for unit in units:
            unit.close()
    return np.array(rows)


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--taus", default="1e-3,5e-4", help="comma-separated steps [s]")
    ap.add_argument("--stop", type=float, default=10.0, help="horizon [s]")
    ap.add_argument("--build-dir", default="build", help="where the FMUs are")
    ap.add_argument("--native", action="store_true", help="the native (C) FMUs of BUILD/native")
    ap.add_argument("--sigma-only", action="store_true",
                    help="feed sigma alone (the controller's differentiator estimates the rest)")
    ap.add_argument("--out", default="out/linear_plant", help="folder of the figure")
    args = ap.parse_args()
    from scipy.signal import freqs

    from hosm.tuning import suggest

    fmu_dir = Path(args.build_dir) / ("native" if args.native else "")
    A, B, C = from_transfer_function(NUM, DEN)
    params = plant_parameters(A, B, C)
    probe = Unit(fmu_dir / "LinearPlant.fmu", params)
    r = int(probe.get(["relative_degree"])[0])
    probe.close()
    g = float((C @ np.linalg.matrix_power(A, r - 1) @ B).item())
    gain_at_ref = abs(freqs(NUM, DEN, worN=[REFERENCE[1]])[1][0])
    h_bound = abs(g) * (DISTURBANCE[0] + REFERENCE[0] / gain_at_ref)
    rec = suggest(r=r, C=2.0 * h_bound, Km=abs(g), KM=abs(g))
    print(f"n = {len(B)}, A = {np.array2string(A, precision=3, separator=', ')}, "
          f"B = {B.ravel()}, C = {C.ravel()} (scipy.signal.tf2ss)")
    print(f"relative degree r = {r} (from the FMU); g = C A^(r-1) B = {g:.4g}")
    print(f"on the sliding set |h| <= |g| (|d| + |y_ref| / |G(j)|) = {h_bound:.4g}; "
          f"C = 2 x that = {rec['C']:.4g}")
    alpha = rec["alpha"] if g > 0 else -rec["alpha"]   # the sign of d sigma^(r) / du
    print(f"alpha = {alpha:.4g} (minimum {rec['alpha_min']:.4g}), differentiator order "
          f"{rec['order']}, L = {rec['L']:.4g}")
    ctrl = dict(r=r, alpha=alpha, derivative_source=0 if args.sigma_only else 1)
    if args.sigma_only:
        ctrl.update(differentiator=1, differentiator_order=rec["order"],
                    differentiator_gain=rec["L"])

    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    taus, sups = [float(x) for x in args.taus.split(",")], []
    fig, (ax0, ax1) = plt.subplots(2, 1, sharex=True, figsize=(7, 6))
    for tau in taus:
        rows = run(fmu_dir, params, ctrl, r, tau, args.stop, args.sigma_only)
        late = rows[:, 0] >= args.stop / 2
        sup = np.max(np.abs(rows[late, 1:1 + r]), axis=0)
        sups.append(sup)
        print(f"tau = {tau:g}: sup over [{args.stop / 2:g}, {args.stop:g}] s: "
              + "  ".join(f"|sigma^({j})| {v:.3g}" for j, v in enumerate(sup))
              + f"  (max |u| {np.max(np.abs(rows[:, -1])):.3g})")
        ax0.semilogy(rows[::5, 0], np.abs(rows[::5, 1]) + 1e-16, lw=0.7, label=f"tau = {tau:g}")
        ax1.plot(rows[::5, 0], rows[::5, 1] + np.sin(rows[::5, 0]), lw=0.8,
                 label=f"y, tau = {tau:g}")
    if len(taus) >= 2:   # Levant (2001): sup |sigma^(j)| ~ tau^(r - j)
        slopes = np.polyfit(np.log(taus), np.log(np.array(sups)), 1)[0]
        print("log-log slopes against tau: " + ", ".join(
            f"sigma^({j}) {s:.2f} (r - j = {r - j})" for j, s in enumerate(slopes)))
    ax0.set_ylabel("|sigma| = |y - sin t|")
    ax0.legend()
    ax0.set_title("G(s) = (s + 2) / ((s - 0.5)(s^2 + 0.2 s + 4)) under HosmController")
    ax1.plot(rows[::5, 0], np.sin(rows[::5, 0]), "k--", lw=0.6, label="y_ref = sin t")
    ax1.set_ylabel("y")
    ax1.legend()
    ax1.set_xlabel("t [s]")
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    fig.savefig(out / "linear_plant.png", dpi=100)
    print(f"wrote {out / 'linear_plant.png'}")


if __name__ == "__main__":
    main()
