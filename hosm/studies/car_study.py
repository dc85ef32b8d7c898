"""Study of the kinematic-car settings that Levant (2001) leaves open.

Run ``python -m hosm.studies.car_study [--quick]``; every table is printed as Markdown. The study uses
:mod:`hosm_core` only (the in-process reference loop :func:`hosm_core.closed_loop.simulate`),
with the paper's car (v = 10 m/s, l = 5 m, g(x) = 10 sin(0.05 x) + 5, x = y = phi = theta = 0)
and the paper's controllers:

- 3-sliding car, alpha = 20, u = 0 for t < 0.5 s, sigma' and sigma'' from the cascade of two
  first-order differentiators eq. (5) with gains (7, 15) and (15, 50), Euler step tau;
- 4-sliding car, alpha = 40, modification eq. (4), u' the new control (one control
  integrator), sigma, sigma', sigma'' computed from the state.

What the paper leaves open, and what is varied here: the differentiators' initial values, the
horizon and the measurement window, the plant solver, the ordering (Gauss-Seidel: the control
uses the sample of the same instant; Jacobi: one step of delay), the differentiator itself for
the tau = 2e-5 row, and how the integrated control of the 4-sliding car is held over a step.

Outcome (tables printed by this module): one window serves all three car rows, the last 5 s of
a 30-s run, [25, 30], with the paper's settings as stated (cascade (7, 15), (15, 50) started at
z1 = sigma(0), Euler car at step tau, the control of the same sample). The sup over a window is
a draw from a chaotic chattering process (sensitive to 1e-6 m in y(0)), so the 3-sliding rows
hold for this realization with the spread the ensemble tables show.

Figures are ratios ours / paper of ``sup |sigma^(j)|`` over a window, sigma^(j) computed
from the car's state (the ``sigma_d*`` outputs of the KinematicCar component).

References
----------
.. [L01] A. Levant, "Universal single-input-single-output (SISO) sliding-mode controllers with
   finite-time convergence", IEEE Trans. Automat. Contr. 46(9):1447-1451, 2001, Sec. III.
.. [L03] A. Levant, "Higher-order sliding modes, differentiation and output-feedback
   control", Int. J. Control 76(9/10):924-941, 2003 (arbitrary-order differentiator).
"""
import argparse
import math
import time

import numpy as np

from hosm import models
from hosm.scenario import load as load_scenario
from hosm_core import metrics
from hosm_core.closed_loop import simulate
from hosm_core.controller import SlidingController

#: the models' components (fmu_src/<Model>/model.py)
HosmController = models.component("HosmController")
KinematicCar = models.component("KinematicCar")

#: The paper's reported accuracies, sup |sigma^(j)| [L01], read from the scenario files
#: (the one place they live).
PAPER = {(name, tau): tuple(values) for name in ("car3", "car4")
         for tau, values in load_scenario(name).paper}

PAPER_GAINS = ((7.0, 15.0), (15.0, 50.0))

# The car at t = 0 (x = y = phi = theta = 0): sigma = -5, sigma' = -g'(0) v = -5, sigma'' = 0.
SIGMA0 = (-5.0, -5.0, 0.0)

CAR3_LINKS = [("plant", "sigma", "ctrl", "sigma"), ("ctrl", "u", "plant", "u")]
MEASURED_LINKS = [("plant", "sigma_d1", "ctrl", "sigma_d1"),
                  ("plant", "sigma_d2", "ctrl", "sigma_d2")]
SIGMAS = ("plant.sigma", "plant.sigma_d1", "plant.sigma_d2", "plant.sigma_d3")


# --- controllers -----------------------------------------------------------------------------

