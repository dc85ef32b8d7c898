"""FMU states of the pythonfmu FMUs: fmi2Get/Set/FreeFMUstate and their serialization.

pythonfmu 0.7.0's ``fmi2GetFMUstate`` keeps the object returned by ``_get_fmu_state`` by
reference and ``fmi2FreeFMUstate`` only drops that reference; its default saves the registered
variables only and serializes them as JSON. Here a state is a :class:`FmuState` holding a deep
copy of the variables *and* the component's state (:meth:`hosm_core.component.Component.get_state`:
differentiator, held samples, integrators),
serialized by :func:`encode_state` (a header with magic, format version, model name, length
and SHA-256, then a pickle restricted to hosm_core's classes and numpy arrays). A state freed
by the host is kept (marked freed) among the last :data:`FREED_STATES_KEPT` ones, so that
setting it is rejected instead of reading freed memory.

Class-level calls: ``fmi2(De)SerializeFMUstate`` call ``_fmu_state_to_bytes`` /
``_fmu_state_from_bytes`` on the class, not the instance, and a failure there drops the same
three references as any failed call (:func:`pythonfmu_workarounds.repair_failed_call`).
pythonfmu re-executes the FMU script at every fmi2Instantiate and takes the class from the
script module; ``CoreSlave.__init_subclass__`` puts each execution's new class into the module,
so every FMU instance (C++ component) has a class of its own, and a class-level call knows its
instance (``_fmi_instance``) to log on and give back to.
"""
import collections
import hashlib
import importlib
import io
import pickle
import struct
import types

from .hosm_fmu_core import hosm_core, model_class
from .hosm_fmu_machine import FmiCallFailed

#: How many freed FMU states are kept (marked freed) so that setting one is rejected.
FREED_STATES_KEPT = 64

_freed_states = collections.deque(maxlen=FREED_STATES_KEPT)


class FmuState:
    """What ``fmi2GetFMUstate`` hands to the host: a deep copy of an instance's state.

    ``owner`` is the instance's component token (see :meth:`CoreSlave._token`), ``data`` a
    plain dict (variables, component, FMI state, time check), ``rejected`` the reason when
    ``fmi2DeSerializeFMUstate`` could not read its bytes.
    """

    __slots__ = ("owner", "model", "data", "freed", "rejected", "__weakref__")

    def __init__(self, owner, model, data, rejected=None):
        self.owner = owner
        self.model = model
        self.data = data
        self.freed = False
        self.rejected = rejected

    def __del__(self):
        # fmi2FreeFMUstate dropped the host's reference; keep the object (resurrected once, as
        # PEP 442 allows) so that a later fmi2SetFMUstate on the freed pointer is rejected
        try:
            self.freed = True
            self.data = None
            _freed_states.append(self)
        except Exception:  # interpreter shutdown: nothing to protect any more
            pass


_MAGIC = b"HOSMFMUS"
_FORMAT_VERSION = 1
_HEADER = struct.Struct("<8sHH")  # magic, format version, length of the model name
_TRAILER = struct.Struct("<Q32s")  # payload length, SHA-256 of the payload


def _core_name(module):
    """``_hosm_core_bundle_<hash>.x`` (this FMU's private copy) -> ``hosm_core.x``."""
    root = hosm_core.__name__
    if module == root or module.startswith(root + "."):
        return "hosm_core" + module[len(root):]
    return None


class _StatePickler(pickle.Pickler):
    # classes and functions of the bundled hosm_core are stored by their public name, so a
    # state serialized by one copy of the FMU reads in another (its private module name
    # depends on where the FMU was extracted)
    def persistent_id(self, obj):
        if isinstance(obj, (type, types.FunctionType)):
            module = _core_name(getattr(obj, "__module__", None) or "")
            if module is not None:
                return (module, obj.__qualname__)
        return None


#: the only globals a state's payload may name besides hosm_core's (numpy arrays and scalars)
_SAFE_GLOBALS = {
    ("numpy._core.multiarray", "_reconstruct"), ("numpy.core.multiarray", "_reconstruct"),
    ("numpy._core.multiarray", "scalar"), ("numpy.core.multiarray", "scalar"),
    ("numpy", "ndarray"), ("numpy", "dtype"), ("copyreg", "_reconstructor"),
    ("builtins", "object"), ("builtins", "complex"),
}


