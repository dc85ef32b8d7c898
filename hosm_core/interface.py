"""A model's FMI interface, declared once as a table: ``interface.csv`` in the model's folder.

Every variable of every FMU is one row of its model's table, with the columns of
:data:`COLUMNS`. Everything else is derived from it: the component's ``PARAMETERS`` /
``INPUTS`` / ``OUTPUTS`` / ``TUNABLE`` and its single-variable checks
(:class:`hosm_core.component.Component`), the pythonfmu FMU's variables (the adapter), the
native FMU's modelDescription.xml and C variable and check tables (the native build), and the
variable tables in each model's README.

Output rows leave ``start`` empty: an output's start value is what the model computes from
its parameter defaults, so it is derived, never written by hand.

The checks of one variable
--------------------------
A parameter's or an input's rule is declared by its row, and nowhere else:

- ``type``: a Real is a float, an Integer an integer, a Boolean true or false;
- ``min`` and ``max`` of an Integer: its range, both bounds allowed;
- ``check`` of a Real: words joined by ``|``, each a condition on the value, all of which
  must hold: ``finite`` (not NaN nor infinite), ``positive`` (> 0), ``nonnegative`` (>= 0),
  ``nonzero`` (!= 0). For example ``finite | nonzero``. A Real's ``min`` (FMI's bound, in
  the modelDescription) says the same as its words: 0 exactly when the check has
  ``positive`` or ``nonnegative``; a Real has no ``max``.

:func:`expected` states a row's rule in words ("a finite nonzero number", "an integer in
1..8"), the one text both backends print after ``<name> = <value>: expected``;
:func:`check_value` applies it in Python, and the native build writes the same rule into the
FMU's C check table (:func:`check_flags`). Rules that relate two variables (an order no
larger than another, an entry that must be 0 beyond a length) are the model's own, written
in its setup.

:func:`parse_value` is the one parser of typed values (table cells, ``--set``, ``--grid``,
external masters' parameter files).

This module reads a table it is given; which folders hold the models is
:mod:`hosm.models`'s business.
"""
import csv
import math
import numbers
from pathlib import Path
from typing import NamedTuple

from .errors import MeasurementError, ParameterError

COLUMNS = ("name", "causality", "variability", "type", "start", "unit", "min", "max",
           "check", "description")
CAUSALITIES = ("parameter", "input", "output")
TYPES = ("Real", "Integer", "Boolean")
#: the words of the ``check`` column, in the order :func:`expected` says them, with the
#: condition each puts on a float (NaN fails every one but ``nonzero``)
CHECKS = {
    "finite": lambda x: x - x == 0.0,
    "positive": lambda x: x > 0.0,
    "nonnegative": lambda x: x >= 0.0,
    "nonzero": lambda x: x != 0.0,
}
#: the bit of each word (and of an Integer's bounds) in the native FMU's check table
#: (``hosm_check`` in fmu_src/native/hosm_model.h)
CHECK_BITS = {"finite": 1, "positive": 2, "nonnegative": 4, "nonzero": 8, "min": 16, "max": 32}

_TRUE = ("true", "1", "yes", "on")
_FALSE = ("false", "0", "no", "off")


class Variable(NamedTuple):
    """One row of an interface table, with ``start``, ``min`` and ``max`` typed (None: empty)
    and ``check`` the tuple of its words (in :data:`CHECKS` order)."""

    name: str
    causality: str
    variability: str
    type: str
    start: object
    unit: str
    min: object
    max: object
    check: tuple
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


# --- the rule of one variable -----------------------------------------------------------------

def expected(row):
    """What ``row`` allows, in the words of the messages: "a finite nonzero number", "a
    finite measurement" (an input), "an integer in 1..8", "true or false".

    Parameters
    ----------
    row : Variable
        A parameter or input row.
    """
    if row.type == "Boolean":
        return "true or false"
    if row.type == "Integer":
        if row.min is not None and row.max is not None:
            return f"an integer in {row.min}..{row.max}"
        if row.min is not None:
            return f"an integer >= {row.min}"
        if row.max is not None:
            return f"an integer <= {row.max}"
        return "an integer"
    noun = "measurement" if row.causality == "input" else "number"
    words = " ".join(row.check) if row.check else "real"
    return f"a {words} {noun}"


