"""Filtering differentiators against the standard one, on noisy signals and in closed loop.

``python -m hosm.studies.filtering [--out out/filtering]`` (about 3 minutes, in process) prints:

1. **The signal table.** f = sin t + eta, differentiation order n = 2, L = 1.5 (a bound on
   |f'''| = |cos t|), tau = 1e-4, horizon 20 s, sup |z_i - f^(i)| over [10, 20], from
   ``z_0 = f(0)`` and every other state 0, for the standard differentiator
   (:class:`hosm_core.differentiators.RobustExactDifferentiator`, ``n_f = 0``) and the
   filtering one (:class:`hosm_core.filtering.FilteringDifferentiator`, ``n_f = 1, 2, 3``), in
   each discretization (0 Euler, 1 Taylor, 2 implicit), on three noises (:data:`NOISES`):
   uniform of amplitude 1e-3 (SplitMix64, seed 1), a zero-mean square wave of amplitude 0.1 at
   1 kHz, a random telegraph of amplitude 1 with exponential dwell times of mean 1e-3 s
   (seed 1). The goals: on the square wave and the telegraph the filtering z_1 and z_2 errors
   at least 10x below the standard's, on the uniform noise at most 2x it.
2. **The linear floor.** For the same signals, the smallest sup errors of a steady-state
   Kalman filter of the chain f^(m) = white noise (m = 3, 4), its one ratio (process / sample
   noise) tuned on a grid for each error separately, on this very realization: an optimistic
   figure of what a causal linear estimator can reach (:func:`kalman_floor`).
3. **Closed loops** with the square wave on the measured sigma: car3-output and chain4-output
   at tau = 1e-4 (at the scenarios' other taus the 1 kHz wave is sampled once a period or
   less: an offset, not noise), the scenario's differentiator (``n_f = 0``) against the
   filtering one of the same order, L and discretization, the law fed the filtered z_0
   (:func:`closed_loop_table`).

Figures: ``<out>/filtering_noise.png`` (sup errors against n_f) and
``<out>/filtering_square_trace.png`` (the z_2 error on the square wave over time).

References
----------
A. Levant, M. Livne, "Robust exact filtering differentiators", European Journal of Control,
2020, doi:10.1016/j.ejcon.2019.08.006.
"""
import argparse
import math
import sys
from pathlib import Path

import numpy as np

from hosm.studies import pyplot, save_figure
from hosm_core.filtering import make_differentiator
from hosm_core.noise import TelegraphNoise, UniformNoise, square_wave

ORDER = 2
LIPSCHITZ = 1.5
TAU = 1e-4
HORIZON = 20.0
WINDOW = (10.0, 20.0)
FILTERING_ORDERS = (0, 1, 2, 3)
DISCRETIZATIONS = (0, 1, 2)
DISC_NAMES = {0: "Euler", 1: "Taylor", 2: "implicit"}
SEED = 1
SQUARE = dict(amplitude=0.1, frequency=1000.0)
TELEGRAPH = dict(amplitude=1.0, mean_dwell=1e-3)
UNIFORM = dict(amplitude=1e-3)


def uniform_noise(t, seed=SEED):
    """Uniform noise on [-1e-3, 1e-3), one SplitMix64 draw per sample."""
    return np.array(UniformNoise(UNIFORM["amplitude"], seed).samples(len(t)))


def square_noise(t, seed=SEED):
    """0.1 sign(cos(2 pi 1000 t)) (the seed is not used)."""
    return np.array([square_wave(x, SQUARE["amplitude"], SQUARE["frequency"])
                     for x in np.asarray(t).tolist()])


def telegraph_noise(t, seed=SEED):
    """+-1, switching after exponential dwell times of mean 1e-3 s (SplitMix64)."""
    tn = TelegraphNoise(TELEGRAPH["amplitude"], TELEGRAPH["mean_dwell"], seed)
    return np.array([tn.value(x) for x in np.asarray(t).tolist()])


#: name -> (label, generator of the samples at the times t)
NOISES = {
    "uniform": ("uniform, amplitude 1e-3, seed 1", uniform_noise),
    "square": ("square wave 0.1 at 1 kHz", square_noise),
    "telegraph": ("telegraph 1, mean dwell 1e-3 s, seed 1", telegraph_noise),
}


def times(tau=TAU, horizon=HORIZON):
    return np.arange(int(round(horizon / tau))) * tau


def estimates(differentiator, samples, tau):
    """The rows of ``differentiator.update(f_k, tau)`` for the samples."""
    update = differentiator.update
    return np.array([update(x, tau) for x in np.asarray(samples).tolist()])


