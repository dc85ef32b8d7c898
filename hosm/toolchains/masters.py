"""Independent co-simulation masters for FMI 2.0 co-simulation FMUs.

This module runs a system of FMUs under two masters that share no code with fmpy:
`libcosim <https://github.com/open-simulation-platform/libcosim>`_ (Open Simulation
Platform, through ``libcosimpy``) and `Ecos <https://github.com/Ecos-platform/ecos>`_
(through ``ecospy``, both its Python API and its C++ command-line tool on an SSP file).
The SSP files come from :mod:`hosm.toolchains.ssp`; the FMI cross-check trees and their
validation are :mod:`hosm.toolchains.crosscheck`'s.

``libcosimpy`` and ``ecospy`` are optional: they are imported lazily inside the functions
that need them, and :class:`ExternalMasterUnavailable` names the missing package and
``tools/install_external_masters.sh`` (which pins ``libcosimpy==0.0.6`` and
``ecospy==0.7.2`` and PyPI's ``tbb``, whose ``libtbb.so.12`` ecospy links; no root
needed) when one is absent.

Time alignment
--------------
Every function returns ``{"time": ndarray, "inst.var": ndarray, ...}`` with ``time`` always
``k * tau`` (never an accumulated float). How each tool's samples line up with a plain Jacobi
loop on :class:`fmpy.fmi2.FMU2Slave` (libcosim's inputs lag one step, Ecos's CLI prints six
decimals, fmpy's SSP runner has no initial transfer, ...) is written out, with the reference
loop, in the tool-chain guide (``docs/guides/toolchains.md``, "How each tool's samples line
up"); ``tests/test_external_masters_smoke.py`` checks it to 1e-12.

Command-line tool and libpython
-------------------------------
pythonfmu's linux64 binary is not linked to libpython. Inside a Python process (fmpy,
libcosimpy, ecospy) the interpreter is already loaded, but the Ecos C++ CLI crashes
(SIGSEGV) unless libpython is preloaded. :func:`run_ecos_cli_ssp` therefore runs it with
``LD_PRELOAD`` set to the running interpreter's shared library (``sysconfig``'s
``LIBDIR``/``INSTSONAME``, e.g. ``/root/.pyenv/versions/3.11.7/lib/libpython3.11.so.1.0``),
``PYTHONHOME=sys.base_prefix`` (so the embedded interpreter finds the standard library)
and ``PYTHONPATH`` set to the caller's ``sys.path`` (so it finds the virtualenv's
site-packages, numpy included). See :func:`embedded_python_env`.

pythonfmu's runtime defects
---------------------------
:func:`run_libcosim` and :func:`run_ecos` instantiate every pythonfmu FMU through
:class:`hosm.pythonfmu_support.HostRepairs`, so an FMU whose script lacks ``keep_alive`` keeps
its namespace and its library's exit path is guarded. After a Python exception in such an FMU
libcosim and Ecos free (or keep calling) the instance themselves, so only an FMU that gives its
references back (``repair_failed_call``, as hosm's FMUs do) survives that. The Ecos
command-line tool is a C++ process: there only what the FMU's own script does applies.
"""
from __future__ import annotations

import csv
import importlib
import importlib.util
import os
import signal
import subprocess
import sys
import sysconfig
import zipfile
from pathlib import Path

import numpy as np

from ..pythonfmu_support import HostRepairs

try:  # the project's error hierarchy, when it is importable
    from hosm_core.errors import HosmError as _HosmError
except ImportError:  # pragma: no cover - hosm_core ships with this package
    _HosmError = None

__all__ = [
    "ExternalMasterUnavailable",
    "ExternalMasterError",
    "INSTALL_SCRIPT",
    "LIBCOSIMPY_VERSION",
    "ECOSPY_VERSION",
    "run_libcosim",
    "run_ecos",
    "run_ecos_cli_ssp",
    "embedded_python_env",
]