def car3_controller(derivatives="cascade", gains=PAPER_GAINS, lipschitz=1.0, discretization=0,
                    init=None):
    """The paper's 3-sliding car controller (alpha = 20, u = 0 for t < 0.5 s).

    Parameters
    ----------
    derivatives : {"cascade", "arbitrary", "exact"}
        "cascade": two first-order differentiators eq. (5) with ``gains``; "arbitrary": the
        order-2 differentiator of [L03] with L = ``lipschitz`` and ``discretization``
        (0 Euler, 1 Taylor); "exact": sigma', sigma'' read from the car (``derivative_source=1``).
    init : sequence of 4 floats, optional
        Cascade start state (z1, w1, z2, w2). Default: the core's (the first update sets
        z1 = sigma(0), w1 = 0, then z2 = v1(0) = 0, w2 = 0).
    """
    p = dict(r=3, alpha=20.0, t_enable=0.5)
    if derivatives == "exact":
        p.update(derivative_source=1)
    elif derivatives == "arbitrary":
        p.update(differentiator=1, differentiator_gain=lipschitz, discretization=discretization)
    else:
        (l1, m1), (l2, m2) = gains
        p.update(differentiator=0, cascade_lambda_1=l1, cascade_mu_1=m1,
                 cascade_lambda_2=l2, cascade_mu_2=m2)
    core = HosmController(**p)
    if init is not None:
        core.differentiator.set_state(list(init) + [1.0])
    return core


class _HoldStart(SlidingController):
    """Applies u(t_i), the control integrator's value at the start of the step."""

    def integrate(self, w, tau):
        u_start = self._integrators[0]
        super().integrate(w, tau)
        return u_start


class _HoldEnd(SlidingController):
    """Applies u(t_i + tau), the integrator's value at the end of the step (forward Euler)."""

    def integrate(self, w, tau):
        super().integrate(w, tau)
        return self._integrators[0]


HOLDS = {"mean": None, "start": _HoldStart, "end": _HoldEnd}


def car4_controller(hold="mean"):
    """The paper's 4-sliding car controller: alpha = 40, eq. (4), u' the new control.

    ``hold``: "mean" (the core: the mean of the integrated u over the step), "start" or "end"
    (u at the start or the end of the step; local emulations, not core options).
    """
    core = HosmController(r=4, alpha=40.0, discrete_delta=True, derivative_source=1,
                          control_integrators=1)
    if HOLDS[hold] is not None:
        core.controller = HOLDS[hold](4, 40.0, discrete=True, control_integrators=1)
    return core


class _FastDifferentiator(HosmController):
    """The differentiator sampled every ``tau``, the law every ``m`` samples (multirate).

    Not an FMU option: it emulates a differentiator with a smaller effective step tau / m
    than the control period (simulate at tau / m). Supports the cascade, source 0 only.
    """

    def __init__(self, m, **params):
        super().__init__(**params)
        self.m = int(m)
        self._count = 0

    def do_step(self, t, tau, inputs):
        est = self.differentiator.update(inputs["sigma"], tau)
        if self._count % self.m == 0:
            enabled = t + 1e-9 * tau >= self.t_enable
            u, phi = self.controller.update([est[0]] + list(est[1:]), tau * self.m, enabled)
            self._out.update(u=u, phi=phi)
        self._count += 1
        for j, v in enumerate(est):
            self._out[f"sigma_hat_{j}"] = v
        return self._out


# --- runs --------------------------------------------------------------------------------------

def run(case, tau, stop, controller=None, ordering="gauss-seidel", solver=0, substeps=1,
        y0=0.0, estimates=True):
    """Simulate one car case; returns (record, wall seconds).

    The record holds time, the car's sigma..sigma''' and x, and, for the 3-sliding car with
    ``estimates``, the controller's sigma_hat_1, sigma_hat_2 (the row at t_k holds the
    estimates made at t_{k-1}).
    """
    ctrl = controller or (car3_controller() if case == "car3" else car4_controller())
    plant = KinematicCar(solver=solver, substeps=substeps, y0=y0)
    links = list(CAR3_LINKS)
    if ctrl.derivative_source == 1:
        links += MEASURED_LINKS
    record = [tuple(f.split(".")) for f in SIGMAS]
    if case == "car3" and estimates and ctrl.derivative_source == 0:
        record += [("ctrl", "sigma_hat_1"), ("ctrl", "sigma_hat_2")]
    t0 = time.perf_counter()
    rec = simulate({"ctrl": ctrl, "plant": plant}, links, tau, stop, ordering=ordering,
                   order=["ctrl", "plant"], record=record)
    return rec, time.perf_counter() - t0


