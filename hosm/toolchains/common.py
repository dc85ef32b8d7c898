"""What every tool chain module shares: the errors, the time conventions, the optional import,
the checked system a master is given, the :class:`Master` record and a C++ host's environment.

Time conventions
----------------
With ``tau`` the communication step and ``k = 0, 1, ...`` the step number, ``fmi2DoStep``
receives (measured on a probe FMU that echoes its arguments; every convention below is
bit-exact):

========== ============================================= ===================================
convention ``currentCommunicationPoint`` t_k             ``communicationStepSize`` h_k
========== ============================================= ===================================
hosm       ``k * tau``                                   ``tau``
libcosim   ``(k * tau_ns) / 1e9`` (integer nanoseconds)  ``t_{k+1} - t_k`` (varies by ulps)
ecos       ``t_{k-1} + tau`` (accumulated float)         ``tau``
fmpy-ssp   ``t_{k-1} + tau`` (accumulated float)         ``tau``
fmpy       ``k * tau`` (``fmpy.simulate_fmu``)           ``(k + 1) * tau - k * tau``
========== ============================================= ===================================

The kinematic car integrates with ``h_k`` (explicit Euler), so libcosim's ulp-varying step
moves sigma by 4.4e-11 over 10 s (car3, tau = 1e-3); the integrator chain evaluates its
reference z(t) at ``t_k + h_k``, so Ecos's accumulated time moves sigma by about z'(t) times
the time error (5.7e-13 over 12 s, chain4, tau = 1e-2). The controller uses ``t_k`` only
for ``t_enable``, with a tolerance of ``1e-9 tau``. Nothing else in the FMUs depends on the
tool.
"""
import importlib
import os
import sys
import sysconfig
from dataclasses import dataclass
from pathlib import Path
from typing import Callable

import numpy as np

from hosm_core.errors import HosmError

from ..system import System

__all__ = [
    "ToolchainError", "ExternalMasterUnavailable", "ExternalMasterError", "INSTALL_SCRIPT",
    "TIME_CONVENTIONS", "step_times", "import_optional", "step_count", "FmuSystem",
    "check_fmus", "Master", "embedded_python_env", "libpython_path",
]

#: The script that installs the optional masters (relative to the repository root).
INSTALL_SCRIPT = "tools/install_external_masters.sh"


class ToolchainError(HosmError, ValueError):
    """An unknown tool, time convention or model name, or an inconsistent tool result."""


class ExternalMasterUnavailable(HosmError, RuntimeError):
    """An optional co-simulation master (libcosimpy, ecospy or its CLI) cannot be used.

    The message names the missing piece and the install script.
    """


class ExternalMasterError(HosmError, RuntimeError):
    """A co-simulation run or a file written for one failed, or its arguments are invalid."""


# --------------------------------------------------------------------------------------
# time conventions
# --------------------------------------------------------------------------------------

#: convention -> what fmi2DoStep receives (see the module docstring)
TIME_CONVENTIONS = {
    "hosm": "t_k = k tau, h_k = tau (hosm.master, hosm_core.closed_loop)",
    "libcosim": "t_k = (k tau_ns) / 1e9 s, h_k = t_(k+1) - t_k (integer nanoseconds)",
    "ecos": "t_(k+1) = t_k + tau (accumulated float), h_k = tau",
    "fmpy-ssp": "t_(k+1) = t_k + tau (accumulated float), h_k = tau",
    "fmpy": "t_k = k tau, h_k = (k + 1) tau - k tau (fmpy.simulate_fmu)",
}


def _accumulated(tau, n):
    t = np.empty(n + 1)
    acc = 0.0
    for i in range(n + 1):
        t[i] = acc
        acc += tau
    return t[:-1], np.full(n, tau)


def _nanoseconds(tau, n):
    tau_ns = round(tau * 1e9)
    if abs(tau_ns - tau * 1e9) > 1e-3:
        raise ToolchainError(f"tau = {tau!r}: libcosim counts time in integer nanoseconds")
    # int * int is exact, int / float rounds once: C++'s duration<double> conversion
    t = np.array([(i * tau_ns) / 1e9 for i in range(n + 1)])
    return t[:-1], np.diff(t)


