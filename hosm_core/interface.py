"""A model's FMI interface, declared once as a table: ``fmu_src/<Model>/interface.csv``, and the
model folder's manifest, ``fmu_src/<Model>/model.toml``.

Every variable of every FMU is one row of its model's table, with the columns of
:data:`COLUMNS`. Everything else is derived from it: the components' ``PARAMETERS`` /
``INPUTS`` / ``OUTPUTS`` (:mod:`hosm_core.components`), the pythonfmu FMU's variables (the
adapter), the native FMU's modelDescription.xml and C variable table (the native build), and
the variable tables in each model's README.

Output rows leave ``start`` empty: an output's start value is what the model computes from
its parameter defaults, so it is derived, never written by hand.

The tables sit in ``fmu_src/<Model>/`` beside the FMU's script and readme. ``hosm_core`` finds
them in the folder that holds it: in the source tree and in an installed wheel
``hosm_core/`` and ``fmu_src/`` are siblings, and inside a pythonfmu FMU the build puts
``fmu_src/<Model>/interface.csv`` next to the bundled ``hosm_core/`` in ``resources/``.

:func:`parse_value` is the one parser of typed values (table cells, ``--set``, ``--grid``,
external masters' parameter files).

The manifest (:func:`manifest`) says what the folder is: the model's name (the folder's), a
one-line description, the class of :mod:`hosm_core.components` that holds its equations, how
its pythonfmu FMU is made, and its cross-check experiment. :func:`model_names` lists the
folders that have one: that list is the project's one registry of models (inside a pythonfmu
FMU, where the build bundles the model's own folder, it holds that model alone).
"""
import csv
import functools
import math
import tomllib
from pathlib import Path
from typing import NamedTuple

from .errors import ModelError, ParameterError

COLUMNS = ("name", "causality", "variability", "type", "start", "unit", "min", "max",
           "description")
CAUSALITIES = ("parameter", "input", "output")
TYPES = ("Real", "Integer", "Boolean")

_TRUE = ("true", "1", "yes", "on")
_FALSE = ("false", "0", "no", "off")


class Variable(NamedTuple):
    """One row of an interface table, with ``start``, ``min`` and ``max`` typed (None: empty)."""

    name: str
    causality: str
    variability: str
    type: str
    start: object
    unit: str
    min: object
    max: object
    description: str


def parse_value(text, kind, name="value"):
    """Convert ``text`` to the Python value of FMI type ``kind`` (Real, Integer or Boolean).

    Booleans accept true/false, 1/0, yes/no and on/off (any case); integers accept a float
    text with an integral value ("3.0"). ``bool``, ``int`` and ``float`` are also accepted as
    ``kind``. Raises :class:`ParameterError` naming ``name``, the text and what is allowed.

    Parameters
    ----------
    text : str or bool or int or float
        The value as written (a table cell, a command-line value).
    kind : str or type
        ``"Real"``, ``"Integer"``, ``"Boolean"`` (or ``float``, ``int``, ``bool``).
    name : str
        What the value is, for the message.
    """
    kind = {bool: "Boolean", int: "Integer", float: "Real"}.get(kind, kind)
    if not isinstance(text, str):
        text = repr(text) if isinstance(text, float) else str(text)
    t = text.strip()
    if kind == "Boolean":
        if t.lower() in _TRUE:
            return True
        if t.lower() in _FALSE:
            return False
        raise ParameterError(f"{name} = {text!r}: expected true or false")
    if kind == "Integer":
        try:
            return int(t)
        except ValueError:
            try:
                f = float(t)
            except ValueError:
                f = math.nan
            if math.isfinite(f) and f == int(f):
                return int(f)
        raise ParameterError(f"{name} = {text!r}: expected an integer")
    if kind == "Real":
        try:
            return float(t)
        except ValueError:
            raise ParameterError(f"{name} = {text!r}: expected a real number") from None
    raise ParameterError(f"type of {name} = {kind!r}: expected one of {', '.join(TYPES)}")


@functools.cache
def tables_root():
    """The ``fmu_src`` folder next to the folder that holds ``hosm_core`` (resolved once: a
    sweep's worker asks for it for every point)."""
    return Path(__file__).resolve().parent.parent / "fmu_src"


