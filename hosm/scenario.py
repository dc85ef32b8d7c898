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

from hosm_core import components as core_components
from hosm_core.closed_loop import check_ordering, simulate, step_count
from hosm_core.errors import ParameterError, ScenarioError
from hosm_core.interface import parse_value
from hosm_core.metrics import Monitor

from . import userfmu
from .builder import DEFAULT_DEST as DEFAULT_BUILD_DIR  # noqa: F401 (the commands' default)
from .system import check_system, model_variables

TOP_LEVEL = ("tau", "stop", "window", "ordering")
COMPONENT_KEYS = ("model", "fmu", "parameters")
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
        theta of our models, every Real output of a user's FMU."""
        names = list(self.metrics) + [n for n in self.extra_record if n not in self.metrics]
        for inst, model in self.models.items():
            if self.is_ours(inst):
                wanted = [v for v in core_components.COMPONENTS[model].OUTPUTS
                          if v in FIGURE_OUTPUTS]
            else:
                wanted = [n for n, v in userfmu.variables(self.fmu_files[inst]).items()
                          if v.causality == "output" and v.type == "Real"]
            names += [f"{inst}.{v}" for v in wanted if f"{inst}.{v}" not in names]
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
        return {inst: core_components.COMPONENTS[model](**self.parameters[inst])
                for inst, model in self.models.items() if self.is_ours(inst)}

    def user_fmus(self):
        """instance -> path of each user's FMU (empty for the project's scenarios)."""
        return dict(self.fmu_files)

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
                                    f"{self.name}: expected one of {', '.join(self.models)}")
            known = (core_components.COMPONENTS[self.models[inst]].PARAMETERS
                     if self.is_ours(inst) else userfmu.parameters(self.fmu_files[inst]))
            if par not in known:
                raise ScenarioError(f"{where}: unknown parameter '{par}' of {inst} "
                                    f"({self.models[inst]}): expected one of "
                                    f"{', '.join(sorted(known))}")
            return known[par]
        if name not in TOP_LEVEL:
            raise ScenarioError(f"{where}: unknown name '{name}': expected "
                                f"INSTANCE.PARAMETER or one of {', '.join(TOP_LEVEL)}")
        return None

    def with_overrides(self, tau=None, stop=None, sets=()):
        """A copy with ``tau``, ``stop`` and ``NAME=VALUE`` overrides applied.

        NAME is ``instance.parameter`` (for example ``controller.alpha``) or one of
        tau, stop, ordering, window (``window=10:12``).

        Parameters
        ----------
        tau, stop : float, optional
            A new communication step and horizon [s].
        sets : sequence of str
            ``NAME=VALUE`` overrides (``tau``, ``stop``, ``ordering``, ``window=START:END`` or
            ``INSTANCE.PARAMETER``).
        """
        s = self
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
        if tau is not None:
            changes["tau"] = tau
        if stop is not None:
            changes["stop"] = stop
        new = {}
        for key, value in changes.items():
            if key == "window":
                new["window"] = _window(value, item="window")
            elif key == "ordering":
                new["ordering"] = check_ordering(value)
            else:
                new[key] = _float(value, key)
        s = replace(self, parameters=params, overrides=self.overrides + tuple(sets), **new)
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
        for m in self.metrics:  # in the record, so known; a figure of merit is an output
            inst, var = m.split(".", 1)
            if system.variables[inst][var].causality != "output":
                raise ScenarioError(f"scenario {self.name}: metric '{m}' is a "
                                    f"{system.variables[inst][var].causality}: expected an "
                                    f"output of {self.models[inst]}")
        return self


def _float(value, name):
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise ScenarioError(f"{name} = {value!r}: expected a number") from None
    if not math.isfinite(v):
        raise ScenarioError(f"{name} = {value!r}: expected a finite number")
    return v


