"""The implicit law's chattering where it is not the equivalent control's: the tables behind
docs/design/implicit-law.md's "The plant's gain off from g_n" and "The output loops'
chattering" (printed by ``python -m hosm.studies.implicit_law``, which runs them).

- :func:`linear_pole_table`: the shipped nested law's linear regime on x^(r) = g u; the
  critical g / g_n above which a real pole passes -1 and u rings at period 2.
- :func:`cycle_table`: the r = 3 implicit law with its implicit differentiator fed g_n u on
  the chain sigma''' = g u (g = g_n = 21.6, alpha = 20, tau = 1e-3), stepped by explicit
  Euler or exactly: the period-2 cycle of the output loop on the Euler car, its growth in the
  linear regime and its amplitude.
- :func:`variant_table`: the implicit output loops' differentiators (order, n_f, L,
  discretization, g_n, the car's integrator) against the explicit output loops chain4-output
  (tau = 1e-2, 1e-4) and car3-output (1e-3).
- :func:`output_robustness_table`: the output loops at g = ratio g_n, ratio in
  {0.5, 0.7, 1.5, 2}, explicit and implicit (chain4 at 1e-2, car3 at 1e-3).
- :func:`late_window_table`: chain4 at g / g_n = 0.5 and 2 over 40 s, where the window [10, 12]
  makes the implicit output loop look 7.6x less accurate: a later convergence, not a higher
  floor.
- :func:`rounding_table`: chain4 at tau = 1e-4 with exact derivatives, where the TV(u) goal is
  missed with the shipped poles 1/2: the poles and relaxation that trade sigma for TV(u).

Settings: chain4 over 12 s from x = (1, 1, 1, 1), window [10, 12], g_n = 1; car3 over 30 s from
rest, window [25, 30], the paper's Euler car unless said, g_n = 21.6; the implicit law with the
default reach (poles 1/2) and relaxation 1.
"""
import math
from fractions import Fraction

import numpy as np

from hosm import models
from hosm import scenario as sc
from hosm.studies.car_study import table
from hosm.studies.implicit_law import RATIOS, TAUS, figures_of, run_loop
from hosm_core import implicit
from hosm_core.metrics import convergence_time, sup_abs
from hosm_core.zoh import chain_step


def _percent(x):
    return f"{100 * x:.0f} %"


# --- the plant's gain above g_n: the linear regime's period-2 pole ------------------------------

def linear_regime_poles(r, ratio, relaxation=1.0, tau=1e-2):
    """The closed-loop poles of the shipped implicit nested law in its linear regime (every
    clamp inside its bounds) on the ZOH chain x^(r) = g u with g = ratio g_n.

    There psi_{r-1} = sum_j a_j x_j with a the products of the reach factors over tau
    (:func:`hosm_core.implicit.reach_factors`), and the law solves
    psi_{r-1}(A x + g_n B u) = (1 - kappa) psi_{r-1}(x) for u: u = -K x. The poles are the
    eigenvalues of A - ratio g_n B K (g_n = 1 here; they do not depend on g_n, nor on tau).
    At ratio 1 and kappa = 1 they are 1/2 (r - 1 times) and 0.
    """
    c = implicit.default_reach(r)
    a = np.zeros(r)
    a[0] = 1.0
    for i in range(1, r):
        a = a * c[i - 1] / tau
        a[i] += 1.0
    A = np.array([[tau ** (m - j) / math.factorial(m - j) if m >= j else 0.0
                   for m in range(r)] for j in range(r)])
    B = np.array([tau ** (r - j) / math.factorial(r - j) for j in range(r)])
    K = (a @ A - (1.0 - relaxation) * a) / (a @ B)
    return np.linalg.eigvals(A - ratio * np.outer(B, K))


def critical_gain_ratio(r, relaxation=1.0):
    """The g / g_n above which :func:`linear_regime_poles` leaves the unit disk (bisection
    over [1, 10], 60 halvings)."""
    lo, hi = 1.0, 10.0
    for _ in range(60):
        mid = 0.5 * (lo + hi)
        if np.abs(linear_regime_poles(r, mid, relaxation)).max() < 1.0:
            lo = mid
        else:
            hi = mid
    return lo


