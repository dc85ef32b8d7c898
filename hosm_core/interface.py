"""A model's FMI interface, declared once as a table: ``fmu_src/<Model>/interface.csv``.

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
"""
import csv
import math
from pathlib import Path
from typing import NamedTuple

from .errors import ParameterError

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


def tables_root():
    """The ``fmu_src`` folder next to the folder that holds ``hosm_core``."""
    return Path(__file__).resolve().parent.parent / "fmu_src"


def table_path(model, root=None):
    return Path(root or tables_root()) / model / "interface.csv"


def read_table(path):
    """Read an interface table: a tuple of :class:`Variable`, in file order.

    Raises :class:`ParameterError` on a missing file, wrong columns, an unknown causality or
    type, a duplicate name, or a start value that does not parse as its type.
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
    """The variables of ``model`` (cached per table file)."""
    path = table_path(model, root)
    if path not in _CACHE:
        _CACHE[path] = read_table(path)
    return _CACHE[path]


class Interface:
    """Class attribute that reads the model's table the first time it is used.

    ``PARAMETERS = Interface("KinematicCar", "parameter")`` gives the dict name -> default;
    with ``"input"`` or ``"output"`` it gives the tuple of names.
    """

    def __init__(self, model, causality):
        self.model, self.causality = model, causality
        self.value = None

    def __get__(self, obj, owner=None):
        if self.value is None:
            rows = [v for v in variables(self.model) if v.causality == self.causality]
            if self.causality == "parameter":
                self.value = {v.name: v.start for v in rows}
            else:
                self.value = tuple(v.name for v in rows)
        return self.value
