"""The two FMU backends and the FMI versions, one setting threaded through ``hosm run``,
``reproduce``, ``bench`` and ``sweep`` (``--backend``, ``--fmi``):

- ``python`` (the default, the design's reference): the pythonfmu FMUs in ``<build-dir>/``,
  built by :mod:`hosm.builder.pythonfmu`; FMI 2.0 only;
- ``native``: the C source-code FMUs, built by :mod:`hosm.builder.native`: FMI 2.0 in
  ``<build-dir>/native/``, FMI 3.0 in ``<build-dir>/native/fmi3/``.

All have the same model names, variables and value references, so a scenario runs on any
by taking its FMUs from the other folder (:meth:`hosm.scenario.Scenario.fmus`). ``--fmi 3``
without ``--backend`` means the native backend; with ``--backend python`` it is an error.
"""
from hosm_core.errors import HosmError

BACKENDS = ("python", "native")
DEFAULT = "python"
FMI_VERSIONS = (2, 3)


class BackendError(HosmError, ValueError):
    """An unknown backend name or FMI version, or a pair of them that has no FMUs."""


def check(backend, fmi=2):
    """``backend`` if it is one of :data:`BACKENDS` and has FMUs of FMI version ``fmi``,
    else :class:`BackendError`.

    Parameters
    ----------
    backend : str
        ``"python"`` or ``"native"``.
    fmi : int
        2 or 3 (3: native only).
    """
    if backend not in BACKENDS:
        raise BackendError(f"backend = {backend!r}: expected one of {', '.join(BACKENDS)}")
    if fmi not in FMI_VERSIONS:
        raise BackendError(f"fmi = {fmi!r}: expected one of "
                           f"{', '.join(map(str, FMI_VERSIONS))}")
    if fmi != 2 and backend != "native":
        raise BackendError(f"--fmi {fmi} with --backend {backend}: the {backend} backend's "
                           f"FMUs are FMI 2.0 only; FMI {fmi}.0 FMUs are native (--backend "
                           "native, or leave --backend out)")
    return backend


def fmu_dir(build_dir=None, backend=DEFAULT, fmi=2):
    """The folder of ``backend``'s FMUs of FMI version ``fmi``: ``build_dir`` (python),
    ``build_dir/native`` or ``build_dir/native/fmi3``.

    ``build_dir`` as :func:`hosm.builder.resolve_dest` reads it (None: the default build
    folder; relative: to the checkout, or to the current directory when installed).

    Parameters
    ----------
    build_dir : str or Path or None
        The build folder (None: the default).
    backend : str
        ``"python"`` or ``"native"``.
    fmi : int
        2 or 3 (3: native only).
    """
    from . import builder
    return builder.fmu_dir(build_dir, check(backend, fmi), fmi)


def ensure(build_dir=None, backend=DEFAULT, names=None, quiet=True, fmi=2):
    """The FMUs of ``backend`` and FMI version ``fmi``, building those that are missing or
    stale (:func:`hosm.builder.ensure`).

    Parameters
    ----------
    build_dir : str or Path or None
        The build folder (None: the default).
    backend : str
        ``"python"`` or ``"native"``.
    names : iterable of str, optional
        Model names (default: every model of the backend).
    quiet : bool
        Print nothing.
    fmi : int
        2 or 3 (3: native only).

    Returns
    -------
    dict
        model name -> Path of the .fmu file (in :func:`fmu_dir`).
    """
    from . import builder
    return builder.ensure(build_dir, check(backend, fmi), names=names, quiet=quiet, fmi=fmi)


def resolve(args):
    """Complete ``args.backend`` and ``args.fmi`` of a command line (:func:`add_argument`)
    in place and check them: ``--fmi 3`` alone means the native backend.

    Parameters
    ----------
    args : argparse.Namespace
        With ``backend`` and ``fmi`` (None: not given).

    Returns
    -------
    (str, int)
        ``(backend, fmi)``.
    """
    fmi = getattr(args, "fmi", None) or 2
    backend = getattr(args, "backend", None)
    if backend is None:
        backend = "native" if fmi != 2 else DEFAULT
    check(backend, fmi)
    args.backend, args.fmi = backend, fmi
    return backend, fmi


def add_argument(parser, native_help=None, fmi=True):
    """Add ``--backend python|native`` (default python) and, with ``fmi``, ``--fmi 2|3``
    (default 2; 3 means the native backend) to an argparse parser; :func:`resolve`
    completes them (:func:`hosm.cli.main` calls it before the command).

    Parameters
    ----------
    parser : argparse.ArgumentParser
        The subcommand's parser.
    native_help : str, optional
        The option's help text (a default one otherwise).
    fmi : bool
        Add ``--fmi`` too.
    """
    parser.add_argument("--backend", choices=BACKENDS, default=None if fmi else DEFAULT,
                        help=native_help or "which FMUs run: python (pythonfmu, in the build "
                        "directory) or native (C, in <build-dir>/native); default python, "
                        "native with --fmi 3")
    if fmi:
        parser.add_argument("--fmi", type=int, choices=FMI_VERSIONS, default=None,
                            help="the FMI version of the FMUs: 2 (default) or 3 (native "
                                 "only, in <build-dir>/native/fmi3)")
    return parser