def sups(rec, window, n=3):
    """sup |sigma^(j)|, j = 0..n-1, over the window (both ends inclusive)."""
    return tuple(metrics.sup_abs(rec["time"], rec[f], window) for f in SIGMAS[:n])


def ratios(values, paper):
    return tuple(v / p for v, p in zip(values, paper))


def differentiator_errors(rec, window):
    """sup |v1 - sigma'| and sup |v2 - sigma''| over the window (estimates at t_k)."""
    t = rec["time"][:-1]
    e1 = rec["ctrl.sigma_hat_1"][1:] - rec["plant.sigma_d1"][:-1]
    e2 = rec["ctrl.sigma_hat_2"][1:] - rec["plant.sigma_d2"][:-1]
    return metrics.sup_abs(t, e1, window), metrics.sup_abs(t, e2, window)


def block_sups(rec, start, stop, width=1.0):
    """sup |sigma| over consecutive blocks [a, a + width) from ``start`` to ``stop``."""
    t, s = rec["time"], np.abs(rec["plant.sigma"])
    edges = np.arange(start, stop - 1e-9, width)
    return np.array([s[(t >= a) & (t < a + width)].max() for a in edges])


# --- formatting --------------------------------------------------------------------------------

def g3(x):
    return "n/a" if x is None or (isinstance(x, float) and math.isnan(x)) else f"{x:.3g}"


def triple(xs):
    return " / ".join(g3(x) for x in xs)


def table(header, rows):
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    lines += ["| " + " | ".join(str(c) for c in row) + " |" for row in rows]
    return "\n".join(lines)


def say(title, text, note=""):
    print(f"\n### {title}\n")
    print(text)
    if note:
        print(f"\n{note}")


# --- tables ------------------------------------------------------------------------------------

CAR3_WINDOWS = ((10, 20), (15, 30), (20, 30), (25, 30), (20, 50), (40, 50))


def car3_settings(quick):
    """Car3 at tau = 1e-3: differentiator start values, solver, ordering x windows."""
    tau, stop = 1e-3, 50.0
    paper = PAPER[("car3", tau)]
    exact = (SIGMA0[0], SIGMA0[1], SIGMA0[1], SIGMA0[2])
    variants = [
        ("default start (z1 = sigma(0), rest 0); Euler; GS", {}, {}),
        ("all-zero start (z1 = w1 = z2 = w2 = 0)", dict(init=(0.0, 0.0, 0.0, 0.0)), {}),
        ("exact start (z1 = sigma, w1 = z2 = sigma', w2 = sigma'')", dict(init=exact), {}),
        ("Jacobi (one step of delay)", {}, dict(ordering="jacobi")),
        ("RK4 plant, 1 substep", {}, dict(solver=1)),
        ("Euler plant, 10 substeps", {}, dict(substeps=10)),
        ("RK4 plant + Jacobi", {}, dict(solver=1, ordering="jacobi")),
    ]
    if quick:
        variants = variants[:4]
    rows = []
    for name, ckw, rkw in variants:
        rec, _ = run("car3", tau, stop, car3_controller(**ckw), estimates=False, **rkw)
        rows.append([name] + [triple(ratios(sups(rec, w), paper)) for w in CAR3_WINDOWS])
    say("Car, 3-sliding, tau = 1e-3: settings x windows (ratios ours/paper for "
        "|s| / |s'| / |s''|)",
        table(["variant"] + [f"[{a}, {b}]" for a, b in CAR3_WINDOWS], rows),
        "Horizon 50 s (a window inside [0, T] gives the same figure for any horizon T >= its "
        "end: the run is causal). Paper: 3.6e-3 / 2.6e-2 / 1.94.")