def sup_errors(t, y, window=WINDOW):
    """sup |y_i - sin^(i) t| over the window, i = 0..columns - 1."""
    sel = (t >= window[0]) & (t <= window[1])
    return [float(np.max(np.abs(y[sel, i] - np.sin(t[sel] + i * math.pi / 2))))
            for i in range(y.shape[1])]


def signal_run(noise, nf, disc, tau=TAU, horizon=HORIZON, order=ORDER, lipschitz=LIPSCHITZ,
               seed=SEED):
    """(t, y): the estimates on f = sin t + eta, eta the named noise."""
    t = times(tau, horizon)
    f = np.sin(t) + NOISES[noise][1](t, seed)
    return t, estimates(make_differentiator(order, lipschitz, nf, disc), f, tau)


def noise_table(noises=tuple(NOISES), filtering_orders=FILTERING_ORDERS,
                discretizations=DISCRETIZATIONS, tau=TAU, horizon=HORIZON, window=WINDOW,
                seed=SEED):
    """{(noise, disc, nf): [sup |z_i - f^(i)|, i = 0..n]} (see the module docstring)."""
    out = {}
    for noise in noises:
        for disc in discretizations:
            for nf in filtering_orders:
                t, y = signal_run(noise, nf, disc, tau, horizon, seed=seed)
                out[(noise, disc, nf)] = sup_errors(t, y, window)
    return out


def goal_met(table, noise, disc, nf, i):
    """The goal of the study for the error of z_i (i = 1, 2)."""
    std, filt = table[(noise, disc, 0)][i], table[(noise, disc, nf)][i]
    return filt <= 2.0 * std if noise == "uniform" else filt * 10.0 <= std


def format_noise_table(table, tau=TAU, horizon=HORIZON, window=WINDOW):
    lines = [f"f = sin t + eta, n = {ORDER}, L = {LIPSCHITZ:g}, tau = {tau:g}, horizon "
             f"{horizon:g} s, sup over [{window[0]:g}, {window[1]:g}], from z_0 = f(0), the "
             "other states 0; goal: square, telegraph std/filt >= 10, uniform std/filt >= 0.5",
             f"{'noise':<10} {'disc':<9} {'n_f':>3}  {'z_0':>9} {'z_1':>9} {'z_2':>9}  "
             f"{'std/filt z_1':>12} {'z_2':>6}  goal z_1, z_2"]
    for (noise, disc, nf), v in table.items():
        std = table.get((noise, disc, 0))
        if nf == 0 or std is None:
            ratio, goal = "", ""
        else:
            ratio = f"{std[1] / v[1]:>12.3g} {std[2] / v[2]:>6.3g}"
            goal = ", ".join("met" if goal_met(table, noise, disc, nf, i) else "MISSED"
                             for i in (1, 2))
        lines.append(f"{noise:<10} {DISC_NAMES[disc]:<9} {nf:>3}  "
                     + " ".join(f"{x:>9.2e}" for x in v) + f"  {ratio:>19}  {goal}")
    return "\n".join(lines)


# --- the linear floor --------------------------------------------------------------------------

KALMAN_RATIOS = tuple(10.0 ** (k / 2) for k in range(0, 13))


def kalman_gain(m, ratio, tau):
    """Steady-state Kalman gain of the chain f^(m) = w sampled at tau, y = f + v, with
    var(w increment) / var(v) = ``ratio`` (state f, f', ..., f^(m-1))."""
    from scipy.linalg import solve_discrete_are
    F = np.eye(m)
    for i in range(m):
        for j in range(i + 1, m):
            F[i, j] = tau ** (j - i) / math.factorial(j - i)
    g = np.array([tau ** (m - i) / math.factorial(m - i) for i in range(m)])
    H = np.zeros((m, 1))
    H[0, 0] = 1.0
    P = solve_discrete_are(F.T, H, ratio * np.outer(g, g), np.array([[1.0]]))
    return F, P[:, 0] / (P[0, 0] + 1.0)


def kalman_run(samples, m, ratio, tau):
    """The filtered states (predict, then correct with y_k) on the samples (pure floats)."""
    F, K = kalman_gain(m, ratio, tau)
    F, K = F.tolist(), K.tolist()
    x = [samples[0]] + [0.0] * (m - 1)
    out = np.empty((len(samples), m))
    for k, y in enumerate(samples):
        x = [sum(F[i][j] * x[j] for j in range(i, m)) for i in range(m)]
        e = y - x[0]
        x = [x[i] + K[i] * e for i in range(m)]
        out[k] = x
    return out


