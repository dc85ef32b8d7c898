"""FMI plumbing shared by the project's FMUs, written once: FMI variables <-> a hosm_core component.

A :class:`CoreSlave` subclass names one component of :mod:`hosm_core.components` (which holds all
the equations). This module registers one FMI variable per row of the model's interface table
(``fmu_src/<Model>/interface.csv``, read by :mod:`hosm_core.interface`: name, causality,
variability, type, start and description), builds the component in ``exit_initialization_mode``,
calls ``component.do_step(t, tau, inputs)`` in ``do_step`` and copies the outputs back.

Behaviour of pythonfmu 0.7.0 that this module is built around (read from its sources and checked
on its linux64 binary):

* Failure. ``do_step`` returning False becomes fmi2Discard, which ``fmpy.simulate_fmu`` takes as
  "stop here" without an error, so every failure here is a Python exception, which the C wrapper
  turns into fmi2Fatal (fmpy raises ``FMICallException``). Messages queued by ``self.log`` before
  the exception are flushed to the FMI logger (only when logging is on); the exception's own text
  is lost ("unknown error"). So each failure logs exactly one line at status fmi2Error that names
  the variable, its value and what is allowed, then raises.
* The wrapper's exception handler also drops one reference to the slave object, to its class and
  to its log queue without forgetting the pointers: the next FMI call on that instance, or
  ``fmi2FreeInstance``, then touches freed memory and the host crashes. :meth:`CoreSlave._fail`
  gives those three references back first (only when the C wrapper created the instance), so the
  host survives; after a failure the outputs are NaN and every later ``do_step`` fails again.
* Each instantiation re-executes the FMU script (with separate locals) and then drops one
  reference to the script module's globals that it never took; after a few instances the
  namespace is freed and the host crashes in the garbage collector. Every FMU script therefore
  gives that reference back when it runs with separate locals (three lines at module level).
* ``fmi2Reset`` creates a new Python object (``__init__`` again): defaults, no state.
* ``fmi2GetFMUstate`` keeps the object returned by ``_get_fmu_state`` by reference; the default
  saves the registered variables only, so here it is a deep copy of the variables *and* the
  component (differentiator, held samples, integrators).
* The wrapper inserts the FMU's ``resources/`` at the front of ``sys.path`` and imports the script
  by its module name, which is cached per process. A plain ``import hosm_core`` would therefore
  run whichever copy the process imported first (often the host's). This module instead loads the
  ``hosm_core`` folder found next to it (the FMU's bundled copy) under a private module name, so
  the bundled copy is the one that runs and the host's ``hosm_core`` is never replaced. Outside
  an FMU (the source tree, fast tests) there is no folder next to it and it imports ``hosm_core``.
"""
import copy
import ctypes
import hashlib
import importlib
import importlib.util
import math
import sys
from pathlib import Path

from pythonfmu import Boolean, Fmi2Causality, Fmi2Initial, Fmi2Slave, Fmi2Variability, Integer, Real
from pythonfmu.enums import Fmi2Status

HERE = Path(__file__).resolve().parent


