"""Ecos (Ecos-platform/ecos, through ``ecospy``): its Python API and its C++ command-line
tool on an SSP file, two masters that share no code with fmpy. Both step in Jacobi order on an
accumulated float time.

``ecospy`` is optional: it is imported when a run starts, and
:class:`~hosm.toolchains.common.ExternalMasterUnavailable` names
``tools/install_external_masters.sh`` (which pins ``ecospy==0.7.2`` and PyPI's ``tbb``, whose
``libtbb.so.12`` ecospy links; no root needed) when it is absent.

Command-line tool and libpython
-------------------------------
pythonfmu's linux64 binary is not linked to libpython. Inside a Python process (fmpy,
libcosimpy, ecospy) the interpreter is already loaded, but the Ecos C++ CLI crashes
(SIGSEGV) unless libpython is preloaded. :func:`run_ecos_cli_ssp` therefore runs it in the
environment of :func:`hosm.toolchains.common.embedded_python_env`. The native FMUs need
nothing: :func:`native_host_env`.

pythonfmu's runtime defects
---------------------------
:func:`run_ecos` instantiates every pythonfmu FMU through
:class:`hosm.pythonfmu_support.HostRepairs`, so an FMU whose script lacks ``keep_alive`` keeps
its namespace and its library's exit path is guarded. The command-line tool is a C++
process: there only what the FMU's own script does applies.
"""
import csv
import importlib.util
import os
import signal
import subprocess
import sys
from pathlib import Path

import numpy as np

from ..pythonfmu_support import HostRepairs
from .common import (INSTALL_SCRIPT, ExternalMasterError, ExternalMasterUnavailable, Master,
                     ToolchainError, check_fmus, embedded_python_env, import_optional,
                     step_count)
from .ssp import parameter_set_names, write_system_ssp

__all__ = ["ECOSPY_VERSION", "tbb_library_dir", "run_ecos", "run", "ecos_executable",
           "run_ecos_cli_ssp", "read_ecos_csv", "native_host_env", "run_cli", "API", "CLI"]

#: The ecospy release this module was written and tested against.
ECOSPY_VERSION = "0.7.2"


def tbb_library_dir():
    """The folder of ``libtbb.so.12`` from PyPI's ``tbb`` package (``sys.prefix/lib``, where
    its wheel puts it), or None. ecospy's ``libecosc.so`` and ``ecos`` binary link it, and
    ``tools/install_external_masters.sh`` gives both a run path to this folder, so neither
    needs ``LD_LIBRARY_PATH``, a preload or a system ``libtbb12``."""
    d = Path(sys.prefix) / "lib"
    return d if (d / "libtbb.so.12").is_file() else None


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


# --------------------------------------------------------------------------------------
# the Python API
# --------------------------------------------------------------------------------------

