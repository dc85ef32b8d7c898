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
import ast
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


# --- hosm fmu SCRIPT.py: a user's self-contained pythonfmu FMU ---------------------------------

#: packages a user's FMU cannot carry: hosm and its FMU sources (hosm_core it can, see below)
NOT_BUNDLED = ("hosm", "fmu_src")


def _protected(tree):
    """The import nodes inside a ``try`` whose handlers catch ImportError (or wider): an FMU
    without the module takes the fallback."""
    names = {"ImportError", "ModuleNotFoundError", "Exception", "BaseException"}
    out = set()
    for node in ast.walk(tree):
        if not isinstance(node, ast.Try):
            continue
        caught = set()
        for h in node.handlers:
            types = h.type.elts if isinstance(h.type, ast.Tuple) else [h.type]
            caught |= {getattr(t, "id", None) for t in types} if h.type else {"BaseException"}
        if caught & names:
            for part in node.body + [x for h in node.handlers for x in h.body]:
                out |= {id(n) for n in ast.walk(part) if isinstance(n, (ast.Import,
                                                                        ast.ImportFrom))}
    return out


def script_needs(script):
    """What the FMU of ``script`` must carry beside it, read from its imports: the modules
    and packages of the script's own folder it imports, and ``hosm_core`` if it imports it
    (numpy and the standard library only, so it runs in the FMU). A BuildError names an
    import of hosm itself (which no FMU carries) that no ``except ImportError`` falls back
    from.

    Parameters
    ----------
    script : str or Path
        The FMU script.

    Returns
    -------
    list of Path
        The files and folders to bundle.
    """
    from .builder.common import BuildError
    script = Path(script)
    try:
        tree = ast.parse(script.read_text(encoding="utf-8"), str(script))
    except SyntaxError as e:
        raise BuildError(f"{script}:{e.lineno}: {e.msg}: expected a Python script") from None
    protected = _protected(tree)
    found, out = set(), []
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            names = [a.name for a in node.names]
        elif isinstance(node, ast.ImportFrom) and not node.level:
            names = [node.module]
        else:
            continue
        for top in {n.split(".")[0] for n in names}:
            if top in NOT_BUNDLED and id(node) not in protected:
                raise BuildError(f"{script}:{node.lineno}: imports {top}, which an FMU does not "
                                 "carry: the FMU would fail to instantiate where hosm is not "
                                 "installed; import keep_alive from the bundled "
                                 "pythonfmu_workarounds, with hosm.pythonfmu_support only as "
                                 "the `except ImportError` fallback")
            found.add(top)
    for top in sorted(found):
        here = [script.parent / f"{top}.py", script.parent / top]
        local = next((p for p in here if p.exists() and p != script), None)
        if local is not None:
            out.append(local)
        elif top == "hosm_core" and "hosm_core" not in {p.name for p in out}:
            import hosm_core
            out.append(Path(hosm_core.__file__).parent)
    return out


