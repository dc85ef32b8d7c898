"""Output feedback at the exact-derivative level: what the differentiator costs car3 and chain4.

``python -m hosm.studies.output_feedback [--quick] [--out out/output_feedback]`` runs, in
process (equal to the FMUs bit for bit, tests/test_cosim.py), car3-output (tau = 1e-3 and
2e-5, horizon 30 s, window [25, 30]) and chain4-output (tau = 1e-2 and 1e-4, horizon 12 s,
window [10, 12]) from the paper's initial conditions, and prints for each variant the ratio
``sup |sigma^(j)| / exact`` (the same loop fed the plant's exact derivatives,
:func:`hosm.report.exact_variant`; the goal is <= 1.5 for every j):

1. **Variants** (:data:`CAR3_VARIANTS`, :data:`CHAIN4_VARIANTS`): the shipped scenario; the
   implicit scheme; the filtering differentiator; an order-3 differentiator (car3: sigma'''
   estimated as well; chain4: into the continuous nested law eq. (3), which is the implicit
   eq. (4) with the estimated sigma''' in place of the change of the sigma'' estimate over
   tau: ``phi_4 = tau phi_3``, the same sign, the same control); a larger L. chain4 also on a
   second window of a longer run ([12, 40] at 1e-2, [12, 20] at 1e-4), since its sampled
   regime scatters from one 2-s window to the next. Where a variant changes the law, its own
   law fed the exact derivatives is printed too: eq. (3) with exact derivatives is itself 4x
   better on sigma than eq. (4) with them, so against its own exact loop eq. (3) is further
   from the goal than against the shipped one.
2. **The diagnostic** (:func:`exact_top`): the shipped loop with ONE derivative, the highest
   the law uses, taken exact from the plant and the others still estimated. If that restores
   the exact loop's figures, the estimate of that derivative is what the goal is missed by.
3. **The estimate's error** (:func:`estimate_errors`): sup |estimate - sigma^(j)| in the loop
   beside the exact loop's own sup |sigma^(j)|, and ``tau`` times the jump of sigma^(r) at a
   switch of the control (``2 K alpha``).

Figures: ``<out>/output_feedback_chain4.png`` (the two chain4 options against L, per window,
with the level of eq. (3) fed exact derivatives)
and ``<out>/output_feedback_car3.png`` (the sigma'' estimate against the true sigma'' over
0.05 s of the window, with the control's switches).

References
----------
A. Levant, IEEE TAC 46(9):1447-1451, 2001 (eq. (3), eq. (4)).
A. Levant, Int. J. Control 76(9/10):924-941, 2003 (output feedback with the differentiator).
"""
import argparse
import sys
from dataclasses import replace
from pathlib import Path

import numpy as np

from hosm.studies import pyplot, save_figure
from hosm import scenario as sc
from hosm.report import exact_variant
from hosm_core.closed_loop import simulate
from hosm_core.metrics import sup_abs

TAUS = {"car3-output": (1e-3, 2e-5), "chain4-output": (1e-2, 1e-4)}
#: the longer runs of chain4: (horizon, later window) per tau
CHAIN4_LATER = {1e-2: (40.0, (12.0, 40.0)), 1e-4: (20.0, (12.0, 20.0))}

CAR3_VARIANTS = [
    ("shipped: order 2, Euler, L = 935", {}),
    ("order 2, implicit, L = 935", dict(discretization=2)),
    ("filtering n_f = 1, order 2, Euler, L = 935", dict(differentiator=2, filtering_order=1)),
    ("filtering n_f = 1, order 2, implicit", dict(differentiator=2, filtering_order=1,
                                                  discretization=2)),
    ("order 3, implicit, L = 1e7", dict(differentiator_order=3, discretization=2,
                                        differentiator_gain=1e7)),
    ("order 3, Taylor, L = 1e6", dict(differentiator_order=3, discretization=1,
                                      differentiator_gain=1e6)),
    ("order 2, Euler, L = 4 L_rule", dict(differentiator_gain=4 * 467.56)),
]

CHAIN4_VARIANTS = [
    ("shipped: eq. (4), order 3, implicit, L = 95.3", {}),
    ("eq. (3), order 3, implicit, L = 190.6", dict(discrete_delta="false",
                                                   differentiator_gain=190.6)),
    ("eq. (3), order 3, implicit, L = 1000", dict(discrete_delta="false",
                                                  differentiator_gain=1000.0)),
    ("eq. (4), order 4, implicit, L = 1e6", dict(differentiator_order=4,
                                                 differentiator_gain=1e6)),
    ("eq. (4), filtering n_f = 1, implicit", dict(differentiator=2, filtering_order=1)),
    ("eq. (4), order 3, Taylor, L = 95.3", dict(discretization=1)),
]