def linear_pole_table(orders=(2, 3, 4, 5)):
    """Per r: the critical g / g_n (kappa = 1 and 0.5) and the most negative pole at 1.5."""
    rows = []
    for r in orders:
        pole = min(linear_regime_poles(r, 1.5).real)
        rows.append((r, f"{critical_gain_ratio(r):.3f}", f"{critical_gain_ratio(r, 0.5):.3f}",
                     f"{pole:.3f}"))
    return table(("r", "critical g / g_n, kappa = 1", "kappa = 0.5",
                  "period-2 pole at g / g_n = 1.5"), rows)


# --- the output loops' chattering: the period-2 cycle ------------------------------------------

#: the r = 3 chain of the cycle's study: car3's alpha, tau and g_n, with g = g_n
CYCLE_TAU, CYCLE_GAIN, CYCLE_ALPHA = 1e-3, 21.6, 20.0
#: L of the linear regime: the implicit differentiator's dead zone lt_0 L tau^(n+1) is never left
CYCLE_LINEAR_L = 1e6


def cycle_loop(order, lipschitz, plant="euler", measured=False, steps=3000, x0=1e-30,
               substeps=1):
    """u and sigma of the implicit law (r = 3) on sigma''' = g u, g = g_n = 21.6,
    tau = 1e-3, from sigma = x0, sigma' = sigma'' = 0 (a pure loop, in process).

    The controller is the HosmController component (law_discretization = 1, input_gain
    g_n): with ``measured`` it reads the plant's exact sigma', sigma'' (derivative_source =
    1), otherwise the estimates of its arbitrary-order differentiator of ``order`` and
    L = ``lipschitz``, implicit discretization 2, fed g_n u. The plant is stepped by
    explicit Euler (``plant = "euler"``, ``substeps`` equal Euler steps per tau: the paper's
    car's integrator) or exactly (``"zoh"``: the chain that the law's prediction and the
    differentiator's known input assume). Returns ``(u, sigma)``, one value per step.
    """
    params = dict(r=3, alpha=CYCLE_ALPHA, law_discretization=1, input_gain=CYCLE_GAIN)
    if measured:
        params.update(derivative_source=1)
    else:
        params.update(differentiator=1, differentiator_order=order,
                      differentiator_gain=lipschitz, discretization=2)
    ctrl = models.component("HosmController")(**params)
    tau, g = CYCLE_TAU, CYCLE_GAIN
    x = [x0, 0.0, 0.0]
    us, sig = np.empty(steps), np.empty(steps)
    h = tau / substeps
    for k in range(steps):
        u = ctrl.do_step(k * tau, tau, {"sigma": x[0], "sigma_d1": x[1],
                                        "sigma_d2": x[2]})["u"]
        us[k], sig[k] = u, x[0]
        if plant == "zoh":
            x = list(chain_step(x, g * u, tau))
        else:
            for _ in range(substeps):
                x = [x[0] + h * x[1], x[1] + h * x[2], x[2] + h * g * u]
    return us, sig


def alternating(u):
    """The period-2 part of u: ``|u_k - (u_{k-1} + u_{k+1}) / 2| / 2`` at each inner step."""
    return np.abs(u[1:-1] - 0.5 * (u[:-2] + u[2:])) / 2


def cycle_figures(order, lipschitz, plant="euler", measured=False, substeps=1):
    """The figures of :func:`cycle_loop`: ``growth``, the factor per step of u's period-2
    part in the linear regime (L = :data:`CYCLE_LINEAR_L` from sigma = 1e-30, steps 10 to
    30; NaN where that part is 0); ``amplitude``, its largest value over the last 300 of
    3000 steps at L = ``lipschitz``; ``sigma``, sup |sigma| over the last 500."""
    u, _ = cycle_loop(order, CYCLE_LINEAR_L, plant, measured, steps=40, substeps=substeps)
    a = alternating(u)
    growth = (a[30] / a[10]) ** (1 / 20) if a[10] > 0.0 else math.nan
    u, sig = cycle_loop(order, lipschitz, plant, measured, substeps=substeps)
    return dict(growth=growth, amplitude=float(alternating(u)[-300:].max()),
                sigma=float(np.abs(sig[-500:]).max()))


