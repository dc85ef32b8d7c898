"""What both backends' builds share: the build folder, content GUIDs, reproducible zips,
validation and the up-to-date check.

Reproducible: an FMU's GUID is made from a SHA-256 of everything that goes into it
(:class:`Digest`), its zip has sorted entries with fixed timestamps and modes
(:func:`write_zip`), so two builds of the same sources are byte-identical, and an FMU whose
GUID equals the digest of the current sources is up to date (:func:`up_to_date`) and is not
rebuilt.
"""
import hashlib
import os
import uuid
import zipfile
from pathlib import Path

from hosm_core.errors import HosmError

import fmu_src as _fmu_src
import hosm_core as _hosm_core

#: The sources, found as packages: the same in a checkout and in site-packages (the wheel
#: carries fmu_src/ with its model folders, hosm_core and hosm).
FMU_SRC = Path(_fmu_src.__file__).resolve().parent
CORE = Path(_hosm_core.__file__).resolve().parent
#: The folder that holds the packages: the checkout, or site-packages.
ROOT = CORE.parent
#: A source checkout (pyproject.toml beside the packages), or None for an installed wheel.
REPO = ROOT if (ROOT / "pyproject.toml").is_file() and (ROOT / "hosm").is_dir() else None
#: the native FMUs' folder inside the build folder
NATIVE_SUBDIR = "native"

_FIXED_ZIP_TIME = (1980, 1, 1, 0, 0, 0)


class BuildError(HosmError, RuntimeError):
    """An FMU could not be generated, built or validated, or a build was asked for something
    that does not exist (a model, a backend)."""


def model_names(names, backend=None):
    """:func:`hosm.models.check_names`, with an unknown name as a :class:`BuildError`.

    Parameters
    ----------
    names : iterable of str or None
        The names asked for (None: every model of ``backend``).
    backend : str, optional
        Only the models with an FMU in this backend.
    """
    from .. import models
    from hosm_core.errors import ModelError
    try:
        return models.check_names(names, backend)
    except ModelError as exc:
        raise BuildError(str(exc)) from None


def default_dest():
    """``<checkout>/build`` in a source checkout; ``./build`` (of the current directory)
    when the package is installed from a wheel."""
    return REPO / "build" if REPO is not None else Path.cwd() / "build"


def resolve_dest(dest):
    """The build folder: ``dest`` if absolute; else relative to the checkout (in one) or
    to the current directory (installed); None: :func:`default_dest`.

    Parameters
    ----------
    dest : str or Path or None
        The build folder as given.
    """
    if dest is None:
        return default_dest()
    dest = Path(dest)
    return dest if dest.is_absolute() else (REPO if REPO is not None else Path.cwd()) / dest


def fmu_dir(build_dir=None, backend="python", fmi=2):
    """The folder of ``backend``'s FMUs: the build folder (python) or its ``native/``, and
    ``native/fmi3/`` for the native FMI 3.0 FMUs.

    Parameters
    ----------
    build_dir : str or Path or None
        The build folder (None: :func:`default_dest`).
    backend : str
        ``"python"`` or ``"native"``.
    fmi : int
        The FMI version of the native FMUs (2 or 3).
    """
    base = resolve_dest(build_dir)
    if backend != "native":
        return base
    return base / NATIVE_SUBDIR if fmi == 2 else base / NATIVE_SUBDIR / f"fmi{fmi}"


class Digest:
    """A SHA-256 of labelled parts: what decides an FMU (sources, flags, tool versions).

    Parameters
    ----------
    *labels : str
        Parts added first, each with no data (the tool versions, the flags).
    """

    def __init__(self, *labels):
        self._h = hashlib.sha256()
        for label in labels:
            self.add(label)

    def add(self, label, data=b""):
        """Add a labelled part (``data`` as bytes or text).

        Parameters
        ----------
        label : str
            What the part is (a file's path in the FMU, a setting's name).
        data : bytes or str
            Its content (text is hashed as UTF-8).
        """
        if isinstance(data, str):
            data = data.encode("utf-8")
        self._h.update(str(label).encode("utf-8") + b"\0" + data + b"\0")
        return self

    def hexdigest(self):
        """The SHA-256 of the parts added so far, as 64 hex digits."""
        return self._h.hexdigest()

    def guid(self):
        """The FMU GUID made from the digest (its first 128 bits as a UUID)."""
        return str(uuid.UUID(hex=self.hexdigest()[:32]))


def fmu_guid(path):
    """The GUID (FMI 2) or instantiation token (FMI 3) of an FMU, read with fmpy's reader;
    None if the FMU cannot be read.

    Parameters
    ----------
    path : str or Path
        An FMU file.
    """
    from fmpy import read_model_description
    try:
        md = read_model_description(str(path), validate=False)
    except Exception:  # a missing, truncated or foreign file: simply not up to date
        return None
    return md.guid


def up_to_date(target, guid):
    """True if the FMU ``target`` exists and carries ``guid``.

    Parameters
    ----------
    target : str or Path
        The FMU file.
    guid : str
        The GUID its current sources give.
    """
    return Path(target).is_file() and fmu_guid(target) == guid


def write_zip(entries, target):
    """Write ``entries`` (archive name -> bytes) as a reproducible zip at ``target``: sorted
    names, fixed timestamps, mode 0644, written beside the target and moved over it.

    Parameters
    ----------
    entries : dict
        Archive name -> bytes.
    target : str or Path
        The zip file to write.
    """
    target = Path(target)
    tmp = target.with_name(target.name + ".tmp")
    with zipfile.ZipFile(tmp, "w", zipfile.ZIP_DEFLATED) as out:
        for name in sorted(entries):
            info = zipfile.ZipInfo(name, date_time=_FIXED_ZIP_TIME)
            info.compress_type = zipfile.ZIP_DEFLATED
            info.external_attr = 0o644 << 16
            info.create_system = 3
            out.writestr(info, entries[name])
    os.replace(tmp, target)
    return target


def folder_entries(folder):
    """Archive name -> bytes of every file under ``folder``.

    Parameters
    ----------
    folder : str or Path
        The folder.
    """
    folder = Path(folder)
    return {p.relative_to(folder).as_posix(): p.read_bytes()
            for p in sorted(folder.rglob("*")) if p.is_file()}


def validate(path):
    """Raise :class:`BuildError` if ``fmpy.validation.validate_fmu`` finds problems.

    Parameters
    ----------
    path : str or Path
        The FMU file.
    """
    from fmpy.validation import validate_fmu
    problems = validate_fmu(str(path))
    if problems:
        raise BuildError(f"{path} does not validate: " + "; ".join(problems))