def _multiples(tau, n):
    t = np.arange(n + 1) * tau
    return t[:-1], np.full(n, tau)


def _multiples_differenced(tau, n):
    t = np.arange(n + 1) * tau
    return t[:-1], np.diff(t)


_STEP_TIMES = {"hosm": _multiples, "libcosim": _nanoseconds, "ecos": _accumulated,
               "fmpy-ssp": _accumulated, "fmpy": _multiples_differenced}


def step_times(convention, tau, n):
    """The ``(t_k, h_k)`` that a tool passes to ``fmi2DoStep`` for steps ``k = 0 .. n-1``.

    Parameters
    ----------
    convention : str
        A key of :data:`TIME_CONVENTIONS`.
    tau : float
        Communication step [s]; for ``"libcosim"`` a whole number of nanoseconds.
    n : int
        Number of steps.

    Returns
    -------
    t, h : numpy.ndarray
        Communication points and step sizes [s], float64, length ``n``.
    """
    if convention not in _STEP_TIMES:
        raise ToolchainError(f"time convention {convention!r}: expected one of "
                             f"{', '.join(TIME_CONVENTIONS)}")
    return _STEP_TIMES[convention](float(tau), int(n))


# --------------------------------------------------------------------------------------
# the optional masters and the system they are given
# --------------------------------------------------------------------------------------

def import_optional(module, package, version, extra=""):
    """Import ``module`` (of the optional ``package``) or raise
    :class:`ExternalMasterUnavailable` naming the package, the version the install script
    pins and the script.

    Parameters
    ----------
    module, package : str
        What to import, and the package it belongs to (imported first).
    version : str
        The release :data:`INSTALL_SCRIPT` installs.
    extra : str, optional
        A sentence put before the install hint.
    """
    try:
        importlib.import_module(package)
        return importlib.import_module(module)
    except (ImportError, OSError) as exc:
        raise ExternalMasterUnavailable(
            f"{package} is not usable ({type(exc).__name__}: {exc}). {extra}"
            f"Install it with `bash {INSTALL_SCRIPT}` (pins {package}=={version})."
        ) from exc


def step_count(tau, stop):
    """The number of steps ``n`` with ``n * tau == stop``: :func:`hosm_core.closed_loop.step_count`
    (the one step counter), its ParameterError raised as ExternalMasterError."""
    from hosm_core.closed_loop import step_count as count
    from hosm_core.errors import ParameterError
    try:
        return count(tau, stop)
    except ParameterError as e:
        raise ExternalMasterError(str(e)) from None


#: FMI type -> the numpy dtype of its recorded column
_NP_DTYPES = {"Real": np.float64, "Integer": np.int64, "Boolean": np.bool_}


@dataclass(frozen=True)
class FmuSystem(System):
    """A system of FMU files checked by :func:`hosm.system.check_system` against their model
    descriptions: what every master is given.

    Attributes
    ----------
    fmus : dict
        Instance -> the ``.fmu`` path, as given.
    name : str
        The system's name (an SSP's system and file stem).
    """

    fmus: dict
    name: str = "System"

    def result(self, n, tau, columns):
        """``{"time": k * tau (k = 0 .. n), "inst.var": column}``, each column as the numpy
        type of the variable (Real float64, Integer int64, Boolean bool).

        Parameters
        ----------
        n : int
            The number of steps.
        tau : float
            The communication step [s].
        columns : dict
            ``(instance, var)`` -> its ``n + 1`` samples.
        """
        out = {"time": np.arange(n + 1, dtype=np.float64) * float(tau)}
        for (inst, var), values in columns.items():
            dtype = _NP_DTYPES.get(self.variables[inst][var].type, object)
            out[f"{inst}.{var}"] = np.asarray(values, dtype=dtype)
        return out


def _describe(fmus):
    """Read every FMU's model description: ``{inst: {var: ScalarVariable}}``."""
    from fmpy import read_model_description

    from ..system import fmu_variables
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


