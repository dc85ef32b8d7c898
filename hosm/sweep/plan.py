"""The plan of a sweep: parse --grid / --perturb, the points and their ids (see
:mod:`hosm.sweep`)."""
import hashlib
import itertools
import json
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from hosm_core.errors import HosmError
from hosm_core.interface import parse_value

from ..scenario import DEFAULT_CONVERGED_BELOW  # noqa: F401 (the band's one default)

RESULTS = "results.jsonl"
CONTROLLER_MODEL = "HosmController"
TOP_LEVEL_FLOAT = ("tau", "stop")


class SweepError(HosmError, ValueError):
    """A sweep specification is malformed (unknown name, empty grid, bad range, ...)."""


class SchedulerError(HosmError, ConnectionError):
    """The Dask scheduler cannot be reached, or went away during the sweep."""


# --- the points --------------------------------------------------------------------------

@dataclass(frozen=True)
class Point:
    """One co-simulation of the sweep: the scenario with ``overrides`` applied.

    Attributes
    ----------
    id : str
        The stable id (:func:`point_id`).
    overrides : tuple
        ``((NAME, value), ...)``: grid names first, then perturbed names.
    sample : int or None
        The Monte Carlo sample index (None without ``--samples``).
    """

    id: str
    overrides: tuple          # ((NAME, value), ...): grid names first, then perturbed names
    sample: int = None        # Monte Carlo sample index, None without --samples

    @property
    def sets(self):
        """The overrides as ``NAME=VALUE`` strings for :meth:`Scenario.with_overrides`."""
        return [f"{n}={override_text(v)}" for n, v in self.overrides]

    def label(self, skip=()):
        """``name=value, ...`` of the overrides not in ``skip``, every value in full (``-``
        when none is left).

        Parameters
        ----------
        skip : iterable of str
            Names left out.
        """
        return ", ".join(f"{n}={override_text(v)}" for n, v in self.overrides
                         if n not in skip) or "-"


@dataclass
class Plan:
    """A validated sweep: the base scenario and every point, in order.

    Attributes
    ----------
    scenario : hosm.scenario.Scenario
        The base scenario, without the overrides.
    scenario_text : str
        The scenario file, shipped to the workers as is.
    points : list of Point
        Every point, in order.
    grid : dict
        NAME -> [values], in the order given.
    perturb : dict
        NAME -> (low, high).
    samples, seed : int
        Monte Carlo draws per grid point, and their seed.
    threshold : float
        The convergence threshold.
    """

    scenario: object          # hosm.scenario.Scenario, without the overrides
    scenario_text: str        # the scenario file, shipped to the workers as is
    points: list
    grid: dict                # NAME -> [values], in the order given
    perturb: dict             # NAME -> (low, high)
    samples: int
    seed: int
    threshold: float

    @property
    def is_tau_sweep(self):
        return len(self.grid.get("tau", ())) >= 2

    @property
    def is_monte_carlo(self):
        return self.samples > 0


def override_text(value):
    """A point's override value as ``--set`` writes it (true/false, a float's repr).

    Parameters
    ----------
    value : bool or int or float or str
        The value.
    """
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, float):
        return repr(value)
    return str(value)


def _split_assignment(item, flag, example):
    if "=" not in item:
        raise SweepError(f"{flag} {item!r}: expected NAME={example}")
    name, rhs = (x.strip() for x in item.split("=", 1))
    if not name:
        raise SweepError(f"{flag} {item!r}: expected NAME={example}")
    return name, rhs


def _check_name(scenario, name, flag):
    """Raise SweepError unless NAME is something Scenario.with_overrides accepts; return the
    default value that gives its type (None for a top-level name)."""
    from hosm_core.errors import ScenarioError
    try:
        return scenario.check_name(name, f"{flag} {name}")
    except ScenarioError as e:
        raise SweepError(str(e)) from None


def _canonical(name, text, default, flag):
    """VALUE of ``NAME=VALUE`` parsed as its parameter's type (float, int, bool; window as
    "start:end"; ordering by its full name), so that equal values give equal ids."""
    from hosm_core.closed_loop import check_ordering
    where = f"{flag} {name}={text}"

    def number(value):
        try:
            v = float(value)
        except ValueError:
            raise SweepError(f"{where}: expected a number") from None
        if not math.isfinite(v):
            raise SweepError(f"{where}: expected a finite number")
        return v

    if name in TOP_LEVEL_FLOAT:
        return number(text)
    if name == "window":
        parts = text.split(":")
        if len(parts) != 2:
            raise SweepError(f"{where}: expected START:END, e.g. window=10:12")
        lo, hi = (number(part) for part in parts)
        return f"{lo!r}:{hi!r}"
    if name == "ordering":
        try:
            return check_ordering(text)
        except HosmError as e:
            raise SweepError(f"{where}: {e}") from None
    if isinstance(default, bool) or isinstance(default, int):
        try:  # the one typed-value parser
            return parse_value(text, type(default), f"{flag} {name}")
        except HosmError as e:
            raise SweepError(str(e)) from None
    return number(text)


