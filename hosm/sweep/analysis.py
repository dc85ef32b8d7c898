"""Analysis of a sweep's rows: slopes against tau, Monte Carlo statistics, the table, the
figures (see :mod:`hosm.sweep`)."""
import json

import numpy as np


from ..report import law_columns
from .plan import RESULTS, override_text


# --- figures of merit --------------------------------------------------------------------

def tau_slopes(plan_, rows):
    """Least-squares log-log slopes of sup |sigma^(j)| against tau, beside Levant's r - j.

    One fit per group of points that differ in tau only. Returns a list of dicts with keys
    group, j, slope (None with fewer than 2 usable taus), expected (r - j), taus, sups.

    Parameters
    ----------
    plan_ : hosm.sweep.plan.Plan
        The sweep's plan.
    rows : dict
        Point id -> result row.
    """
    from hosm_core.metrics import loglog_slope
    groups = {}
    for p in plan_.points:
        row = rows.get(p.id)
        if row is None or row["status"] != "ok" or row["sup"] is None:
            continue
        key = p.label(skip=("tau",))
        groups.setdefault(key, []).append((dict(p.overrides)["tau"], row))
    fits = []
    for key, items in groups.items():
        items.sort(key=lambda x: x[0])
        r = items[0][1]["r"]
        for j in range(len(items[0][1]["sup"])):
            pairs = [(tau, row["sup"][j]) for tau, row in items
                     if row["sup"][j] is not None and row["sup"][j] > 0]
            taus = [t for t, _ in pairs]
            sups = [s for _, s in pairs]
            slope = loglog_slope(taus, sups) if len(set(taus)) >= 2 else None
            fits.append(dict(group=key, j=j, slope=slope,
                             expected=None if r is None else r - j, taus=taus, sups=sups))
    return fits


def monte_carlo(plan_, rows):
    """Fraction converged and convergence-time statistics per grid point.

    Returns a list of dicts with keys group, runs, ok, converged, fraction, times (the
    convergence times of the converged runs, sorted) and min/median/p90/max of them.

    Parameters
    ----------
    plan_ : hosm.sweep.plan.Plan
        The sweep's plan.
    rows : dict
        Point id -> result row.
    """
    groups = {}
    for p in plan_.points:
        key = p.label(skip=tuple(plan_.perturb))
        groups.setdefault(key, []).append(rows.get(p.id))
    stats = []
    for key, rs in groups.items():
        done = [r for r in rs if r is not None]
        times = sorted(r["convergence_time"] for r in done if r["converged"])
        q = (lambda x, times=times: float(np.quantile(times, x))) if times else (lambda x: None)
        stats.append(dict(group=key, runs=len(rs), finished=len(done),
                          ok=sum(r["status"] == "ok" for r in done), converged=len(times),
                          fraction=len(times) / len(rs) if rs else 0.0, times=times,
                          min=q(0.0), median=q(0.5), p90=q(0.9), max=q(1.0)))
    return stats


def format_rows(plan_, rows, limit=40):
    """The table of runs: one line per point (at most ``limit``), with the sups, the
    chattering of u over the window (TV(u) per second, the share of steps at abs(u) = alpha:
    :func:`hosm.scenario.chattering`), where a point has control integrators the same of the
    law's output u^(k) (:func:`hosm.report.law_columns`), and the convergence.

    Parameters
    ----------
    plan_ : hosm.sweep.plan.Plan
        The sweep's plan.
    rows : dict
        Point id -> result row.
    limit : int
        The most lines.
    """
    names = list(plan_.grid) + list(plan_.perturb)
    shown = plan_.points[:limit]
    width = {n: max([len(n), 10] + [len(override_text(dict(p.overrides)[n])) for p in shown
                                    if n in dict(p.overrides)]) for n in names}
    found = {p.id: rows[p.id] for p in shown if p.id in rows}   # read once each
    law_head, law_cells = law_columns(found.values())
    n_sig = max((len(r["sup"]) for r in found.values() if r.get("sup")), default=0)
    head = (f"{'#':>4}  " + " ".join(f"{n:>{width[n]}}" for n in names)
            + f"  {'status':<6} " + " ".join(f"{f'sigma^({j})':>10}" for j in range(n_sig))
            + f" {'TV(u)/s':>9} {'|u|=alph':>8}{law_head} {'t_conv':>7} conv")
    lines = [head]
    for i, p in enumerate(shown):
        row = found.get(p.id)
        vals = dict(p.overrides)
        cells = " ".join(f"{override_text(vals[n]):>{width[n]}}" for n in names)
        if row is None:
            lines.append(f"{i:>4}  {cells}  {'-':<6}")
            continue
        sup = row["sup"] or [None] * n_sig
        t_c = row["convergence_time"]
        c = row.get("chattering")
        chat = (f" {c['tv_per_s']:>9.3g} {100 * c['saturated_share']:>7.1f}%" if c
                else f" {'-':>9} {'-':>8}") + law_cells(row, 0)
        line = (f"{i:>4}  {cells}  {row['status']:<6} "
                + " ".join(f"{s:>10.3e}" if s is not None else f"{'-':>10}" for s in sup)
                + chat + f" {(f'{t_c:.3f}' if t_c is not None else '-'):>7} "
                + ("yes" if row["converged"] else "no"))
        if row["status"] != "ok":
            line += f"  {row['message']}"
        lines.append(line)
    if len(plan_.points) > limit:
        lines.append(f"... {len(plan_.points) - limit} more rows in {RESULTS}")
    return "\n".join(lines)