class _StateUnpickler(pickle.Unpickler):
    def persistent_load(self, pid):
        try:
            module, qualname = pid
            if module != "hosm_core" and not module.startswith("hosm_core."):
                raise ValueError
            obj = importlib.import_module(hosm_core.__name__ + module[len("hosm_core"):])
            for part in qualname.split("."):
                obj = getattr(obj, part)
        except (ValueError, TypeError, ImportError, AttributeError):
            raise pickle.UnpicklingError(f"reference {pid!r}: expected a class or function "
                                         "of hosm_core") from None
        return obj

    def find_class(self, module, name):
        if (module, name) not in _SAFE_GLOBALS:
            raise pickle.UnpicklingError(f"global {module}.{name}: expected only hosm_core "
                                         "classes, numpy arrays and plain values")
        return super().find_class(module, name)


def encode_state(model, data):
    """The bytes of an FMU state: a header, then a pickle of the plain dict ``data``.

    Layout (little-endian): ``b"HOSMFMUS"``, format version (uint16), length of the model name
    (uint16), the model name (UTF-8), payload length (uint64), SHA-256 of the payload (32
    bytes), payload (pickle protocol 4; hosm_core's classes by their public names).
    """
    buf = io.BytesIO()
    _StatePickler(buf, protocol=4).dump(data)
    payload = buf.getvalue()
    name = model.encode("utf-8")
    return b"".join((_HEADER.pack(_MAGIC, _FORMAT_VERSION, len(name)), name,
                     _TRAILER.pack(len(payload), hashlib.sha256(payload).digest()), payload))


def decode_state(model, raw):
    """The dict of :func:`encode_state`; ValueError naming what is wrong with ``raw``."""
    raw = bytes(raw)
    n = len(raw)
    if n < _HEADER.size:
        raise ValueError(f"FMU state of {n} bytes: expected at least {_HEADER.size} bytes of "
                         "header")
    magic, version, name_len = _HEADER.unpack_from(raw)
    if magic != _MAGIC:
        raise ValueError(f"FMU state header {magic!r}: expected {_MAGIC!r} (bytes written by "
                         "fmi2SerializeFMUstate of a hosm FMU)")
    if version != _FORMAT_VERSION:
        raise ValueError(f"FMU state format version {version}: expected {_FORMAT_VERSION}")
    start = _HEADER.size + name_len + _TRAILER.size
    if n < start:
        raise ValueError(f"FMU state of {n} bytes: expected at least {start} bytes of header")
    name = raw[_HEADER.size:_HEADER.size + name_len].decode("utf-8", "replace")
    if name != model:
        raise ValueError(f"FMU state of model {name!r}: expected a state of {model!r}")
    length, digest = _TRAILER.unpack_from(raw, _HEADER.size + name_len)
    payload = raw[start:]
    if length != len(payload):
        raise ValueError(f"FMU state payload of {len(payload)} bytes: expected {length} bytes "
                         "(the length in its header; truncated or extended bytes)")
    if hashlib.sha256(payload).digest() != digest:
        raise ValueError("FMU state payload: expected the SHA-256 in its header (corrupt bytes)")
    try:
        data = _StateUnpickler(io.BytesIO(payload)).load()
    except Exception as exc:
        raise ValueError(f"FMU state payload: {exc}") from None
    if not isinstance(data, dict):
        raise ValueError(f"FMU state payload of type {type(data).__name__}: expected a dict")
    return data