def check_value(row, value, name=None, t=None):
    """``value`` as the Python value of ``row``'s type, if ``row``'s rule allows it.

    Raises :class:`ParameterError` (:class:`MeasurementError` for an input) with the one
    message of every single-variable check: ``"<name> = <value>: expected <rule>"``
    (:func:`expected`), ``"<name> = <value> at t = <t>: expected <rule>"`` for a sample.

    Parameters
    ----------
    row : Variable
        A parameter or input row.
    value : object
        The value (a number, or a bool for a Boolean).
    name : str, optional
        How the message names the variable (default ``row.name``; a scenario prefixes the
        instance: ``controller.alpha``).
    t : float, optional
        The sampling instant of an input's value, for the message.
    """
    if row.type == "Real":
        if value.__class__ is not float:
            if isinstance(value, bool) or not isinstance(value, numbers.Real):
                _refuse(row, value, name, t)
            value = float(value)
        for word in row.check:
            if not CHECKS[word](value):
                _refuse(row, value, name, t)
        return value
    if row.type == "Integer":
        if isinstance(value, bool) or not isinstance(value, numbers.Real):
            _refuse(row, value, name, t)
        if not isinstance(value, numbers.Integral):
            if not (math.isfinite(value) and value == int(value)):
                _refuse(row, value, name, t)
        value = int(value)
        if (row.min is not None and value < row.min) or (row.max is not None and value > row.max):
            _refuse(row, value, name, t)
        return value
    if isinstance(value, bool):
        return value
    if isinstance(value, numbers.Real) and value in (0, 1):
        return bool(value)
    _refuse(row, value, name, t)


def _refuse(row, value, name, t):
    error = MeasurementError if row.causality == "input" else ParameterError
    at = "" if t is None else f" at t = {t!r}"
    raise error(f"{name or row.name} = {value!r}{at}: expected {expected(row)}")


def check_flags(row):
    """The bits of :data:`CHECK_BITS` that ``row``'s rule sets (the native check table's
    column): its words, and ``min`` / ``max`` for an Integer's bounds (0: nothing to check).

    Parameters
    ----------
    row : Variable
        A parameter or input row.
    """
    bits = sum(CHECK_BITS[w] for w in row.check)
    if row.type == "Integer":
        bits |= (CHECK_BITS["min"] if row.min is not None else 0)
        bits |= (CHECK_BITS["max"] if row.max is not None else 0)
    return bits


# --- reading a table --------------------------------------------------------------------------

def _check_words(where, row):
    """The ``check`` cell of ``row`` as a tuple of words in :data:`CHECKS` order."""
    text = row["check"].strip()
    words = tuple(w.strip() for w in text.split("|")) if text else ()
    unknown = [w for w in words if w not in CHECKS]
    if unknown:
        raise ParameterError(f"{where}: check {text!r}: expected words among "
                             f"{', '.join(CHECKS)}, joined by |")
    if len(set(words)) != len(words) or {"positive", "nonnegative"} <= set(words):
        raise ParameterError(f"{where}: check {text!r}: expected each word once, and "
                             "positive or nonnegative, not both")
    if words and (row["type"] != "Real" or row["causality"] == "output"):
        raise ParameterError(f"{where}: check {text!r} on a {row['type']} "
                             f"{row['causality']}: expected the check words on Real "
                             "parameters and inputs only (an Integer's rule is its min..max)")
    return tuple(w for w in CHECKS if w in words)


def _check_real_bounds(where, name, kind, typed, words):
    """A Real's min says what its words say: 0 exactly with positive or nonnegative."""
    if kind != "Real":
        return
    signed = "positive" in words or "nonnegative" in words
    if typed["max"] is not None or (typed["min"] is not None) != signed or \
            (signed and typed["min"] != 0.0):
        raise ParameterError(f"{where}: {name}: min = {typed['min']!r}, max = "
                             f"{typed['max']!r} with check {' | '.join(words)!r}: expected "
                             "min = 0 exactly when the check is positive or nonnegative, "
                             "and no max")


def read_table(path):
    """Read an interface table: a tuple of :class:`Variable`, in file order.

    Raises :class:`ParameterError` on a missing file, wrong columns, an unknown causality or
    type, a duplicate name, a start value that does not parse as its type, a check word that
    is unknown or on a row that takes none, or a Real's ``min`` that says other than its
    check.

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
        words = _check_words(where, row)
        _check_real_bounds(where, name, kind, typed, words)
        out.append(Variable(name, caus, row["variability"], kind, typed["start"], row["unit"],
                            typed["min"], typed["max"], words, row["description"]))
    return tuple(out)


def table_beside(module_file):
    """The table ``interface.csv`` in the folder of ``module_file`` (a model's ``model.py``
    passes its ``__file__``): read once per path.

    Parameters
    ----------
    module_file : str or Path
        A file in the model's folder.
    """
    path = Path(module_file).resolve().with_name("interface.csv")
    if path not in _TABLES:
        _TABLES[path] = read_table(path)
    return _TABLES[path]


_TABLES = {}