#: The script that installs the optional masters (relative to the repository root).
INSTALL_SCRIPT = "tools/install_external_masters.sh"
#: The libcosimpy release this module was written and tested against.
LIBCOSIMPY_VERSION = "0.0.6"
#: The ecospy release this module was written and tested against.
ECOSPY_VERSION = "0.7.2"

_ERROR_BASES = (_HosmError, RuntimeError) if _HosmError is not None else (RuntimeError,)


class ExternalMasterUnavailable(*_ERROR_BASES):
    """An optional co-simulation master (libcosimpy, ecospy or its CLI) cannot be used.

    Derives from :class:`hosm_core.errors.HosmError` (when importable) and from
    :class:`RuntimeError`. The message names the missing piece and the install script.
    """


class ExternalMasterError(*_ERROR_BASES):
    """A co-simulation run or a file written for one failed, or its arguments are invalid.

    Derives from :class:`hosm_core.errors.HosmError` (when importable) and from
    :class:`RuntimeError`.
    """


_SSP_NS = {
    "ssd": "http://ssp-standard.org/SSP1/SystemStructureDescription",
    "ssc": "http://ssp-standard.org/SSP1/SystemStructureCommon",
    "ssv": "http://ssp-standard.org/SSP1/SystemStructureParameterValues",
}
_NP_DTYPES = {"Real": np.float64, "Integer": np.int64, "Boolean": np.bool_}


# --------------------------------------------------------------------------------------
# shared helpers
# --------------------------------------------------------------------------------------

def tbb_library_dir():
    """The folder of ``libtbb.so.12`` from PyPI's ``tbb`` package (``sys.prefix/lib``, where
    its wheel puts it), or None. ecospy's ``libecosc.so`` and ``ecos`` binary link it, and
    ``tools/install_external_masters.sh`` gives both a run path to this folder, so neither
    needs ``LD_LIBRARY_PATH``, a preload or a system ``libtbb12``."""
    d = Path(sys.prefix) / "lib"
    return d if (d / "libtbb.so.12").is_file() else None


def _import_optional(module, package, extra=""):
    """Import ``module`` or raise :class:`ExternalMasterUnavailable`."""
    try:
        importlib.import_module(package)
        return importlib.import_module(module)
    except (ImportError, OSError) as exc:
        raise ExternalMasterUnavailable(
            f"{package} is not usable ({type(exc).__name__}: {exc}). {extra}"
            f"Install it with `bash {INSTALL_SCRIPT}` (pins {package}=="
            f"{LIBCOSIMPY_VERSION if package == 'libcosimpy' else ECOSPY_VERSION})."
        ) from exc


def _sys_path():
    """The existing directories of ``sys.path`` (less the FMUs' ``resources/``,
    :func:`hosm.isolation.importable_path`), as a ``PYTHONPATH`` value."""
    from hosm.isolation import importable_path
    return os.pathsep.join(dict.fromkeys(
        str(Path(p).resolve()) for p in importable_path() if Path(p).is_dir()))


def _steps(tau, stop):
    """The number of steps ``n`` with ``n * tau == stop``: :func:`hosm_core.closed_loop.step_count`
    (the one step counter), its ParameterError raised as ExternalMasterError."""
    from hosm_core.closed_loop import step_count
    from hosm_core.errors import ParameterError
    try:
        return step_count(tau, stop)
    except ParameterError as e:
        raise ExternalMasterError(str(e)) from None


def _describe(fmus):
    """Read every FMU's model description: ``{inst: {var: ScalarVariable}}``."""
    from fmpy import read_model_description
    from hosm.system import fmu_variables
    if not fmus:
        raise ExternalMasterError("fmus = {}: expected at least one instance")
    out = {}
    for inst, path in fmus.items():
        if not isinstance(inst, str) or not inst or "::" in inst or "." in inst:
            raise ExternalMasterError(
                f"instance name {inst!r}: expected a non-empty string without '.' or '::'")
        path = Path(path)
        if not path.is_file():
            raise ExternalMasterError(f"fmus[{inst!r}] = {str(path)!r}: no such file")
        md = read_model_description(str(path), validate=False)
        if md.coSimulation is None:
            raise ExternalMasterError(f"fmus[{inst!r}] = {str(path)!r}: not a co-simulation FMU")
        out[inst] = fmu_variables({inst: md})[inst]  # FMI 3.0's types in FMI 2.0's names
    return out


