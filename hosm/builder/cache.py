"""The FMU cache: every FMU the build makes is kept under its content, so that building the
same inputs again (another build folder, another checkout, a test session, a second
``hosm build``) is a copy.

The key is the FMU's GUID, which is already a digest of everything that goes into it
(:class:`hosm.builder.common.Digest`), with what the GUID leaves out on purpose
(:func:`key`): a native FMU's platforms (its GUID does not name them, so that a platform's
binary is the same in an FMU built for it alone as in one built for all), the FMI version,
``SOURCE_DATE_EPOCH`` (the generation date of a pythonfmu FMU) and the build's own code
(``hosm/builder/``: how the inputs are put together).

Where: ``$HOSM_FMU_CACHE``, else ``hosm-fmus`` in the user's cache folder
(``$XDG_CACHE_HOME`` or ``~/.cache``), beside zig's (:func:`hosm.builder.platforms.cache_dir`);
``HOSM_FMU_CACHE=off`` builds without it. At most :data:`MAX_ENTRIES` FMUs are kept, the
least recently used go first.

Safe for concurrent builds (pytest-xdist workers, two ``hosm build`` at once): an entry is
written beside its final name and renamed into place (``os.replace``: a reader sees the
whole file or none), and the build of a missing entry holds a lock on its key (filelock),
so that two processes wanting the same FMU build it once and the second copies it.
"""
import hashlib
import os
import shutil
import tempfile
from pathlib import Path

from .common import BuildError, fmu_guid

#: the FMUs kept (each is tens to hundreds of kB; an edit of a source adds one per model)
MAX_ENTRIES = 400
#: seconds a build waits for another process's build of the same FMU
LOCK_TIMEOUT = 900
#: ``HOSM_FMU_CACHE`` set to this: no cache
OFF = "off"


def cache_dir():
    """The cache folder: ``$HOSM_FMU_CACHE``, or ``hosm-fmus`` under ``$XDG_CACHE_HOME``
    (default ``~/.cache``); None when ``HOSM_FMU_CACHE`` is ``off``."""
    env = os.environ.get("HOSM_FMU_CACHE")
    if env == OFF:
        return None
    if env:
        return Path(env)
    base = os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache"
    return Path(base) / "hosm-fmus"


def _builder_code():
    """A digest of the build's own code (the modules and the page template of
    ``hosm/builder/``), computed once per process."""
    global _BUILDER_CODE
    if _BUILDER_CODE is None:
        d = hashlib.sha256()
        here = Path(__file__).resolve().parent
        for f in sorted(here.glob("*.py")) + sorted(here.glob("*.html")):
            d.update(f.name.encode() + b"\0" + f.read_bytes() + b"\0")
        _BUILDER_CODE = d.hexdigest()
    return _BUILDER_CODE


_BUILDER_CODE = None


def key(model, guid, backend, *variant):
    """The cache key of one FMU: the model, its GUID and what the GUID does not hold.

    Parameters
    ----------
    model : str
        The model name (the entry's readable prefix).
    guid : str
        The FMU's GUID (FMI 3.0: its instantiation token).
    backend : str
        ``"python"`` or ``"native"``.
    *variant : str
        What else decides the file (a native FMU's FMI version and platforms).

    Returns
    -------
    str
        ``<model>-<backend>-<40 hex digits>``.
    """
    d = hashlib.sha256()
    for part in (model, guid, backend, *variant, "SOURCE_DATE_EPOCH=" +
                 os.environ.get("SOURCE_DATE_EPOCH", ""), _builder_code()):
        d.update(str(part).encode("utf-8") + b"\0")
    return f"{model}-{backend}-{d.hexdigest()[:40]}"


def _copy(src, target):
    """Copy ``src`` to ``target`` through a temporary file beside it (atomic rename)."""
    target = Path(target)
    target.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{target.name}.", suffix=".tmp", dir=target.parent)
    try:
        with os.fdopen(fd, "wb") as out, open(src, "rb") as inp:
            shutil.copyfileobj(inp, out)
        os.replace(tmp, target)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
    return target


def _lock(entry):
    from filelock import FileLock
    return FileLock(str(entry) + ".lock", timeout=LOCK_TIMEOUT)


def provide(cache_key, guid, target, build, force=False):
    """Write the FMU ``target``: a copy of the cached entry ``cache_key``, or ``build(target)``
    and then a copy of the result kept under ``cache_key``.

    Parameters
    ----------
    cache_key : str
        :func:`key` of the FMU.
    guid : str
        Its GUID: a cached entry that does not carry it is not used (and is replaced).
    target : str or Path
        The .fmu file to write.
    build : callable
        ``build(target)`` builds, normalizes and validates the FMU at ``target``.
    force : bool
        Build even if the entry is cached (the result replaces it).

    Returns
    -------
    str
        ``"cached"`` (a copy) or ``"built"``.

    Raises
    ------
    BuildError
        Another process held the entry's lock for more than :data:`LOCK_TIMEOUT` s.
    """
    folder = cache_dir()
    if folder is None:
        build(target)
        return "built"
    folder.mkdir(parents=True, exist_ok=True)
    entry = folder / f"{cache_key}.fmu"
    from filelock import Timeout
    try:
        with _lock(entry):
            if not force and entry.is_file() and fmu_guid(entry) == guid:
                try:
                    _copy(entry, target)
                    os.utime(entry)  # recently used
                    return "cached"
                except FileNotFoundError:  # pruned by another process meanwhile
                    pass
            build(target)
            _copy(target, entry)
    except Timeout:
        raise BuildError(f"{Path(target).name}: another build of the same FMU held "
                         f"{entry}.lock for more than {LOCK_TIMEOUT} s (remove the lock file "
                         "if no build is running)") from None
    prune(folder)
    return "built"


def prune(folder=None, keep=MAX_ENTRIES):
    """Remove the least recently used entries beyond ``keep``.

    Parameters
    ----------
    folder : str or Path, optional
        The cache folder (default :func:`cache_dir`).
    keep : int
        The entries kept.
    """
    folder = Path(folder) if folder is not None else cache_dir()
    if folder is None or not folder.is_dir():
        return
    entries = []
    for p in folder.glob("*.fmu"):
        try:
            entries.append((p.stat().st_mtime, p))
        except FileNotFoundError:
            pass
    for _, p in sorted(entries, reverse=True)[keep:]:
        p.unlink(missing_ok=True)
        Path(str(p) + ".lock").unlink(missing_ok=True)
