"""One validator of a co-simulation system: instances, connections, start values, record, order.

A system is checked against the variables of its models, wherever they come from: the FMUs'
model descriptions (:func:`fmu_variables`, used by :mod:`hosm.master` and by the other
tools' wrappers through :func:`hosm.toolchains.common.check_fmus`) or the interface tables
(:func:`model_variables`, used by :mod:`hosm.scenario` before any FMU is built). Each
variable needs ``causality`` and ``type`` attributes (fmpy's ``ScalarVariable`` and
:class:`hosm_core.interface.Variable` both have them). Every message names the thing, the value and what is allowed; the caller
chooses the exception class.
"""
import copy
from dataclasses import dataclass

from hosm_core.errors import ParameterError, ScenarioError
from hosm_core.interface import parse_value
from hosm_core.validation import one_of

from . import models as _models


@dataclass(frozen=True)
class System:
    """A checked system: ``start_values`` typed as declared, ``order`` a permutation.

    Attributes
    ----------
    variables : dict
        Instance -> {name: variable}.
    connections : tuple
        ``(src_instance, src_var, dst_instance, dst_var)``.
    start_values : dict
        Instance -> {name: value of the declared type}.
    record : tuple
        ``(instance, var)`` recorded.
    order : tuple of str
        The stepping order of the instances.
    """

    variables: dict      # instance -> {name: variable}
    connections: tuple   # (src_instance, src_var, dst_instance, dst_var)
    start_values: dict   # instance -> {name: value of the declared type}
    record: tuple        # (instance, var)
    order: tuple         # stepping order of the instances


def model_variables(models):
    """``{instance: {name: Variable}}`` from the interface tables (instance -> model name).

    Parameters
    ----------
    models : dict
        Instance -> model name.
    """
    return {inst: {v.name: v for v in _models.variables(model)} for inst, model in models.items()}


#: FMI 3.0 type -> the same type as FMI 2.0 (and the interface tables) name it
FMI3_TYPES = {"Float64": "Real", "Int32": "Integer", "Boolean": "Boolean"}


def fmu_variables(model_descriptions):
    """``{instance: {name: variable}}`` from fmpy model descriptions: their variables, an
    FMI 3.0 one as a copy whose ``type`` is named as in FMI 2.0 (Float64 -> Real, ...).

    Parameters
    ----------
    model_descriptions : dict
        instance -> fmpy ModelDescription (FMI 2.0 or 3.0).
    """
    out = {}
    for inst, md in model_descriptions.items():
        out[inst] = {v.name: _as_fmi2_type(v) if md.fmiVersion == "3.0" else v
                     for v in md.modelVariables}
    return out


def _as_fmi2_type(v):
    v = copy.copy(v)
    v.type = FMI3_TYPES.get(v.type, v.type)
    return v


#: the causalities a variable in each role may have, for the list of an unknown one's message
ROLE_CAUSALITIES = {"connection source": ("output",), "connection target": ("input",),
                    "start value": ("parameter", "input")}


def _variable(variables, inst, var, role, error, where="", models=None):
    if inst not in variables:
        raise error(f"{where}{role} '{inst}.{var}' names an unknown instance '{inst}': "
                    f"{one_of(variables, inst)}")
    v = variables[inst].get(var)
    if v is None:
        model = f" in {models[inst]}" if models and inst in models else ""
        causalities = ROLE_CAUSALITIES.get(role)
        names = sorted(n for n, x in variables[inst].items()
                       if causalities is None or x.causality in causalities)
        what = "" if causalities is None else f" ({' or '.join(c + 's' for c in causalities)})"
        raise error(f"{where}unknown variable '{inst}.{var}' ({role}){model}: "
                    f"{one_of(names, var)}{what}")
    return v