def parse_grid(scenario, items, flags=()):
    """``["NAME=V1,V2,...", ...]`` -> {NAME: [values]} (canonical values, in order).

    Parameters
    ----------
    scenario : hosm.scenario.Scenario
        The base scenario (names are checked against it).
    items : sequence of str
        The ``--grid`` values.
    flags : sequence of str
        The option of each item, for the messages (default ``--grid``); an item of
        ``--set`` holds one value.
    """
    grid, given = {}, {}
    flags = list(flags) + ["--grid"] * (len(items or ()) - len(flags))
    for item, flag in zip(items or (), flags):
        one = flag == "--set"
        name, rhs = _split_assignment(item, flag, "VALUE" if one else "V1,V2,...")
        default = _check_name(scenario, name, flag)
        texts = [t.strip() for t in rhs.split(",")]
        if one and len(texts) != 1:
            raise SweepError(f"--set {item!r}: expected one value (several: --grid "
                             f"{name}={rhs})")
        if not rhs or any(not t for t in texts):
            raise SweepError(f"{flag} {item!r}: expected NAME={'VALUE' if one else 'V1,V2,...'}"
                             " with at least one value and no empty ones")
        if name in grid:
            twice = ("given twice: expected each NAME once" if given[name] == flag else
                     f"both in {given[name]} and {flag}: expected it in one")
            raise SweepError(f"{flag} {name}: {twice}")
        values = [_canonical(name, t, default, flag) for t in texts]
        seen = set()
        for t, v in zip(texts, values):
            if v in seen:
                raise SweepError(f"{flag} {item!r}: value {t} appears twice")
            seen.add(v)
        grid[name], given[name] = values, flag
    return grid


def parse_perturb(scenario, items):
    """``["NAME=LOW:HIGH", ...]`` -> {NAME: (low, high)}; NAME a real parameter.

    Parameters
    ----------
    scenario : hosm.scenario.Scenario
        The base scenario.
    items : sequence of str
        The ``--perturb`` values.
    """
    perturb = {}
    for item in items or ():
        name, rhs = _split_assignment(item, "--perturb", "LOW:HIGH")
        default = _check_name(scenario, name, "--perturb")
        if "." not in name or isinstance(default, (bool, int)):
            raise SweepError(f"--perturb {name}: expected a real INSTANCE.PARAMETER (a float "
                             "such as plant.x0_0 or controller.alpha)")
        parts = rhs.split(":")
        if len(parts) != 2 or not all(p.strip() for p in parts):
            raise SweepError(f"--perturb {item!r}: expected NAME=LOW:HIGH, e.g. "
                             "plant.x0_0=0.5:1.5")
        low, high = (_canonical(name, p.strip(), 0.0, "--perturb") for p in parts)
        if not low < high:
            raise SweepError(f"--perturb {item!r}: expected LOW < HIGH, got {low:g} >= "
                             f"{high:g}")
        if name in perturb:
            raise SweepError(f"--perturb {name}: given twice: expected each NAME once")
        perturb[name] = (low, high)
    return perturb


def point_id(scenario_name, scenario_text, threshold, overrides):
    """The stable id of a point (see the module docstring).

    Parameters
    ----------
    scenario_name : str
        The scenario's name.
    scenario_text : str
        Its file's contents.
    threshold : float
        The convergence threshold.
    overrides : sequence of (str, value)
        The point's overrides.
    """
    key = json.dumps({"scenario": scenario_name,
                      "scenario_sha256": hashlib.sha256(scenario_text.encode()).hexdigest(),
                      "threshold": float(threshold),
                      "overrides": sorted([n, v] for n, v in overrides)}, sort_keys=True)
    return hashlib.sha256(key.encode()).hexdigest()[:16]