def _check_system(desc, connections, start_values, record, require_record=True):
    """Validate the system with :func:`hosm.system.check_system` (the one validator).

    Returns ``(connections, start_values, record)`` with start values converted to the
    declared types.
    """
    from hosm.system import check_system
    system = check_system(desc, connections, start_values, record, error=ExternalMasterError,
                          require_record=require_record)
    return list(system.connections), system.start_values, list(system.record)


def _result(n, tau, columns, desc):
    """Assemble the result dictionary with ``time = k * tau``."""
    out = {"time": np.arange(n + 1, dtype=np.float64) * float(tau)}
    for (inst, var), values in columns.items():
        dtype = _NP_DTYPES.get(desc[inst][var].type, object)
        out[f"{inst}.{var}"] = np.asarray(values, dtype=dtype)
    return out


# --------------------------------------------------------------------------------------
# libcosim
# --------------------------------------------------------------------------------------

def _libcosim_samples(lib, observer, slave, ref, type_name, count):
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


def _libcosim_simulate(fmus, desc, conns, starts, rec, n, tau, tau_ns, log_level):
    """Build, run and read one libcosim execution (see :func:`run_libcosim`)."""
    from libcosimpy.CosimEnums import CosimVariableType
    from libcosimpy.CosimExecution import CosimExecution
    from libcosimpy.CosimLogging import CosimLogLevel, log_output_level
    from libcosimpy.CosimObserver import CosimObserver
    from libcosimpy.CosimSlave import CosimLocalSlave
    from libcosimpy._internal import get_last_error_message, libcosimc

    try:
        log_output_level(CosimLogLevel[str(log_level).upper()])
    except KeyError:
        raise ExternalMasterError(f"log_level = {log_level!r}: expected one of "
                                  f"{', '.join(l.name.lower() for l in CosimLogLevel)}") from None

    def fail(what):
        raise ExternalMasterError(f"libcosim: {what} failed: {get_last_error_message()}")

    execution = CosimExecution.from_step_size(tau_ns)
    slaves, index, refs = [], {}, {}
    for inst, path in fmus.items():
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
    for inst, values in starts.items():
        for var, value in values.items():
            if not setters[desc[inst][var].type](index[inst], refs[inst][var], value):
                fail(f"setting the initial value {inst}.{var} = {value!r}")
    connectors = {"Real": execution.connect_real_variables,
                  "Integer": execution.connect_integer_variables,
                  "Boolean": execution.connect_boolean_variables,
                  "String": execution.connect_string_variables}
    for si, sv, di, dv in conns:
        # libcosimpy 0.0.6 returns the C status here (0 on success), not a bool
        rc = connectors[desc[si][sv].type](index[si], refs[si][sv], index[di], refs[di][dv])
        if not (rc is True or (not isinstance(rc, bool) and rc == 0)):
            fail(f"connecting {si}.{sv} -> {di}.{dv}")

    observer = CosimObserver.create_time_series(buffer_size=n + 1)
    if not execution.add_observer(observer):
        fail("adding the time-series observer")
    vtypes = {"Real": CosimVariableType.REAL, "Integer": CosimVariableType.INTEGER}
    for inst, var in rec:
        if not observer.start_time_series(index[inst], refs[inst][var],
                                          vtypes[desc[inst][var].type]):
            fail(f"observing {inst}.{var}")

    if not execution.step(n):
        fail(f"stepping {n} steps of {tau_ns} ns")

    columns = {}
    for inst, var in rec:
        got, values, steps, times = _libcosim_samples(libcosimc(), observer, index[inst],
                                                      refs[inst][var], desc[inst][var].type,
                                                      n + 1)
        if got != n + 1 or not np.array_equal(steps, np.arange(n + 1)) \
                or not np.array_equal(times, np.arange(n + 1, dtype=np.int64) * tau_ns):
            raise ExternalMasterError(
                f"libcosim: {inst}.{var}: expected samples at steps 0..{n}, got {got} samples "
                f"(steps {steps[:got].tolist()[:5]}...)")
        columns[(inst, var)] = values
    return _result(n, tau, columns, desc)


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
        loop at every sample; inputs lag by one sample (see the module docstring).

    Raises
    ------
    ExternalMasterUnavailable
        libcosimpy is not installed.
    ExternalMasterError
        Invalid arguments, or libcosim failed.
    """
    n = _steps(tau, stop)
    tau_ns = round(float(tau) * 1e9)
    if tau_ns < 1 or abs(tau_ns - float(tau) * 1e9) > 1e-3:
        raise ExternalMasterError(
            f"tau = {tau!r}: libcosim counts time in integer nanoseconds; expected a whole "
            f"number of ns")
    desc = _describe(fmus)
    conns, starts, rec = _check_system(desc, connections, start_values, record)
    for inst, var in rec:
        if desc[inst][var].type not in ("Real", "Integer"):
            raise ExternalMasterError(
                f"record entry {inst}.{var}: type {desc[inst][var].type}; libcosim's "
                f"time-series observer records Real and Integer variables only")

    _import_optional("libcosimpy.CosimExecution", "libcosimpy")
    from libcosimpy._internal import libcosimc
    try:
        libcosimc()  # loads libcosimc.so, which libcosimpy imports lazily
    except OSError as exc:
        raise ExternalMasterUnavailable(
            f"libcosimpy's libcosimc.so does not load ({exc}). Reinstall with "
            f"`bash {INSTALL_SCRIPT}` (pins libcosimpy=={LIBCOSIMPY_VERSION}).") from exc
    try:
        return _libcosim_simulate(fmus, desc, conns, starts, rec, n, tau, tau_ns, log_level)
    except BaseException as exc:
        _release_frames(exc)
        raise


# --------------------------------------------------------------------------------------
# Ecos (Python API)
# --------------------------------------------------------------------------------------

_ECOS_EXTRA = ("ecospy's native library needs libtbb.so.12, from PyPI's tbb package in "
               "this environment's lib/, found through the run path the install script sets. ")


def _run_in_child(name, args, kwargs, what, timeout):
    """Run ``name(*args, **kwargs)`` of this module in a child Python process
    (:func:`hosm.isolation.call`).

    A crash of native code in the child (Ecos dies of SIGSEGV when an FMU reports
    fmi2Fatal) becomes an :class:`ExternalMasterError` naming the signal instead of killing
    the caller; the function's own exceptions are re-raised as they are.
    """
    from ..isolation import ChildFailed, call
    try:
        return call(f"{__name__}:{name}", args, kwargs, timeout=timeout, what=what)
    except ChildFailed as exc:
        o = exc.outcome
        if o.timed_out:
            raise ExternalMasterError(f"{what}: no result after {timeout} s") from None
        tail = (o.stdout + o.stderr).strip()[-2000:]
        raise ExternalMasterError(
            f"{what} crashed ({o.how()}); an FMU that reports fmi2Error/fmi2Fatal (a Python "
            f"exception in a pythonfmu FMU) does this to Ecos\n{tail}") from None


def _ecos_structure(structure, EcosLib, fmus, desc, conns, starts):
    """Fill an ``EcosSimulationStructure``: the models, the connections and the start values
    as a parameter set; return the set's name (None without start values)."""
    for inst, path in fmus.items():
        try:
            structure.add_model(inst, str(Path(path).resolve()))
        except Exception as exc:
            raise ExternalMasterError(f"Ecos: loading {inst} from {path}: {exc}") from exc
    make = {"Real": structure.make_real_connection, "Integer": structure.make_int_connection,
            "Boolean": structure.make_bool_connection,
            "String": structure.make_string_connection}
    for si, sv, di, dv in conns:
        make[desc[si][sv].type](f"{si}::{sv}", f"{di}::{dv}")
    params = {f"{inst}::{var}": value for inst, values in starts.items()
              for var, value in values.items()}
    if not params:
        return None
    if not structure.add_parameter_set("hosm_start_values", params):
        raise ExternalMasterError(f"Ecos: parameter set rejected: {EcosLib.get_last_error()}")
    return "hosm_start_values"


