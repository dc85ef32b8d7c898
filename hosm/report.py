"""The accuracy table and the JSON report of ``hosm reproduce``.

JSON schema (``hosm reproduce --json FILE``), version 1::

    {
      "schema": "hosm-reproduce/1",
      "cases": [
        {
          "case": "chain4",             # scenario name
          "tau": 0.01,                  # communication step [s]
          "horizon": 12.0,              # simulated [0, horizon] [s]
          "window": [10.0, 12.0],       # sup taken over t in [start, end] [s]
          "ordering": "gauss-seidel",
          "signals": ["plant.sigma", ...],   # sigma^(j), j = 0..
          "ours": [1.9e-4, ...],        # sup |sigma^(j)| over the window, through the FMUs
          "paper": [1.3e-4, ...],       # the paper's reported figure (null where none)
          "ratio": [1.45, ...],         # ours / paper
          "within_factor": 3.0,
          "ok": true,                   # every ratio within [1/3, 3]
          "converged": true,            # |sigma| < converged_below from t_c <= the window's
          "converged_below": 0.01,      # start to the end (hosm.scenario.convergence)
          "convergence_time": 8.1,      # that t_c; null when not converged
          "seconds": 4.2                # wall time of the co-simulation
        },
        {
          "case": "car3-output", ...    # the output-only cases (sigma alone fed back): the
                                        # same fields, and
          "exact": [...],               # sup |sigma^(j)| of the same loop fed the plant's exact
                                        # derivatives (derivative_source = 1), through the FMUs
          "exact_ratio": [...],         # ours / exact
          "goals": {"sigma_10x_below_paper": true,
                    "sigma_within_1_5x_of_exact": false,
                    "derivatives_within_1_5x_of_exact": false},
          "sigma_goal": "paper"         # the goal of the sigma row: "paper" (<= paper / 10)
                                        # or "exact" (<= 1.5 exact, chain4-output)
        },
        {
          "case": "car3-implicit-rk4", ...   # the implicit-law rows (IMPLICIT_ROWS): the
                                        # fields of the first record, and
          "explicit_case": "car3-implicit-rk4 (explicit)",   # the twin: case (kind)
          "explicit": [...],            # sup |sigma^(j)| of the twin, the explicit law
          "explicit_over_implicit": [...],   # explicit / implicit (above 1: implicit better)
          "explicit_chattering": {...}, # the twin's chattering of u
          "plant": "classical RK4",     # how the plant is stepped (plant_integration)
          "sigma_goal_factor": 10.0     # explicit / implicit on sigma at least this; each
                                        # derivative at least 1
        }
      ]
    }

The output cases run at the paper's taus (car3-output at 1e-3 and 2e-5, chain4-output at 1e-2
and 1e-4); ``within_factor``/``ok`` keep their meaning (within 3x of the paper).
"""
import math

FACTOR = 3.0
SCHEMA = "hosm-reproduce/1"


def ratios(ours, paper):
    if paper is None:
        return [None] * len(ours)
    return [o / p if p else None for o, p in zip(ours, paper)]


def within(ratio, factor=FACTOR):
    return all(r is not None and math.isfinite(r) and 1 / factor <= r <= factor for r in ratio)


def case_record(scenario, ours, seconds, convergence, chattering=None):
    """The record of one run: its settings, the sups beside the paper's figures and their
    ratios, the convergence verdict, the chattering of u and the wall time.

    Parameters
    ----------
    scenario : hosm.scenario.Scenario
        The scenario that ran.
    ours : sequence of float
        sup |sigma^(j)| over the window.
    seconds : float
        Wall time [s].
    convergence : (bool, float or None)
        :func:`hosm.scenario.convergence` of the run: converged, and t_c (recorded only
        when converged; null otherwise).
    chattering : dict, optional
        :func:`hosm.scenario.chattering` of the run (``tv_per_s``, ``saturated_share``,
        and with control integrators ``law_output``, the same of the law's output u^(k));
        null when the scenario has no controller.
    """
    paper = scenario.paper_values()
    r = ratios(ours, paper)
    converged, t_c = convergence
    return dict(case=scenario.name, tau=scenario.tau, horizon=scenario.stop,
                window=list(scenario.window), ordering=scenario.ordering,
                signals=list(scenario.metrics), ours=list(ours),
                paper=list(paper) if paper else None, ratio=r, within_factor=FACTOR,
                ok=within(r) if paper else None, converged=bool(converged),
                converged_below=scenario.converged_below,
                convergence_time=t_c if converged else None,
                chattering=dict(chattering) if chattering else None, seconds=seconds)