def load_private(path, prefix):
    """Import the module or package at ``path`` under a name private to that file's location.

    Parameters
    ----------
    path : pathlib.Path
        A ``.py`` file or a package folder.
    prefix : str
        Start of the private module name; a hash of ``path`` completes it, so two FMUs (or two
        builds of one FMU) never share a module.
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
components = importlib.import_module(hosm_core.__name__ + ".components")
errors = importlib.import_module(hosm_core.__name__ + ".errors")
interface = importlib.import_module(hosm_core.__name__ + ".interface")
validation = importlib.import_module(hosm_core.__name__ + ".validation")


class FmiCallFailed(RuntimeError):
    """Raised out of an FMI call to make the C wrapper return fmi2Fatal (the reason is logged)."""


_FMI_TYPES = {"Real": Real, "Integer": Integer, "Boolean": Boolean}
_VARIABILITY = {"fixed": Fmi2Variability.fixed, "tunable": Fmi2Variability.tunable,
                "continuous": Fmi2Variability.continuous,
                "discrete": Fmi2Variability.discrete}


class CoreSlave(Fmi2Slave):
    """An FMI 2.0 co-simulation slave that delegates to one hosm_core component.

    Subclasses set :attr:`component`, a key of ``hosm_core.components.COMPONENTS``. The
    variables are the rows of that model's interface table (``interface.csv``), registered in
    table order: parameters with the table's start value, inputs, then outputs with the
    component's output at the parameter defaults as their start.
    """

    component = None

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        # Only pythonfmu's C wrapper passes a logger; it is the caller whose exception handler
        # drops references (see the module docstring).
        self._wrapped = "logger" in kwargs
        self._failure = None
        self._initialized = False
        self._core_class = cls = components.COMPONENTS[self.component]
        self._names = tuple(cls.PARAMETERS) + tuple(cls.INPUTS) + tuple(cls.OUTPUTS)
        self._nan_outputs = dict.fromkeys(cls.OUTPUTS, math.nan)
        self.core = cls()  # the defaults give the outputs' start values
        self._publish(self.core.outputs())
        parameter_refs = {}
        for row in interface.variables(self.component):
            if row.causality == "output":
                var = Real(row.name, causality=Fmi2Causality.output,
                           variability=Fmi2Variability.continuous, initial=Fmi2Initial.exact,
                           description=row.description)
            else:
                setattr(self, row.name, row.start)
                causality = getattr(Fmi2Causality, row.causality)
                var = _FMI_TYPES[row.type](row.name, causality=causality,
                                           variability=_VARIABILITY[row.variability],
                                           description=row.description)
            self.register_variable(var)
            if row.causality == "parameter":
                parameter_refs[var.value_reference] = row.name
        self._parameter_refs = parameter_refs

    # --- life cycle -------------------------------------------------------------------------

    def exit_initialization_mode(self):
        try:
            self.core = self._core_class(**{name: getattr(self, name)
                                            for name in self._core_class.PARAMETERS})
            self._publish(self.core.outputs())
            self._initialized = True
        except Exception as exc:
            self._fail("fmi2ExitInitializationMode", exc)

    def do_step(self, current_time, step_size):
        try:
            if self._failure is not None:
                raise FmiCallFailed(f"not stepping after an earlier failure ({self._failure}); "
                                    "call fmi2Reset or instantiate again")
            tau = step_size
            if tau.__class__ is not float or not 0.0 < tau < math.inf:
                tau = validation.as_positive("communicationStepSize", step_size)
            inputs = {name: getattr(self, name) for name in self._core_class.INPUTS}
            self._publish(self.core.do_step(current_time, tau, inputs))
            return True
        except Exception as exc:
            self._fail(f"fmi2DoStep at t = {current_time!r}", exc)

    # --- variable access: every exception goes through _fail --------------------------------

    def _check_fixed(self, vrs, values):
        """A parameter is fixed: after initialization the running component would ignore it."""
        for vr, value in zip(vrs, values):
            name = self._parameter_refs.get(vr)
            if name is not None and value != getattr(self, name):
                raise errors.ParameterError(
                    f"{name} = {value!r}: expected no change after fmi2ExitInitializationMode "
                    f"(a fixed parameter; the running component uses {getattr(self, name)!r})")

    def set_real(self, vrs, values):
        try:
            if self._initialized:
                self._check_fixed(vrs, values)
            super().set_real(vrs, values)
        except Exception as exc:
            self._fail("fmi2SetReal", exc)

    def set_integer(self, vrs, values):
        try:
            if self._initialized:
                self._check_fixed(vrs, values)
            super().set_integer(vrs, values)
        except Exception as exc:
            self._fail("fmi2SetInteger", exc)

    def set_boolean(self, vrs, values):
        try:
            if self._initialized:
                self._check_fixed(vrs, values)
            super().set_boolean(vrs, values)
        except Exception as exc:
            self._fail("fmi2SetBoolean", exc)

    def set_string(self, vrs, values):
        try:
            super().set_string(vrs, values)
        except Exception as exc:
            self._fail("fmi2SetString", exc)

    def get_real(self, vrs):
        try:
            return super().get_real(vrs)
        except Exception as exc:
            self._fail("fmi2GetReal", exc)

    def get_integer(self, vrs):
        try:
            return super().get_integer(vrs)
        except Exception as exc:
            self._fail("fmi2GetInteger", exc)

    def get_boolean(self, vrs):
        try:
            return super().get_boolean(vrs)
        except Exception as exc:
            self._fail("fmi2GetBoolean", exc)

    def get_string(self, vrs):
        try:
            return super().get_string(vrs)
        except Exception as exc:
            self._fail("fmi2GetString", exc)

    # --- FMU state: the variables and the whole component, deep-copied both ways -------------

    def _get_fmu_state(self):
        try:
            return copy.deepcopy({
                "model": self.modelName,
                "values": {name: getattr(self, name) for name in self._names},
                "core": self.core,
                "initialized": self._initialized,
                "failure": self._failure,
            })
        except Exception as exc:
            self._fail("fmi2GetFMUstate", exc)

    def _set_fmu_state(self, state):
        try:
            if not isinstance(state, dict) or state.get("model") != self.modelName:
                model = state.get("model") if isinstance(state, dict) else type(state).__name__
                raise errors.ParameterError(f"FMU state of {model!r}: expected a state saved "
                                            f"by fmi2GetFMUstate of {self.modelName!r}")
            state = copy.deepcopy(state)
            for name, value in state["values"].items():
                setattr(self, name, value)
            self.core = state["core"]
            self._initialized = state["initialized"]
            self._failure = state["failure"]
        except Exception as exc:
            self._fail("fmi2SetFMUstate", exc)

    # --- helpers ---------------------------------------------------------------------------

    def _publish(self, outputs):
        for name, value in outputs.items():
            setattr(self, name, value)

    def _fail(self, call, exc):
        """Log one line naming what was wrong, poison the outputs, and make the FMI call fail."""
        if isinstance(exc, (errors.HosmError, ValueError, FmiCallFailed)):
            reason = str(exc)
        else:  # not a user's mistake: say what it was
            reason = f"{type(exc).__name__}: {exc}"
        message = f"{self.modelName} {self.instance_name!r}: {call} failed: {reason}"
        # FMI 2.0 passes the message to the host's logger as a printf format string.
        self.log(message.replace("%", "%%"), status=Fmi2Status.error)
        if self._failure is None:
            self._failure = reason
        # No value may look valid after a failure.
        self._publish(self._nan_outputs)
        if self._wrapped:
            # pythonfmu 0.7.0's handler decrefs these three and keeps using them (module docstring).
            for obj in (self, type(self), self.log_queue):
                ctypes.pythonapi.Py_IncRef(ctypes.py_object(obj))
        raise FmiCallFailed(message) from exc
