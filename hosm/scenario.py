"""Scenarios as data: TOML files that name the FMUs, connections, parameters, tau, horizon,
measurement window and the paper's reported figures; the same scenario runs through the FMUs
(:mod:`hosm.master`) or in process (:mod:`hosm_core.closed_loop`).

A component is one of the project's models (``model = "KinematicCar"``: its FMU comes from the
build folder of the chosen backend, its variables from its interface table) or any FMI 2.0
co-simulation FMU named by its file (``fmu = "msd/MassSpringDamper.fmu"``, relative to the
scenario file's folder or absolute; ``model``, if given beside it, must be the FMU's
modelName). A user's FMU is checked against its own modelDescription (:mod:`hosm.userfmu`)
and runs through the FMUs only: it has no in-process twin.
"""
import copy
import math
import sys
import tomllib
from dataclasses import dataclass, field, replace
from importlib import resources
from pathlib import Path

import numpy as np

from hosm_core.closed_loop import check_ordering, simulate, step_count
from hosm_core.errors import HosmError, ParameterError, ScenarioError
from hosm_core.interface import check_value, parse_value
from hosm_core.metrics import Monitor
from hosm_core.validation import one_of

from . import models as _models
from .chattering import (chattering, control_of, law_output_of,  # noqa: F401 (the run's figures)
                         monitored_controls)
from . import userfmu
from .builder import DEFAULT_DEST as DEFAULT_BUILD_DIR  # noqa: F401 (the commands' default)
from .system import check_system, model_variables

#: the names ``--set`` and ``--grid`` take besides INSTANCE.PARAMETER
TOP_LEVEL = ("tau", "stop", "window", "ordering")
#: the keys of a scenario file: at its top level (those of :data:`REQUIRED` must be there), in
#: a ``[components.INSTANCE]`` table, a ``[[paper]]`` entry and the ``[tuning]`` table
FILE_KEYS = ("name", "description", "tau", "stop", "window", "ordering", "order", "metrics",
             "connections", "components", "paper", "record", "converged_below", "tuning")
REQUIRED = ("tau", "stop", "window", "metrics", "components")
COMPONENT_KEYS = ("model", "fmu", "parameters")
PAPER_KEYS = ("tau", "values")
TUNING_KEYS = ("C", "Km", "KM", "margin", "C_alpha", "input_gain")
TUNING_REQUIRED = ("C", "Km", "KM")
#: ``differentiator_gain = "rule"``: L follows alpha by the tuning rule (:func:`rule_gain`)
RULE = "rule"
#: converged: abs(sigma) below this band from a time no later than the window's start to the
#: end (:func:`convergence`), unless the scenario's ``converged_below`` says otherwise
DEFAULT_CONVERGED_BELOW = 1e-2
#: outputs of the project's models recorded for the figures beside the metrics
FIGURE_OUTPUTS = ("u", "x", "y", "theta")