def _window(value, item):
    if isinstance(value, str):
        parts = value.replace(",", ":").split(":")
    else:
        parts = list(value)
    if len(parts) != 2:
        raise ScenarioError(f"{item} = {value!r}: expected START:END")
    return (_float(parts[0], "window start"), _float(parts[1], "window end"))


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


def _find(name):
    """(text, source) of a shipped scenario by name or of a scenario file by path."""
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
    text, source = _find(name)
    return loads(text, source)


def _component(inst, c, source, base_dir):
    """(model name, path of a user's FMU or None) of one ``[components.INST]`` table."""
    where = f"scenario file {source}: instance '{inst}': "
    if not isinstance(c, dict):
        raise ScenarioError(f"{where}expected a table with model = ... or fmu = ...")
    unknown = sorted(set(c) - set(COMPONENT_KEYS))
    if unknown:
        raise ScenarioError(f"{where}unknown key {unknown[0]!r}: expected "
                            f"{', '.join(COMPONENT_KEYS)}")
    if "fmu" in c:
        path = userfmu.resolve(c["fmu"], base_dir, where)
        name = userfmu.describe(path, where).modelName
        if "model" in c and c["model"] != name:
            raise ScenarioError(f"{where}model = {c['model']!r} but the FMU {path} is model "
                                f"{name!r}: expected the FMU's modelName (or no model key)")
        return name, str(path)
    if "model" not in c:
        raise ScenarioError(f"{where}expected model = one of "
                            f"{', '.join(core_components.COMPONENTS)}, or fmu = the path of "
                            "an FMU file")
    if c["model"] not in core_components.COMPONENTS:
        raise ScenarioError(f"{where}model {c['model']!r}: expected one of "
                            f"{', '.join(core_components.COMPONENTS)}, or fmu = the path of "
                            "your own FMU file (relative to the scenario file)")
    return c["model"], None


def loads(text, source="<scenario>", base_dir=None):
    """A scenario from the text of its TOML file.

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
    try:
        d = tomllib.loads(text)
    except tomllib.TOMLDecodeError as e:
        raise ScenarioError(f"scenario file {source}: {e}") from None
    try:
        models, files = {}, {}
        for inst, c in d["components"].items():
            models[inst], path = _component(inst, c, source, base_dir)
            if path:
                files[inst] = path
        params = {inst: dict(c.get("parameters", {})) for inst, c in d["components"].items()}
        for inst, p in params.items():
            if inst in files:   # checked against the FMU's modelDescription by validate()
                continue
            known = core_components.COMPONENTS[models[inst]].PARAMETERS
            for key in p:
                if key not in known:
                    raise ScenarioError(f"scenario file {source}: unknown parameter "
                                        f"'{inst}.{key}' of {models[inst]}: expected one of "
                                        f"{', '.join(sorted(known))}")
        conns = []
        for src, dst in d.get("connections", []):
            s, sv = src.split(".", 1)
            t, tv = dst.split(".", 1)
            conns.append((s, sv, t, tv))
        s = Scenario(
            name=d.get("name", Path(source).stem),
            description=d.get("description", "").strip(),
            tau=float(d["tau"]), stop=float(d["stop"]),
            window=_window(d["window"], "window"),
            ordering=check_ordering(d.get("ordering", "gauss-seidel")),
            order=tuple(d.get("order", list(models))),
            metrics=tuple(d["metrics"]),
            connections=tuple(conns), models=models, parameters=params,
            paper=tuple((float(p["tau"]), tuple(float(v) for v in p["values"]))
                        for p in d.get("paper", [])),
            extra_record=tuple(d.get("record", [])),
            source=source, fmu_files=files)
    except (KeyError, ValueError, TypeError, AttributeError) as e:
        if isinstance(e, ScenarioError):
            raise
        raise ScenarioError(f"scenario file {source}: malformed ({type(e).__name__}: {e})") from None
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
    return Monitor(scenario.metrics, scenario.window)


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
    """The same loop with the hosm_core components, no FMUs.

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