def car3_ensemble(quick):
    """Car3 at tau = 1e-3: spread of the sups over realizations of the unstated start values."""
    tau, stop = 1e-3, 30.0
    paper = PAPER[("car3", tau)]
    cases = [("default", {}, 0.0)]
    cases += [(f"y(0) = {dy:+g} m", {}, dy) for dy in (1e-6, -1e-6, 1e-3)]
    w1s = (-5.0, -4.0, -3.0, -2.0, -1.0) if not quick else (-5.0, -3.0)
    cases += [(f"w1(0) = {w1:g}, z2(0) = {z2:g}", dict(init=(SIGMA0[0], w1, z2, 0.0)), 0.0)
              for w1 in w1s for z2 in (SIGMA0[1], 0.0)]
    windows = ((10, 20), (20, 30), (25, 30))
    values = []
    for _, ckw, dy in cases:
        rec, _ = run("car3", tau, stop, car3_controller(**ckw), y0=dy, estimates=False)
        values.append([ratios(sups(rec, w), paper) for w in windows])
    v = np.array(values)  # case, window, j
    rows = []
    for i, w in enumerate(windows):
        cells = [f"{g3(v[:, i, j].min())} / {g3(np.median(v[:, i, j]))} / {g3(v[:, i, j].max())}"
                 for j in range(3)]
        share = np.mean(np.all(v[:, i, :] <= 3.0, axis=1))
        rows.append([f"[{w[0]}, {w[1]}]"] + cells + [f"{share:.0%}"])
    say(f"Car, 3-sliding, tau = 1e-3: {len(cases)} realizations of the unstated start values",
        table(["window", "s: min / median / max", "s'", "s''", "all three <= 3x"], rows),
        "Realizations: the default start, y(0) moved by +-1e-6 and 1e-3 m, and the cascade "
        "started at z1 = sigma(0) with w1(0) in {-5..-1} and z2(0) in {sigma'(0), 0}. "
        "A 1e-9 m move changes nothing (same sign sequence); 1e-6 m already changes the sups: "
        "the chattering is chaotic and a sup over a window is a random draw.")


def car3_derivatives(quick):
    """Car3: the derivative sources against tau (horizon 30 s)."""
    taus = (1e-3, 1e-4) if quick else (1e-3, 1e-4, 2e-5)
    options = [
        ("cascade (7, 15), (15, 50) (paper)", dict()),
        ("cascade (7, 15), (18.4, 165) (C2 = 150)", dict(gains=((7.0, 15.0), (18.4, 165.0)))),
        ("arbitrary order 2, L = 400, Euler", dict(derivatives="arbitrary", lipschitz=400.0)),
        ("arbitrary order 2, L = 400, Taylor",
         dict(derivatives="arbitrary", lipschitz=400.0, discretization=1)),
        ("arbitrary order 2, L = 1000, Euler", dict(derivatives="arbitrary", lipschitz=1000.0)),
        ("arbitrary order 2, L = 1000, Taylor",
         dict(derivatives="arbitrary", lipschitz=1000.0, discretization=1)),
        ("exact sigma', sigma'' (derivative_source = 1)", dict(derivatives="exact")),
    ]
    rows, cascade = [], {}
    for tau in taus:
        paper = PAPER.get(("car3", tau))
        for name, kw in options:
            if tau < 1e-4 and ("C2" in name or "400, Euler" in name):
                continue  # no better than their neighbours at 1e-3 and 1e-4
            if quick and tau < 1e-3 and "C2" in name:
                continue
            rec, dt = run("car3", tau, 30.0, car3_controller(**kw))
            s20, s25 = sups(rec, (20, 30)), sups(rec, (25, 30))
            blocks = block_sups(rec, 10.0, 30.0)
            err = "n/a" if kw.get("derivatives") == "exact" else \
                " / ".join(g3(e) for e in differentiator_errors(rec, (20, 30)))
            if paper is None:
                r20 = r25 = share = "n/a"
            else:
                r20, r25 = triple(ratios(s20, paper)), triple(ratios(s25, paper))
                share = f"{np.mean(blocks <= 3 * paper[0]):.0%}"
            rows.append([f"{tau:g}", name, triple(s20), r20, r25,
                         f"{g3(blocks.min())} / {g3(np.median(blocks))} / {g3(blocks.max())}",
                         share, err])
            if name.endswith("(paper)"):
                cascade[tau] = cascade_summary(rec, tau)
            del rec
            print(f"  [car3 tau={tau:g} {name}: {dt:.0f} s]", flush=True)
    say("Car, 3-sliding: derivative sources against tau (horizon 30 s)",
        table(["tau", "derivatives", "sup s / s' / s'' on [20, 30]", "ratio [20, 30]",
               "ratio [25, 30]", "1-s block sup s on [10, 30]: min / median / max",
               "1-s blocks with sup s <= 3x paper", "e1 / e2 on [20, 30]"], rows),
        "Default start (z1 = sigma(0)), Euler plant, Gauss-Seidel. e1 = sup |v1 - sigma'|, "
        "e2 = sup |v2 - sigma''|. Paper: 3.6e-3 / 2.6e-2 / 1.94 (1e-3) and "
        "2.8e-6 / 1.1e-4 / 0.11 (2e-5).")
    return cascade


