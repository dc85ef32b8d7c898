"""One place that converts and checks arguments, naming them in the message.

Each helper returns the converted value or raises :class:`~hosm_core.errors.ParameterError`
(or :class:`~hosm_core.errors.MeasurementError`) with a message of the form
``"<name> = <value>: expected <what is allowed>"``.
"""
import math
import numbers

import numpy as np

from .errors import MeasurementError, ParameterError


def _fail(name, value, allowed, cls=ParameterError):
    raise cls(f"{name} = {value!r}: expected {allowed}")


def as_int(name, value, low=None, high=None):
    """Return ``value`` as an int in ``[low, high]`` (bounds inclusive, None = open).

    Parameters
    ----------
    name : str
        The value's name, for the message.
    value : object
        The value.
    low, high : int, optional
        The bounds (inclusive; None: open).
    """
    if isinstance(value, bool) or not isinstance(value, numbers.Real):
        _fail(name, value, "an integer")
    if isinstance(value, float):
        if not math.isfinite(value) or value != int(value):
            _fail(name, value, "an integer")
    value = int(value)
    if (low is not None and value < low) or (high is not None and value > high):
        lo = "-inf" if low is None else low
        hi = "inf" if high is None else high
        _fail(name, value, f"an integer in {lo}..{hi}")
    return value


def as_real(name, value):
    """Return ``value`` as a finite float.

    Parameters
    ----------
    name : str
        The value's name, for the message.
    value : object
        The value.
    """
    if isinstance(value, bool) or not isinstance(value, numbers.Real):
        _fail(name, value, "a finite real number")
    value = float(value)
    if not math.isfinite(value):
        _fail(name, value, "a finite real number")
    return value


def as_positive(name, value):
    """Return ``value`` as a finite float > 0.

    Parameters
    ----------
    name : str
        The value's name, for the message.
    value : object
        The value.
    """
    value = as_real(name, value)
    if value <= 0.0:
        _fail(name, value, "a finite number > 0")
    return value


def as_nonnegative(name, value):
    """Return ``value`` as a finite float >= 0.

    Parameters
    ----------
    name : str
        The value's name, for the message.
    value : object
        The value.
    """
    value = as_real(name, value)
    if value < 0.0:
        _fail(name, value, "a finite number >= 0")
    return value


def as_nonzero(name, value):
    """Return ``value`` as a finite float != 0.

    Parameters
    ----------
    name : str
        The value's name, for the message.
    value : object
        The value.
    """
    value = as_real(name, value)
    if value == 0.0:
        _fail(name, value, "a finite nonzero number (negative where d sigma^(r)/du < 0)")
    return value


def as_choice(name, value, choices):
    """Return ``value`` if it is one of ``choices`` (compared after int() for ints).

    Parameters
    ----------
    name : str
        The value's name, for the message.
    value : object
        The value.
    choices : sequence
        The allowed values.
    """
    if value in choices:
        return value
    _fail(name, value, "one of " + ", ".join(repr(c) for c in choices))


def positive_vector(name, values, length):
    """Return ``values`` as a tuple of ``length`` finite floats > 0.

    Parameters
    ----------
    name : str
        The vector's name, for the message.
    values : sequence
        The values.
    length : int
        The length expected.
    """
    try:
        values = tuple(values)
    except TypeError:
        _fail(name, values, f"a sequence of {length} positive numbers")
    if len(values) != length:
        _fail(name, values, f"{length} values, got {len(values)}")
    return tuple(as_positive(f"{name}[{i}]", v) for i, v in enumerate(values))


def finite_measurements(name, values):
    """Return ``values`` as a tuple of floats, raising MeasurementError on NaN, inf or a
    non-number.

    Parameters
    ----------
    name : str
        The measurements' name, for the message.
    values : sequence
        The measurements.
    """
    return tuple(finite_measurement(f"{name}[{i}]", v) for i, v in enumerate(values))


def finite_measurement(name, value):
    """Return ``value`` as a float, raising MeasurementError on NaN, inf or a non-number.

    Parameters
    ----------
    name : str
        The measurement's name, for the message.
    value : object
        The measurement.
    """
    if isinstance(value, bool) or not isinstance(value, numbers.Real):
        _fail(name, value, "a finite measurement (a real number)", MeasurementError)
    value = float(value)
    if not math.isfinite(value):
        _fail(name, value, "a finite measurement", MeasurementError)
    return value


def one_of(allowed, name=None):
    """The end of a message about an unknown name: ``expected one of a, b, c``, preceded by
    ``did you mean 'b'? `` when ``name`` is close to one of ``allowed`` (difflib's ratio).

    Parameters
    ----------
    allowed : iterable of str
        The names that are allowed, in the order to list them.
    name : str, optional
        The name that came.
    """
    import difflib
    allowed = [str(a) for a in allowed]
    near = difflib.get_close_matches(str(name), allowed, n=1) if name is not None else []
    return (f"did you mean {near[0]!r}? " if near else "") + "expected one of " + \
        ", ".join(allowed)


def check_sample(f, tau):
    """Return ``(f, tau)`` as floats, raising before anything is mutated.

    Plain finite floats take the fast path; anything else goes through the helpers of
    :mod:`hosm_core.validation`, which convert it or raise with the parameter's name.

    Parameters
    ----------
    f : float
        The measured sample (finite).
    tau : float
        The sampling step [s] (positive, finite).
    """
    if f.__class__ is not float or f - f != 0.0:  # f - f is nan for nan and +-inf
        try:
            f = finite_measurement("f", f)
        except MeasurementError:
            raise
        except (TypeError, ValueError):
            raise MeasurementError(f"f = {f!r}: expected a finite measurement") from None
    if tau.__class__ is not float or not 0.0 < tau < math.inf:
        tau = as_positive("tau", tau)
    return f, tau


def state_vector(state, length, what):
    """Validate a saved state: ``length`` finite floats, the last (the flag) 0 or 1.

    Parameters
    ----------
    state : array-like
        The saved state.
    length : int
        The number of floats expected.
    what : str
        What they are, for the message.
    """
    try:
        arr = np.asarray(state, dtype=float)
    except (TypeError, ValueError):
        _fail("state", state, f"{length} finite numbers ({what})")
    if arr.shape != (length,):
        _fail("state", state, f"{length} finite numbers ({what}), got shape {arr.shape}")
    if not np.all(np.isfinite(arr)):
        _fail("state", state, f"{length} finite numbers ({what})")
    if arr[-1] not in (0.0, 1.0):
        _fail("state[-1]", float(arr[-1]), "0.0 or 1.0 (the 'initialised' flag)")
    return arr.tolist()