def kalman_floor(noise, tau=TAU, horizon=HORIZON, window=WINDOW, seed=SEED, orders=(3, 4),
                 ratios=KALMAN_RATIOS):
    """(best sup |z_1 - f'|, best sup |z_2 - f''|) over the models and ratios, and the best
    (m, ratio) of each: the tuned-on-the-answer steady-state Kalman filter."""
    t = times(tau, horizon)
    f = (np.sin(t) + NOISES[noise][1](t, seed)).tolist()
    best = [(math.inf, None), (math.inf, None)]
    for m in orders:
        for q in ratios:
            e = sup_errors(t, kalman_run(f, m, q, tau)[:, :3], window)
            for i in (1, 2):
                if e[i] < best[i - 1][0]:
                    best[i - 1] = (e[i], (m, q))
    return best


def format_kalman(floors, table, disc=1):
    lines = ["best steady-state Kalman filter (chain of m integrators, m = 3, 4, ratio tuned per "
             "error on this realization) beside the standard and filtering (best n_f) errors, "
             f"{DISC_NAMES[disc]}:",
             f"{'noise':<10} {'KF z_1':>9} {'KF z_2':>9}  {'std z_1':>9} {'std z_2':>9}  "
             f"{'filt z_1':>9} {'filt z_2':>9}"]
    for noise, ((e1, _), (e2, _)) in floors.items():
        std = table[(noise, disc, 0)]
        f1 = min(v[1] for (n, d, nf), v in table.items() if n == noise and d == disc and nf)
        f2 = min(v[2] for (n, d, nf), v in table.items() if n == noise and d == disc and nf)
        lines.append(f"{noise:<10} {e1:>9.2e} {e2:>9.2e}  {std[1]:>9.2e} {std[2]:>9.2e}  "
                     f"{f1:>9.2e} {f2:>9.2e}")
    return "\n".join(lines)


# --- closed loops with the square wave on sigma ----------------------------------------------

class SquareWaveOnSigma:
    """A plant component whose ``sigma_measured`` carries the square wave of :data:`SQUARE`
    (evaluated at the time the output is published), in place of its own noise."""

    def __init__(self, plant):
        self.plant = plant
        self.INPUTS, self.OUTPUTS = plant.INPUTS, plant.OUTPUTS

    def _noisy(self, out, t):
        out = dict(out)
        out["sigma_measured"] = out["sigma"] + square_wave(t, **SQUARE)
        return out

    def outputs(self):
        return self._noisy(self.plant.outputs(), 0.0)

    def do_step(self, t, tau, inputs):
        return self._noisy(self.plant.do_step(t, tau, inputs), t + tau)


def closed_loop_run(name, nf, tau=TAU, noisy=True):
    """sup |sigma^(j)| over the scenario's window, in process, ``filtering_order = nf``
    (``differentiator = 2``; 0 keeps the scenario's differentiator), the square wave on the
    measured sigma if ``noisy``."""
    from hosm import scenario as sc
    from hosm_core.closed_loop import simulate
    sets = ["controller.differentiator=2", f"controller.filtering_order={nf}"] if nf else []
    s = sc.load(name).with_overrides(tau=tau, sets=sets)
    comps = s.components()
    if noisy:
        comps["plant"] = SquareWaveOnSigma(comps["plant"])
    mon = sc.monitor(s)
    simulate(comps, s.connections, s.tau, s.stop, ordering=s.ordering, order=s.order,
             record=s.record, record_every=max(1, round(s.stop / s.tau)), monitor=mon)
    return sc.accuracy(mon, s), s


def closed_loop_table(names=("car3-output", "chain4-output"), filtering_orders=FILTERING_ORDERS,
                      tau=TAU):
    """{(name, nf, noisy): (sups, scenario)}: no noise with the scenario's differentiator, and
    the square wave with each n_f."""
    out = {}
    for name in names:
        out[(name, 0, False)] = closed_loop_run(name, 0, tau, noisy=False)
        for nf in filtering_orders:
            out[(name, nf, True)] = closed_loop_run(name, nf, tau)
    return out