def cascade_summary(rec, tau):
    """What the later tables need from a cascade run (so that long records can be freed)."""
    summary = dict(errors=differentiator_errors(rec, (20, 30)), sups=sups(rec, (20, 30)),
                   blocks=block_sups(rec, 10.0, 30.0))
    if ("car3", tau) in PAPER:
        summary["regime"] = regime_cells(rec, PAPER[("car3", tau)])
    return summary


def cascade_scaling(cascade, quick):
    """The cascade's own errors against tau, and the loop's regimes."""
    extra = () if quick else (1e-5,)
    for tau in extra:
        rec, dt = run("car3", tau, 30.0)
        cascade[tau] = cascade_summary(rec, tau)
        del rec
        print(f"  [car3 tau={tau:g} cascade: {dt:.0f} s]", flush=True)
    taus = sorted(cascade, reverse=True)
    rows, e1s, e2s = [], [], []
    for tau in taus:
        c = cascade[tau]
        e1, e2 = c["errors"]
        e1s.append(e1)
        e2s.append(e2)
        blocks = c["blocks"]
        floor = e1 ** 1.5
        rows.append([f"{tau:g}", g3(e1), g3(e1 / tau), g3(e2), g3(e2 / math.sqrt(tau)),
                     triple(c["sups"]), g3(floor),
                     " / ".join(g3(b / floor) for b in
                                (blocks.min(), np.median(blocks), blocks.max()))])
    note = ("e1 = sup |v1 - sigma'|, e2 = sup |v2 - sigma''| over [20, 30] (the estimate at "
            "t_k against the exact value at t_k). Stage 1 differentiates a sampled signal: "
            "e1 = O(tau). Stage 2 sees v1 as sigma' plus a noise of size e1, so "
            "e2 ~ (mu2 e1)^(1/2) = O(tau^(1/2)); besides, mu2 = 50 is far below "
            "|sigma'''| ~ (dsigma'''/du) alpha ~ 400, so v2 cannot follow sigma'' exactly. "
            "The law's inner switch sign(v1 + |sigma|^(2/3) sign sigma) is set by the noise on "
            "v1 once |sigma| < e1^(3/2) ~ 140 tau^(3/2): below that level the law no longer "
            "enforces the tau^3 contraction, the noise dithers it, and sup |sigma| lands "
            "anywhere between ~0.15 and ~5 times e1^(3/2) (quiet chattering or a ~5 Hz "
            "oscillation), at every tau. Hence no tau^3 law: at best tau^(3/2). "
            "The paper's own figures are 0.8 e1^(3/2) (1e-3) and 0.2 e1^(3/2) (2e-5).")
    if len(taus) >= 2:
        note += (f" Fitted slopes: e1 ~ tau^{metrics.loglog_slope(taus, e1s):.2f}, "
                 f"e2 ~ tau^{metrics.loglog_slope(taus, e2s):.2f}.")
    say("Cascade (paper gains): its own errors against tau (horizon 30 s)",
        table(["tau", "e1", "e1 / tau", "e2", "e2 / tau^(1/2)", "sup s / s' / s'' on [20, 30]",
               "e1^(3/2)", "1-s block sup s on [10, 30] / e1^(3/2): min / median / max"],
              rows), note)


