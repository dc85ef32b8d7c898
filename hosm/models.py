"""The models: one folder each, ``fmu_src/<Model>/``, discovered (the project's one registry).

A model folder holds everything that declares the model:

- ``model.toml``, the manifest: name (the folder's), description, the class of
  :mod:`hosm_core.components` that holds its equations, how its pythonfmu FMU is made
  (``pythonfmu = "adapter"``: a script generated over the shared adapter; ``"bare"``: the
  folder's own script), and its cross-check experiment (``[crosscheck]``);
- ``interface.csv``, the variables (:mod:`hosm_core.interface`);
- ``model.c``, the C equations of the native FMU (a model without it has no native FMU);
- ``README.md``, the equations and the generated variable table (:mod:`hosm.modeldocs`);
- ``<Model>_ref.csv``, the reference result of the cross-check experiment, computed in
  process (:func:`hosm.toolchains.crosscheck.cross_check_reference`; a test holds it current).

The pythonfmu build, the native build, the components table, the cross-check, the model
docs and the tests all iterate over :func:`names`. Adding a model is adding a folder (and its
equations in ``hosm_core`` and ``model.c``); a folder copied under a new name with the model
renamed inside is a new model of the same equations.
"""
from dataclasses import dataclass
from pathlib import Path

from hosm_core import interface
from hosm_core.errors import ModelError

#: the backends a model can have an FMU in (see :mod:`hosm.backends`)
BACKENDS = ("python", "native")


@dataclass(frozen=True)
class Model:
    """One model folder, as its manifest declares it.

    Attributes
    ----------
    name : str
        The model's name (its folder's).
    folder : pathlib.Path
        The folder.
    description : str
        One line.
    component : str
        The class of :mod:`hosm_core.components` holding its equations.
    pythonfmu : str
        ``"adapter"`` (a script generated over the shared adapter) or ``"bare"``.
    script : str, optional
        The folder's own pythonfmu script (``pythonfmu = "bare"``).
    crosscheck : dict, optional
        Its cross-check experiment (stop, step, inputs, outputs, text).
    """

    name: str
    folder: Path
    description: str
    component: str          # class name in hosm_core.components
    pythonfmu: str          # "adapter" or "bare"
    script: str = None      # the folder's own pythonfmu script (pythonfmu = "bare")
    crosscheck: dict = None  # stop, step, inputs (name -> expression of t), outputs, text

    @property
    def table(self):
        return self.folder / "interface.csv"

    @property
    def model_c(self):
        return self.folder / "model.c"

    @property
    def readme(self):
        return self.folder / "README.md"

    @property
    def reference(self):
        """The reference result of the cross-check experiment, ``<Model>_ref.csv``."""
        return self.folder / f"{self.name}_ref.csv"

    @property
    def native(self):
        """Has a native (C) FMU: the folder holds ``model.c``."""
        return self.model_c.is_file()

    def input_signals(self, t):
        """The cross-check experiment's inputs at ``t`` (a float or an array): input name ->
        the value of its numpy expression (``sin``, ``cos``, ``exp``, ``sqrt``, ``pi`` and
        ``t``).

        Parameters
        ----------
        t : float or numpy.ndarray
            Time(s) [s].
        """
        import numpy as np
        names = {"sin": np.sin, "cos": np.cos, "exp": np.exp, "sqrt": np.sqrt, "pi": np.pi,
                 "t": np.asarray(t, dtype=float)}
        out = {}
        for name, expr in self.crosscheck["inputs"].items():
            try:
                value = eval(compile(expr, f"{self.name} [crosscheck] {name}", "eval"),
                             {"__builtins__": {}}, names)
            except Exception as exc:
                raise ModelError(f"model manifest {self.folder / 'model.toml'}: [crosscheck] "
                                 f"input {name} = {expr!r}: expected a numpy expression of t "
                                 f"({type(exc).__name__}: {exc})") from None
            out[name] = np.broadcast_to(np.asarray(value, dtype=float), names["t"].shape).copy()
        return out

    def has(self, backend):
        """Whether the model has an FMU in ``backend`` (python: always).

        Parameters
        ----------
        backend : str
            ``"python"`` or ``"native"``.
        """
        if backend not in BACKENDS:
            raise ModelError(f"backend = {backend!r}: expected one of {', '.join(BACKENDS)}")
        return backend == "python" or self.native


def root():
    """The ``fmu_src`` folder (the checkout's, or the installed package's)."""
    return interface.tables_root()


def names(backend=None):
    """The model names, sorted; with ``backend``, those that have an FMU in it.

    Parameters
    ----------
    backend : str, optional
        ``"python"`` or ``"native"``.
    """
    found = interface.model_names()
    if backend is None:
        return list(found)
    return [n for n in found if get(n).has(backend)]


def get(name):
    """The :class:`Model` of ``name``; :class:`ModelError` naming the known models.

    Parameters
    ----------
    name : str
        A model name (a folder of ``fmu_src``).
    """
    m = interface.manifest(name)
    for f in ("interface.csv", "README.md"):
        if not (root() / name / f).is_file():
            raise ModelError(f"model folder {root() / name}: {f} is missing (a model folder "
                             "holds model.toml, interface.csv, README.md and, for a native "
                             "FMU, model.c)")
    return Model(name=name, folder=root() / name, description=m["description"],
                 component=m["component"], pythonfmu=m["pythonfmu"], script=m.get("script"),
                 crosscheck=m.get("crosscheck"))


def check_names(requested, backend=None):
    """``requested`` (None: every model of ``backend``) as a list; :class:`ModelError`
    naming the unknown ones and what is allowed.

    Parameters
    ----------
    requested : iterable of str or None
        The names asked for.
    backend : str, optional
        Only the models with an FMU in this backend.
    """
    known = names(backend)
    if requested is None:
        return known
    requested = list(requested)
    unknown = [n for n in requested if n not in known]
    if unknown:
        where = f" with a {backend} FMU" if backend else ""
        raise ModelError(f"unknown model name(s) {unknown}: expected names among the models"
                         f"{where}: {', '.join(known)}")
    return requested