def format_closed_loop(table):
    lines = ["closed loops, square wave 0.1 at 1 kHz on the measured sigma, in process, the "
             "scenario's differentiator order, L and discretization (n_f = 0: that "
             "differentiator; n_f >= 1: the filtering one, the law fed its z_0)"]
    for (name, nf, noisy), (sups, s) in table.items():
        c = s.parameters["controller"]
        if not noisy:
            lines.append(f"{name}: tau = {s.tau:g}, horizon {s.stop:g} s, window "
                         f"[{s.window[0]:g}, {s.window[1]:g}], order "
                         f"{c.get('differentiator_order')}, L = {c['differentiator_gain']:g}, "
                         f"discretization {c['discretization']}")
            lines.append(f"  {'noise':<8} {'n_f':>3}  " + " ".join(
                f"{'s^(%d)' % j:>9}" for j in range(len(sups))) + "   std/filt on sigma")
            ref = None
        else:
            if nf == 0:
                ref = sups[0]
        ratio = f"   {ref / sups[0]:.3g}" if noisy and nf and ref else ""
        lines.append(f"  {'square' if noisy else 'none':<8} {nf:>3}  "
                     + " ".join(f"{v:>9.2e}" for v in sups) + ratio)
    return "\n".join(lines)


# --- figures ---------------------------------------------------------------------------------

def figure_noise(table, path):
    plt = pyplot()
    noises = list(dict.fromkeys(k[0] for k in table))
    fig, axes = plt.subplots(1, len(noises), figsize=(4.2 * len(noises), 4), squeeze=False)
    for ax, noise in zip(axes[0], noises):
        for disc, style in ((0, ":"), (1, "-"), (2, "--")):
            nfs = [nf for (n, d, nf) in table if n == noise and d == disc]
            if not nfs:
                continue
            for i, color in ((1, "C0"), (2, "C1")):
                ax.semilogy(nfs, [table[(noise, disc, nf)][i] for nf in nfs], style, marker="o",
                            color=color, label=f"z_{i}, {DISC_NAMES[disc]}")
        ax.set_title(NOISES[noise][0], fontsize=9)
        ax.set_xlabel("filtering order n_f (0: standard)")
        ax.set_xticks(list(FILTERING_ORDERS))
        ax.grid(True, which="both", alpha=0.3)
    axes[0][0].set_ylabel(f"sup |z_i - f^(i)| over [{WINDOW[0]:g}, {WINDOW[1]:g}]")
    axes[0][0].legend(fontsize=7)
    fig.suptitle(f"f = sin t + noise, n = {ORDER}, L = {LIPSCHITZ:g}, tau = {TAU:g}",
                 fontsize=10)
    return save_figure(fig, path)


def figure_square_trace(path, tau=TAU, horizon=HORIZON, disc=1, every=50):
    """The z_1 and z_2 errors on the square wave over the whole run, n_f = 0..3."""
    plt = pyplot()
    fig, axes = plt.subplots(2, 1, figsize=(7.5, 5.5), sharex=True)
    for nf in FILTERING_ORDERS:
        t, y = signal_run("square", nf, disc, tau, horizon)
        t, y = t[::every], y[::every]
        label = "standard" if nf == 0 else f"filtering n_f = {nf}"
        for i, ax in zip((1, 2), axes):
            ax.plot(t, y[:, i] - np.sin(t + i * math.pi / 2), lw=0.9, label=label)
    for i, ax in zip((1, 2), axes):
        ax.set_ylabel(f"z_{i} - f^({i})")
        ax.grid(True, alpha=0.3)
        ax.axvspan(*WINDOW, color="0.92", zorder=0)
    axes[0].set_ylim(-1.0, 1.0)
    axes[1].set_ylim(-2.0, 2.0)
    axes[1].set_xlabel("t (s); shaded: the window of the table")
    axes[0].legend(fontsize=8, ncol=2)
    axes[0].set_title(f"f = sin t + square wave 0.1 at 1 kHz, n = {ORDER}, L = {LIPSCHITZ:g}, "
                      f"tau = {tau:g}, {DISC_NAMES[disc]}", fontsize=9)
    return save_figure(fig, path)


def main(argv=None):
    p = argparse.ArgumentParser(prog="python -m hosm.studies.filtering",
                                description=__doc__.split("\n")[0])
    p.add_argument("--out", default="out/filtering", help="folder of the figures")
    p.add_argument("--no-closed-loop", action="store_true", help="the signal tables only")
    a = p.parse_args(argv)
    table = noise_table()
    print(format_noise_table(table))
    print()
    floors = {noise: kalman_floor(noise) for noise in NOISES}
    print(format_kalman(floors, table))
    print(f"wrote {figure_noise(table, Path(a.out) / 'filtering_noise.png')}")
    print(f"wrote {figure_square_trace(Path(a.out) / 'filtering_square_trace.png')}")
    if not a.no_closed_loop:
        print()
        print(format_closed_loop(closed_loop_table()))
    return 0


if __name__ == "__main__":
    sys.exit(main())