def build(script, dest=None, extra=()):
    """``hosm fmu SCRIPT.py``: build the pythonfmu FMU of a user's script with everything it
    needs inside (the workarounds file, :func:`script_needs`, the ``extra`` files) and
    return its path in ``dest`` (default: the script's folder). The FMU is pythonfmu's as it
    builds it (its modelDescription lists no initial unknowns, which fmpy's validator
    flags and fmpy's and hosm's masters accept); :func:`check_standalone` runs it.

    Parameters
    ----------
    script : str or Path
        The FMU script (a ``pythonfmu.Fmi2Slave`` subclass).
    dest : str or Path, optional
        The folder of the .fmu file.
    extra : sequence of str or Path
        More files or folders for the FMU's ``resources/``.
    """
    import shutil
    import subprocess
    import tempfile
    from .builder.common import BuildError
    script = Path(script)
    if script.is_dir() or script.suffix != ".py":
        raise BuildError(f"hosm fmu {script}: expected a Python script (.py) with a "
                         "pythonfmu.Fmi2Slave subclass")
    if not script.is_file():
        raise BuildError(f"hosm fmu {script}: the script does not exist")
    for e in extra:
        if not Path(e).exists():
            raise BuildError(f"hosm fmu --with {e}: does not exist: expected a file or folder "
                             "for the FMU's resources/")
    files = [*script_needs(script), *map(Path, extra)]
    dest = Path(dest) if dest else script.parent
    with tempfile.TemporaryDirectory(prefix="hosm_fmu_") as work:
        stage = Path(work) / "stage"   # a package is copied in under its own name
        for f in files:
            if f.is_dir():
                shutil.copytree(f, stage / f.name,
                                ignore=shutil.ignore_patterns("__pycache__", "*.pyc"))
        staged = [stage / f.name if f.is_dir() else f for f in files]
        proc = subprocess.run(build_args(script.resolve(), work, *staged),
                              capture_output=True, text=True)
        built = sorted(Path(work).glob("*.fmu"))
        if proc.returncode != 0 or len(built) != 1:
            tail = "\n".join((proc.stderr or proc.stdout).strip().splitlines()[-12:])
            raise BuildError(f"pythonfmu could not build {script} (exit status "
                             f"{proc.returncode}):\n{tail}")
        dest.mkdir(parents=True, exist_ok=True)
        target = dest / built[0].name
        shutil.move(str(built[0]), target)
    return target


#: run by :func:`check_standalone` in ``python -S`` (no .pth file, so no editable hosm)
_STANDALONE = r'''
import importlib.abc, json, sys
from pathlib import Path

class NoHosm(importlib.abc.MetaPathFinder):   # an installed hosm too, not only an editable one
    def find_spec(self, name, path=None, target=None):
        top = name.split(".")[0]
        if top in ("hosm", "fmu_src"):
            raise ModuleNotFoundError(f"No module named {name!r} (hidden)")
        if top == "hosm_core":   # the FMU's own copy in resources/ only
            from importlib.machinery import PathFinder
            spec = PathFinder.find_spec(name, path)
            if spec is None or "resources" not in Path(spec.origin or "").parts:
                raise ModuleNotFoundError(f"No module named {name!r} (hidden)")
            return spec
        return None

sys.meta_path.insert(0, NoHosm())
from fmpy import simulate_fmu
result = simulate_fmu(sys.argv[1], stop_time=float(sys.argv[2]),
                      output_interval=float(sys.argv[3]))
print(json.dumps({"rows": len(result), "names": list(result.dtype.names)}))
'''


def check_standalone(fmu, steps=10, step=1e-3):
    """Instantiate ``fmu`` and step it ``steps`` times with fmpy in a fresh ``python -S``
    where neither hosm nor its FMU sources can be imported (and hosm_core only from the
    FMU's own resources/), as on a machine without hosm. Returns None when it ran, else the
    end of what the process printed.

    Parameters
    ----------
    fmu : str or Path
        The .fmu file.
    steps : int
        Communication steps.
    step : float
        Their size [s].
    """
    import os
    import subprocess
    import sysconfig
    import tempfile
    paths = dict.fromkeys([sysconfig.get_paths()["purelib"], sysconfig.get_paths()["platlib"]])
    env = {k: v for k, v in os.environ.items() if not k.startswith("PYTHON")}
    env["PYTHONPATH"] = os.pathsep.join(paths)
    with tempfile.TemporaryDirectory(prefix="hosm_standalone_") as cwd:
        proc = subprocess.run([sys.executable, "-S", "-c", _STANDALONE, str(Path(fmu).resolve()),
                               repr(steps * step), repr(step)], capture_output=True,
                              text=True, cwd=cwd, env=env, timeout=300)
    if proc.returncode == 0:
        return None
    return "\n".join((proc.stderr or proc.stdout).strip().splitlines()[-6:])