@dataclass(frozen=True)
class Scenario:
    """One closed loop, as read from a scenario file.

    Attributes
    ----------
    name, description : str
        The scenario's name and what it is.
    tau, stop : float
        The communication step and the horizon [s].
    window : (float, float)
        The interval of the accuracy sups [s].
    ordering : str
        ``"gauss-seidel"`` or ``"jacobi"``.
    order : tuple of str
        The Gauss-Seidel stepping order of the instances.
    metrics : tuple of str
        ``"inst.var"`` of sigma, sigma', ... (the accuracy table).
    connections : tuple
        ``(src, src_var, dst, dst_var)``.
    models : dict
        Instance -> model name (FMU name).
    parameters : dict
        Instance -> {parameter: value}.
    paper : tuple
        The paper's figures, ``((tau, (values...)), ...)``.
    extra_record : tuple of str
        More ``"inst.var"`` to record for the figures.
    source : str
        The file it was read from.
    overrides : tuple
        The overrides applied (:meth:`with_overrides`).
    fmu_files : dict
        Instance -> absolute path of a user's FMU (``fmu = ...`` in the file); the other
        instances are the project's models.
    converged_below : float
        The band of :func:`convergence`, in sigma's units.
    tuning : dict
        The plant's bounds of the ``[tuning]`` table (``C``, ``Km``, ``KM``, ``margin``), or
        empty.
    rule_gains : tuple of str
        The controller instances whose ``differentiator_gain`` follows alpha by the tuning
        rule (``differentiator_gain = "rule"`` in the file, :meth:`rule_gain`).
    """

    name: str
    description: str
    tau: float
    stop: float
    window: tuple
    ordering: str
    order: tuple
    metrics: tuple               # "inst.var" of sigma, sigma', ... (the accuracy table)
    connections: tuple           # (src, src_var, dst, dst_var)
    models: dict                 # instance -> model name (FMU name)
    parameters: dict             # instance -> {parameter: value}
    paper: tuple = ()            # ((tau, (values...)), ...)
    extra_record: tuple = ()     # more "inst.var" to record for the figures
    source: str = ""
    overrides: tuple = field(default=())
    fmu_files: dict = field(default_factory=dict)   # instance -> absolute path (user FMUs)
    converged_below: float = DEFAULT_CONVERGED_BELOW
    tuning: dict = field(default_factory=dict)      # the plant's bounds: C, Km, KM, margin
    rule_gains: tuple = ()       # instances whose differentiator_gain follows the rule

    # -- derived ---------------------------------------------------------------------------
    def is_ours(self, inst):
        """Whether ``inst`` is one of the project's models (not a user's FMU file).

        Parameters
        ----------
        inst : str
            An instance name of the scenario.
        """
        return inst not in self.fmu_files

    def own_models(self):
        """The sorted names of the project's models among the scenario's instances (the FMUs
        that ``hosm build`` makes for it; none for a user's FMU)."""
        return sorted({m for i, m in self.models.items() if self.is_ours(i)})

    def variables(self):
        """``{instance: {name: variable}}``: the interface tables of our models, the
        modelDescription of a user's FMU."""
        ours = model_variables({i: m for i, m in self.models.items() if self.is_ours(i)})
        return {i: ours[i] if self.is_ours(i) else userfmu.variables(self.fmu_files[i])
                for i in self.models}

    def labels(self):
        """instance -> how messages name its model ("model KinematicCar", "FMU
        MassSpringDamper (/path/MassSpringDamper.fmu)")."""
        return {i: f"model {m}" if self.is_ours(i) else f"FMU {m} ({self.fmu_files[i]})"
                for i, m in self.models.items()}

    def units(self):
        """``{"inst.var": unit}`` of every variable that declares one."""
        out = {}
        for inst, vs in self.variables().items():
            for name, v in vs.items():
                u = v.unit if self.is_ours(inst) else userfmu.unit(v)
                if u:
                    out[f"{inst}.{name}"] = u
        return out

    @property
    def record(self):
        """The metrics, the ``record`` entries, and the outputs the figures need: u, x, y,
        theta of our models, every Real output of a user's FMU; with control integrators the
        controller's ``law_output`` (u^(k), :func:`hosm.chattering.law_output_of`)."""
        names = list(self.metrics) + [n for n in self.extra_record if n not in self.metrics]
        for inst, model in self.models.items():
            if self.is_ours(inst):
                wanted = [v for v in _models.component(model).OUTPUTS
                          if v in FIGURE_OUTPUTS]
            else:
                wanted = [n for n, v in userfmu.variables(self.fmu_files[inst]).items()
                          if v.causality == "output" and v.type == "Real"]
            names += [f"{inst}.{v}" for v in wanted if f"{inst}.{v}" not in names]
        law = law_output_of(self)
        if law is not None and law[0] not in names:
            names.append(law[0])
        return [tuple(n.split(".", 1)) for n in names]

    def paper_values(self, tau=None):
        """The paper's figures at ``tau`` (default: the scenario's), or None.

        Parameters
        ----------
        tau : float, optional
            The step (default: the scenario's).
        """
        tau = self.tau if tau is None else tau
        for t, values in self.paper:
            if math.isclose(t, tau, rel_tol=1e-9):
                return values
        return None

    def fmus(self, build_dir=None, backend="python", fmi=2):
        """instance -> path of its FMU; ``backend`` python or native, ``fmi`` 2 or 3
        (native only) (:mod:`hosm.backends`).

        Parameters
        ----------
        build_dir : str or Path, optional
            The build folder (default: the checkout's ``build/``).
        backend : str
            ``"python"`` or ``"native"``.
        fmi : int
            2 or 3 (3: native only).
        """
        from .backends import fmu_dir
        build_dir = fmu_dir(build_dir, backend, fmi)
        return {inst: self.fmu_files.get(inst) or str(build_dir / f"{model}.fmu")
                for inst, model in self.models.items()}

    def components(self):
        """The in-process components of the same loop (hosm_core only); ScenarioError for a
        user's FMU, which has none."""
        for inst, path in self.fmu_files.items():
            raise ScenarioError(f"scenario {self.name}: instance '{inst}' is the FMU {path}: "
                                "in process runs the project's components only, and a user's "
                                "FMU has none: run it through the FMUs (without --in-process)")
        return self.check_parameters()

    def check_parameters(self):
        """Construct the in-process components of our models (which checks every parameter
        value, one line for the first bad one) and return them; a user's FMU checks its own
        values when it runs."""
        return {inst: _models.component(model)(**self.parameters[inst])
                for inst, model in self.models.items() if self.is_ours(inst)}

    def user_fmus(self):
        """instance -> path of each user's FMU (empty for the project's scenarios)."""
        return dict(self.fmu_files)

    def rule_gain(self, inst, parameters=None):
        """The differentiator gain L of controller ``inst`` by the tuning rule at its alpha
        and r (:func:`hosm.tuning.suggest`, the rule of ``hosm tune``, on the bounds
        of the ``[tuning]`` table): ``L = margin (C + C_alpha |alpha| + K_M |alpha|)``, or
        with the table's ``input_gain = g_n`` (the nominal gain the controller feeds with its
        applied control into its differentiator, docs/design/known-input.md)
        ``L = margin (C + C_alpha |alpha| + max(K_M - g_n, g_n - K_m) |alpha|)``, the bound of
        the unknown part only. The rule takes ``g_n`` from the table, not from the
        controller's ``input_gain`` parameter: ``--set controller.input_gain=...`` changes
        what is fed and keeps ``L`` as tuned for the table's nominal ``g_n``.

        Parameters
        ----------
        inst : str
            A HosmController instance.
        parameters : dict, optional
            Its parameters (default: the scenario's).
        """
        from .tuning import suggest
        known = _models.component(self.models[inst]).PARAMETERS
        p = {**known, **(self.parameters[inst] if parameters is None else parameters)}
        t = self.tuning
        try:
            return suggest(p["r"], t["C"], t["Km"], t["KM"], alpha=p["alpha"],
                           **{k: t[k] for k in ("margin", "C_alpha", "input_gain")
                              if k in t})["L"]
        except ParameterError as e:
            raise ScenarioError(f"scenario {self.name}: {inst}.differentiator_gain = "
                                f"{RULE!r}: {e}") from None

    # -- overrides -------------------------------------------------------------------------
    def check_name(self, name, where):
        """The default value of parameter ``INSTANCE.PARAMETER`` (it gives the type), or None
        for a top-level name (tau, stop, ordering, window); ScenarioError, prefixed by
        ``where``, for anything else.

        Parameters
        ----------
        name : str
            ``instance.variable``.
        where : str
            What names it, for the message.
        """
        if "." in name:
            inst, par = name.split(".", 1)
            if inst not in self.models:
                raise ScenarioError(f"{where}: unknown instance '{inst}' in scenario "
                                    f"{self.name}: {one_of(self.models, inst)}")
            known = (_models.component(self.models[inst]).PARAMETERS
                     if self.is_ours(inst) else userfmu.parameters(self.fmu_files[inst]))
            if par not in known:
                raise ScenarioError(f"{where}: unknown parameter '{par}' of {inst} "
                                    f"({self.models[inst]}): {one_of(sorted(known), par)}")
            return known[par]
        if name not in TOP_LEVEL:
            raise ScenarioError(f"{where}: unknown name '{name}': {one_of(TOP_LEVEL, name)}, "
                                "or INSTANCE.PARAMETER")
        return None

    def with_overrides(self, tau=None, stop=None, sets=(), converged_below=None):
        """A copy with ``tau``, ``stop``, ``converged_below`` and ``NAME=VALUE`` overrides
        applied.

        NAME is ``instance.parameter`` (for example ``controller.alpha``) or one of
        tau, stop, ordering, window (``window=10:12``).

        Parameters
        ----------
        tau, stop : float, optional
            A new communication step and horizon [s].
        sets : sequence of str
            ``NAME=VALUE`` overrides (``tau``, ``stop``, ``ordering``, ``window=START:END`` or
            ``INSTANCE.PARAMETER``).
        converged_below : float, optional
            A new band of :func:`convergence` (> 0, in sigma's units).
        """
        params = copy.deepcopy(dict(self.parameters))
        changes = {}
        for item in sets:
            if "=" not in item:
                raise ScenarioError(f"--set {item!r}: expected NAME=VALUE, e.g. controller.alpha=30")
            name, value = (x.strip() for x in item.split("=", 1))
            default = self.check_name(name, f"--set {item!r}")
            if default is None:
                changes[name] = value
            else:
                inst, par = name.split(".", 1)
                params[inst][par] = _parse_like(value, default, item)
        explicit = {name.split("=", 1)[0].strip() for name in sets}
        rule_gains = tuple(i for i in self.rule_gains
                           if f"{i}.differentiator_gain" not in explicit)
        for inst in rule_gains:
            params[inst]["differentiator_gain"] = self.rule_gain(inst, params[inst])
        if tau is not None:
            changes["tau"] = tau
        if stop is not None:
            changes["stop"] = stop
        new = {}
        if converged_below is not None:
            new["converged_below"] = _positive(converged_below, "--converged-below")
        for key, value in changes.items():
            if key == "window":
                new["window"] = _window(value, item="window")
            elif key == "ordering":
                new["ordering"] = check_ordering(value)
            else:
                new[key] = _float(value, key)
        s = replace(self, parameters=params, overrides=self.overrides + tuple(sets),
                    rule_gains=rule_gains, **new)
        s.validate()
        return s

    def validate(self):
        """Check times and names; raise ScenarioError / ParameterError with one clear line."""
        step_count(self.tau, self.stop)
        lo, hi = self.window
        if not 0 <= lo < hi <= self.stop + 1e-12:
            raise ScenarioError(f"window = [{lo}, {hi}]: expected 0 <= start < end <= stop = "
                                f"{self.stop}")
        system = check_system(self.variables(), self.connections,
                              self.parameters, self.record, self.order,
                              where=f"scenario {self.name}: ", models=self.labels())
        self._check_values(system)
        for m in self.metrics:  # in the record, so known; a figure of merit is an output
            inst, var = m.split(".", 1)
            if system.variables[inst][var].causality != "output":
                raise ScenarioError(f"scenario {self.name}: metric '{m}' is a "
                                    f"{system.variables[inst][var].causality}: expected an "
                                    f"output of {self.models[inst]}")
        return self

    def _check_values(self, system):
        """Every value set on our models against its interface table's rule, before any FMU
        is built, extracted or instantiated: ParameterError (MeasurementError for an input)
        in one line naming ``instance.variable``, the value and what is allowed
        (``controller.alpha = nan: expected a finite nonzero number``). The rules that relate
        parameters are the models' own, met when the components start. A user's FMU checks
        its values itself when it runs."""
        for inst, values in system.start_values.items():
            if self.is_ours(inst):
                for name, value in values.items():
                    check_value(system.variables[inst][name], value, f"{inst}.{name}")