def convergence_line(rec):
    """The verdict line of ``hosm run``: converged or NOT, by the sweep's rule.

    Parameters
    ----------
    rec : dict
        A :func:`case_record`.
    """
    band = f"abs(sigma) < {rec['converged_below']:g}"
    start = rec["window"][0]
    if rec["converged"]:
        return (f"converged: yes ({band} from t = {rec['convergence_time']:.4g} s on, before "
                f"the window's start {start:g} s)")
    return (f"converged: NO ({band} does not hold from the window's start {start:g} s to the "
            f"end {rec['horizon']:g} s; the band is the scenario's converged_below, or "
            "--converged-below)")


def format_tau(tau):
    """tau in the tables, in as few digits of an exponent form as give it back exactly (at
    most 4): ``1e-03``, ``2.5e-04`` (``.0e`` printed 2.5e-4 as ``3e-04``).

    Parameters
    ----------
    tau : float
        The step [s].
    """
    for digits in range(4):
        text = f"{tau:.{digits}e}"
        if float(text) == tau:
            return text
    return f"{tau:.3e}"


def chattering_columns(rec, j):
    """The chattering columns of a table line: TV(u) per second and the share of the window's
    steps at abs(u) = alpha, on the sigma line (j = 0) of a record that has them, blank
    otherwise."""
    c = rec.get("chattering")
    if j or not c:
        return f"{'':>9} {'':>8}"
    return f"{c['tv_per_s']:>9.3g} {100 * c['saturated_share']:>7.1f}%"


def _law_chattering(rec):
    """The chattering of the law's output u^(k) in a record (control integrators), or None."""
    return (rec.get("chattering") or {}).get("law_output")


#: the header of the law-output columns (:func:`law_columns`)
LAW_HEADER = f" {'TV(u^(k))/s':>11} {'|u^(k)|=a':>9}"


def law_columns(records):
    """The columns of the law's output u^(k), TV per second and the share of the window's
    steps at abs(u^(k)) = abs(alpha), for tables in which some loop has control integrators:
    ``(header, cells(rec, j))``, the cells on the sigma line (j = 0) of a record with k > 0
    and blank otherwise; ``("", a function giving "")`` where no loop has them, so that those
    tables print as without them."""
    if not any(_law_chattering(rec) for rec in records):
        return "", lambda rec, j: ""

    def cells(rec, j):
        c = _law_chattering(rec)
        if j or not c:
            return f" {'':>11} {'':>9}"
        return f" {c['tv_per_s']:>11.3g} {100 * c['saturated_share']:>8.1f}%"
    return LAW_HEADER, cells


def format_table(records):
    """One line per case and derivative: case, tau, j, ours, paper, ratio; on the sigma line
    the chattering of u over the window (:func:`chattering_columns`) and, where a loop has
    control integrators, that of the law's output u^(k) (:func:`law_columns`)."""
    w = max([8] + [len(rec["case"]) for rec in records])
    law_head, law_cells = law_columns(records)
    lines = [f"{'case':<{w}} {'tau':>8} {'j':>2} {'sup|sigma^(j)|':>15} {'paper':>10} "
             f"{'ratio':>7} {'TV(u)/s':>9} {'|u|=alph':>8}{law_head}  window"]
    for rec in records:
        for j, o in enumerate(rec["ours"]):
            p = rec["paper"][j] if rec["paper"] else None
            r = rec["ratio"][j]
            flag = "" if r is None or 1 / FACTOR <= r <= FACTOR else "  (> 3x)"
            lines.append(f"{rec['case']:<{w}} {format_tau(rec['tau']):>8} {j:>2} {o:>15.3e} "
                         f"{(f'{p:.2e}' if p else '-'):>10} "
                         f"{(f'{r:.2f}' if r is not None else '-'):>7} "
                         f"{chattering_columns(rec, j)}{law_cells(rec, j)}  "
                         f"[{rec['window'][0]:g}, {rec['window'][1]:g}]{flag}")
    return "\n".join(lines)