def table_path(model, root=None):
    """The path of ``model``'s variable table ``interface.csv``.

    Parameters
    ----------
    model : str
        A model name.
    root : str or Path, optional
        The folder of the model folders (default :func:`tables_root`).

    Returns
    -------
    pathlib.Path
    """
    return Path(root or tables_root()) / model / "interface.csv"


def read_table(path):
    """Read an interface table: a tuple of :class:`Variable`, in file order.

    Raises :class:`ParameterError` on a missing file, wrong columns, an unknown causality or
    type, a duplicate name, or a start value that does not parse as its type.

    Parameters
    ----------
    path : str or Path
        The ``interface.csv`` file.
    """
    path = Path(path)
    try:
        with open(path, newline="", encoding="utf-8") as f:
            rows = list(csv.DictReader(f))
            header = tuple(rows[0].keys()) if rows else ()
    except OSError as exc:
        raise ParameterError(f"interface table {path}: cannot be read ({exc.strerror})") from None
    if header != COLUMNS:
        raise ParameterError(f"interface table {path}: columns {list(header)}, expected "
                             f"{list(COLUMNS)}")
    out, seen = [], set()
    for k, row in enumerate(rows, start=2):
        where = f"{path.name} line {k}"
        name, caus, kind = row["name"], row["causality"], row["type"]
        if name in seen:
            raise ParameterError(f"{where}: variable {name!r} declared twice")
        seen.add(name)
        if caus not in CAUSALITIES:
            raise ParameterError(f"{where}: causality {caus!r}, expected one of {CAUSALITIES}")
        if kind not in TYPES:
            raise ParameterError(f"{where}: type {kind!r}, expected one of {TYPES}")
        typed = {c: (parse_value(row[c], kind, f"{where} {c}") if row[c] != "" else None)
                 for c in ("start", "min", "max")}
        if caus != "output" and typed["start"] is None:
            raise ParameterError(f"{where}: {name} needs a start value")
        if caus == "output" and typed["start"] is not None:
            raise ParameterError(f"{where}: output {name} has a start value; an output's "
                                 "start is computed from the parameter defaults")
        out.append(Variable(name, caus, row["variability"], kind, typed["start"], row["unit"],
                            typed["min"], typed["max"], row["description"]))
    return tuple(out)


_CACHE = {}


def variables(model, root=None):
    """The variables of ``model`` (cached per table file).

    Parameters
    ----------
    model : str
        A model name.
    root : str or Path, optional
        The folder of the model folders (default :func:`tables_root`).
    """
    path = table_path(model, root)
    if path not in _CACHE:
        _CACHE[path] = read_table(path)
    return _CACHE[path]


class Interface:
    """Class attribute that reads the variables of the class's model (its ``MODEL``) from the
    model's table, once per model.

    ``PARAMETERS = Interface("parameter")`` gives the dict name -> default; with ``"input"``
    or ``"output"`` it gives the tuple of names. A subclass that sets another ``MODEL`` (a
    copy of a model folder under a new name, see :func:`hosm_core.components.component_class`)
    reads that model's table.

    Parameters
    ----------
    causality : str
        ``"parameter"``, ``"input"`` or ``"output"``.
    """

    def __init__(self, causality):
        self.causality = causality
        self.values = {}  # model -> the value

    def __get__(self, obj, owner=None):
        model = (owner if owner is not None else type(obj)).MODEL
        value = self.values.get(model)
        if value is None:
            rows = [v for v in variables(model) if v.causality == self.causality]
            if self.causality == "parameter":
                value = {v.name: v.start for v in rows}
            else:
                value = tuple(v.name for v in rows)
            self.values[model] = value
        return value


# --- the model folder's manifest ------------------------------------------------------------

MANIFEST = "model.toml"
#: how a model's pythonfmu FMU is made: "adapter", a script generated by the build over the
#: shared adapter (bundles hosm_core and the folder's tables); "bare", the folder's own
#: pythonfmu script, built as it is (bundles only the workarounds)
PYTHONFMU_KINDS = ("adapter", "bare")
_MANIFEST_KEYS = {"name": str, "description": str, "component": str, "pythonfmu": str,
                  "script": str, "crosscheck": dict}
_CROSSCHECK_KEYS = {"stop": (int, float), "step": (int, float), "inputs": dict,
                    "outputs": list, "text": str}