def with_controller(scenario, settings, tau=None, stop=None, window=None):
    sets = [f"controller.{k}={v}" for k, v in settings.items()]
    if window is not None:
        sets.append(f"window={window[0]!r}:{window[1]!r}")
    return scenario.with_overrides(tau=tau, stop=stop, sets=sets)


def sups_on(scenario, windows, components=None, connections=None):
    """sup |sigma^(j)| over each window (one run, recorded every step), in process."""
    comps = components if components is not None else scenario.components()
    res = simulate(comps, connections or scenario.connections, scenario.tau, scenario.stop,
                   ordering=scenario.ordering, order=scenario.order, record=scenario.record)
    return [[sup_abs(res["time"], res[m], w) for m in scenario.metrics] for w in windows], res


def windows_of(name, tau):
    """(stop, windows): the scenario's window, and for chain4 a later one of a longer run."""
    s = sc.load(name)
    if name == "chain4-output":
        stop, later = CHAIN4_LATER[tau]
        return stop, [tuple(s.window), later]
    return s.stop, [tuple(s.window)]


def variant_table(name, variants, taus=None):
    """{tau: (exact sups per window, [(label, sups per window or None, own exact or None)],
    windows)}: ``own exact`` is the variant's own law fed the exact derivatives, on the first
    window, where the variant changes the law (else None: the shipped exact loop)."""
    out = {}
    for tau in taus or TAUS[name]:
        stop, wins = windows_of(name, tau)
        base = sc.load(name).with_overrides(tau=tau, stop=stop)
        exact, _ = sups_on(exact_variant(base), wins)
        rows = []
        for label, settings in variants:
            s = with_controller(base, settings)
            try:
                got, _ = sups_on(s, wins)
            except (ValueError, OverflowError, ZeroDivisionError):
                got = None
            own = None
            if "discrete_delta" in settings:
                own = sups_on(exact_variant(s), wins[:1])[0][0]
            rows.append((label, got, own))
        out[tau] = (exact, rows, wins)
    return out


def format_variants(name, table):
    lines = []
    for tau, (exact, rows, wins) in table.items():
        r = len(exact[0])
        lines.append(f"{name}, tau = {tau:g}: sup |sigma^(j)| / exact loop (the shipped law fed "
                     f"the plant's derivatives), j = 0..{r - 1}, per window")
        lines.append(f"  {'exact derivatives':<46} " + " | ".join(
            f"[{w[0]:g}, {w[1]:g}] " + " ".join(f"{v:.2e}" for v in ex)
            for w, ex in zip(wins, exact)))
        for label, got, own in rows:
            if got is None:
                lines.append(f"  {label:<46} failed")
                continue
            cells = []
            for ex, g in zip(exact, got):
                ratios = [v / e for v, e in zip(g, ex)]
                flag = " met" if all(q <= 1.5 for q in ratios) else ""
                cells.append(" ".join(f"{q:6.2f}" for q in ratios) + flag)
            lines.append(f"  {label:<46} " + " | ".join(cells))
            if own is not None:
                lines.append(f"  {'  its own law fed exact derivatives:':<46} "
                             + " ".join(f"{v:.2e}" for v in own) + "; ratios to it "
                             + " ".join(f"{v / e:.2f}" for v, e in zip(got[0], own)))
    return "\n".join(lines)


# --- the diagnostic: one derivative exact --------------------------------------------------

class ExactDerivatives:
    """The controller of a scenario with the derivatives ``exact`` (indices j >= 1) read from
    the plant's ``sigma_d<j>`` and the others from its own differentiator (a diagnostic: in
    process only; the law and the differentiator are those of the HosmController component)."""

    def __init__(self, core, exact):
        self.core, self.exact = core, tuple(exact)
        self.INPUTS, self.OUTPUTS = core.INPUTS, core.OUTPUTS

    def outputs(self):
        return self.core.outputs()

    def do_step(self, t, tau, inputs):
        c = self.core
        sigma = inputs["sigma"]
        d = [sigma, *c.differentiator.advance(sigma, tau)[1:c.used]]
        for j in self.exact:
            d[j] = inputs[f"sigma_d{j}"]
        u, phi = c.controller.step(d, tau, t + 1e-9 * tau >= c.t_enable)
        out = c._out
        out["u"], out["phi"] = u, phi
        for j, v in enumerate(d):
            out[f"sigma_hat_{j}"] = v
        return out