def plan(scenario, grid=(), samples=0, perturb=(), seed=0, converged_below=None, sets=()):
    """Validate a sweep and list its points.

    Parameters
    ----------
    scenario : str
        A shipped scenario name (chain4, car3, car4) or a path to a scenario .toml.
    grid : sequence of str
        ``NAME=V1,V2,...``; NAME as for :meth:`hosm.scenario.Scenario.with_overrides`
        (tau, stop, window, ordering or INSTANCE.PARAMETER).
    samples : int
        Monte Carlo samples per grid point (0: none); needs ``perturb``.
    perturb : sequence of str
        ``INSTANCE.PARAMETER=LOW:HIGH``, drawn uniformly; the same draws for every grid point.
    seed : int
        Seed of ``numpy.random.default_rng``.
    converged_below : float, optional
        The convergence threshold eps on ``|sigma|`` (units of sigma), > 0 (default: the
        scenario's ``converged_below``, :data:`hosm.scenario.DEFAULT_CONVERGED_BELOW` when
        it gives none).
    sets : sequence of str
        ``NAME=VALUE``: the same value at every point (``hosm sweep --set``; a grid of one
        value, listed before the grids).

    Returns
    -------
    Plan

    Raises
    ------
    SweepError
        An unknown name, an empty grid, a bad range, a point the scenario rejects.
    """
    from .. import scenario as sc
    base = sc.load(scenario)
    text = Path(base.source).read_text()
    id_text = text + "".join(  # a rebuilt user FMU is another sweep
        f"\n# fmu {inst} sha256 {hashlib.sha256(Path(path).read_bytes()).hexdigest()}"
        for inst, path in sorted(base.user_fmus().items()))
    g = parse_grid(base, [*(sets or ()), *(grid or ())], flags=["--set"] * len(sets or ()))
    p = parse_perturb(base, perturb)
    samples = int(samples or 0)
    if samples < 0:
        raise SweepError(f"--samples {samples}: expected a count >= 0")
    if int(seed) < 0:
        raise SweepError(f"--seed {seed}: expected an integer >= 0")
    if samples and not p:
        raise SweepError(f"--samples {samples}: expected at least one --perturb NAME=LOW:HIGH")
    if p and not samples:
        raise SweepError("--perturb needs --samples N (N >= 1)")
    both = sorted(set(g) & set(p))
    if both:
        raise SweepError(f"{both[0]} is both in --grid and --perturb: expected it in one")
    if not g and not samples:
        raise SweepError("nothing to sweep: expected at least one --grid NAME=V1,V2,... or "
                         "--samples N --perturb NAME=LOW:HIGH")
    if converged_below is None:
        converged_below = base.converged_below
    try:
        threshold = float(converged_below)
    except (TypeError, ValueError):
        threshold = math.nan
    if not (math.isfinite(threshold) and threshold > 0):
        raise SweepError(f"--converged-below {converged_below!r}: expected a number > 0")

    draws = None
    if samples:
        rng = np.random.default_rng(int(seed))
        lows = np.array([lo for lo, _ in p.values()])
        highs = np.array([hi for _, hi in p.values()])
        draws = rng.uniform(lows, highs, size=(samples, len(p)))
    points, seen = [], set()
    names = list(g)
    for combo in itertools.product(*(g[n] for n in names)):
        for k in range(samples) if samples else [None]:
            overrides = tuple(zip(names, combo))
            if k is not None:
                overrides += tuple((n, float(v)) for n, v in zip(p, draws[k]))
            pid = point_id(base.name, id_text, threshold, overrides)
            if pid in seen:      # two identical draws: one run
                continue
            seen.add(pid)
            point = Point(pid, overrides, k)
            check_point(base, point)
            points.append(point)
    return Plan(base, text, points, g, p, samples, int(seed), threshold)


def check_point(base, point):
    """The scenario must accept the point's overrides and build its components.

    Parameters
    ----------
    base : hosm.scenario.Scenario
        The sweep's scenario.
    point : Point
        The point whose overrides are checked (SweepError naming it otherwise).
    """
    try:
        s = base.with_overrides(sets=point.sets)
        s.check_parameters()
    except HosmError as e:
        msg = str(e)
        if msg.startswith("--set "):          # with_overrides names its own flag
            msg = msg.split(": ", 1)[-1]
        raise SweepError(f"point {point.label()}: {msg}") from None


def gain_notes(plan_):
    """One line for each controller whose alpha the sweep changes while its differentiator's
    L is in use: L follows alpha by the tuning rule (``differentiator_gain = "rule"``), or L
    stays fixed, at the scenario's value (tuned for one alpha; the rule's L grows with it) or
    at the one value the sweep gives it (``--set``). Nothing when the sweep varies L too.

    Parameters
    ----------
    plan_ : Plan
        The sweep's plan.

    Returns
    -------
    list of str
    """
    from .. import models
    s, lines = plan_.scenario, []
    changed = {**{n: v for n, v in plan_.grid.items()}, **plan_.perturb}
    for inst, model in s.models.items():
        if model != CONTROLLER_MODEL or not s.is_ours(inst):
            continue
        p = {**models.component(model).PARAMETERS, **s.parameters[inst]}
        alpha, gain = f"{inst}.alpha", f"{inst}.differentiator_gain"
        given = plan_.grid.get(gain)     # one value (--set): L fixed all the same
        if (alpha not in changed or gain in plan_.perturb or (given and len(given) > 1)
                or p["derivative_source"] != 0 or p["differentiator"] not in (1, 2)):
            continue
        if given:
            lines.append(f"note: {alpha} changes while {gain} stays L = {given[0]:g} at every "
                         "point (the tuning rule's L = 2 (C + K_M alpha) grows with alpha)")
        elif inst in s.rule_gains:
            t = s.tuning
            lines.append(f"{gain} follows {alpha} by the tuning rule: L = "
                         f"{t.get('margin', 2.0):g} (C + K_M |alpha|), C = {t['C']:g}, "
                         f"K_M = {t['KM']:g} ([tuning] of the scenario)")
        else:
            lines.append(f"note: {alpha} changes while {gain} stays L = "
                         f"{p['differentiator_gain']:g}, the scenario's value for alpha = "
                         f"{p['alpha']:g} (the tuning rule's L = 2 (C + K_M alpha) grows with "
                         f"alpha): to make L follow it, write differentiator_gain = \"rule\" "
                         "and a [tuning] table with the plant's C, Km, KM in the scenario")
    return lines
