"""Figures (matplotlib, PNG) for a co-simulation result, like the paper's Fig. 1.

Works from the structured result (as written to CSV) and, when known, the run's record
(:func:`hosm.report.case_record`: the metrics, the window, the paper's figures and ours) and
the variables' units; ``hosm run`` writes both into ``summary.json`` beside the CSV, so
``hosm plot`` draws the same figures later. The car's path y = g(x) is recovered as
y - sigma at the car's own positions.

- ``trajectory.png`` (car): the trajectory (x, y) and the path;
- ``sigma.png``: |sigma^(j)|(t) on a log scale, one panel per j, the measurement window
  shaded, the paper's figure and our sup over the window marked;
- ``control.png``: the steering angle theta(t) (car), the control u(t) over the run, with
  control integrators the law's output u^(k)(t) (the controller's ``law_output``), and a
  last panel of u, or of u^(k) when there are integrators, zoomed on the end of the window,
  where it chatters.
"""
import functools
import json
import re
from pathlib import Path

import numpy as np
from matplotlib.figure import Figure   # not pyplot: no GUI backend, no global figure list

#: units the project's controller gives its output, meaning "whatever the plant's input is"
_GENERIC = ("", "u", "1")
_ZOOM_SAMPLES = 80  # recorded samples in the zoom panel of u


def _sigma_columns(names):
    """{j: column} for the columns named <inst>.sigma and <inst>.sigma_d<j> of one plant."""
    out = {}
    for n in names:
        inst, _, var = n.partition(".")
        if var == "sigma":
            out[0] = n
        elif var.startswith("sigma_d") and var[7:].isdigit():
            out[int(var[7:])] = n
    return dict(sorted(out.items()))


def _find(names, var):
    return next((n for n in names if n.partition(".")[2] == var), None)


#: a power named by a parameter in a unit of ours: the chain's ``x/s^n``
_POWER = re.compile(r"\^([A-Za-z_]\w*)")


def _power(match, values):
    value = values.get(match.group(1))
    ok = isinstance(value, int) and not isinstance(value, bool)
    return f"^{value}" if ok else match.group(0)


def units_of(scenario):
    """``{"inst.var": unit}`` for the figures: the declared units, a power named by an
    integer parameter read from it (the chain's ``x/s^n`` at n = 4: ``x/s^4``), and for an
    output of ours without a unit of its own (the controller's u) the unit of the input it
    drives.

    Parameters
    ----------
    scenario : hosm.scenario.Scenario
    """
    from . import models
    units = scenario.units()
    for name, unit in units.items():
        inst = name.split(".", 1)[0]
        if "^" in unit and scenario.is_ours(inst):
            values = {**models.component(scenario.models[inst]).PARAMETERS,
                      **scenario.parameters[inst]}
            units[name] = _POWER.sub(functools.partial(_power, values=values), unit)
    for si, sv, di, dv in scenario.connections:
        src, dst = f"{si}.{sv}", f"{di}.{dv}"
        if (scenario.is_ours(si) and units.get(src, "") in _GENERIC
                and units.get(dst, "") not in _GENERIC):
            units[src] = units[dst]
    return units


def _label(text, unit):
    return f"{text} [{unit}]" if unit and unit not in _GENERIC else text


def _save(fig, path):
    fig.savefig(path, dpi=120, bbox_inches="tight")
    return path


def _trajectory(result, x, y, sigma, out_dir, title):
    fig = Figure(figsize=(7, 3.5))
    ax = fig.subplots()
    ax.plot(result[x], result[y] - result[sigma], "k--", lw=1, label="path y = g(x)")
    ax.plot(result[x], result[y], lw=1.2, label="car (x, y)")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.set_title(f"{title}: trajectory")
    ax.legend(loc="upper left", bbox_to_anchor=(1.01, 1.0), fontsize=8)
    return _save(fig, out_dir / "trajectory.png")


def _sigma(result, columns, out_dir, title, window, paper, sups, units):
    t = result["time"]
    fig = Figure(figsize=(8, 1.9 * len(columns) + 0.8))
    axes = fig.subplots(len(columns), 1, sharex=True, squeeze=False)
    for ax, (j, col) in zip(axes[:, 0], columns.items()):
        v = np.abs(result[col])
        positive = v[v > 0]
        ax.semilogy(t, np.where(v > 0, v, np.nan), lw=0.6, color="C0", label="ours")
        if positive.size:
            ax.set_ylim(max(positive.min(), positive.max() * 1e-14), positive.max() * 3)
        if window:
            ax.axvspan(*window, color="0.85", zorder=0,
                       label=f"window [{window[0]:g}, {window[1]:g}] s")
        if sups and j < len(sups) and sups[j]:
            ax.hlines(sups[j], *(window or (t[0], t[-1])), colors="C0", linestyles=":",
                      label=f"our sup {sups[j]:.3g}")
        if paper and j < len(paper) and paper[j]:
            ax.axhline(paper[j], color="C3", ls="--", lw=1, label=f"paper {paper[j]:.3g}")
        name = col.partition(".")[2]
        text = f"|sigma^({j})|" if name.startswith("sigma") else f"|{name}|"
        ax.set_ylabel(_label(text, units.get(col)), fontsize=8)
        ax.grid(True, which="major", alpha=0.3)
        ax.legend(loc="upper left", bbox_to_anchor=(1.01, 1.0), fontsize=7)
    axes[-1, 0].set_xlabel("t [s]")
    axes[0, 0].set_title(f"{title}: sliding variables, sup over the shaded window")
    return _save(fig, out_dir / "sigma.png")


