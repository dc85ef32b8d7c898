"""libcosim (Open Simulation Platform, through ``libcosimpy``), a master that shares no code
with fmpy: its fixed-step algorithm runs a system of FMUs in Jacobi order, on integer
nanoseconds.

libcosim's recorded *inputs* lag one sample behind ours (its observer reads them before the
step's transfer); its outputs agree at every sample. ``libcosimpy`` is optional: it is
imported when a run starts, and :class:`~hosm.toolchains.common.ExternalMasterUnavailable`
names ``tools/install_external_masters.sh`` (which pins ``libcosimpy==0.0.6``) when it is
absent. Every pythonfmu FMU is instantiated through
:class:`hosm.pythonfmu_support.HostRepairs`.
"""
from pathlib import Path

import numpy as np

from ..pythonfmu_support import HostRepairs
from .common import (INSTALL_SCRIPT, ExternalMasterError, ExternalMasterUnavailable, Master,
                     check_fmus, import_optional, step_count)

__all__ = ["LIBCOSIMPY_VERSION", "run_libcosim", "run", "MASTER"]

#: The libcosimpy release this module was written and tested against.
LIBCOSIMPY_VERSION = "0.0.6"


def _samples(lib, observer, slave, ref, type_name, count):
    """Read ``count`` time-series samples from step 0 with the C API.

    libcosimpy 0.0.6's ``time_series_real_samples`` trims its arrays by counting zero
    step numbers, which drops the last sample whenever step 0 is requested; the C
    function's return value is the true count.
    """
    import ctypes as ct

    c_type = {"Real": ct.c_double, "Integer": ct.c_int}[type_name]
    name = {"Real": "cosim_observer_slave_get_real_samples",
            "Integer": "cosim_observer_slave_get_integer_samples"}[type_name]
    # a private prototype, so libcosimpy's own argtypes on the shared symbol stay untouched
    prototype = ct.CFUNCTYPE(ct.c_int64, ct.c_void_p, ct.c_int, ct.c_uint32, ct.c_int64,
                             ct.c_size_t, ct.POINTER(c_type), ct.POINTER(ct.c_int64),
                             ct.POINTER(ct.c_int64))
    func = prototype((name, lib))
    values = (c_type * count)()
    steps = (ct.c_int64 * count)()
    times = (ct.c_int64 * count)()
    got = func(ct.cast(observer.ptr(), ct.c_void_p), slave, ref, 0, count, values, steps, times)
    return got, np.ctypeslib.as_array(values).copy(), np.ctypeslib.as_array(steps).copy(), \
        np.ctypeslib.as_array(times).copy()


def _release_frames(exc):
    """Clear the locals of the finished frames in ``exc``'s tracebacks (and its chain).

    A traceback keeps its frames' locals alive. Native co-simulation objects kept that way
    until interpreter shutdown destroy their pythonfmu instances too late, and the process
    dies of SIGSEGV at exit; clearing the frames destroys them now.
    """
    import traceback

    seen = set()
    while exc is not None and id(exc) not in seen:
        seen.add(id(exc))
        traceback.clear_frames(exc.__traceback__)
        exc = exc.__cause__ or exc.__context__


def _simulate(system, n, tau, tau_ns, log_level):
    """Build, run and read one libcosim execution (see :func:`run`)."""
    from libcosimpy.CosimEnums import CosimVariableType
    from libcosimpy.CosimExecution import CosimExecution
    from libcosimpy.CosimLogging import CosimLogLevel, log_output_level
    from libcosimpy.CosimObserver import CosimObserver
    from libcosimpy.CosimSlave import CosimLocalSlave
    from libcosimpy._internal import get_last_error_message, libcosimc

    desc = system.variables
    try:
        log_output_level(CosimLogLevel[str(log_level).upper()])
    except KeyError:
        raise ExternalMasterError(f"log_level = {log_level!r}: expected one of "
                                  f"{', '.join(l.name.lower() for l in CosimLogLevel)}") from None

    def fail(what):
        raise ExternalMasterError(f"libcosim: {what} failed: {get_last_error_message()}")

    execution = CosimExecution.from_step_size(tau_ns)
    slaves, index, refs = [], {}, {}
    for inst, path in system.fmus.items():
        def add(inst=inst, path=path):
            slave = CosimLocalSlave(fmu_path=str(Path(path).resolve()), instance_name=inst)
            slaves.append(slave)  # keep the wrappers alive as long as the execution
            return execution.add_local_slave(slave)
        repairs = HostRepairs.for_fmu_file(path, inst)  # a pythonfmu FMU: its workarounds
        idx = add() if repairs is None else repairs.instantiate(add)
        if idx is None or idx < 0:
            fail(f"loading {inst} from {path}")
        index[inst] = idx
        refs[inst] = {v.name.decode(): v.reference for v in execution.slave_variables(idx)}

    setters = {"Real": execution.real_initial_value, "Integer": execution.integer_initial_value,
               "Boolean": execution.boolean_initial_value,
               "String": execution.string_initial_value}
    for inst, values in system.start_values.items():
        for var, value in values.items():
            if not setters[desc[inst][var].type](index[inst], refs[inst][var], value):
                fail(f"setting the initial value {inst}.{var} = {value!r}")
    connectors = {"Real": execution.connect_real_variables,
                  "Integer": execution.connect_integer_variables,
                  "Boolean": execution.connect_boolean_variables,
                  "String": execution.connect_string_variables}
    for si, sv, di, dv in system.connections:
        # libcosimpy 0.0.6 returns the C status here (0 on success), not a bool
        rc = connectors[desc[si][sv].type](index[si], refs[si][sv], index[di], refs[di][dv])
        if not (rc is True or (not isinstance(rc, bool) and rc == 0)):
            fail(f"connecting {si}.{sv} -> {di}.{dv}")

    observer = CosimObserver.create_time_series(buffer_size=n + 1)
    if not execution.add_observer(observer):
        fail("adding the time-series observer")
    vtypes = {"Real": CosimVariableType.REAL, "Integer": CosimVariableType.INTEGER}
    for inst, var in system.record:
        if not observer.start_time_series(index[inst], refs[inst][var],
                                          vtypes[desc[inst][var].type]):
            fail(f"observing {inst}.{var}")

    if not execution.step(n):
        fail(f"stepping {n} steps of {tau_ns} ns")

    columns = {}
    for inst, var in system.record:
        got, values, steps, times = _samples(libcosimc(), observer, index[inst],
                                                      refs[inst][var], desc[inst][var].type,
                                                      n + 1)
        if got != n + 1 or not np.array_equal(steps, np.arange(n + 1)) \
                or not np.array_equal(times, np.arange(n + 1, dtype=np.int64) * tau_ns):
            raise ExternalMasterError(
                f"libcosim: {inst}.{var}: expected samples at steps 0..{n}, got {got} samples "
                f"(steps {steps[:got].tolist()[:5]}...)")
        columns[(inst, var)] = values
    return system.result(n, tau, columns)