def _float(value, name):
    if isinstance(value, bool):
        raise ScenarioError(f"{name} = {value!r}: expected a number")
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise ScenarioError(f"{name} = {value!r}: expected a number") from None
    if not math.isfinite(v):
        raise ScenarioError(f"{name} = {value!r}: expected a finite number")
    return v


def _ordering(value, where):
    try:
        return check_ordering(value)
    except HosmError as e:
        raise ScenarioError(f"{where}{e}") from None


def _positive(value, name):
    v = _float(value, name)
    if not v > 0:
        raise ScenarioError(f"{name} = {value!r}: expected a number > 0")
    return v


def _window(value, item):
    if isinstance(value, str):
        parts = value.replace(",", ":").split(":")
    elif isinstance(value, (list, tuple)):
        parts = list(value)
    else:
        raise ScenarioError(f"{item} = {value!r}: expected [START, END]")
    if len(parts) != 2:
        raise ScenarioError(f"{item} = {value!r}: expected START:END")
    return (_float(parts[0], f"{item} start"), _float(parts[1], f"{item} end"))


def _parse_like(text, default, item):
    """Parse ``text`` as the type of the parameter's default (bool, int or float), with the
    one typed-value parser, :func:`hosm_core.interface.parse_value`."""
    try:
        return parse_value(text, type(default), "--set " + item.split("=", 1)[0].strip())
    except ParameterError as e:
        raise ScenarioError(str(e)) from None