# --- beyond the paper: output feedback beside the exact-derivative loop ---------------------------

#: The output-only cases of ``hosm reproduce`` at the paper's taus.
OUTPUT_ROWS = [("car3-output", 1e-3), ("car3-output", 2e-5), ("car3-output-known", 1e-3),
               ("car3-output-known", 2e-5), ("chain4-output", 1e-2), ("chain4-output", 1e-4),
               ("chain4-output-known", 1e-2), ("chain4-output-known", 1e-4)]
SIGMA_GOAL = 10.0      # sup |sigma| at least this factor below the paper's figure
DERIVATIVE_GOAL = 1.5  # sup |sigma^(j)|, j >= 1, within this factor of the exact-derivative run
#: The goal of each case's sigma row: "paper" (<= paper / SIGMA_GOAL) or "exact" (<=
#: DERIVATIVE_GOAL x the exact-derivative loop). chain4's exact-derivative loop is itself at
#: 1.46x (1e-2) and 1.8x (1e-4) the paper, so its fair sigma goal is the exact loop.
#: The known-input rows (the controller feeds g_n u into its differentiator, issue 28) are held
#: to the exact-derivative loop on every figure, sigma too, as chain4-output's sigma row is.
SIGMA_GOALS = {"car3-output": "paper", "chain4-output": "exact", "car3-output-known": "exact",
               "chain4-output-known": "exact"}


def exact_variant(scenario):
    """The same loop fed the plant's exact derivatives: ``derivative_source = 1`` with
    ``plant.sigma_d1..sigma_d(r-1)`` connected (and the noise-free ``plant.sigma``)."""
    from dataclasses import replace
    params = {k: dict(v) for k, v in scenario.parameters.items()}
    ctrl = params["controller"]
    ctrl["derivative_source"] = 1
    r = int(ctrl.get("r", 3))
    conns = [c for c in scenario.connections if c[2:] != ("controller", "sigma")]
    conns.insert(0, ("plant", "sigma", "controller", "sigma"))
    conns[1:1] = [("plant", f"sigma_d{j}", "controller", f"sigma_d{j}") for j in range(1, r)]
    return replace(scenario, parameters=params, connections=tuple(conns)).validate()


def output_record(scenario, ours, exact, seconds, convergence, chattering=None):
    """:func:`case_record` plus ``exact`` (the exact-derivative sups), ``exact_ratio``
    (ours / exact), ``goals`` (sigma at least 10x below the paper; sigma within 1.5x of the
    exact run; every derivative within 1.5x of the exact run) and ``sigma_goal`` (which of the
    first two the table shows for sigma, :data:`SIGMA_GOALS`)."""
    rec = case_record(scenario, ours, seconds, convergence, chattering)
    er = [o / e if e else None for o, e in zip(ours, exact)]
    rec["exact"] = list(exact)
    rec["exact_ratio"] = er
    paper = rec["paper"]
    rec["goals"] = dict(
        sigma_10x_below_paper=bool(paper and math.isfinite(ours[0])
                                   and ours[0] <= paper[0] / SIGMA_GOAL),
        sigma_within_1_5x_of_exact=bool(er[0] is not None and math.isfinite(er[0])
                                        and er[0] <= DERIVATIVE_GOAL),
        derivatives_within_1_5x_of_exact=all(r is not None and math.isfinite(r)
                                             and r <= DERIVATIVE_GOAL for r in er[1:]))
    rec["sigma_goal"] = SIGMA_GOALS.get(scenario.name, "paper")
    return rec