def check_start_values(variables, start_values, *, error=ScenarioError, where="",
                       models=None):
    """``start_values`` checked and typed: instance -> {name: value of the declared type}.

    Start values are set on parameters and inputs only, and converted to the declared type
    by :func:`hosm_core.interface.parse_value` (the one typed-value parser). Checked once
    per run by a system that runs many times (:class:`hosm.master.Cosimulation`), and by
    :func:`check_system`.

    Parameters
    ----------
    variables : dict
        instance -> {name: variable with ``causality`` and ``type``}.
    start_values : dict or None
        instance -> {name: value}.
    error, where, models
        As for :func:`check_system`.
    """
    starts = {}
    for inst, values in (start_values or {}).items():
        if inst not in variables:
            raise error(f"{where}start values for unknown instance '{inst}': expected one of "
                        f"{', '.join(variables)}")
        for name, value in values.items():
            v = _variable(variables, inst, name, "start value", error, where, models)
            if v.causality not in ("parameter", "input"):
                raise error(f"{where}'{inst}.{name}' is an {v.causality}: start values may be "
                            "set on parameters and inputs only")
            try:
                if hasattr(value, "item"):  # a numpy scalar: its Python value
                    value = value.item()
                starts.setdefault(inst, {})[name] = parse_value(value, v.type,
                                                                f"{inst}.{name}")
            except ParameterError as e:
                raise error(f"{where}{e}") from None
    return starts


def check_system(variables, connections, start_values=None, record=None, order=None, *,
                 error=ScenarioError, where="", require_record=False, models=None):
    """Check a system once, before anything runs; return a :class:`System`.

    Parameters
    ----------
    variables : dict
        instance -> {name: variable with ``causality`` and ``type``}.
    connections : sequence of (src_instance, src_var, dst_instance, dst_var)
        An output to an input of the same type; each input connected at most once.
    start_values : dict, optional
        instance -> {name: value}, on parameters and inputs; converted to the declared type
        by :func:`hosm_core.interface.parse_value` (the one typed-value parser).
    record : sequence of (instance, var), optional
        Variables to record (default: every Real output).
    order : sequence of str, optional
        The stepping order, a permutation of the instances (default: their order).
    error : type
        The exception raised (ScenarioError by default).
    where : str
        A prefix for the messages (for example the scenario's name).
    models : dict, optional
        instance -> a label of its model for the messages ("FMU KinematicCar").
    require_record : bool
        A system must record at least one variable.
    """
    def var(inst, name, role):
        return _variable(variables, inst, name, role, error, where, models)

    conns, seen = [], set()
    for c in connections:
        if len(c) != 4:
            raise error(f"{where}connection {c!r}: expected (src_instance, src_var, "
                        "dst_instance, dst_var)")
        s, sv, d, dv = c
        a = var(s, sv, "connection source")
        b = var(d, dv, "connection target")
        if a.causality != "output" or b.causality != "input":
            raise error(f"{where}connection {s}.{sv} -> {d}.{dv}: expected an output to an "
                        f"input, got {a.causality} -> {b.causality}")
        if a.type != b.type:
            raise error(f"{where}connection {s}.{sv} -> {d}.{dv}: expected the same type at "
                        f"both ends, got {a.type} -> {b.type}")
        if (d, dv) in seen:
            raise error(f"{where}connection target {d}.{dv}: connected twice, expected once")
        seen.add((d, dv))
        conns.append((s, sv, d, dv))
    starts = check_start_values(variables, start_values, error=error, where=where,
                                models=models)
    if record is None:
        record = [(i, n) for i, vs in variables.items() for n, v in vs.items()
                  if v.causality == "output" and v.type == "Real"]
    rec = []
    for r in record:
        if len(r) != 2:
            raise error(f"{where}record entry {r!r}: expected (instance, var)")
        var(r[0], r[1], "record")
        rec.append((r[0], r[1]))
    if require_record and not rec:
        raise error(f"{where}record = []: expected at least one (instance, var)")
    order = tuple(order or variables)
    if sorted(order) != sorted(variables):
        raise error(f"{where}order = {list(order)}: expected a permutation of "
                    f"{list(variables)}")
    return System(variables, tuple(conns), starts, tuple(rec), order)