#: (label, order, L, plant, measured, Euler substeps)
CYCLE_ROWS = (("exact ZOH chain, differentiator order 2", 2, 71.12, "zoh", False, 1),
              ("Euler chain, exact derivatives", 2, 71.12, "euler", True, 1),
              ("Euler chain, differentiator order 2", 2, 71.12, "euler", False, 1),
              ("Euler chain, differentiator order 2", 2, 5.0, "euler", False, 1),
              ("Euler chain in 2 steps per tau, order 2", 2, 71.12, "euler", False, 2),
              ("Euler chain in 4 steps per tau, order 2", 2, 71.12, "euler", False, 4),
              ("Euler chain, differentiator order 3", 3, 71.12, "euler", False, 1),
              ("Euler chain, differentiator order 4", 4, 5.0, "euler", False, 1))


def cycle_table(rows=CYCLE_ROWS):
    """:func:`cycle_figures` per row of :data:`CYCLE_ROWS`."""
    out = []
    for label, order, lip, plant, measured, sub in rows:
        f = cycle_figures(order, lip, plant, measured, sub)
        out.append((label, "-" if measured else f"{lip:g}",
                    "-" if math.isnan(f["growth"]) else f"{f['growth']:.3g}",
                    f"{f['amplitude']:.3g}", f"{f['sigma']:.3g}"))
    return table(("loop", "L", "growth per step of u's period-2 part (L = 1e6)",
                  "period-2 amplitude of u (last 0.3 s)", "sup |sigma| (last 0.5 s)"), out)


#: the output loops' variants: (case, label, controller settings, plant settings); no
#: settings is the scenario as shipped, the others override it
OLD_CHAIN4_DIFF = dict(differentiator=1, differentiator_order=4, filtering_order=0,
                       differentiator_gain=20.0)
OLD_CAR3_DIFF = dict(differentiator_order=2, differentiator_gain=71.12)
OUTPUT_VARIANTS = (
    ("chain4", "order 4, L = 20 (shipped before)", OLD_CHAIN4_DIFF, None),
    ("chain4", "order 5, L = 20", dict(OLD_CHAIN4_DIFF, differentiator_order=5), None),
    ("chain4", "order 4, n_f = 1, L = 20", dict(OLD_CHAIN4_DIFF, differentiator=2,
                                                filtering_order=1), None),
    ("chain4", "order 4, n_f = 1, L = 1000 (chain4-output-known's)",
     dict(differentiator_order=4, differentiator_gain=1000.0), None),
    ("chain4", "order 6, n_f = 1, L = 20", dict(differentiator_gain=20.0), None),
    ("chain4", "order 6, n_f = 2, L = 20", dict(differentiator_gain=20.0, filtering_order=2),
     None),
    ("chain4", "order 6, n_f = 1, L = 100 (shipped)", None, None),
    ("car3", "order 2, L = 71.12 (shipped before)", OLD_CAR3_DIFF, None),
    ("car3", "order 2, L = 20", dict(OLD_CAR3_DIFF, differentiator_gain=20.0), None),
    ("car3", "order 2, L = 71.12, g_n = 30", dict(OLD_CAR3_DIFF, input_gain=30.0), None),
    ("car3", "order 2, L = 71.12, Taylor", dict(OLD_CAR3_DIFF, discretization=1), None),
    ("car3", "order 2, L = 71.12, RK4 car", OLD_CAR3_DIFF, {"solver": 1}),
    ("car3", "order 2, L = 71.12, car in 4 Euler substeps", OLD_CAR3_DIFF, {"substeps": 4}),
    ("car3", "order 3, L = 20", dict(differentiator_order=3, differentiator_gain=20.0), None),
    ("car3", "order 4, L = 20", dict(differentiator_order=4, differentiator_gain=20.0), None),
    ("car3", "order 4, L = 5", dict(differentiator_order=4, differentiator_gain=5.0), None),
    ("car3", "order 5, L = 30", dict(differentiator_gain=30.0), None),
    ("car3", "order 5, L = 100 (shipped)", None, None))
#: the taus of the variants' table (--quick: the first of each)
VARIANT_TAUS = {"chain4": (1e-2, 1e-4), "car3": (1e-3,)}