def _zoom(t, window):
    """The interval of the zoom panel: the last recorded samples of the window (or the run)."""
    end = window[1] if window else t[-1]
    dt = float(np.median(np.diff(t))) if len(t) > 1 else 1.0
    start = max(end - _ZOOM_SAMPLES * dt, window[0] if window else t[0])
    return start, end


def control_panels(result, theta, u, law):
    """The panels of control.png, top down, as ``(column, zoomed)``: theta (car), u over the
    run, the law's output u^(k) (column ``law``) over the run when it differs from u (control
    integrators; with k = 0 it is u itself), and a zoom of the signal that chatters: u^(k) when
    shown, else u."""
    if law and u and np.array_equal(result[law], result[u]):
        law = None
    runs = [(c, False) for c in (theta, u, law) if c]
    zoomed = law or u
    return runs + ([(zoomed, True)] if zoomed else [])


def _control(result, theta, u, out_dir, title, window, units, every, law=None, k=None):
    t = result["time"]
    law_name = f"law output u^({k})" if k else "law output u^(k)"
    panels = control_panels(result, theta, u, law)
    law = law if any(c == law for c, _ in panels) else None
    names = {theta: "steering angle theta", u: "control u", law: law_name}
    fig = Figure(figsize=(8, 2.3 * len(panels) + 0.6))
    axes = fig.subplots(len(panels), 1, squeeze=False)
    for ax, (col, zoomed) in zip(axes[:, 0], panels):
        color = "C0" if col == theta else "C2" if col == law else "C1"
        if zoomed:
            lo, hi = _zoom(t, window)
            sel = (t >= lo) & (t <= hi)
            ax.step(t[sel], result[col][sel], where="post", lw=0.8, color=color)
            ax.set_title(f"{names[col].split()[-1]} zoomed on [{lo:g}, {hi:g}] s, held over "
                         "each step" + (f" (every {every} steps recorded)" if every > 1 else ""),
                         fontsize=8)
        else:
            ax.plot(t, result[col], lw=0.5, color=color)
            if window:
                ax.axvspan(*window, color="0.9", zorder=0)
        ax.set_ylabel(_label(names[col], None if col == law else units.get(col)), fontsize=8)
        ax.grid(True, alpha=0.3)
        ax.set_xlabel("t [s]", fontsize=8)
    shown = [f"{names[c]}(t)" for c, zoomed in panels if not zoomed]
    axes[0, 0].set_title(f"{title}: " + (" and ".join(shown) if len(shown) < 3 else
                                         ", ".join(shown[:-1]) + " and " + shown[-1]))
    fig.tight_layout()
    return _save(fig, out_dir / "control.png")


def make_figures(result, out_dir, title="", nonzero_only=True, record=None, units=None):
    """Write the figures for ``result`` into ``out_dir``; return their paths.

    Parameters
    ----------
    result : numpy structured array
        ``time`` and ``"inst.var"`` columns.
    out_dir : str or Path
        Where the PNGs go.
    title : str
        The figures' title.
    nonzero_only : bool
        Leave out sigma columns that are zero throughout.
    record : dict, optional
        A case record (:func:`hosm.report.case_record`): the metrics (``signals``), the
        window, the paper's figures and ours (``ours``). Without it the sigma columns are
        found by name (``<inst>.sigma``, ``<inst>.sigma_d<j>``).
    units : dict, optional
        ``"inst.var"`` -> unit.
    """
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    names = [n for n in result.dtype.names if n != "time"]
    record, units = record or {}, units or {}
    t = result["time"]
    paths = []
    signals = [c for c in record.get("signals") or () if c in names]
    sig = dict(enumerate(signals)) if signals else _sigma_columns(names)
    x, y = _find(names, "x"), _find(names, "y")
    if x and y and 0 in sig and sig[0].partition(".")[2] == "sigma":
        paths.append(_trajectory(result, x, y, sig[0], out_dir, title))
    shown = {j: c for j, c in sig.items() if not nonzero_only or np.any(result[c])}
    window = tuple(record["window"]) if record.get("window") else None
    if shown:
        paths.append(_sigma(result, shown, out_dir, title, window, record.get("paper"),
                            record.get("ours"), units))
    u, theta = _find(names, "u"), _find(names, "theta")
    if u or theta:
        every = 1
        if len(t) > 1 and record.get("tau"):
            every = max(1, round((t[1] - t[0]) / record["tau"]))
        law = _find(names, "law_output")
        k = ((record.get("chattering") or {}).get("law_output") or {}).get("k")
        paths.append(_control(result, theta, u, out_dir, title, window, units, every, law, k))
    return paths


def write_run(scenario, result, record, out_dir, csv_rows=None):
    """What ``hosm run`` writes into ``out_dir``: ``result.csv`` (at most ``csv_rows`` rows,
    50 000 by default, decimated evenly), the figures, ``summary.json`` (the record and the
    units). Returns (the CSV's row spacing in steps of tau, the paths).

    Parameters
    ----------
    scenario : hosm.scenario.Scenario
    result : numpy structured array
        The run's record.
    record : dict
        Its case record (:func:`hosm.report.case_record`).
    out_dir : str or Path
    csv_rows : int, optional
    """
    from fmpy.util import write_csv
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    step = max(1, -(-len(result) // (csv_rows or 50_000)))
    write_csv(str(out_dir / "result.csv"), result[::step])
    units = units_of(scenario)
    figs = make_figures(result[::step], out_dir, title=f"{scenario.name}, tau = "
                        f"{scenario.tau:g} s", record=record, units=units)
    (out_dir / "summary.json").write_text(json.dumps({**record, "units": units}, indent=2))
    every = step
    if len(result) > 1:
        every *= round((result["time"][1] - result["time"][0]) / scenario.tau)
    return every, [out_dir / "result.csv", out_dir / "summary.json", *figs]
