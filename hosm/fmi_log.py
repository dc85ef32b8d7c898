"""The FMUs' messages and failures for :mod:`hosm.master`: :class:`FMUError`, the FMI 2.0
callbacks (:class:`FMI2Callbacks`) and a master's log of its FMUs' messages.

FMI 2.0 messages: the standard's logger is variadic, which ctypes cannot receive, so every
message goes through fmpy's formatting proxy, which forwards to ONE target per process.
That target is :data:`_FMI2_LOGGER`, made once with this module; it hands each message to
the sink its ``componentEnvironment`` names (:class:`FMI2Callbacks`), so every run, and any
other code of the process that makes its callbacks here, gets its own FMUs' messages and
nothing points at freed memory.
"""
import ctypes
import weakref
from ctypes import byref

from fmpy.fmi1 import calloc, free
from fmpy.fmi2 import (fmi2CallbackAllocateMemoryTYPE, fmi2CallbackFreeMemoryTYPE,
                       fmi2CallbackFunctions, fmi2CallbackLoggerTYPE)

from hosm_core.errors import SimulationError

STATUS = ["OK", "WARNING", "DISCARD", "ERROR", "FATAL", "PENDING"]


class FMUError(SimulationError):
    """An FMU could not be loaded or an FMI call failed. ``result`` holds the rows kept so far
    (None before the first step); ``log`` the FMUs' logged messages.

    Parameters
    ----------
    message : str
        One line: what failed, where, why.
    result : numpy.ndarray, optional
        The rows recorded up to the failure.
    log : sequence of str
        The FMUs' logged messages.
    """

    def __init__(self, message, result=None, log=()):
        super().__init__(message)
        self.result = result
        self.log = list(log)


def _route(env, instance, status, category, message):
    """The one target of fmpy's logger proxy: the message to the sink of the callbacks the
    FMU was given (its componentEnvironment points at their weak reference), or nowhere when
    they are gone or were not made by :class:`FMI2Callbacks`."""
    if not env:
        return
    owner = ctypes.cast(env, ctypes.POINTER(ctypes.py_object)).contents.value()
    if owner is not None:
        owner.sink(instance.decode(errors="replace"), status, category, message)


# made once, never rebound: the proxy may call it at any time, from any FMU of the process
_FMI2_LOGGER = fmi2CallbackLoggerTYPE(_route)
_ALLOCATE = fmi2CallbackAllocateMemoryTYPE(calloc)
_FREE = fmi2CallbackFreeMemoryTYPE(free)


class FMI2Callbacks:
    """``fmi2CallbackFunctions`` whose logger hands each message, formatted, to ``sink``.

    Give :attr:`struct` to ``FMU2Slave.instantiate(callbacks=...)`` and keep this object as
    long as the instance lives (the FMU keeps a pointer to the struct). The messages of every
    FMI 2.0 FMU of the process pass through fmpy's formatting proxy to :func:`_route`, which
    reads the receiving callbacks from the componentEnvironment: two sets of callbacks (two
    masters, a test harness beside a run) never receive each other's messages, whichever
    was made last.

    Parameters
    ----------
    sink : callable
        ``sink(instance, status, category, message)``: ``instance`` a str, ``status`` the
        fmi2Status, ``category`` and ``message`` bytes.
    """

    def __init__(self, sink):
        self.sink = sink
        self._env = ctypes.py_object(weakref.ref(self))
        self.struct = _proxied(componentEnvironment=ctypes.addressof(self._env))

    @staticmethod
    def claim():
        """Make :func:`_route` the proxy's target again. An FMU instantiated with fmpy's
        default callbacks (``FMU2Slave.instantiate()`` without ``callbacks``, fmpy's
        ``simulate_fmu``) takes it for fmpy's printer, which lives only as long as that FMU:
        claim it before calls whose messages matter (every
        :meth:`hosm.master.Cosimulation.run` does)."""
        _proxied()


def _proxied(**fields):
    """New callbacks on the router, registered with fmpy's proxy (which makes it the target
    and puts itself in the struct's logger)."""
    from fmpy.logging import addLoggerProxy
    struct = fmi2CallbackFunctions(logger=_FMI2_LOGGER, allocateMemory=_ALLOCATE,
                                   freeMemory=_FREE, **fields)
    addLoggerProxy(byref(struct))
    return struct


class MasterLog:
    """The FMUs' logger callbacks (FMI 2.0: :class:`FMI2Callbacks`; FMI 3.0: one per
    instance, whose messages do not name it); keeps the messages."""

    def __init__(self):
        self.lines = []
        self._fmi2 = FMI2Callbacks(self._sink)
        self.callbacks = self._fmi2.struct

    def _sink(self, instance, status, category, message):
        self._keep(instance, status, message)

    def _keep(self, instance, status, message):
        self.lines.append(f"[{STATUS[status] if 0 <= status < 6 else status}] "
                          f"{instance}: {message.decode(errors='replace')}")

    def fmi3_logger(self, instance):
        """The fmi3LogMessageCallback of one FMI 3.0 instance.

        Parameters
        ----------
        instance : str
            The instance's name, which its messages get.
        """
        def log(env, status, category, message):
            self._keep(instance, status, message)
        return log

    def failure(self, where, err, result=None):
        """The :class:`FMUError` of a failed call, with the FMU's own last error message.

        Parameters
        ----------
        where : str
            What failed ("step 180 at t = 1.8 of 'controller'", ...).
        err : Exception
            The failed call's exception.
        result : numpy.ndarray, optional
            The rows recorded up to the failure.
        """
        msg = f"{where} failed ({err})"
        # the FMU's own reason is logged as ERROR; pythonfmu then adds a FATAL "unknown error"
        errors = ([m for m in self.lines if m.startswith("[ERROR]")]
                  or [m for m in self.lines if m.startswith("[FATAL]")])
        if errors:
            msg += ": " + errors[-1]
        return FMUError(msg, result, self.lines)
