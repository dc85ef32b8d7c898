"""The one loader of the project's pythonfmu FMU scripts.

Every FMU script (``fmu_src/<Model>/<script>.py``) runs this file with :func:`runpy.run_path`
and calls :func:`load`, which returns the FMU's own copy of the shared adapter
(``hosm_fmu_adapter.py``). The file is run, never imported: an import would be cached by
module name, so two FMUs in one process would share the first one's copy. For the same reason
the adapter is loaded under a module name made from its path (each FMU's ``resources/`` holds
its own copy; in the source tree all scripts share ``fmu_src/hosm_fmu_adapter.py``).

pythonfmu 0.7.0's findClass re-executes the script at every fmi2Instantiate, with separate
locals, and then Py_DECREFs the script module's ``__dict__``, which it only borrowed. Unless
that reference is given back, the namespace is freed after a few instances and the host
crashes in the garbage collector: :func:`load` gives it back and keeps the dict alive.
"""
import builtins
import ctypes
import hashlib
import importlib.util
import sys
from pathlib import Path

ADAPTER = "hosm_fmu_adapter.py"


def find(script_file, name):
    """``name`` next to the script (inside an FMU) or one folder up (the source tree)."""
    here = Path(script_file).resolve().parent
    for folder in (here, here.parent):
        if (folder / name).is_file():
            return folder / name
    raise FileNotFoundError(f"{name}: expected next to {here} or in {here.parent}")


def load(script_globals, script_locals):
    """Keep the script's namespace alive and return the adapter that sits next to it (found
    at the first call; later calls, from pythonfmu's re-executions, return the same one)."""
    builtins.__dict__.setdefault("_pythonfmu_module_keepalive", []).append(script_globals)
    if script_locals is not script_globals:
        ctypes.pythonapi.Py_IncRef(ctypes.py_object(script_globals))
    if "_hosm_fmu_adapter" in script_globals:
        return script_globals["_hosm_fmu_adapter"]
    path = find(script_globals["__file__"], ADAPTER)
    name = "_hosm_fmu_adapter_" + hashlib.sha1(str(path).encode("utf-8")).hexdigest()[:12]
    if name not in sys.modules:
        spec = importlib.util.spec_from_file_location(name, path)
        module = importlib.util.module_from_spec(spec)
        sys.modules[name] = module
        try:
            spec.loader.exec_module(module)
        except BaseException:
            del sys.modules[name]
            raise
    script_globals["_hosm_fmu_adapter"] = sys.modules[name]
    return sys.modules[name]