def manifest_path(model, root=None):
    """The path of ``model``'s manifest ``model.toml``.

    Parameters
    ----------
    model : str
        A model name.
    root : str or Path, optional
        The folder of the model folders (default :func:`tables_root`).

    Returns
    -------
    pathlib.Path
    """
    return Path(root or tables_root()) / model / MANIFEST


_MODEL_NAMES = {}


def model_names(root=None):
    """The models: the folders of ``fmu_src`` (or ``root``) that hold a ``model.toml``, sorted.

    Found once per root and kept: inside an FMU the folder it was found in may be gone later
    (fmpy removes an extraction after its run, while the process keeps the loaded code).

    Parameters
    ----------
    root : str or Path, optional
        The folder of the model folders (default :func:`tables_root`).
    """
    root = Path(root or tables_root())
    if root not in _MODEL_NAMES:
        _MODEL_NAMES[root] = tuple(sorted(p.parent.name for p in root.glob(f"*/{MANIFEST}")))
    return _MODEL_NAMES[root]


def _check_keys(where, table, allowed, required):
    unknown = sorted(set(table) - set(allowed))
    if unknown:
        raise ModelError(f"{where}: unknown key(s) {unknown}: expected names among "
                         f"{sorted(allowed)}")
    missing = [k for k in required if k not in table]
    if missing:
        raise ModelError(f"{where}: missing key(s) {missing}")
    for key, kind in allowed.items():
        if key in table and not isinstance(table[key], kind):
            names = " or ".join(k.__name__ for k in (kind if isinstance(kind, tuple) else (kind,)))
            raise ModelError(f"{where}: {key} = {table[key]!r}: expected a {names}")


def read_manifest(path):
    """Read and check a model folder's ``model.toml``; return its dict.

    Keys: ``name`` (must be the folder's name), ``description``, ``component`` (a class name
    of :mod:`hosm_core.components`), ``pythonfmu`` (one of :data:`PYTHONFMU_KINDS`),
    ``script`` (the folder's pythonfmu script, for ``pythonfmu = "bare"`` only) and an
    optional ``[crosscheck]`` table (``stop``, ``step``, ``inputs``: input name -> numpy
    expression of ``t``, ``outputs``, ``text``). Raises :class:`ModelError` naming the file,
    the key, the value and what is allowed.

    Parameters
    ----------
    path : str or Path
        The ``model.toml`` file.
    """
    path = Path(path)
    try:
        data = tomllib.loads(path.read_text(encoding="utf-8"))
    except OSError as exc:
        raise ModelError(f"model manifest {path}: cannot be read ({exc.strerror})") from None
    except tomllib.TOMLDecodeError as exc:
        raise ModelError(f"model manifest {path}: {exc}") from None
    where = f"model manifest {path}"
    _check_keys(where, data, _MANIFEST_KEYS, ("name", "description", "component", "pythonfmu"))
    if data["name"] != path.parent.name:
        raise ModelError(f"{where}: name = {data['name']!r}: expected the folder's name "
                         f"{path.parent.name!r}")
    if data["pythonfmu"] not in PYTHONFMU_KINDS:
        raise ModelError(f"{where}: pythonfmu = {data['pythonfmu']!r}: expected one of "
                         f"{', '.join(PYTHONFMU_KINDS)}")
    if (data["pythonfmu"] == "bare") != ("script" in data):
        raise ModelError(f"{where}: a script is named exactly when pythonfmu = \"bare\" "
                         f"(here pythonfmu = {data['pythonfmu']!r})")
    if "crosscheck" in data:
        case = data["crosscheck"]
        _check_keys(f"{where} [crosscheck]", case, _CROSSCHECK_KEYS, tuple(_CROSSCHECK_KEYS))
        if not all(isinstance(v, str) for v in case["inputs"].values()):
            raise ModelError(f"{where} [crosscheck]: inputs = {case['inputs']!r}: expected "
                             "input name = \"expression of t\"")
    return data


_MANIFESTS = {}


def manifest(model, root=None):
    """The manifest of ``model`` (cached); :class:`ModelError` for a folder without one.

    Parameters
    ----------
    model : str
        A model name.
    root : str or Path, optional
        The folder of the model folders (default :func:`tables_root`).
    """
    path = manifest_path(model, root)
    if path not in _MANIFESTS:
        if not path.is_file():
            raise ModelError(f"unknown model {model!r}: expected one of "
                             f"{', '.join(model_names(root))}")
        _MANIFESTS[path] = read_manifest(path)
    return _MANIFESTS[path]
