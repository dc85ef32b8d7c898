"""The ``hosm_core`` and the model an FMU runs: its own bundled copies, under private module
names.

pythonfmu's runtime inserts the FMU's ``resources/`` at the front of ``sys.path`` and imports
the FMU script by its module name, which is cached per process. A plain ``import hosm_core``
would therefore run whichever copy the process imported first (often the host's). This module
loads the ``hosm_core`` folder found next to it (the FMU's bundled copy) under a private
module name instead, so the bundled copy is the one that runs and the host's ``hosm_core`` is
never replaced; and :func:`model_class` loads the bundled ``fmu_src/<Model>/model.py`` the
same way, with its ``import hosm_core...`` statements resolved to that private copy (the
module's own ``__import__``, :func:`bundle_builtins`). Outside an FMU (the source tree, fast
tests) there is no folder next to it: it imports ``hosm_core`` and ``fmu_src.<Model>.model``.
"""
import hashlib
import importlib
import importlib.util
import sys
from pathlib import Path

HERE = Path(__file__).resolve().parent


def load_private(path, prefix, builtins=None):
    """Import the module or package at ``path`` under a name private to that file's location.

    Parameters
    ----------
    path : pathlib.Path
        A ``.py`` file or a package folder.
    prefix : str
        Start of the private module name; a hash of ``path`` completes it, so two FMUs (or two
        builds of one FMU) never share a module.
    builtins : dict, optional
        The module's builtins (:func:`bundle_builtins`), set before it runs.
    """
    name = prefix + hashlib.sha1(str(path).encode("utf-8")).hexdigest()[:12]
    if name in sys.modules:
        return sys.modules[name]
    if path.is_dir():
        spec = importlib.util.spec_from_file_location(
            name, path / "__init__.py", submodule_search_locations=[str(path)])
    else:
        spec = importlib.util.spec_from_file_location(name, path)
    module = importlib.util.module_from_spec(spec)
    if builtins is not None:
        module.__dict__["__builtins__"] = builtins
    sys.modules[name] = module
    try:
        spec.loader.exec_module(module)
    except BaseException:
        del sys.modules[name]
        raise
    return module


def _core_package():
    bundled = HERE / "hosm_core"
    if (bundled / "__init__.py").is_file():
        return load_private(bundled, "_hosm_core_bundle_")
    return importlib.import_module("hosm_core")


hosm_core = _core_package()
errors = importlib.import_module(hosm_core.__name__ + ".errors")


def bundle_builtins():
    """The builtins of a bundled module: ``__import__`` resolves ``hosm_core`` and its
    submodules (an absolute import, as a model.py writes it) to this FMU's private copy."""
    import builtins
    private = hosm_core.__name__

    def bundled_import(name, globals=None, locals=None, fromlist=(), level=0):
        if level == 0 and (name == "hosm_core" or name.startswith("hosm_core.")):
            name = private + name[len("hosm_core"):]
        return builtins.__import__(name, globals, locals, fromlist, level)

    return dict(vars(builtins), __import__=bundled_import)


_MODELS = {}


def model_class(model):
    """The component class of ``model`` (its ``model.py``'s class of that name): inside an
    FMU the bundled ``fmu_src/<model>/model.py``, on this FMU's ``hosm_core``; elsewhere
    the module ``fmu_src.<model>.model``.

    Parameters
    ----------
    model : str
        The model's name.
    """
    if model not in _MODELS:
        bundled = HERE / "fmu_src" / model / "model.py"
        if bundled.is_file() and hosm_core.__name__ != "hosm_core":
            module = load_private(bundled, "_hosm_model_", bundle_builtins())
        else:
            module = importlib.import_module(f"fmu_src.{model}.model")
        _MODELS[model] = getattr(module, model)
    return _MODELS[model]