def exact_top(name, tau, stop=None, window=None):
    """(ratios to the exact loop with the top derivative the law uses exact, that index)."""
    base = sc.load(name).with_overrides(tau=tau, stop=stop)
    wins = [tuple(window or base.window)]
    exact, _ = sups_on(exact_variant(base), wins)
    comps = base.components()
    top = comps["controller"].used - 1
    comps["controller"] = ExactDerivatives(comps["controller"], [top])
    got, _ = sups_on(base, wins, comps, exact_variant(base).connections)
    return [g / e for g, e in zip(got[0], exact[0])], top


def estimate_errors(name, tau, settings=None):
    """sup over the window of |sigma_hat_j(t_k) - sigma^(j)(t_k)| in the output-feedback loop,
    j = 1..used-1, beside the exact loop's sup |sigma^(j)|."""
    base = with_controller(sc.load(name).with_overrides(tau=tau), settings or {})
    used = base.components()["controller"].used
    s = replace(base, extra_record=tuple(f"controller.sigma_hat_{j}" for j in range(used)))
    _, res = sups_on(s, [tuple(s.window)])
    exact, _ = sups_on(exact_variant(base), [tuple(base.window)])
    t = res["time"]
    sel = (t[:-1] >= base.window[0]) & (t[:-1] <= base.window[1])
    errs = []
    for j in range(1, used):
        # row k + 1 holds the estimate used at t_k; row k the plant's sigma^(j)(t_k)
        e = res[f"controller.sigma_hat_{j}"][1:] - res[base.metrics[j]][:-1]
        errs.append(float(np.max(np.abs(e[sel]))))
    return errs, exact[0][1:used]


def format_diagnostic(rows):
    lines = ["the loop with the highest derivative the law uses taken EXACT (the others "
             "estimated): sup |sigma^(j)| / exact loop, scenario window"]
    for name, tau, ratios, top in rows:
        lines.append(f"  {name:<14} tau = {tau:<6g} exact sigma^({top}):  "
                     + " ".join(f"{q:6.2f}" for q in ratios)
                     + ("   met" if all(q <= 1.5 for q in ratios) else ""))
    return "\n".join(lines)


def format_errors(rows):
    lines = ["the estimates' error in the output-feedback loop against the exact loop's own "
             "figure, scenario window: sup |sigma_hat_j - sigma^(j)| / sup |sigma^(j)|_exact"]
    for name, tau, errs, exact, jump in rows:
        cells = " ".join(f"j={j + 1}: {e:.2e} / {x:.2e} ({e / x:.2f})"
                         for j, (e, x) in enumerate(zip(errs, exact)))
        lines.append(f"  {name:<14} tau = {tau:<6g} {cells};  tau x jump of sigma^(r) = "
                     f"{jump * tau:.2e}")
    return "\n".join(lines)


#: 2 K_M alpha: the jump of sigma^(r) when u switches from -alpha to alpha (the bounds of
#: hosm.tuning.PLANTS)
JUMPS = {"car3-output": 2 * 23.3 * 20.0, "chain4-output": 2 * 1.0 * 40.0}


# --- figures ---------------------------------------------------------------------------------