def output_variants(quick=False, variants=OUTPUT_VARIANTS):
    """The implicit output loops' variants against the explicit output loop (chain4-output,
    car3-output) at the same tau: rows ``(case, tau, label, window, sup |sigma|, its ratio,
    TV(u) / s, its ratio, share of steps at |u| = alpha)``, ratios explicit / implicit."""
    out = []
    for case in ("chain4", "car3"):
        rows = [v for v in variants if v[0] == case]
        if not rows:
            continue
        for tau in VARIANT_TAUS[case][:1] if quick else VARIANT_TAUS[case]:
            s, ex = run_loop(case, tau, "output", "explicit")
            alpha = float(s.parameters["controller"]["alpha"])
            fe = figures_of(s, ex, alpha)
            for _, label, settings, plant in rows:
                _, im = run_loop(case, tau, "output", "implicit", settings=settings,
                                 plant=plant)
                fi = figures_of(s, im, alpha)
                out.append((case, tau, label, s.window, fi["sups"][0],
                            fe["sups"][0] / fi["sups"][0], fi["u"]["tv_per_s"],
                            fe["u"]["tv_per_s"] / fi["u"]["tv_per_s"],
                            fi["u"]["saturated_share"]))
    return out


def variant_table(quick=False):
    """:func:`output_variants` as a table."""
    rows = [(case, f"{tau:g}", label, f"[{w[0]:g}, {w[1]:g}]", f"{sup:.3g}", f"{sr:.3g}",
             f"{tv:.3g}", f"{tr:.3g}", _percent(sat))
            for case, tau, label, w, sup, sr, tv, tr, sat in output_variants(quick)]
    return table(("case", "tau", "implicit differentiator", "window", "sup |sigma|",
                  "explicit / implicit", "TV(u) / s", "explicit / implicit",
                  "steps at |u| = alpha"), rows)


#: the output loops of the robustness check: (label, controller settings per case; None:
#: the implicit scenario as shipped)
OUTPUT_ROBUSTNESS_LOOPS = (("implicit, shipped before", {"chain4": OLD_CHAIN4_DIFF,
                                                         "car3": OLD_CAR3_DIFF}),
                           ("implicit, car3 order 4 L = 5 / chain4 L = 20",
                            {"chain4": dict(differentiator_gain=20.0),
                             "car3": dict(differentiator_order=4, differentiator_gain=5.0)}),
                           ("implicit, shipped", {"chain4": None, "car3": None}))


def output_robustness(ratios=RATIOS[:2] + RATIOS[3:]):
    """The output loops at g = ratio g_n (:class:`PlantGain`; the differentiator is still fed
    g_n u): chain4 at tau = 1e-2, car3 at 1e-3; rows ``(case, ratio, [(label, sup |sigma|,
    TV(u) / s, converged)])``, the explicit output loop first, then
    :data:`OUTPUT_ROBUSTNESS_LOOPS`; converged by ``hosm run``'s rule."""
    out = []
    for case in ("chain4", "car3"):
        tau, band = TAUS[case][0], sc.load(case).converged_below
        for ratio in ratios:
            loops = [("explicit", "explicit", None)]
            loops += [(label, "implicit", by_case[case])
                      for label, by_case in OUTPUT_ROBUSTNESS_LOOPS]
            got = []
            for label, law, settings in loops:
                s, res = run_loop(case, tau, "output", law, ratio=ratio, settings=settings)
                f = figures_of(s, res, float(s.parameters["controller"]["alpha"]))
                got.append((label, f["sups"][0], f["u"]["tv_per_s"],
                            sc.convergence(res, s, band)[0]))
            out.append((case, ratio, got))
    return out


def output_robustness_table():
    """:func:`output_robustness` as a table: sup |sigma| (TV(u) / s) and converged."""
    rows = []
    for case, ratio, got in output_robustness():
        rows.append((case, f"{ratio:g}", *(f"{sup:.2g} ({tv:.3g}) {'yes' if ok else 'no'}"
                                           for _label, sup, tv, ok in got)))
    labels = ["explicit"] + [label for label, _ in OUTPUT_ROBUSTNESS_LOOPS]
    return table(("case", "g / g_n", *(f"{x}: sup |sigma| (TV(u) / s) converged"
                                       for x in labels)), rows)


# --- chain4 at g / g_n = 0.5 and 2 over 40 s: when the loops converge, and to what ----------

#: the bands of abs(sigma) whose entry time :func:`late_window` reports (the first is chain4's
#: convergence band)
LATE_BANDS = (1e-2, 2e-3)