def available():
    """Names of the scenarios shipped with the package."""
    return sorted(p.name[:-5] for p in resources.files("hosm.scenarios").iterdir()
                  if p.name.endswith(".toml"))


def find(name):
    """The TOML text of a scenario and where it was read from, before any check.

    Parameters
    ----------
    name : str
        A scenario shipped with the package or a ``.toml`` path (as for :func:`load`).

    Returns
    -------
    tuple of str
        (text, source): the file's text and its path.

    Raises
    ------
    ScenarioError
        No such shipped scenario, or no such file.
    """
    path = Path(name)
    if path.suffix == ".toml":
        if not path.is_file():
            raise ScenarioError(f"scenario file {name!r} does not exist: expected a path to a "
                                f".toml file or one of {', '.join(available())}")
        return path.read_text(), str(path)
    res = resources.files("hosm.scenarios") / f"{name}.toml"
    if not res.is_file():
        raise ScenarioError(f"unknown scenario {name!r}: expected one of "
                            f"{', '.join(available())} or a path to a .toml file")
    return res.read_text(), str(res)


def load(name):
    """Load a shipped scenario by name, or a scenario file by path.

    Parameters
    ----------
    name : str
        A scenario shipped with the package (``chain4``, ``car3``, ...) or a ``.toml`` path
        (a component's relative ``fmu`` path is read from the file's folder).
    """
    text, source = find(name)
    return loads(text, source)