def run(system, tau, stop, *, log_level="warning", out_dir=None, ssp_path=None, env=None):
    """Run a checked system (:func:`~hosm.toolchains.common.check_fmus`) with libcosim: the
    :class:`~hosm.toolchains.common.Master` entry (``out_dir``, ``ssp_path`` and ``env`` are
    not used). See :func:`run_libcosim`."""
    n = step_count(tau, stop)
    tau_ns = round(float(tau) * 1e9)
    if tau_ns < 1 or abs(tau_ns - float(tau) * 1e9) > 1e-3:
        raise ExternalMasterError(
            f"tau = {tau!r}: libcosim counts time in integer nanoseconds; expected a whole "
            f"number of ns")
    for inst, var in system.record:
        if system.variables[inst][var].type not in ("Real", "Integer"):
            raise ExternalMasterError(
                f"record entry {inst}.{var}: type {system.variables[inst][var].type}; "
                f"libcosim's time-series observer records Real and Integer variables only")

    import_optional("libcosimpy.CosimExecution", "libcosimpy", LIBCOSIMPY_VERSION)
    from libcosimpy._internal import libcosimc
    try:
        libcosimc()  # loads libcosimc.so, which libcosimpy imports lazily
    except OSError as exc:
        raise ExternalMasterUnavailable(
            f"libcosimpy's libcosimc.so does not load ({exc}). Reinstall with "
            f"`bash {INSTALL_SCRIPT}` (pins libcosimpy=={LIBCOSIMPY_VERSION}).") from exc
    try:
        return _simulate(system, n, tau, tau_ns, log_level)
    except BaseException as exc:
        _release_frames(exc)
        raise


def run_libcosim(fmus, connections, start_values, tau, stop, record, *, log_level="warning"):
    """Run a system of FMUs with libcosim's fixed-step (Jacobi) algorithm.

    Parameters
    ----------
    fmus : dict of str to path-like
        Instance name -> ``.fmu`` path.
    connections : list of tuple of str
        ``(src_instance, src_var, dst_instance, dst_var)``; an output to an input of the
        same type.
    start_values : dict of str to dict of str to float, int or bool
        Instance -> variable -> value, applied as libcosim initial values (set after
        instantiation, before ``fmi2EnterInitializationMode``). Values are converted to the
        declared type (an int for a Real is fine).
    tau : float
        Communication step in seconds; ``tau * 1e9`` must be a whole number of
        nanoseconds, since libcosim counts time in integer nanoseconds.
    stop : float
        Stop time in seconds, a whole multiple of ``tau``.
    record : list of tuple of str
        ``(instance, var)`` pairs to record at every step (Real or Integer only).
    log_level : {"trace", "debug", "info", "warning", "error", "fatal"}, optional
        libcosim's console log level (a process-wide setting), by default ``"warning"``.

    Returns
    -------
    dict of str to numpy.ndarray
        ``"time"`` (``k * tau``, ``k = 0 .. n``) and ``"inst.var"`` for every record entry.
        Sample 0 is taken after initialization. Outputs agree with the reference Jacobi
        loop at every sample; inputs lag by one sample (see :mod:`hosm.toolchains.libcosim`).

    Raises
    ------
    ExternalMasterUnavailable
        libcosimpy is not installed.
    ExternalMasterError
        Invalid arguments, or libcosim failed.
    """
    system = check_fmus(fmus, connections, start_values, record)
    return run(system, tau, stop, log_level=log_level)


#: the registry's entry (:data:`hosm.toolchains.registry.MASTERS`)
MASTER = Master("libcosim", "libcosim", run, "libcosim through libcosimpy "
                f"{LIBCOSIMPY_VERSION} (Jacobi, integer nanoseconds)")