def run_ecos(fmus, connections, start_values, tau, stop, record, *, log_level="warn",
             isolate=True, timeout=600.0):
    """Run a system of FMUs with Ecos's fixed-step (Jacobi) algorithm through ecospy.

    Parameters
    ----------
    fmus : dict of str to path-like
        Instance name -> ``.fmu`` path.
    connections : list of tuple of str
        ``(src_instance, src_var, dst_instance, dst_var)``; an output to an input of the
        same type.
    start_values : dict of str to dict of str to float, int or bool
        Instance -> variable -> value, passed to Ecos as a parameter set applied by
        ``init`` (before initialization mode). Values are converted to the declared type.
    tau : float
        Communication step in seconds.
    stop : float
        Stop time in seconds, a whole multiple of ``tau``.
    record : list of tuple of str
        ``(instance, var)`` pairs to record at every step (Real, Integer, Boolean or String).
    log_level : {"trace", "debug", "info", "warn", "err", "off"}, optional
        Ecos's log level (process-wide), by default ``"warn"``.
    isolate : bool, optional
        Run Ecos in a child Python process (default True; about half a second more), so
        that a crash of Ecos raises :class:`ExternalMasterError` instead of killing the
        caller. False runs it in this process.
    timeout : float, optional
        Seconds to wait for the child process when ``isolate``, by default 600.

    Returns
    -------
    dict of str to numpy.ndarray
        ``"time"`` (``k * tau``, ``k = 0 .. n``) and ``"inst.var"`` for every record entry.
        Sample 0 is read after ``init``; every sample agrees with the reference Jacobi loop,
        inputs included (see the module docstring).

    Raises
    ------
    ExternalMasterUnavailable
        ecospy (or libtbb12) is not installed.
    ExternalMasterError
        Invalid arguments, or Ecos failed or crashed.

    Notes
    -----
    ecos 0.7.2 ignores the status of ``fmi2DoStep``: an FMU that returns fmi2Discard
    (a pythonfmu ``do_step`` returning False) keeps being stepped without any error, and
    one that returns fmi2Error or fmi2Fatal (a Python exception) makes Ecos crash with
    SIGSEGV, hence ``isolate``. libcosim reports both as errors.
    """
    n = _steps(tau, stop)
    desc = _describe(fmus)
    conns, starts, rec = _check_system(desc, connections, start_values, record)
    if isolate:
        if importlib.util.find_spec("ecospy") is None:  # fail here, not in the child
            _import_optional("ecospy", "ecospy", _ECOS_EXTRA)
        fmus = {inst: str(Path(path).resolve()) for inst, path in fmus.items()}
        return _run_in_child("run_ecos", (fmus, conns, starts, tau, stop, rec),
                             {"log_level": log_level, "isolate": False}, "Ecos", timeout)
    ecospy = _import_optional("ecospy", "ecospy", _ECOS_EXTRA)
    EcosLib = ecospy.EcosLib
    try:
        EcosLib.set_log_level(str(log_level))
    except Exception as exc:  # ecospy raises bare Exceptions
        raise ExternalMasterError(f"log_level = {log_level!r}: {exc}") from exc

    structure = ecospy.EcosSimulationStructure()
    sim = None
    try:
        pset = _ecos_structure(structure, EcosLib, fmus, desc, conns, starts)
        repairs = [r for r in (HostRepairs.for_fmu_file(path, inst)
                               for inst, path in fmus.items()) if r is not None]
        for r in repairs:  # pythonfmu FMUs: the workarounds around their instantiation
            r.before()
        try:
            sim = ecospy.EcosSimulation(structure=structure, step_size=float(tau))
        except Exception as exc:
            raise ExternalMasterError(f"Ecos: creating the simulation: {exc}") from exc
        finally:
            for r in repairs:
                r.after()
        getters = {"Real": sim.get_real, "Integer": sim.get_integer, "Boolean": sim.get_bool,
                   "String": sim.get_string}
        readers = [(f"{inst}::{var}", getters[desc[inst][var].type]) for inst, var in rec]
        columns = [[] for _ in rec]

        def sample():
            for column, (ident, get) in zip(columns, readers):
                column.append(get(ident))

        if not sim.init(0.0, pset):
            raise ExternalMasterError(f"Ecos: init failed: {EcosLib.get_last_error()}")
        sample()
        for _ in range(n):
            sim.step(1)
            sample()
        sim.terminate()
    except ExternalMasterError:
        raise
    except Exception as exc:
        raise ExternalMasterError(f"Ecos: {exc}") from exc
    finally:
        if sim is not None:
            sim.free()
        structure.free()
    return _result(n, tau, dict(zip(rec, columns)), desc)