def figure_chain4(path, gains=(95.31, 190.6, 300.0, 1000.0, 3000.0, 1e4, 1e5)):
    """sup |sigma| / exact on the scenario's window and the later one, against L, for eq. (4)
    with the change of the sigma'' estimate and eq. (3) with the sigma''' estimate."""
    plt = pyplot()
    fig, axes = plt.subplots(1, 2, figsize=(10, 4))
    for ax, tau in zip(axes, TAUS["chain4-output"]):
        stop, wins = windows_of("chain4-output", tau)
        base = sc.load("chain4-output").with_overrides(tau=tau, stop=stop)
        exact, _ = sups_on(exact_variant(base), wins)
        for law, style in (("true", "o-"), ("false", "s--")):
            runs = [sups_on(with_controller(base, dict(discrete_delta=law,
                                                       differentiator_gain=g)), wins)[0]
                    for g in gains]
            for k, w in enumerate(wins):
                label = ("eq. (4), change of sigma''" if law == "true" else
                         "eq. (3), sigma''' estimate") + f", [{w[0]:g}, {w[1]:g}]"
                ax.loglog(gains, [got[k][0] / exact[k][0] for got in runs], style,
                          color=f"C{2 * (law == 'false') + k}", label=label)
        exact3, _ = sups_on(exact_variant(with_controller(base, dict(discrete_delta="false"))),
                            wins)
        for k, w in enumerate(wins):
            ax.axhline(exact3[k][0] / exact[k][0], color=f"C{2 + k}", lw=0.8, ls="-.",
                       label=f"eq. (3) fed exact derivatives, [{w[0]:g}, {w[1]:g}]")
        ax.axhline(1.5, color="k", lw=0.8, ls=":")
        ax.set_xlabel("L (differentiator_gain), order 3, implicit")
        ax.set_ylabel("sup |sigma| / exact-derivative loop")
        ax.set_ylim(0.1, 1e3)  # at 1e-4 eq. (3) with L = 95.3 is off the top (not converged)
        ax.set_title(f"chain4-output, tau = {tau:g}", fontsize=9)
        ax.grid(True, which="both", alpha=0.3)
    axes[0].legend(fontsize=7)
    return save_figure(fig, path)


def figure_car3(path, tau=1e-3, span=(27.0, 27.05)):
    """sigma'' and its estimates (order 2 Euler, order 2 implicit, order 3 implicit) over a
    short span of the window, each in its own loop, with the control's switches."""
    plt = pyplot()
    fig, axes = plt.subplots(3, 1, figsize=(8, 7), sharex=True)
    for ax, (label, settings) in zip(axes, [CAR3_VARIANTS[0], CAR3_VARIANTS[1],
                                            CAR3_VARIANTS[4]]):
        s = with_controller(sc.load("car3-output").with_overrides(tau=tau), settings)
        s = replace(s, extra_record=("controller.sigma_hat_2", "controller.u"))
        _, res = sups_on(s, [tuple(s.window)])
        t = res["time"]
        sel = (t[:-1] >= span[0]) & (t[:-1] <= span[1])
        tt = t[:-1][sel]
        ax.plot(tt, res["plant.sigma_d2"][:-1][sel], "k-", lw=1.2, label="sigma''")
        ax.plot(tt, res["controller.sigma_hat_2"][1:][sel], "C1.-", lw=0.8, ms=3,
                label="its estimate used at t_k")
        u = res["controller.u"][1:][sel]
        for x in tt[1:][np.diff(np.sign(u)) != 0]:
            ax.axvline(x, color="C2", alpha=0.35, lw=0.8, zorder=0)
        ax.set_title(f"car3-output, tau = {tau:g}: {label} (green: control switches)", fontsize=9)
        ax.grid(True, alpha=0.3)
    axes[0].legend(fontsize=8)
    axes[-1].set_xlabel("t (s)")
    return save_figure(fig, path)


def main(argv=None):
    p = argparse.ArgumentParser(prog="python -m hosm.studies.output_feedback",
                                description=__doc__.split("\n")[0])
    p.add_argument("--out", default="out/output_feedback", help="folder of the figures")
    p.add_argument("--quick", action="store_true",
                   help="car3 at tau = 1e-3 only (the 2e-5 runs take about 40 s each)")
    a = p.parse_args(argv)
    car_taus = (1e-3,) if a.quick else TAUS["car3-output"]
    print(format_variants("car3-output", variant_table("car3-output", CAR3_VARIANTS, car_taus)))
    print()
    print(format_variants("chain4-output", variant_table("chain4-output", CHAIN4_VARIANTS)))
    print()
    diag = [(n, tau, *exact_top(n, tau)) for n in TAUS
            for tau in (TAUS[n][:1] if a.quick and n == "car3-output" else TAUS[n])]
    print(format_diagnostic(diag))
    print()
    errs = [(n, tau, *estimate_errors(n, tau), JUMPS[n]) for n, tau in
            (("car3-output", 1e-3), ("chain4-output", 1e-2), ("chain4-output", 1e-4))]
    print(format_errors(errs))
    print(f"wrote {figure_chain4(Path(a.out) / 'output_feedback_chain4.png')}")
    print(f"wrote {figure_car3(Path(a.out) / 'output_feedback_car3.png')}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