def check_fmus(fmus, connections, start_values, record, *, order=None, require_record=True,
               name=None):
    """Check a system of FMU files once, before any master runs it.

    Parameters
    ----------
    fmus : dict of str to path-like
        Instance name -> ``.fmu`` path (co-simulation, FMI 2.0 or 3.0).
    connections : sequence of (str, str, str, str)
        ``(src_instance, src_var, dst_instance, dst_var)``; an output to an input of the
        same type.
    start_values : dict of str to dict
        Instance -> variable -> value, converted to the declared type.
    record : sequence of (str, str)
        ``(instance, var)`` to record.
    order : sequence of str, optional
        The stepping order (default: the order of ``fmus``; Jacobi order makes it moot).
    require_record : bool, optional
        At least one record entry is required (default True; an SSP needs none).
    name : str, optional
        The system's name (default ``"System"``).

    Returns
    -------
    FmuSystem

    Raises
    ------
    ExternalMasterError
        A missing file, a bad instance name, an unknown variable, a connection of the wrong
        causality or type, a start value of the wrong type.
    """
    from ..system import check_system
    system = check_system(_describe(fmus), connections, start_values, record, order,
                          error=ExternalMasterError, require_record=require_record)
    fields = {f: getattr(system, f) for f in System.__dataclass_fields__}
    return FmuSystem(**fields, fmus=dict(fmus), name=name or "System")


@dataclass(frozen=True)
class Master:
    """One co-simulation master of :data:`hosm.toolchains.registry.MASTERS`.

    Attributes
    ----------
    name : str
        How the commands and :func:`hosm.toolchains.registry.run_system` name it.
    time_convention : str
        A key of :data:`TIME_CONVENTIONS`: what it passes to ``fmi2DoStep``.
    run : callable
        ``run(system, tau, stop, *, out_dir=None, ssp_path=None, env=None)`` -> ``{"time":
        ..., "inst.var": ...}``: runs an :class:`FmuSystem` in Jacobi order. ``out_dir`` is
        a working folder, ``ssp_path`` an SSP file to run instead of one written from the
        system, ``env`` a child process's whole environment; a master that has no use for
        one ignores it.
    description : str
        One line for the docs and messages.
    """

    name: str
    time_convention: str
    run: Callable
    description: str = ""

    def __post_init__(self):
        if self.time_convention not in TIME_CONVENTIONS:
            raise ToolchainError(f"master {self.name!r}: time convention "
                                 f"{self.time_convention!r}, expected one of "
                                 f"{', '.join(TIME_CONVENTIONS)}")


# --------------------------------------------------------------------------------------
# a C or C++ host's environment for the pythonfmu FMUs
# --------------------------------------------------------------------------------------

def libpython_path():
    """The shared libpython of the running interpreter (ExternalMasterUnavailable for a
    static build)."""
    if not sysconfig.get_config_var("Py_ENABLE_SHARED"):
        raise ExternalMasterUnavailable(
            f"{sys.executable} is a static build of Python: there is no libpython to preload "
            f"for the Ecos command-line tool (use run_ecos instead)")
    libdir = sysconfig.get_config_var("LIBDIR") or ""
    for name in (sysconfig.get_config_var("INSTSONAME"), sysconfig.get_config_var("LDLIBRARY")):
        if name and (Path(libdir) / name).is_file():
            return str(Path(libdir) / name)
    raise ExternalMasterUnavailable(f"libpython of {sys.executable} not found in {libdir!r}")


def _sys_path():
    """The existing directories of ``sys.path`` (less the FMUs' ``resources/``,
    :func:`hosm.isolation.importable_path`), as a ``PYTHONPATH`` value."""
    from ..isolation import importable_path
    return os.pathsep.join(dict.fromkeys(
        str(Path(p).resolve()) for p in importable_path() if Path(p).is_dir()))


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
    preload = [libpython_path()] + [p for p in env.get("LD_PRELOAD", "").split(":") if p]
    env["LD_PRELOAD"] = ":".join(dict.fromkeys(preload))
    env["PYTHONHOME"] = sys.base_prefix
    env["PYTHONPATH"] = _sys_path()
    env.pop("PYTHONSTARTUP", None)
    return env