# --------------------------------------------------------------------------------------
# Ecos command-line tool on an SSP file
# --------------------------------------------------------------------------------------

def _libpython_path():
    """Return the shared libpython of the running interpreter."""
    if not sysconfig.get_config_var("Py_ENABLE_SHARED"):
        raise ExternalMasterUnavailable(
            f"{sys.executable} is a static build of Python: there is no libpython to preload "
            f"for the Ecos command-line tool (use run_ecos instead)")
    libdir = sysconfig.get_config_var("LIBDIR") or ""
    for name in (sysconfig.get_config_var("INSTSONAME"), sysconfig.get_config_var("LDLIBRARY")):
        if name and (Path(libdir) / name).is_file():
            return str(Path(libdir) / name)
    raise ExternalMasterUnavailable(f"libpython of {sys.executable} not found in {libdir!r}")


def embedded_python_env(base=None):
    """Return an environment in which a C++ host can run pythonfmu FMUs.

    pythonfmu's binary does not link libpython, and an interpreter embedded in a non-Python
    host must find the standard library and the caller's packages.

    Parameters
    ----------
    base : mapping, optional
        Environment to extend, by default ``os.environ``.

    Returns
    -------
    dict of str to str
        ``base`` with ``LD_PRELOAD`` prefixed by the running interpreter's libpython,
        ``PYTHONHOME = sys.base_prefix`` and ``PYTHONPATH`` = the existing directories of
        ``sys.path`` (the virtualenv's site-packages included).
    """
    env = dict(os.environ if base is None else base)
    preload = [_libpython_path()] + [p for p in env.get("LD_PRELOAD", "").split(":") if p]
    env["LD_PRELOAD"] = ":".join(dict.fromkeys(preload))
    env["PYTHONHOME"] = sys.base_prefix
    env["PYTHONPATH"] = _sys_path()
    env.pop("PYTHONSTARTUP", None)
    return env