def format_output_table(records):
    """The "beyond the paper" table: ours (output feedback) / paper / exact derivatives, and
    the output loop's chattering of u on the sigma line (and of u^(k) where a loop has
    control integrators, :func:`law_columns`)."""
    law_head, law_cells = law_columns(records)
    lines = [f"{'case':<19} {'tau':>6} {'j':>2} {'output fb':>10} {'paper':>9} {'/paper':>8} "
             f"{'exact der.':>10} {'/exact':>7} {'TV(u)/s':>9} {'|u|=alph':>8}{law_head}  goal"]
    for rec in records:
        for (j, o), (met, goal, _) in zip(enumerate(rec["ours"]), goal_checks(rec)):
            p = rec["paper"][j] if rec["paper"] else None
            e = rec["exact"][j]
            rp = o / p if p else None
            re_ = rec["exact_ratio"][j]
            goal = f"{'met' if met else 'MISSED'} ({goal})"
            lines.append(f"{rec['case']:<19} {format_tau(rec['tau']):>6} {j:>2} {o:>10.3e} "
                         f"{(f'{p:.2e}' if p else '-'):>9} {(f'{rp:.3g}' if rp else '-'):>8} "
                         f"{e:>10.3e} {(f'{re_:.3g}' if re_ else '-'):>7} "
                         f"{chattering_columns(rec, j)}{law_cells(rec, j)}  {goal}")
    return "\n".join(lines)


# --- beyond the paper: the implicit law beside the explicit one ------------------------------

#: The implicit-law rows of ``hosm reproduce``: (implicit scenario, tau, the explicit twin's
#: row as (case, kind) of :class:`hosm.reproduce.Row`). The twins are the same loops with
#: ``law_discretization = 0``: chain4, car3-output fed the exact derivatives
#: (:func:`exact_variant`), the two output-feedback loops, car4 (one control integrator), and
#: for car3-implicit-rk4 (the car integrated by RK4) the scenario itself with the explicit
#: law (:func:`explicit_variant`).
IMPLICIT_ROWS = [("chain4-implicit", 1e-2, ("chain4", "paper")),
                 ("chain4-implicit", 1e-4, ("chain4", "paper")),
                 ("car3-implicit", 1e-3, ("car3-output", "exact")),
                 ("car3-implicit", 2e-5, ("car3-output", "exact")),
                 ("car3-implicit-rk4", 1e-3, ("car3-implicit-rk4", "explicit")),
                 ("car3-implicit-rk4", 2e-5, ("car3-implicit-rk4", "explicit")),
                 ("chain4-implicit-output", 1e-2, ("chain4-output", "output")),
                 ("chain4-implicit-output", 1e-4, ("chain4-output", "output")),
                 ("car3-implicit-output", 1e-3, ("car3-output", "output")),
                 ("car3-implicit-output", 2e-5, ("car3-output", "output")),
                 ("car4-implicit", 1e-4, ("car4", "paper"))]
#: The goal of an implicit row's sigma line (issue 29): sup |sigma| at least this factor below
#: the explicit twin's (100 for chain4's exact-derivative loop, 10 for the others); each
#: sigma^(j), j >= 1, no worse than the twin's (factor 1). car4-implicit, for which the issue
#: sets no accuracy goal (its aim is u''s chattering), is held to no worse on sigma too.
IMPLICIT_SIGMA_GOALS = {"chain4-implicit": 100.0, "car4-implicit": 1.0}
IMPLICIT_SIGMA_GOAL = 10.0
#: where the implicit rows that miss a goal are explained (the Euler car's floor)
IMPLICIT_DOC = "docs/design/implicit-law.md"


def explicit_variant(scenario):
    """The same loop with the explicit law: ``law_discretization = 0`` in every controller
    that has it set, nothing else changed. ``input_gain`` stays: the explicit law does not
    read it, and a differentiator fed the known input (``input_gain != 0``) stays the same
    differentiator.

    Parameters
    ----------
    scenario : hosm.scenario.Scenario
        A scenario with the implicit law (``law_discretization = 1`` in some component).
    """
    from dataclasses import replace

    from hosm_core.errors import ScenarioError
    params = {k: dict(v) for k, v in scenario.parameters.items()}
    implicit = [inst for inst, p in params.items() if p.get("law_discretization", 0)]
    if not implicit:
        raise ScenarioError(f"scenario {scenario.name}: no component has law_discretization "
                            "= 1: expected a scenario of the implicit law for its explicit twin")
    for inst in implicit:
        params[inst]["law_discretization"] = 0
    return replace(scenario, parameters=params).validate()


