"""pythonfmu 0.7.0's runtime defects, worked around: the public entry for your own FMUs.

The workarounds live in one file, ``fmu_src/pythonfmu_workarounds.py`` (:data:`WORKAROUNDS`),
which every pythonfmu FMU of hosm bundles in its ``resources/``; this module re-exports it for
a user's own pythonfmu script and for hosm's masters. Why each one is needed, and which
pythonfmu issue it answers, is in that file's docstrings.

Your own FMU script calls one function, at its top::

    try:  # inside the FMU: the copy bundled in resources/
        from pythonfmu_workarounds import keep_alive
    except ImportError:  # building the FMU, or running the script as a program
        from hosm.pythonfmu_support import keep_alive
    keep_alive(globals(), locals())

and is built with the workarounds file among its extra files, so that the FMU carries it and
runs where hosm is not installed::

    python -m pythonfmu build -f my_plant.py -d out \\
        "$(python -c 'import hosm.pythonfmu_support as s; print(s.WORKAROUNDS)')"

(:func:`build_args` gives that command). An FMU method that raises may call
:func:`repair_failed_call` on its slave first; then a host that frees the instance after
the failure survives it.

hosm's own masters (:mod:`hosm.master`, :func:`hosm.toolchains.libcosim.run_libcosim` and
:func:`hosm.toolchains.ecos.run_ecos`) apply :class:`HostRepairs` to every pythonfmu FMU they
load, so an FMU without the call also runs there; a C or C++ host (the Ecos command-line tool, the
FMU Compliance Checker, any tool that is not a Python process) runs only what the FMU does
itself.
"""
import sys
from pathlib import Path

from fmu_src import pythonfmu_workarounds as _workarounds
from fmu_src.pythonfmu_workarounds import (RUNTIME_VERSION, HostRepairs, PythonfmuVersionWarning,
                                           check_version, guard_exit, guard_loaded_runtimes,
                                           keep_alive, repair_failed_call)

#: The workarounds file: bundle it into a pythonfmu FMU (an extra file of ``pythonfmu build``).
WORKAROUNDS = Path(_workarounds.__file__).resolve()

__all__ = ["RUNTIME_VERSION", "WORKAROUNDS", "HostRepairs", "PythonfmuVersionWarning",
           "build_args", "check_version", "guard_exit", "guard_loaded_runtimes", "keep_alive",
           "repair_failed_call"]


def build_args(script, dest, *extra):
    """The ``pythonfmu build`` command for ``script`` into folder ``dest`` that bundles the
    workarounds file beside the ``extra`` files, run with this interpreter."""
    return [sys.executable, "-m", "pythonfmu", "build", "-f", str(script), "-d", str(dest),
            *(str(e) for e in extra), str(WORKAROUNDS)]
