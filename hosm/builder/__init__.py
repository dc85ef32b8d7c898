"""Build the project's FMUs (the ``hosm build`` command): one dispatcher over the backends.

- :mod:`hosm.builder.pythonfmu`: the pythonfmu FMUs, ``<build>/<Model>.fmu``;
- :mod:`hosm.builder.native`: the native (C) FMUs, ``<build>/native/<Model>.fmu`` (FMI 2.0)
  and ``<build>/native/fmi3/<Model>.fmu`` (FMI 3.0);
- :mod:`hosm.builder.cache`: the FMU cache, keyed by the GUID (a rebuild of the same inputs
  is a copy);
- :mod:`hosm.builder.common`: what both share (the build folder, content GUIDs, reproducible
  zips, validation, the up-to-date check);
- :mod:`hosm.builder.model_description`: modelDescription.xml with ElementTree.

Every model folder of :mod:`hosm.models` is built in every backend it has (a folder without
``model.c`` has no native FMU). An FMU whose GUID equals the digest of its current sources is
up to date and is not rebuilt; anything else is rebuilt, then validated, or copied from the FMU
cache (:mod:`hosm.builder.cache`) where the same inputs were built before.
"""
from . import cache, native, platforms, pythonfmu
from .common import (model_names, CORE, FMU_SRC, NATIVE_SUBDIR, REPO, ROOT, BuildError, default_dest,
                     fmu_dir, fmu_guid, resolve_dest, validate)

#: backend name -> its build module (see :mod:`hosm.backends`)
BACKENDS = {"python": pythonfmu, "native": native}

DEFAULT_DEST = default_dest()

__all__ = ["BACKENDS", "BuildError", "cache", "CORE", "DEFAULT_DEST", "FMU_SRC", "NATIVE_SUBDIR", "REPO",
           "ROOT", "build", "default_dest", "ensure", "fmu_dir", "fmu_guid", "native",
           "platforms", "pythonfmu", "resolve_dest", "validate"]


def _backend(name):
    if name not in BACKENDS:
        raise BuildError(f"backend = {name!r}: expected one of {', '.join(BACKENDS)}")
    return BACKENDS[name]


def build(build_dir=None, names=None, *, backends=tuple(BACKENDS), force=False, quiet=False,
          platforms=native.DEFAULT_PLATFORMS):
    """Build the FMUs that are missing or stale (all of them with ``force``).

    Parameters
    ----------
    build_dir : str or Path or None
        The build folder; relative: to the checkout (or to the current folder when the
        package is installed); None: :func:`default_dest`.
    names : iterable of str, optional
        Model names (default: every model folder). In a backend a model does not have
        (native without ``model.c``) it is left out; a name no backend has is an error.
    backends : iterable of str
        Among :data:`BACKENDS` (default: both).
    force : bool
        Rebuild even when up to date, and not from the FMU cache.
    quiet : bool
        Print nothing.
    platforms : str or sequence of str
        The native FMUs' platforms (:func:`hosm.builder.platforms.select`; default all of
        them; ``"host"``: this machine's only, the quick build).

    Returns
    -------
    dict
        backend -> {model name -> Path of the .fmu file}; the native FMI 3.0 FMUs under
        ``"native/fmi3"``.

    Raises
    ------
    BuildError
        An unknown model or backend, a failed build (with the tail of the tool's output), or
        an FMU that fmpy does not validate.
    """
    from .. import models
    modules = {b: _backend(b) for b in backends}
    wanted = model_names(names)
    out = {}
    for backend, module in modules.items():
        have = [n for n in wanted if n in models.names(backend)]
        extra = {"platforms": platforms} if module is native else {}
        out[backend] = module.build(build_dir, names=have, force=force, quiet=quiet, **extra)
        if module is native:
            out["native/fmi3"] = native.build(build_dir, names=have, force=force, quiet=quiet,
                                              fmi=3, **extra)
    return out


def ensure(build_dir=None, backend="python", names=None, quiet=True, fmi=2):
    """The FMUs of one backend, building those that are missing or stale (native: with a
    binary for this machine at least, the one they run on here).

    Parameters
    ----------
    build_dir : str or Path or None
        The build folder (None: :func:`default_dest`).
    backend : str
        ``"python"`` or ``"native"``.
    names : iterable of str, optional
        Model names (default: every model of the backend).
    quiet : bool
        Print nothing.
    fmi : int
        The FMI version: 2, or 3 (native only).

    Returns
    -------
    dict
        model name -> Path of the .fmu file (in :func:`fmu_dir`).
    """
    module = _backend(backend)
    if module is native:
        return native.build(build_dir, names=names, force=False, quiet=quiet,
                            platforms="host", fmi=fmi)
    if fmi != 2:
        raise BuildError(f"fmi = {fmi!r} with backend = {backend!r}: the pythonfmu FMUs are "
                         "FMI 2.0 only (use backend = 'native' for FMI 3.0)")
    return module.build(build_dir, names=names, force=False, quiet=quiet)