def plant_integration(scenario):
    """How the scenario's plants are stepped, from their ``solver`` parameter (the choice's
    name in the model's interface table, e.g. ``explicit Euler``, ``classical RK4``, with
    ``x N`` for ``substeps = N > 1``); ``"exact"`` where no component has one (the integrator
    chain is stepped exactly under the zero-order hold).

    Parameters
    ----------
    scenario : hosm.scenario.Scenario
    """
    out = []
    for inst, variables in scenario.variables().items():
        var = variables.get("solver")
        if var is None:
            continue
        params = scenario.parameters.get(inst, {})
        value = int(params.get("solver", var.start))
        names = dict(c.split(": ", 1) for c in var.description.split("; ") if ": " in c)
        name = names.get(str(value), f"solver {value}").split(" (")[0]
        sub = int(params.get("substeps", 1))
        out.append(name + (f" x{sub}" if sub > 1 else ""))
    return ", ".join(out) or "exact"


def implicit_record(scenario, ours, explicit, seconds, convergence, chattering,
                    explicit_chattering, explicit_case):
    """:func:`case_record` of an implicit-law row plus ``explicit_case``, ``explicit`` (the
    explicit twin's sups), ``explicit_over_implicit`` (explicit / implicit, per sigma^(j);
    above 1: the implicit law is more accurate), ``explicit_chattering``, ``plant`` (how the
    plant is stepped, :func:`plant_integration`) and ``sigma_goal_factor`` (the factor the
    sigma line must reach, :data:`IMPLICIT_SIGMA_GOALS`)."""
    rec = case_record(scenario, ours, seconds, convergence, chattering)
    rec["explicit_case"] = explicit_case
    rec["explicit"] = list(explicit)
    rec["explicit_over_implicit"] = [e / o if o else None for e, o in zip(explicit, ours)]
    rec["explicit_chattering"] = dict(explicit_chattering) if explicit_chattering else None
    rec["plant"] = plant_integration(scenario)
    rec["sigma_goal_factor"] = IMPLICIT_SIGMA_GOALS.get(scenario.name, IMPLICIT_SIGMA_GOAL)
    return rec


def implicit_goal_checks(rec):
    """Each figure's goal of one implicit row: j = 0 explicit / implicit >= the row's
    ``sigma_goal_factor``, j >= 1 >= 1 (no worse than the twin); ``(met, goal)`` per j.

    Parameters
    ----------
    rec : dict
        An :func:`implicit_record` record.
    """
    out = []
    for j, q in enumerate(rec["explicit_over_implicit"]):
        goal = rec.get("sigma_goal_factor", IMPLICIT_SIGMA_GOAL) if j == 0 else 1.0
        met = q is not None and math.isfinite(q) and q >= goal
        out.append((met, f">= {goal:g}x"))
    return out


