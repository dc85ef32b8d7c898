"""A user's own FMU in a scenario: any FMI 2.0 or 3.0 co-simulation FMU named by its file.

A scenario names a component either as one of the project's models (``model =
"KinematicCar"``, its FMU taken from the build folder of the chosen backend) or as an FMU
file (``fmu = "msd/MassSpringDamper.fmu"``, relative to the scenario file's folder or
absolute; see :mod:`hosm.scenario`). For such a component the FMU's own modelDescription
(read by fmpy) is the interface: every connection, start value, record entry and override
is checked against it by the one validator, :func:`hosm.system.check_system`. An FMI 3.0
FMU's variables are read with their types named as FMI 2.0 names them (Float64 -> Real,
:func:`hosm.system.fmu_variables`), and the master steps each FMU in its own version, so a
user's FMI 3.0 plant runs beside the controller of either version.

The model descriptions are read once per file version (path, size, modification time).
"""
import os
from pathlib import Path

from hosm_core.errors import ScenarioError
from hosm_core.interface import parse_value

from .system import fmu_variables

_CACHE = {}  # (path, size, mtime_ns) -> fmpy ModelDescription

#: the start value of a parameter whose modelDescription gives none, by type
_ZERO = {"Real": 0.0, "Integer": 0, "Boolean": False}


def resolve(text, base_dir, where="", relative="the scenario file's folder"):
    """The absolute path of ``fmu = TEXT``; ScenarioError if there is no such file.

    Parameters
    ----------
    text : str
        The path as the scenario file gives it.
    base_dir : str or Path
        The folder a relative path is read from (the scenario file's).
    where : str
        A prefix for the message (the scenario file and instance).
    relative : str
        What ``base_dir`` is, for the message.
    """
    if not isinstance(text, str) or not text.strip():
        raise ScenarioError(f"{where}fmu = {text!r}: expected the path of an .fmu file")
    path = Path(os.path.expanduser(text))
    if not path.is_absolute():
        path = Path(base_dir) / path
    path = path.resolve()
    if path.is_dir():
        raise ScenarioError(f"{where}fmu = {text!r}: {path} is a folder: expected an FMU "
                            "file (the zip archive with modelDescription.xml inside), not an "
                            "unpacked one")
    if not path.is_file():
        raise ScenarioError(f"{where}fmu = {text!r}: {path} does not exist: expected an FMU "
                            f"file, relative to {relative} or absolute")
    return path


def describe(path, where=""):
    """The fmpy ModelDescription of the FMU at ``path`` (cached); ScenarioError for a file
    that is not an FMI 2.0 or 3.0 co-simulation FMU.

    Parameters
    ----------
    path : str or Path
        The .fmu file.
    where : str
        A prefix for the message.
    """
    path = Path(path)
    st = path.stat()
    key = (str(path), st.st_size, st.st_mtime_ns)
    if key not in _CACHE:
        from fmpy import read_model_description
        try:
            md = read_model_description(str(path))
        except Exception as e:  # fmpy raises bare Exceptions on a corrupt file
            raise ScenarioError(f"{where}FMU {path} cannot be read ({e}): expected an FMI "
                                "2.0 or 3.0 FMU (a zip with modelDescription.xml)") from None
        if md.fmiVersion not in ("2.0", "3.0"):
            raise ScenarioError(f"{where}FMU {path} is FMI {md.fmiVersion}: expected FMI 2.0 "
                                "or 3.0")
        if md.coSimulation is None:
            raise ScenarioError(f"{where}FMU {path} has no co-simulation interface: expected "
                                f"an FMI {md.fmiVersion} co-simulation FMU")
        _CACHE[key] = md
    return _CACHE[key]


def variables(path):
    """``{name: variable}`` of the FMU (``causality``, ``type``, ``start``, ``unit``), the
    types named as FMI 2.0 names them (:func:`hosm.system.fmu_variables`).

    Parameters
    ----------
    path : str or Path
        The .fmu file.
    """
    return fmu_variables({None: describe(path)})[None]


def fmi_version(path):
    """The FMU's fmiVersion ("2.0" or "3.0").

    Parameters
    ----------
    path : str or Path
        The .fmu file.
    """
    return describe(path).fmiVersion


def model_name(path):
    """The FMU's modelName.

    Parameters
    ----------
    path : str or Path
        The .fmu file.
    """
    return describe(path).modelName


def default(var):
    """The typed start value of a parameter or input (its type's zero without one).

    Parameters
    ----------
    var : fmpy ScalarVariable
        The variable.
    """
    if var.start is None or var.type not in _ZERO:
        return _ZERO.get(var.type)
    return parse_value(var.start, var.type, var.name)


def parameters(path):
    """``{name: typed start value}`` of the FMU's Real, Integer and Boolean parameters.

    Parameters
    ----------
    path : str or Path
        The .fmu file.
    """
    return {n: default(v) for n, v in variables(path).items()
            if v.causality == "parameter" and v.type in _ZERO}


def unit(var):
    """The unit of a variable as its modelDescription declares it ('' without one).

    Parameters
    ----------
    var : fmpy ScalarVariable
        The variable.
    """
    u = getattr(var, "unit", None)
    if not u and getattr(var, "declaredType", None) is not None:
        u = getattr(var.declaredType, "unit", None)
    return u or ""


def generation_tool(path):
    """The FMU's generationTool ('' without one).

    Parameters
    ----------
    path : str or Path
        The .fmu file.
    """
    return describe(path).generationTool or ""