def late_window(ratios=(0.5, 2.0), stop=40.0, late=(20.0, 40.0)):
    """chain4 at tau = 1e-2 and g = ratio g_n (:class:`PlantGain`) over ``stop`` s from
    x = (1, 1, 1, 1), the four loops (exact derivatives and output feedback, each explicit
    and implicit): rows ``(ratio, derivatives, law, sup |sigma| over the scenario's window
    [10, 12], sup |sigma| over late, [time from which |sigma| stays inside each of
    LATE_BANDS])`` (None: not inside at the end)."""
    out = []
    for ratio in ratios:
        for derivatives in ("exact", "output"):
            for law in ("explicit", "implicit"):
                s, res = run_loop("chain4", TAUS["chain4"][0], derivatives, law, ratio=ratio,
                                  stop=stop)
                t, sigma = res["time"], res[s.metrics[0]]
                out.append((ratio, derivatives, law, sup_abs(t, sigma, s.window),
                            sup_abs(t, sigma, late),
                            [convergence_time(t, sigma, band) for band in LATE_BANDS]))
    return out


def late_window_table():
    """:func:`late_window` as a table."""
    rows = [(f"{ratio:g}", derivatives, law, f"{window:.2g}", f"{late:.2g}",
             *("-" if tc is None else f"{tc:.2f}" for tc in times))
            for ratio, derivatives, law, window, late, times in late_window()]
    return table(("g / g_n", "derivatives", "law", "sup |sigma| [10, 12]",
                  "sup |sigma| [20, 40]", *(f"|sigma| < {b:g} from t [s]" for b in LATE_BANDS)),
                 rows)


# --- chain4 at tau = 1e-4, exact derivatives: the rounding the linear regime answers -----------

#: the poles of the implicit law's linear regime screened for chain4 at 1e-4 (the shipped
#: reach puts them at 1/2), with the relaxation kappa
ROUNDING_VARIANTS = ((Fraction(1, 2), 1.0), (Fraction(1, 2), 0.5), (Fraction(11, 20), 1.0),
                     (Fraction(3, 5), 1.0), (Fraction(7, 10), 1.0), (Fraction(4, 5), 1.0),
                     (Fraction(9, 10), 1.0))


def rounding_variants(tau=1e-4, variants=ROUNDING_VARIANTS):
    """chain4 with exact derivatives at ``tau``, explicit, then the implicit law with the
    reach factors of each pole (:func:`hosm_core.implicit.reach_of_pole`, the FMU's
    ``implicit_pole``) and relaxation: ``[(pole, kappa, sup |sigma|, explicit / implicit,
    TV(u) / s, explicit / implicit, share at |u| = alpha)]``. The FMU's default is the pole
    1/2; its kappa is 1 (kappa < 1 is hosm_core's SlidingController(relaxation=...) only)."""
    s, ex = run_loop("chain4", tau, "exact", "explicit")
    fe = figures_of(s, ex, 40.0)
    out = []
    for pole, kappa in variants:
        s, im = run_loop("chain4", tau, "exact", "implicit", implicit_options=dict(
            pole=float(pole), relaxation=kappa))
        fi = figures_of(s, im, 40.0)
        out.append((pole, kappa, fi["sups"][0], fe["sups"][0] / fi["sups"][0],
                    fi["u"]["tv_per_s"], fe["u"]["tv_per_s"] / fi["u"]["tv_per_s"],
                    fi["u"]["saturated_share"]))
    return fe, out


def rounding_table(tau=1e-4):
    """:func:`rounding_variants` as a table, the explicit loop first."""
    fe, got = rounding_variants(tau)
    rows = [("explicit", "-", f"{fe['sups'][0]:.3g}", "1", f"{fe['u']['tv_per_s']:.3g}", "1",
             _percent(fe["u"]["saturated_share"]))]
    rows += [(f"implicit, poles {pole}", f"{kappa:g}", f"{sup:.3g}", f"{sr:.3g}", f"{tv:.3g}",
              f"{tr:.3g}", _percent(sat)) for pole, kappa, sup, sr, tv, tr, sat in got]
    return table(("law", "kappa", "sup |sigma|", "explicit / implicit", "TV(u) / s",
                  "explicit / implicit", "steps at |u| = alpha"), rows)