def format_implicit_table(records):
    """The implicit law's table: per case, tau and j the explicit twin's sup, the implicit
    one's and explicit / implicit with its goal (:func:`implicit_goal_checks`); on the sigma
    line the chattering of u of both (TV(u) per second, the share of the window's steps at
    abs(u) = alpha) and how the plant is stepped, and with control integrators on the sigma'
    line the same chattering figures of the law's output u^(k), marked ``u^(k)``; then one
    line per missed goal, pointing to where the reason is measured (:data:`IMPLICIT_DOC`)."""
    w = max([8] + [len(rec["case"]) for rec in records])
    pw = max([5] + [len(rec.get("plant", "")) for rec in records])
    lines = [f"{'case':<{w}} {'tau':>8} {'j':>2} {'explicit':>10} {'implicit':>10} "
             f"{'expl/impl':>9} {'goal':<16}   "
             f"{'TV(u)/s expl -> impl   |u|=alpha expl -> impl':<49}  {'plant':<{pw}}  window"]
    missed = []
    for rec in records:
        ce, ci = rec.get("explicit_chattering"), rec.get("chattering")
        le, li = ((c or {}).get("law_output") for c in (ce, ci))
        shown = {0: (ce, ci, "")}
        if le and li:
            shown[1] = (le, li, f" u^({li['k']})")
        for j, ((e, o), (met, goal)) in enumerate(zip(zip(rec["explicit"], rec["ours"]),
                                                      implicit_goal_checks(rec))):
            q = rec["explicit_over_implicit"][j]
            a, b, mark = shown.get(j, (None, None, ""))
            chat = (f"{a['tv_per_s']:>9.3g} -> {b['tv_per_s']:<9.3g} "
                    f"{100 * a['saturated_share']:>9.1f}% -> "
                    + f"{100 * b['saturated_share']:.1f}%{mark}".ljust(12) if a and b
                    else f"{'':<49}")
            plant = rec.get("plant", "") if j == 0 else ""
            verdict_ = f"{'met' if met else 'MISSED'} ({goal})"
            lines.append(f"{rec['case']:<{w}} {format_tau(rec['tau']):>8} {j:>2} {e:>10.3e} "
                         f"{o:>10.3e} {(f'{q:.3g}' if q is not None else '-'):>9} "
                         f"{verdict_:<16}   {chat}  {plant:<{pw}}  "
                         f"[{rec['window'][0]:g}, {rec['window'][1]:g}]")
            if not met:
                missed.append(f"  - {rec['case']} tau={rec['tau']:g} ({rec.get('plant', '?')} "
                              f"plant): sup |{_sigma_name(j)}| explicit / implicit = "
                              + (f"{q:.3g}" if q is not None else "-") + f" (goal {goal})")
    if missed:
        lines.append(f"Implicit-law goals missed (the reasons measured in {IMPLICIT_DOC}):")
        lines += missed
    return "\n".join(lines)


# --- the verdict: what the run found ----------------------------------------------------------

def _sigma_name(j):
    return "sigma" + "'" * j


def worst_ratio(records):
    """(factor, record, j) of the figure farthest from the paper: the largest of r and 1/r
    over every ratio; None without a paper figure.

    Parameters
    ----------
    records : list of dict
        :func:`case_record` records.
    """
    worst = None
    for rec in records:
        for j, r in enumerate(rec["ratio"] or ()):
            if r is None or not math.isfinite(r) or r <= 0:
                factor = math.inf
            else:
                factor = max(r, 1 / r)
            if worst is None or factor > worst[0]:
                worst = (factor, rec, j)
    return worst


def goal_checks(rec):
    """Each figure's goal of one output-feedback record, as its row says it
    (:data:`SIGMA_GOALS`): j = 0 sup |sigma| <= paper / 10 (``sigma_goal = "paper"``) or <=
    1.5 x the exact-derivative loop (``"exact"``); each j >= 1 sup |sigma^(j)| <= 1.5 x the
    exact-derivative loop. One ``(met, goal, reason)`` per j, the reason ('' when met) in the
    words of :func:`verdict`; :func:`format_output_table` and :func:`misses` both read it.

    Parameters
    ----------
    rec : dict
        An :func:`output_record` record.
    """
    out = []
    for j, o in enumerate(rec["ours"]):
        if j == 0 and rec.get("sigma_goal", "paper") == "paper":
            p = rec["paper"][0] if rec["paper"] else None
            met = bool(rec["goals"]["sigma_10x_below_paper"])
            how = f"{o / p:.3g}x the paper" if p else "no paper figure"
            out.append((met, f"<= paper/{SIGMA_GOAL:g}",
                        "" if met else f"sup |sigma| = {o:.3g} is {how} (goal <= paper / "
                                       f"{SIGMA_GOAL:g})"))
            continue
        r = rec["exact_ratio"][j]
        met = r is not None and math.isfinite(r) and r <= DERIVATIVE_GOAL
        how = f"{r:.3g}x" if r is not None else "not comparable to"
        out.append((met, f"<= {DERIVATIVE_GOAL:g} exact",
                    "" if met else f"sup |{_sigma_name(j)}| is {how} the exact-derivative "
                                   f"loop's (goal <= {DERIVATIVE_GOAL:g}x)"))
    return out