def _ecos_executable():
    spec = importlib.util.find_spec("ecospy")  # does not load the native library
    if spec is None or not spec.submodule_search_locations:
        raise ExternalMasterUnavailable(
            f"ecospy is not installed, so the Ecos command-line tool is missing. Install it "
            f"with `bash {INSTALL_SCRIPT}` (pins ecospy=={ECOSPY_VERSION}).")
    exe = Path(list(spec.submodule_search_locations)[0]) / "binaries" / "ecos"
    if not exe.is_file():
        raise ExternalMasterUnavailable(f"the Ecos command-line tool {exe} is missing; "
                                        f"reinstall with `bash {INSTALL_SCRIPT}`")
    if not os.access(exe, os.X_OK):
        raise ExternalMasterUnavailable(
            f"{exe} is not executable (the ecospy wheel ships it without the execute bit); "
            f"run `bash {INSTALL_SCRIPT}` or `chmod +x {exe}`")
    return exe


def _ssd_text(ssp_path):
    ssp_path = Path(ssp_path)
    if ssp_path.is_dir():
        return (ssp_path / "SystemStructure.ssd").read_text(encoding="utf-8")
    with zipfile.ZipFile(ssp_path) as zf:
        return zf.read("SystemStructure.ssd").decode("utf-8")