def format_slopes(fits):
    """The slopes, one block per setting of the other swept names (its label in full: every
    name and value), one line per j.

    Parameters
    ----------
    fits : list of dict
        What :func:`tau_slopes` returned.

    Returns
    -------
    str
    """
    if all(f["slope"] is None for f in fits):
        return "log-log slopes: fewer than 2 taus finished ok, no slope to fit"
    lines = ["log-log slopes of sup |sigma^(j)| against tau (least squares), beside Levant's "
             "law tau^(r-j), one fit per setting of the other swept names:"]
    groups = {}
    for f in fits:
        groups.setdefault(f["group"], []).append(f)
    for group, items in groups.items():
        taus = sorted({t for f in items for t in f["taus"]}, reverse=True)
        where = "the scenario's settings" if group == "-" else group
        lines.append(f"  {where} (taus {', '.join(f'{t:g}' for t in taus)}):")
        lines.append(f"    {'j':>2} {'slope':>7} {'r-j':>4} {'diff':>6}")
        for f in items:
            s, e = f["slope"], f["expected"]
            d = abs(s - e) if s is not None and e is not None else None
            lines.append(f"    {f['j']:>2} {(f'{s:.3f}' if s is not None else '-'):>7} "
                         f"{(str(e) if e is not None else '-'):>4} "
                         f"{(f'{d:.3f}' if d is not None else '-'):>6}")
    return "\n".join(lines)