def _check_keys(table, allowed, where, required=()):
    """``table`` if it is a TOML table whose keys are among ``allowed`` and hold every one of
    ``required``; ScenarioError naming the first unknown key (with the nearest allowed one)
    or the first missing one.

    Parameters
    ----------
    table : object
        What the file holds there.
    allowed, required : sequence of str
        The keys allowed there, and those that must be there.
    where : str
        The message's prefix ("scenario file F: ", "... [[paper]] entry 2: ").
    """
    if not isinstance(table, dict):
        raise ScenarioError(f"{where}expected a table (keys {', '.join(allowed)}), got "
                            f"{table!r}")
    for key in table:
        if key not in allowed:
            raise ScenarioError(f"{where}unknown key {key!r}: {one_of(allowed, key)}")
    for key in required:
        if key not in table:
            raise ScenarioError(f"{where}missing key {key!r}: expected "
                                f"{', '.join(required)} (and optionally "
                                f"{', '.join(k for k in allowed if k not in required)})")
    return table


def _component(inst, c, source, base_dir):
    """(model name, path of a user's FMU or None) of one ``[components.INST]`` table."""
    where = f"scenario file {source}: instance '{inst}': "
    if not isinstance(c, dict):
        raise ScenarioError(f"{where}expected a table with model = ... or fmu = ...")
    _check_keys(c, COMPONENT_KEYS, where)
    if "fmu" in c:
        path = userfmu.resolve(c["fmu"], base_dir, where)
        name = userfmu.describe(path, where).modelName
        if "model" in c and c["model"] != name:
            raise ScenarioError(f"{where}model = {c['model']!r} but the FMU {path} is model "
                                f"{name!r}: expected the FMU's modelName (or no model key)")
        return name, str(path)
    if "model" not in c:
        raise ScenarioError(f"{where}expected model = one of "
                            f"{', '.join(_models.names())}, or fmu = the path of "
                            "an FMU file")
    if c["model"] not in _models.names():
        raise ScenarioError(f"{where}model {c['model']!r}: "
                            f"{one_of(_models.names(), c['model'])}, or fmu = the "
                            "path of your own FMU file (relative to the scenario file)")
    return c["model"], None