def _ssp_parameter_set_names(ssp_path):
    """Names of the ParameterSets bound in an SSP (inline or in .ssv files)."""
    from xml.etree import ElementTree as ET

    ssp_path = Path(ssp_path)
    root = ET.fromstring(_ssd_text(ssp_path))
    names = set()
    for binding in root.iter(f"{{{_SSP_NS['ssd']}}}ParameterBinding"):
        for pset in binding.iter(f"{{{_SSP_NS['ssv']}}}ParameterSet"):
            names.add(pset.get("name"))
        source = binding.get("source")
        if source:
            if ssp_path.is_dir():
                text = (ssp_path / source).read_bytes()
            else:
                with zipfile.ZipFile(ssp_path) as zf:
                    text = zf.read(source)
            names.add(ET.fromstring(text).get("name"))
    return names


def run_ecos_cli_ssp(ssp_path, tau, stop, out_dir, record, *, parameter_set=None,
                     parallel=False, timeout=600.0, env=None):
    """Run an SSP file with the Ecos command-line tool and read its CSV output.

    The tool is ``ecospy/binaries/ecos simulate``, run in ``out_dir`` with the environment
    of :func:`embedded_python_env`.

    Parameters
    ----------
    ssp_path : path-like
        An ``.ssp`` file (or a folder holding ``SystemStructure.ssd``), for example one
        written by :func:`write_ssp`.
    tau : float
        Communication step in seconds.
    stop : float
        Stop time in seconds, a whole multiple of ``tau``.
    out_dir : path-like
        Folder for the tool's CSV (``<ssp stem>.csv``; created if missing, overwritten).
    record : list of tuple of str
        ``(instance, var)`` pairs to return (the tool logs every variable).
    parameter_set : str, optional
        Name of the SSP ParameterSet to apply. By default the only one bound in the SSP,
        or none if it binds none; the tool applies no parameter set unless named.
    parallel : bool, optional
        Step the FMUs on several threads (the tool's default); by default False
        (``--noParallel``): pythonfmu FMUs take the GIL anyway.
    timeout : float, optional
        Seconds before the tool is killed, by default 600.
    env : dict, optional
        The tool's whole environment. By default :func:`embedded_python_env` (what pythonfmu
        FMUs need); the native FMUs need nothing, e.g. ``{"PATH": "/usr/bin:/bin"}`` (as
        ``env -i PATH=/usr/bin:/bin``).

    Returns
    -------
    dict of str to numpy.ndarray
        ``"time"`` (``k * tau``, ``k = 0 .. n``, from the ``iterations`` column) and
        ``"inst.var"`` for every record entry. Semantics as :func:`run_ecos`, but Real
        values carry only six decimals (the tool prints them with ``%f``).

    Raises
    ------
    ExternalMasterUnavailable
        ecospy or its command-line tool is missing or not executable, or there is no
        shared libpython to preload.
    ExternalMasterError
        Invalid arguments, the tool failed, or its CSV lacks a requested variable.

    Notes
    -----
    Two defects of ecos 0.7.2's tool are worked around here. It ends its run loop on an
    accumulated float time and stops one step short when the sum lands above ``stop``
    (``stop = 1.7``, ``tau = 0.1`` gives 16 steps), and it divides by ``steps // 10`` for
    its progress log, dying of SIGFPE below 10 steps. The tool is therefore asked for
    ``max(n, 10) * tau + tau / 2`` and the rows after step ``n`` are dropped.
    """
    n = _steps(tau, stop)
    ssp_path = Path(ssp_path).resolve()
    if not ssp_path.exists():
        raise ExternalMasterError(f"ssp_path = {str(ssp_path)!r}: no such file or folder")
    rec = [(r[0], r[1]) for r in record]
    if not rec:
        raise ExternalMasterError("record = []: expected at least one (instance, var)")
    if parameter_set is None:
        names = _ssp_parameter_set_names(ssp_path)
        if len(names) > 1:
            raise ExternalMasterError(
                f"{ssp_path.name} binds several parameter sets ({', '.join(sorted(names))}): "
                f"pass parameter_set")
        parameter_set = next(iter(names), None)
    exe = _ecos_executable()
    out_dir = Path(out_dir).resolve()
    out_dir.mkdir(parents=True, exist_ok=True)
    csv_path = out_dir / f"{ssp_path.stem}.csv"
    if csv_path.exists():
        csv_path.unlink()
    cli_stop = max(n, 10) * float(tau) + 0.5 * float(tau)
    cmd = [str(exe), "simulate", "--path", str(ssp_path), "--stepSize", repr(float(tau)),
           "--startTime", "0", "--stopTime", repr(cli_stop), "--logLevel", "warn"]
    if parameter_set:
        cmd += ["--parameterSet", parameter_set]
    if not parallel:
        cmd.append("--noParallel")
    try:
        proc = subprocess.run(cmd, cwd=out_dir,
                              env=embedded_python_env() if env is None else dict(env),
                              stdin=subprocess.DEVNULL, capture_output=True, text=True,
                              timeout=timeout)
    except subprocess.TimeoutExpired as exc:
        raise ExternalMasterError(f"Ecos CLI: no result after {timeout} s: {cmd}") from exc
    if proc.returncode != 0 or not csv_path.is_file():
        rc = proc.returncode
        why = f"killed by {signal.Signals(-rc).name}" if rc < 0 else f"exit code {rc}"
        hint = (" (it crashes so without libpython preloaded, and when an FMU reports "
                "fmi2Error or fmi2Fatal)" if rc == -signal.SIGSEGV else "")
        tail = (proc.stdout + proc.stderr).strip()[-2000:]
        raise ExternalMasterError(f"Ecos CLI failed ({why}){hint}: {' '.join(cmd)}\n{tail}")
    return _read_ecos_csv(csv_path, n, tau, rec)


