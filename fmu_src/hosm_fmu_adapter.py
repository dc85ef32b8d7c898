"""FMI plumbing shared by the project's FMUs, written once: FMI variables <-> a model's component.

A :class:`CoreSlave` subclass names one model; its component is the class of the model's
``model.py`` (a :class:`hosm_core.component.Component`, which maps its parameters onto the
equations of ``hosm_core``). :class:`CoreSlave` registers one FMI variable per row of the
component's interface table (``fmu_src/<Model>/interface.csv``: name, causality, variability,
type, start and description), builds the component in ``exit_initialization_mode`` (which
checks every parameter) and calls ``component.do_step(t, tau, inputs)`` in ``do_step``. Its
jobs are split over the files next to this one, each bundled into every FMU that runs this
adapter:

==========================  ===================================================================
``hosm_fmu_core.py``        the FMU's own bundled ``hosm_core`` and ``model.py``, under private
                            module names
``hosm_fmu_variables.py``   the variables, where their values live, fmi2Get/Set* (fast paths)
``hosm_fmu_machine.py``     the FMI 2.0 state machine, the time check, how a call fails
``hosm_fmu_states.py``      FMU states: get, set, free, (de)serialize
``pythonfmu_workarounds.py``  pythonfmu 0.7.0's runtime defects: the exit guard and the
                            reference-count repairs (also used by FMUs without this adapter)
==========================  ===================================================================

This file keeps the life cycle that needs the component (``exit_initialization_mode``,
``do_step``) and the per-instance bookkeeping. The files are imported relative to this one:
in the source tree as the package ``fmu_src``, inside an FMU as submodules of the private
name ``hosm_fmu_loader`` gives this file, so two builds in one process never share them.

Behaviour of pythonfmu 0.7.0 that these modules are built around (read from its C++ sources,
``src/pythonfmu/PySlaveInstance.cpp`` and ``fmi2.cpp``, and checked on its linux64 binary):
status codes (``hosm_fmu_machine``), class-level state calls (``hosm_fmu_states``), and three
defects of its runtime worked around in ``pythonfmu_workarounds``: it re-executes the FMU
script at every fmi2Instantiate and drops a reference to the module's namespace it never
took; its exception handler drops references to the slave, its class and its log queue and
keeps using them; and it resets its global interpreter guard twice at process exit, the
second time inside freed memory. ``fmi2Reset`` creates a new Python object (``__init__``
again): defaults, no state.
"""
import math
import sys
import weakref

from pythonfmu import Fmi2Slave

from . import pythonfmu_workarounds as workarounds  # noqa: F401 (the adapter's copy)
from .hosm_fmu_core import errors, hosm_core, load_private, model_class  # noqa: F401
from .hosm_fmu_machine import (ERROR, INITIALIZATION_MODE, INSTANTIATED, STEP_COMPLETE,  # noqa
                               TERMINATED, TIME_RTOL, FmiCallFailed, StateMachine,
                               communication_point_ok)
from .hosm_fmu_states import (FREED_STATES_KEPT, FmuState, FmuStates, decode_state,  # noqa
                              encode_state, instance_names)
from .hosm_fmu_variables import Variables

_INF = math.inf


class CoreSlave(StateMachine, Variables, FmuStates, Fmi2Slave):
    """An FMI 2.0 co-simulation slave that delegates to one model's component.

    Subclasses set :attr:`component`, the model's name (:func:`hosm_fmu_core.model_class`).
    The variables are the rows of that component's interface table (``interface.csv``),
    registered in table order: parameters with the table's start value, inputs, then outputs
    with the component's output at the parameter defaults as their start.
    """

    component = None

    def __init_subclass__(cls, **kwargs):
        super().__init_subclass__(**kwargs)
        # pythonfmu re-executes the script with separate locals and then reads the class from
        # the module: publishing each execution's class there gives every FMU instance a class
        # of its own (hosm_fmu_states, "Class-level calls")
        module = sys.modules.get(cls.__module__)
        if module is not None and cls.__qualname__ == cls.__name__:
            setattr(module, cls.__name__, cls)
        cls._fmi_instance = None
        cls._fmi_unique = None

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        # Only pythonfmu's C wrapper passes a logger; it is the caller whose exception handler
        # drops references (pythonfmu_workarounds.repair_failed_call).
        self._wrapped = "logger" in kwargs
        self._failure = None
        self._core_class = cls = model_class(self.component)
        self._nan_outputs = dict.fromkeys(cls.OUTPUTS, math.nan)
        self.core = cls()  # the defaults give the outputs' start values
        self._out = self.core.outputs()
        self._register_variables(cls.TABLE)
        self._setup = False
        self._start_time = 0.0
        self._t_prev = 0.0
        self._h_prev = 0.0
        self._enter(INSTANTIATED)
        if self._wrapped:
            cls = type(self)
            if cls._fmi_unique is None:  # the first instance of this class: a new component
                module = sys.modules.get(cls.__module__)
                cls._fmi_unique = getattr(module, cls.__name__, None) is cls
            cls._fmi_instance = weakref.ref(self)  # fmi2Reset makes a new one: the latest wins

    def to_xml(self, model_options=None):
        # the builder reads the start values through get_*, before any FMI call
        state = self._state
        self._enter(INITIALIZATION_MODE)
        try:
            return super().to_xml({} if model_options is None else model_options)
        finally:
            self._enter(state)

    # --- the life cycle that needs the component (the rest: hosm_fmu_machine) --------------

    def exit_initialization_mode(self):
        call = "fmi2ExitInitializationMode"
        if self._state != INITIALIZATION_MODE:
            self._reject_state(call, (INITIALIZATION_MODE,))
        try:
            self.core = self._core_class(**self._params)
            self._out = self.core.outputs()
        except Exception as exc:
            self._fail(call, exc)
        self._t_prev = self._start_time
        self._h_prev = 0.0
        self._enter(STEP_COMPLETE)

    def do_step(self, current_time, step_size):
        # the hot path: one test of state, step and time (communication_point_ok, inlined),
        # then the component, which checks its inputs once and returns its output dict
        t_prev = self._t_prev
        h_prev = self._h_prev
        if (self._state != STEP_COMPLETE or not 0.0 < step_size < _INF
                or not abs(current_time - (t_prev + h_prev))
                <= TIME_RTOL * (abs(t_prev) + abs(h_prev))):
            self._reject_step(current_time, step_size)
        try:
            self._out = self.core.do_step(current_time, step_size, self._inputs)
        except Exception as exc:
            self._fail(f"fmi2DoStep at t = {current_time!r}", exc)
        self._t_prev = current_time
        self._h_prev = step_size
        return True