def misses(beyond):
    """One short reason per output-feedback goal missed, and the number of goals: each
    row's goals as :func:`goal_checks` states them (the sigma row's own goal, paper / 10 or
    1.5 x the exact loop; 1.5 x the exact loop for each derivative), the ones
    :func:`format_output_table` flags MISSED.

    Parameters
    ----------
    beyond : list of dict
        :func:`output_record` records.
    """
    reasons, goals = [], 0
    for rec in beyond:
        where = f"{rec['case']} tau={rec['tau']:g}"
        for met, _, reason in goal_checks(rec):
            goals += 1
            if not met:
                reasons.append(f"{where}: {reason}")
    return reasons, goals


#: where the reasons of the missed output-feedback goals are measured and explained
LIMITATIONS = "docs/limitations.md"


def verdict(records, beyond, implicit=()):
    """The closing lines of ``hosm reproduce`` and whether the paper's table holds. The last
    line separates the claim (the paper's table, within :data:`FACTOR`) from our further
    goals beyond the paper (the output-feedback rows, and the implicit-law rows), which do not
    decide the exit status.

    Parameters
    ----------
    records : list of dict
        The paper rows (:func:`case_record`).
    beyond : list of dict
        The output-feedback rows (:func:`output_record`).
    implicit : list of dict
        The implicit-law rows (:func:`implicit_record`); their goals are those of
        :func:`implicit_goal_checks`, the misses listed under their table.

    Returns
    -------
    lines : list of str
        Whether every figure is within :data:`FACTOR` of the paper (yes/no, the worst ratio),
        the output-feedback goals met or missed with the count, each miss with its reason,
        and the one-line verdict.
    ok : bool
        Every paper figure within the factor (True when no row has a paper figure).
    """
    lines, last = [], []
    with_paper = [r for r in records if r["paper"]]
    ok = all(r["ok"] for r in with_paper)
    if with_paper:
        figures = sum(len(r["ratio"]) for r in with_paper)
        within_ = sum(within([x]) for r in with_paper for x in r["ratio"])
        factor, rec, j = worst_ratio(with_paper)
        lines.append(f"The paper's table within {FACTOR:g}x: {'yes' if ok else 'NO'} "
                     f"({figures} figures in {len(with_paper)} rows; worst: {rec['case']} "
                     f"tau={rec['tau']:g} sup |{_sigma_name(j)}| {rec['ratio'][j]:.3g}x the "
                     f"paper's, a factor of {factor:.3g})")
        last.append(f"the paper's claim {'HOLDS' if ok else 'does NOT hold'} "
                    f"({within_} of {figures} figures within {FACTOR:g}x)")
    elif records:
        lines.append("No row has a paper figure: no verdict on the paper's table")
    if beyond:
        reasons, goals = misses(beyond)
        lines.append(f"Output-feedback goals: {goals - len(reasons)} of {goals} met, "
                     f"{len(reasons)} missed" + (":" if reasons else ""))
        lines += [f"  - {x}" for x in reasons]
        last.append(f"our further goals beyond the paper (sigma alone fed back): "
                    f"{goals - len(reasons)} of {goals} met"
                    + (f", {len(reasons)} missed, the reasons measured in {LIMITATIONS}"
                       if reasons else ""))
    if implicit:
        checks = [met for rec in implicit for met, _ in implicit_goal_checks(rec)]
        met = sum(checks)
        lines.append(f"Implicit-law goals: {met} of {len(checks)} met, {len(checks) - met} "
                     "missed" + (" (listed under its table)" if met < len(checks) else ""))
        last.append(f"the implicit law's goals: {met} of {len(checks)} met"
                    + (f", {len(checks) - met} missed, the reasons measured in {IMPLICIT_DOC}"
                       if met < len(checks) else ""))
    if last:
        lines.append("Verdict: " + "; ".join(last))
    return lines, ok