def _read_ecos_csv(csv_path, n, tau, record):
    """Parse an Ecos CSV (``iterations, time, inst::var[TYPE], ...``)."""
    with open(csv_path, newline="") as f:
        rows = [[cell.strip() for cell in row] for row in csv.reader(f) if row]
    header, body = rows[0], rows[1:]
    columns = {}
    for j, name in enumerate(header[2:], start=2):
        ident, _, type_tag = name.partition("[")
        inst, _, var = ident.partition("::")
        columns[(inst, var)] = (j, type_tag.rstrip("]"))
    iterations = np.array([int(r[0]) for r in body], dtype=np.int64)
    keep = iterations <= n
    if not np.array_equal(iterations[keep], np.arange(n + 1)):
        raise ExternalMasterError(f"{csv_path}: expected iterations 0..{n}, got "
                                  f"{iterations.tolist()[:5]}...{iterations.tolist()[-3:]}")
    body = [r for r, k in zip(body, keep) if k]
    convert = {"REAL": (float, np.float64), "INT": (int, np.int64),
               "BOOL": (lambda s: s not in ("0", "false"), np.bool_), "STR": (str, object)}
    out = {"time": np.arange(n + 1, dtype=np.float64) * float(tau)}
    for inst, var in record:
        if (inst, var) not in columns:
            raise ExternalMasterError(f"{csv_path}: no column for {inst}::{var}")
        j, tag = columns[(inst, var)]
        fn, dtype = convert[tag]
        out[f"{inst}.{var}"] = np.array([fn(r[j]) for r in body], dtype=dtype)
    return out