def _names(value, key, where):
    """A list of ``"instance.variable"`` strings (``metrics``, ``record``, ``order``'s
    instances when ``key`` is order)."""
    if not isinstance(value, list) or not all(isinstance(v, str) for v in value):
        raise ScenarioError(f"{where}{key} = {value!r}: expected a list of strings")
    if key != "order":
        for v in value:
            if "." not in v:
                raise ScenarioError(f"{where}{key} entry {v!r}: expected INSTANCE.VARIABLE")
    return tuple(value)


def _connections(value, where):
    """``connections = [["src.var", "dst.var"], ...]`` as ``(src, var, dst, var)`` tuples."""
    out = []
    for c in value if isinstance(value, list) else [value]:
        if (not isinstance(c, list) or len(c) != 2
                or not all(isinstance(x, str) and "." in x for x in c)):
            raise ScenarioError(f"{where}connection {c!r}: expected a pair "
                                '["SOURCE.OUTPUT", "TARGET.INPUT"]')
        s, sv = c[0].split(".", 1)
        t, tv = c[1].split(".", 1)
        out.append((s, sv, t, tv))
    return tuple(out)


def _paper(entries, where):
    """``[[paper]]`` entries as ``((tau, (values, ...)), ...)``."""
    if not isinstance(entries, list):
        raise ScenarioError(f"{where}paper = {entries!r}: expected [[paper]] entries with "
                            f"{', '.join(PAPER_KEYS)}")
    out = []
    for k, e in enumerate(entries, 1):
        at = f"{where}[[paper]] entry {k}: "
        _check_keys(e, PAPER_KEYS, at, PAPER_KEYS)
        if not isinstance(e["values"], list):
            raise ScenarioError(f"{at}values = {e['values']!r}: expected a list of numbers")
        out.append((_float(e["tau"], f"{at}tau"),
                    tuple(_float(v, f"{at}values entry") for v in e["values"])))
    return tuple(out)


def _tuning(table, where):
    """The ``[tuning]`` table (the plant's bounds, :data:`TUNING_KEYS`) as floats."""
    at = f"{where}[tuning]: "
    _check_keys(table, TUNING_KEYS, at, TUNING_REQUIRED)
    return {k: _float(v, f"{at}{k}") for k, v in table.items()}


def _parameters(inst, model, c, files, tuning, where):
    """The start values of one component, checked against its model's parameters (a user's
    FMU: by :meth:`Scenario.validate`), and whether its ``differentiator_gain`` is
    ``"rule"``."""
    params = c.get("parameters", {})
    if not isinstance(params, dict):
        raise ScenarioError(f"{where}instance '{inst}': parameters = {params!r}: expected a "
                            "table { NAME = VALUE, ... }")
    params = dict(params)
    if inst in files:   # checked against the FMU's modelDescription by validate()
        return params, False
    known = _models.component(model).PARAMETERS
    for key in params:
        if key not in known:
            raise ScenarioError(f"{where}unknown parameter '{inst}.{key}' of {model}: "
                                f"{one_of(sorted(known), key)}")
    rule = params.get("differentiator_gain") == RULE
    if rule and not tuning:
        raise ScenarioError(f"{where}{inst}.differentiator_gain = {RULE!r}: expected a "
                            "[tuning] table with the plant's bounds C, Km, KM (hosm tune)")
    return params, rule