def regime_cells(rec, paper, start=10.0, width=0.5):
    """Ratios on [10, 20], [20, 30], [25, 30], the quiet share and the quiet spans.

    A block [a, a + width) is 'quiet' when its sup |sigma| is within 3x of the paper's.
    """
    stop = float(rec["time"][-1])
    quiet = block_sups(rec, start, stop, width) <= 3 * paper[0]
    spans, a = [], None
    for i, q in enumerate(np.r_[quiet, False]):
        if q and a is None:
            a = start + width * i
        if not q and a is not None:
            spans.append(f"[{a:g}, {start + width * i:g}]")
            a = None
    return [triple(ratios(sups(rec, w), paper)) for w in ((10, 20), (20, 30), (25, 30))] + \
        [f"{quiet.mean():.0%}", ", ".join(spans) or "none"]


def car3_regimes(cascade, quick):
    """Car3 at tau = 2e-5 with the paper's cascade: the quiet and the oscillating regime."""
    if quick:
        return
    tau, stop = 2e-5, 30.0
    paper = PAPER[("car3", tau)]
    exact = (SIGMA0[0], SIGMA0[1], SIGMA0[1], SIGMA0[2])
    cases = [("y(0) = +1e-6 m", {}, dict(y0=1e-6)), ("y(0) = -1e-6 m", {}, dict(y0=-1e-6)),
             ("exact start", dict(init=exact), {}), ("Jacobi", {}, dict(ordering="jacobi")),
             ("Jacobi, y(0) = +1e-6 m", {}, dict(ordering="jacobi", y0=1e-6)),
             ("RK4 plant", {}, dict(solver=1))]
    rows = [["default (GS, Euler, z1 = sigma(0))"] + cascade[tau]["regime"]]
    for name, ckw, rkw in cases:
        rec, dt = run("car3", tau, stop, car3_controller(**ckw), estimates=False, **rkw)
        rows.append([name] + regime_cells(rec, paper))
        del rec
        print(f"  [car3 tau=2e-5 {name}: {dt:.0f} s]", flush=True)
    say("Car, 3-sliding, tau = 2e-5, paper's cascade: the two regimes per realization",
        table(["realization", "ratio [10, 20]", "ratio [20, 30]", "ratio [25, 30]",
               "quiet time in [10, 30]", "quiet spans (0.5-s blocks with sup s <= 3x paper)"],
              rows),
        "Horizon 30 s. Quiet regime: sup |s| ~ 2e-6, |s'| ~ 1.2e-4, |s''| ~ 0.1 (the paper's "
        "2.8e-6 / 1.1e-4 / 0.11); oscillating regime: a ~5 Hz swing of sigma' with "
        "|s| ~ 3e-5 to 7e-5, |s'| ~ 1e-3. Which regime holds when is a property of the "
        "realization (the start values, the rounding), not of the settings.")