def _structure(structure, EcosLib, system):
    """Fill an ``EcosSimulationStructure``: the models, the connections and the start values
    as a parameter set; return the set's name (None without start values)."""
    desc = system.variables
    for inst, path in system.fmus.items():
        try:
            structure.add_model(inst, str(Path(path).resolve()))
        except Exception as exc:
            raise ExternalMasterError(f"Ecos: loading {inst} from {path}: {exc}") from exc
    make = {"Real": structure.make_real_connection, "Integer": structure.make_int_connection,
            "Boolean": structure.make_bool_connection,
            "String": structure.make_string_connection}
    for si, sv, di, dv in system.connections:
        make[desc[si][sv].type](f"{si}::{sv}", f"{di}::{dv}")
    params = {f"{inst}::{var}": value for inst, values in system.start_values.items()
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
        inputs included (see :mod:`hosm.toolchains.ecos`).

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
    system = check_fmus(fmus, connections, start_values, record)
    return run(system, tau, stop, log_level=log_level, isolate=isolate, timeout=timeout)


def run(system, tau, stop, *, log_level="warn", isolate=True, timeout=600.0, out_dir=None,
        ssp_path=None, env=None):
    """Run a checked system (:func:`~hosm.toolchains.common.check_fmus`) with Ecos's Python
    API: the :class:`~hosm.toolchains.common.Master` entry (``out_dir``, ``ssp_path`` and
    ``env`` are not used). See :func:`run_ecos`."""
    n = step_count(tau, stop)
    if isolate:
        if importlib.util.find_spec("ecospy") is None:  # fail here, not in the child
            import_optional("ecospy", "ecospy", ECOSPY_VERSION, _ECOS_EXTRA)
        fmus = {inst: str(Path(path).resolve()) for inst, path in system.fmus.items()}
        return _run_in_child("run_ecos", (fmus, list(system.connections), system.start_values,
                                          tau, stop, list(system.record)),
                             {"log_level": log_level, "isolate": False}, "Ecos", timeout)
    ecospy = import_optional("ecospy", "ecospy", ECOSPY_VERSION, _ECOS_EXTRA)
    EcosLib = ecospy.EcosLib
    try:
        EcosLib.set_log_level(str(log_level))
    except Exception as exc:  # ecospy raises bare Exceptions
        raise ExternalMasterError(f"log_level = {log_level!r}: {exc}") from exc

    desc = system.variables
    structure = ecospy.EcosSimulationStructure()
    sim = None
    try:
        pset = _structure(structure, EcosLib, system)
        repairs = [r for r in (HostRepairs.for_fmu_file(path, inst)
                               for inst, path in system.fmus.items()) if r is not None]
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
        readers = [(f"{inst}::{var}", getters[desc[inst][var].type])
                   for inst, var in system.record]
        columns = [[] for _ in system.record]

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
    return system.result(n, tau, dict(zip(system.record, columns)))


# --------------------------------------------------------------------------------------
# the command-line tool on an SSP file
# --------------------------------------------------------------------------------------

def ecos_executable():
    """The Ecos command-line tool of the installed ecospy (ExternalMasterUnavailable when it
    is missing or not executable)."""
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


def run_ecos_cli_ssp(ssp_path, tau, stop, out_dir, record, *, parameter_set=None,
                     parallel=False, timeout=600.0, env=None):
    """Run an SSP file with the Ecos command-line tool and read its CSV output.

    The tool is ``ecospy/binaries/ecos simulate``, run in ``out_dir`` with the environment
    of :func:`embedded_python_env`.

    Parameters
    ----------
    ssp_path : path-like
        An ``.ssp`` file (or a folder holding ``SystemStructure.ssd``), for example one
        written by :func:`hosm.toolchains.ssp.write_ssp`.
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
    n = step_count(tau, stop)
    ssp_path = Path(ssp_path).resolve()
    if not ssp_path.exists():
        raise ExternalMasterError(f"ssp_path = {str(ssp_path)!r}: no such file or folder")
    rec = [(r[0], r[1]) for r in record]
    if not rec:
        raise ExternalMasterError("record = []: expected at least one (instance, var)")
    if parameter_set is None:
        names = parameter_set_names(ssp_path)
        if len(names) > 1:
            raise ExternalMasterError(
                f"{ssp_path.name} binds several parameter sets ({', '.join(sorted(names))}): "
                f"pass parameter_set")
        parameter_set = next(iter(names), None)
    exe = ecos_executable()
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
    return read_ecos_csv(csv_path, n, tau, rec)


def read_ecos_csv(csv_path, n, tau, record):
    """Read an Ecos CSV (``iterations, time, inst::var[TYPE], ...``): rows ``0 .. n`` of the
    ``record`` entries, as :func:`run_ecos_cli_ssp` returns them."""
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


def native_host_env():
    """The whole environment in which the Ecos command-line tool runs the native FMUs:
    ``PATH=/usr/bin:/bin`` and nothing else (``env -i PATH=/usr/bin:/bin``): no Python
    variables, no ``LD_LIBRARY_PATH``. The ``ecos`` binary finds its own ``libtbb.so.12``
    through the run path ``tools/install_external_masters.sh`` gives it; the FMUs need
    nothing."""
    return {"PATH": "/usr/bin:/bin"}


def run_cli(system, tau, stop, *, out_dir=None, ssp_path=None, env=None):
    """Run a checked system with the Ecos command-line tool: the
    :class:`~hosm.toolchains.common.Master` entry. The tool runs ``ssp_path``, by default an
    SSP written from the system into ``out_dir`` (required: the tool's CSV goes there), in
    ``env`` (by default :func:`~hosm.toolchains.common.embedded_python_env`). A given SSP
    applies its own parameters, not the system's."""
    if out_dir is None:
        raise ToolchainError("tool 'ecos-cli': expected out_dir for its CSV")
    out_dir = Path(out_dir)
    if ssp_path is None:
        ssp_path = write_system_ssp(system, out_dir / f"{system.name}.ssp", stop, tau)
    return run_ecos_cli_ssp(ssp_path, tau, stop, out_dir, system.record, env=env)


#: the registry's entries (:data:`hosm.toolchains.registry.MASTERS`)
API = Master("ecos", "ecos", run, f"Ecos through ecospy {ECOSPY_VERSION}, Python API (Jacobi)")
CLI = Master("ecos-cli", "ecos", run_cli,
             f"the Ecos command-line tool of ecospy {ECOSPY_VERSION} on an SSP (Jacobi)")