def loads(text, source="<scenario>", base_dir=None):
    """A scenario from the text of its TOML file.

    Every key is checked before anything runs: an unknown key at the top level
    (:data:`FILE_KEYS`), in a component (:data:`COMPONENT_KEYS`), a ``[[paper]]`` entry
    (:data:`PAPER_KEYS`) or the ``[tuning]`` table (:data:`TUNING_KEYS`) is named with the
    allowed keys and the nearest of them; a missing required key is named as missing.

    Parameters
    ----------
    text : str
        The TOML text.
    source : str
        Where it comes from: names it in messages and gives its default name.
    base_dir : str or Path, optional
        The folder a component's relative ``fmu`` path is read from (default: the folder of
        ``source``).

    Returns
    -------
    Scenario
        Validated (:meth:`Scenario.validate`).
    """
    base_dir = Path(source).parent if base_dir is None else Path(base_dir)
    where = f"scenario file {source}: "
    try:
        d = tomllib.loads(text)
    except tomllib.TOMLDecodeError as e:
        raise ScenarioError(f"{where}{e}") from None
    _check_keys(d, FILE_KEYS, where, REQUIRED)
    if not isinstance(d["components"], dict) or not d["components"]:
        raise ScenarioError(f"{where}components = {d['components']!r}: expected "
                            "[components.INSTANCE] tables")
    tuning = _tuning(d["tuning"], where) if "tuning" in d else {}
    models, files, params, rule_gains = {}, {}, {}, []
    for inst, c in d["components"].items():
        models[inst], path = _component(inst, c, source, base_dir)
        if path:
            files[inst] = path
        params[inst], rule = _parameters(inst, models[inst], c, files, tuning, where)
        if rule:
            rule_gains.append(inst)
    for key in ("name", "description", "ordering"):
        if key in d and not isinstance(d[key], str):
            raise ScenarioError(f"{where}{key} = {d[key]!r}: expected a string")
    s = Scenario(
        name=d.get("name", Path(source).stem),
        description=d.get("description", "").strip(),
        tau=_float(d["tau"], f"{where}tau"), stop=_float(d["stop"], f"{where}stop"),
        window=_window(d["window"], f"{where}window"),
        ordering=_ordering(d.get("ordering", "gauss-seidel"), where),
        order=_names(d.get("order", list(models)), "order", where),
        metrics=_names(d["metrics"], "metrics", where),
        connections=_connections(d.get("connections", []), where),
        models=models, parameters=params,
        paper=_paper(d.get("paper", []), where),
        extra_record=_names(d.get("record", []), "record", where),
        source=source, fmu_files=files,
        converged_below=_positive(d.get("converged_below", DEFAULT_CONVERGED_BELOW),
                                  f"{where}converged_below"),
        tuning=tuning, rule_gains=tuple(rule_gains))
    for inst in s.rule_gains:
        s.parameters[inst]["differentiator_gain"] = s.rule_gain(inst)
    return s.validate()


# --- running ------------------------------------------------------------------------------

def monitor(scenario):
    """A :class:`hosm_core.metrics.Monitor` of the scenario's metrics over its window: pass
    it to :func:`run_fmus` / :func:`run_in_process`, then to :func:`accuracy` and
    :func:`sigma_convergence_time` (the figures of every step, whatever is recorded).

    Parameters
    ----------
    scenario : Scenario
        The scenario.
    """
    return Monitor(scenario.metrics, scenario.window, controls=monitored_controls(scenario))