class FmuStates:
    """fmi2Get/Set/FreeFMUstate and (De)SerializeFMUstate; mixed into ``CoreSlave``."""

    def _token(self):
        """Who owns this instance's FMU states: its component (the class that pythonfmu made
        for it, kept across fmi2Reset), or the object itself outside pythonfmu's wrapper."""
        return type(self) if self._wrapped and type(self)._fmi_unique else self

    def _snapshot(self):
        # the values are plain numbers and the names strings; the component copies its own
        return {
            "names": self._names,
            "values": {name: self._value(name) for name in self._names},
            "core": self.core.get_state(),
            "state": self._state,
            "failure": self._failure,
            "setup": self._setup,
            "start_time": self._start_time,
            "t_prev": self._t_prev,
            "h_prev": self._h_prev,
        }

    def _get_fmu_state(self):
        try:
            return FmuState(self._token(), self.modelName, self._snapshot())
        except Exception as exc:
            self._fail("fmi2GetFMUstate", exc)

    def _set_fmu_state(self, state):
        call = "fmi2SetFMUstate"
        model = getattr(state, "model", None)
        if type(state).__name__ != "FmuState" or not isinstance(model, str):
            self._fail(call, FmiCallFailed(
                f"FMU state of type {type(state).__name__}: expected a state made by "
                f"fmi2GetFMUstate or fmi2DeSerializeFMUstate of {self.modelName}"))
        if model != self.modelName:
            self._fail(call, FmiCallFailed(f"FMU state of {model!r}: expected a state of "
                                           f"{self.modelName!r}"))
        if state.freed:
            self._fail(call, FmiCallFailed("FMU state freed by fmi2FreeFMUstate: expected a "
                                           "state that is still allocated"))
        if state.rejected is not None:
            self._fail(call, FmiCallFailed(f"FMU state rejected by fmi2DeSerializeFMUstate "
                                           f"({state.rejected}): expected a valid state"))
        if type(state) is not FmuState or state.owner is not self._token():
            self._fail(call, FmiCallFailed(
                f"FMU state of another instance: expected a state of {self.instance_name!r} "
                "(fmi2GetFMUstate or fmi2DeSerializeFMUstate on this instance)"))
        try:
            data = state.data
            if tuple(data["names"]) != self._names:
                raise FmiCallFailed(f"FMU state with variables {data['names']}: expected "
                                    f"{self._names}")
            values = data["values"]
            for where in (self._params, self._inputs):
                for name in where:
                    where[name] = values[name]
            self._out = {name: values[name] for name in self._nan_outputs}
            self.core.set_state(data["core"])
            self._failure = data["failure"]
            self._setup = data["setup"]
            self._start_time = data["start_time"]
            self._t_prev = data["t_prev"]
            self._h_prev = data["h_prev"]
            self._enter(data["state"])
        except Exception as exc:
            self._fail(call, exc)

    @classmethod
    def _fmu_state_to_bytes(cls, state):
        try:
            if type(state) is not FmuState or state.freed or state.data is None:
                raise FmiCallFailed("FMU state: expected a state made by fmi2GetFMUstate or "
                                    "fmi2DeSerializeFMUstate and not freed")
            return encode_state(state.model, state.data)
        except Exception as exc:
            return cls._class_failure("fmi2SerializeFMUstate", exc, b"")

    @classmethod
    def _fmu_state_from_bytes(cls, raw):
        instance = cls._live_instance()
        owner = instance._token() if instance is not None else None
        model = instance.modelName if instance is not None else cls.__name__
        try:
            data = decode_state(model, raw)
            if tuple(data.get("names", ())) != instance_names(instance, cls):
                raise ValueError(f"FMU state with variables {data.get('names')}: expected "
                                 f"the variables of this build of {model}")
            return FmuState(owner, model, data)
        except Exception as exc:
            return cls._class_failure("fmi2DeSerializeFMUstate", exc,
                                      FmuState(owner, model, None, rejected=str(exc)))

    @classmethod
    def _live_instance(cls):
        ref = cls.__dict__.get("_fmi_instance")
        return ref() if ref is not None else None

    @classmethod
    def _class_failure(cls, call, exc, fallback):
        """A class-level call failed: fail on the instance it belongs to when that is known
        (fmi2Fatal with the reason logged), else return ``fallback`` (no exception may leave a
        class-level call whose instance is unknown: its references could not be given back)."""
        instance = cls._live_instance()
        if instance is not None and cls._fmi_unique:
            instance._fail(call, exc)
        if instance is None and not cls.__dict__.get("_fmi_unique"):
            raise exc  # outside pythonfmu's wrapper: an ordinary exception
        return fallback


def instance_names(instance, cls):
    """The variable names of ``instance`` (or, without one, of a fresh ``cls()``)."""
    if instance is not None:
        return instance._names
    return tuple(row.name for row in model_class(cls.component).TABLE)