def multirate_note(quick):
    """A differentiator with a smaller effective step than the control period (not in the FMU)."""
    tau, stop = 1e-3, 30.0
    paper = PAPER[("car3", tau)]
    rows = []
    for m in ((1, 10) if quick else (1, 10, 50)):
        p = dict(r=3, alpha=20.0, t_enable=0.5, cascade_lambda_1=7.0, cascade_mu_1=15.0,
                 cascade_lambda_2=15.0, cascade_mu_2=50.0)
        rec, dt = run("car3", tau / m, stop, _FastDifferentiator(m, **p))
        e1, e2 = differentiator_errors(rec, (20, 30))
        rows.append([m, f"{tau / m:g}", triple(ratios(sups(rec, (20, 30)), paper)),
                     f"{g3(e1)} / {g3(e2)}"])
    say("Car, 3-sliding, control period 1e-3, differentiator sampled m times faster",
        table(["m", "differentiator step", "ratio [20, 30]", "e1 / e2"], rows),
        "Not an FMU option (local emulation: the law and its hold run every m-th sample).")


CAR4_WINDOWS = ((10, 20), (12, 20), (15, 20), (15, 30), (20, 30), (25, 30))


def car4_study(quick):
    """Car4 at tau = 1e-4: control hold, plant solver and ordering x windows."""
    tau, stop = 1e-4, 30.0
    paper = PAPER[("car4", tau)]
    variants = [
        ("u = mean over the step (core, control_integrators = 1)", {}, {}),
        ("u = value at the step start (local subclass)", dict(hold="start"), {}),
        ("u = value at the step end (local subclass)", dict(hold="end"), {}),
        ("Jacobi (one step of delay)", {}, dict(ordering="jacobi")),
        ("RK4 plant, 1 substep", {}, dict(solver=1)),
        ("Euler plant, 10 substeps", {}, dict(substeps=10)),
    ]
    if quick:
        variants = variants[:3]
    rows, conv = [], None
    for name, ckw, rkw in variants:
        rec, _ = run("car4", tau, stop, car4_controller(**ckw), **rkw)
        rows.append([name] + [" / ".join(g3(r) for r in ratios(sups(rec, w, 4), paper))
                              for w in CAR4_WINDOWS])
        if conv is None:
            conv = metrics.convergence_time(rec["time"], rec["plant.sigma"], 3 * paper[0])
            absolute = sups(rec, (15, 20), 4)
    say("Car, 4-sliding, tau = 1e-4: ratios ours/paper for |s| / |s'| / |s''| / |s'''|",
        table(["variant"] + [f"[{a}, {b}]" for a, b in CAR4_WINDOWS], rows),
        f"Horizon 30 s, Euler plant 1 substep unless stated, Gauss-Seidel. Default absolute "
        f"sups on [15, 20]: {' / '.join(g3(x) for x in absolute)} (paper 9.6e-6 / 1.2e-4 / "
        f"3.1e-3 / 0.33); |sigma| stays below 3x the paper's from t = {g3(conv)} s. With RK4 "
        "or 10 Euler substeps the figures drop far below the paper's (sigma 12 to 90 times, "
        "sigma''' about 2 times): the paper's numbers are those of the car integrated by "
        "Euler at step tau, whose one-step increment of sigma differs from tau sigma' by "
        "about g''(x) (v tau)^2 / 2, an O(tau) rate error of up to 0.025 * 100 * 1e-4 / 2 = "
        "1.25e-4 against the directly calculated sigma' (the paper's |sigma'| is 1.2e-4).")


def main(argv=None):
    ap = argparse.ArgumentParser(prog="python -m hosm.studies.car_study",
                                 description=__doc__.split("\n")[0])
    ap.add_argument("--quick", action="store_true",
                    help="skip the tau = 2e-5 and 1e-5 runs and trim the variants "
                         "(1 to 4 min instead of 15)")
    args = ap.parse_args(argv)
    t0 = time.perf_counter()
    print("# Kinematic car: the settings Levant (2001) leaves open")
    car3_settings(args.quick)
    car3_ensemble(args.quick)
    cascade = car3_derivatives(args.quick)
    cascade_scaling(cascade, args.quick)
    car3_regimes(cascade, args.quick)
    multirate_note(args.quick)
    car4_study(args.quick)
    print(f"\n(total {time.perf_counter() - t0:.0f} s)")


if __name__ == "__main__":
    main()