def run_fmus(scenario, build_dir=None, record_every=1, progress=None, logging_on=True,
             monitor=None, backend="python", fmi=2):
    """Co-simulate the scenario through its FMUs (``hosm.master``), those of ``backend``
    and FMI version ``fmi``.

    Parameters
    ----------
    scenario : Scenario
        The scenario.
    build_dir : str or Path, optional
        The build folder (default: the checkout's ``build/``).
    record_every : int
        Keep every k-th communication point.
    progress : callable, optional
        Called as ``progress(steps_done)``.
    logging_on : bool
        The FMUs' logging.
    monitor : hosm_core.metrics.Monitor, optional
        Fed after every step.
    backend : str
        ``"python"`` or ``"native"``.
    fmi : int
        2 or 3 (3: native only).
    """
    from .master import cosimulate
    return cosimulate(scenario.fmus(build_dir, backend, fmi), scenario.connections, scenario.tau,
                      scenario.stop, start_values=scenario.parameters,
                      ordering=scenario.ordering, order=scenario.order,
                      record=scenario.record, record_every=record_every,
                      logging_on=logging_on, progress=progress, monitor=monitor)


def run_in_process(scenario, record_every=1, monitor=None, progress=None):
    """The same loop with the models' components (hosm_core), no FMUs.

    Parameters
    ----------
    scenario : Scenario
        The scenario.
    record_every : int
        Keep every k-th communication point.
    monitor : hosm_core.metrics.Monitor, optional
        Fed after every step.
    progress : callable, optional
        Called as ``progress(steps_done)``.
    """
    return simulate(scenario.components(), scenario.connections, scenario.tau, scenario.stop,
                    ordering=scenario.ordering, order=scenario.order,
                    record=scenario.record, record_every=record_every, monitor=monitor,
                    progress=progress)


def _monitored(result, scenario):
    """The monitor of a run, or one fed offline with a full record (the same definitions)."""
    if isinstance(result, Monitor):
        return result
    m = Monitor(scenario.metrics, scenario.window)
    m.add(result["time"], np.column_stack([result[n] for n in scenario.metrics]))
    return m


def accuracy(result, scenario):
    """sup |sigma^(j)| over the scenario's window, j = 0.. (the metrics in order).

    ``result`` is the monitor of the run (:func:`monitor`) or a record of every step.

    Parameters
    ----------
    result : numpy.ndarray or hosm_core.metrics.Monitor
        A run's record, or the monitor fed during it.
    scenario : Scenario
        The scenario it ran.
    """
    return _monitored(result, scenario).sups()


def sigma_convergence_time(result, scenario, threshold=None):
    """First time after which |sigma| stays below ``threshold`` (default: 10x its sup over
    the window); None if it never does. ``result`` as in :func:`accuracy`.

    Parameters
    ----------
    result : numpy.ndarray or hosm_core.metrics.Monitor
        A run's record, or its monitor.
    scenario : Scenario
        The scenario it ran.
    threshold : float, optional
        The band (default: 10 times the window's sup of sigma; when sigma is exactly 0 over
        the window, the smallest normal double, so that the time is the one after which
        sigma stays exactly 0).
    """
    m = _monitored(result, scenario)
    name = scenario.metrics[0]
    if threshold is None:
        threshold = 10.0 * m.sup(name) or sys.float_info.min
    return m.convergence_time(name, threshold)


def convergence(result, scenario, threshold=None):
    """Whether the loop converged, and when: the rule of ``hosm sweep``'s ``conv`` column
    and of ``hosm run``'s verdict. Converged means every sup of the window finite and
    abs(sigma) below ``threshold`` from a time t_c no later than the window's start up to the
    end of the horizon.

    Parameters
    ----------
    result : numpy.ndarray or hosm_core.metrics.Monitor
        A run's record, or its monitor (as in :func:`accuracy`).
    scenario : Scenario
        The scenario it ran.
    threshold : float, optional
        The band, in sigma's units (default: the scenario's ``converged_below``, 1e-2 when
        the file gives none).

    Returns
    -------
    converged : bool
    t_c : float or None
        The first time after which abs(sigma) stays below the band (None: it does not stay
        there to the end); a t_c after the window's start is not converged.
    """
    threshold = scenario.converged_below if threshold is None else threshold
    finite = all(math.isfinite(v) for v in accuracy(result, scenario))
    t_c = sigma_convergence_time(result, scenario, threshold=threshold)
    return bool(finite and t_c is not None and t_c <= scenario.window[0]), t_c