def loglog_figure(plan_, fits):
    """The tau sweep's figure: one panel per setting of the other swept names (titled with
    it in full and its slopes), sup |sigma^(j)| against tau in one colour per j with the fit
    (solid) and Levant's tau^(r-j) through the largest tau (dotted); one legend, outside the
    panels. Returns the matplotlib Figure.

    Parameters
    ----------
    plan_ : Plan
    fits : list of dict
        From :func:`tau_slopes`.
    """
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.lines import Line2D
    groups = {}
    for f in fits:
        if f["taus"]:
            groups.setdefault(f["group"], []).append(f)
    n = max(1, len(groups))
    cols = min(3, n)
    rows = -(-n // cols)
    fig, axes = plt.subplots(rows, cols, figsize=(4.2 * cols + 1.8, 3.4 * rows + 0.6),
                             sharex=True, sharey=True, squeeze=False)
    js = sorted({f["j"] for f in fits})
    colour = {j: f"C{k % 10}" for k, j in enumerate(js)}
    for ax, (group, items) in zip(axes.flat, groups.items()):
        slopes = []
        for f in items:
            t, c = np.array(f["taus"]), colour[f["j"]]
            ax.loglog(t, f["sups"], "o", color=c, ms=4)
            if f["slope"] is None:
                continue
            fit = np.polyfit(np.log(t), np.log(f["sups"]), 1)
            ax.loglog(t, np.exp(np.polyval(fit, np.log(t))), "-", color=c, lw=1)
            if f["expected"] is not None:
                k = int(np.argmax(t))
                ax.loglog(t, f["sups"][k] * (t / t[k]) ** f["expected"], ":", color=c, lw=1)
            slopes.append(f"{f['slope']:.2f}" + (f" ({f['expected']})" if f["expected"]
                                                 is not None else ""))
        head = plan_.scenario.name if group == "-" else group.replace(", ", "\n")
        ax.set_title(f"{head}\nslopes {', '.join(slopes)}", fontsize=8)
        ax.grid(True, which="both", alpha=0.3)
    for ax in axes.flat[len(groups):]:
        ax.set_visible(False)
    for ax in axes[-1, :]:
        ax.set_xlabel(r"$\tau$ [s]")
    for ax in axes[:, 0]:
        ax.set_ylabel(r"$\sup\,|\sigma^{(j)}|$ over the window")
    handles = [Line2D([], [], color=colour[j], marker="o", ls="-", label=f"j = {j}")
               for j in js]
    handles += [Line2D([], [], color="k", ls="-", label="least-squares fit (slope)"),
                Line2D([], [], color="k", ls=":", label=r"$\tau^{r-j}$ (Levant), through the "
                                                        "largest tau")]
    fig.suptitle(f"{plan_.scenario.name}: accuracy against tau; slopes (r - j) per panel",
                 fontsize=10)
    fig.tight_layout()
    fig.legend(handles=handles, loc="center left", bbox_to_anchor=(1.0, 0.5), fontsize=8,
               frameon=False)
    return fig


def format_monte_carlo(plan_, stats):
    """The lines printed for a Monte Carlo sweep: the fraction converged and the convergence times
    per group.

    Parameters
    ----------
    plan_ : hosm.sweep.plan.Plan
        The sweep's plan.
    stats : list of dict
        What :func:`monte_carlo` returned.

    Returns
    -------
    str
    """
    ranges = ", ".join(f"{n} in [{lo:g}, {hi:g}]" for n, (lo, hi) in plan_.perturb.items())
    from ..progress import plural
    lines = [f"Monte Carlo: {plural(plan_.samples, 'sample')} (seed {plan_.seed}) of {ranges}; "
             "converged = "
             f"|sigma| < {plan_.threshold:g} from t_c <= {plan_.scenario.window[0]:g} s to the "
             "end"]
    for s in stats:
        head = f"  {s['group']}: " if len(stats) > 1 or s["group"] != "-" else "  "
        t = (f"; t_c [s] min {s['min']:.3f}, median {s['median']:.3f}, 90 % {s['p90']:.3f}, "
             f"max {s['max']:.3f}" if s["times"] else "")
        lines.append(f"{head}{s['converged']}/{s['runs']} converged "
                     f"({100 * s['fraction']:.1f} %), {s['runs'] - s['ok']} not ok{t}")
    return "\n".join(lines)


def write_outputs(report):
    """summary.json and the figures (loglog.png, convergence.png); return their paths.

    Parameters
    ----------
    report : hosm.sweep.execute.SweepReport
        A finished sweep.
    """
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    plan_, out = report.plan, report.out
    out.mkdir(parents=True, exist_ok=True)
    paths = []
    summary = {"scenario": plan_.scenario.name, "points": len(plan_.points),
               "finished": len(report.rows),
               "ok": sum(r["status"] == "ok" for r in report.rows.values()),
               "grid": plan_.grid, "perturb": {k: list(v) for k, v in plan_.perturb.items()},
               "samples": plan_.samples, "seed": plan_.seed, "threshold": plan_.threshold,
               "window": list(plan_.scenario.window)}
    if plan_.is_tau_sweep:
        fits = tau_slopes(plan_, report.rows)
        summary["slopes"] = fits
        fig = loglog_figure(plan_, fits)
        paths.append(out / "loglog.png")
        fig.savefig(paths[-1], dpi=120, bbox_inches="tight")
        plt.close(fig)
    if plan_.is_monte_carlo:
        stats = monte_carlo(plan_, report.rows)
        summary["monte_carlo"] = stats
        fig, ax = plt.subplots(figsize=(6.4, 4.8))
        times = [t for s in stats for t in s["times"]]
        if times:
            ax.hist([s["times"] for s in stats], bins=min(30, max(5, len(times) // 3)),
                    label=[f"{s['group']}: {s['converged']}/{s['runs']}" for s in stats]
                    if len(stats) > 1 else None)
            ax.yaxis.get_major_locator().set_params(integer=True)
        conv = sum(s["converged"] for s in stats)
        runs = sum(s["runs"] for s in stats)
        ax.set_title(f"{plan_.scenario.name}: {conv}/{runs} converged "
                     f"(|sigma| < {plan_.threshold:g} before t = {plan_.scenario.window[0]:g})")
        ax.set_xlabel("convergence time t_c [s]")
        ax.set_ylabel("runs")
        if len(stats) > 1 and times:
            ax.legend(fontsize=8)
        fig.tight_layout()
        paths.append(out / "convergence.png")
        fig.savefig(paths[-1], dpi=120)
        plt.close(fig)
    (out / "summary.json").write_text(json.dumps(summary, indent=2))
    paths.append(out / "summary.json")
    return paths
