"""The FMI variables of a pythonfmu FMU: one per row of the model's interface table, and
the getters and setters of fmi2Get/Set{Real,Integer,Boolean,String}.

Where the values live
---------------------
Not in attributes: in three dicts, so that a step copies nothing. ``_params`` holds the
parameters (the keywords of the component at ``exit_initialization_mode``), ``_inputs`` the
inputs (the very dict passed to ``component.do_step``; fmi2SetReal writes into it), and
``_out`` the outputs: the dict the component returned from its last ``do_step`` (the
component's own output dict, read by fmi2GetReal as it is), a copy of ``component.outputs()``
before the first step, the values of an FMU state after fmi2SetFMUstate, NaN after a failure.
The getters and setters registered with pythonfmu's variables read and write the same dicts.

Each call has a fast path (a dict lookup per value reference in the tables of the current
state, ``_set_real`` ... ``_get_boolean``, which :meth:`StateMachine._enter` points at the
state's entry of ``_access``) and, when that lookup fails, a slow one that finds out what is
wrong and fails the call naming it.
"""
import functools

from pythonfmu import Boolean, Fmi2Causality, Fmi2Initial, Fmi2Variability, Integer, Real

from .hosm_fmu_machine import (GETTABLE, INITIALIZATION_MODE, INSTANTIATED, SETTABLE, STATES,
                               STEP_COMPLETE, TERMINATED, ERROR, FmiCallFailed)

_FMI_TYPES = {"Real": Real, "Integer": Integer, "Boolean": Boolean}
_VARIABILITY = {"fixed": Fmi2Variability.fixed, "tunable": Fmi2Variability.tunable,
                "continuous": Fmi2Variability.continuous,
                "discrete": Fmi2Variability.discrete}


def access_tables(variables, params, inputs):
    """Per FMI type and state, what the fast paths may reach.

    ``"get"``: value reference -> output name (read from ``_out``); ``"get_var"`` and
    ``"set"``: value reference -> (dict, name) of a parameter or input. ``variables`` maps
    value references to interface rows; ``params`` and ``inputs`` are the slave's dicts.
    """
    access = {}
    for fmi_type in ("Real", "Integer", "Boolean", "String"):
        rows = {vr: row for vr, row in variables.items() if row.type == fmi_type}
        outputs = {vr: row.name for vr, row in rows.items() if row.causality == "output"}
        values = {vr: (inputs if row.causality == "input" else params, row.name)
                  for vr, row in rows.items() if row.causality != "output"}
        # stepComplete's fast path: the inputs; a tunable parameter goes through
        # _set_checked, where the component retunes first
        inputs_only = {vr: slot for vr, slot in values.items()
                       if rows[vr].causality == "input"}
        access[fmi_type] = {
            "get": {s: (outputs if s in GETTABLE else {}) for s in STATES},
            "get_var": {s: (values if s in GETTABLE else {}) for s in STATES},
            "set": {INSTANTIATED: values, INITIALIZATION_MODE: values,
                    STEP_COMPLETE: inputs_only, TERMINATED: {}, ERROR: {}},
        }
    return access


class Variables:
    """Registration and access of the variables; mixed into ``CoreSlave``."""

    def _register_variables(self, table):
        """Register one pythonfmu variable per row of the component's interface ``table``, in
        table order: parameters with the table's start value, inputs, then outputs with the
        component's output at the parameter defaults as their start (``self._out``)."""
        self._params = {}
        self._inputs = {}
        variables = {}  # value reference -> interface row
        for row in table:
            if row.causality == "output":
                var = Real(row.name, causality=Fmi2Causality.output,
                           variability=Fmi2Variability.continuous, initial=Fmi2Initial.exact,
                           description=row.description, getter=self._output_getter(row.name))
            else:
                where = self._inputs if row.causality == "input" else self._params
                where[row.name] = row.start
                causality = getattr(Fmi2Causality, row.causality)
                var = _FMI_TYPES[row.type](row.name, causality=causality,
                                           variability=_VARIABILITY[row.variability],
                                           description=row.description,
                                           getter=functools.partial(where.__getitem__, row.name),
                                           setter=functools.partial(where.__setitem__, row.name))
            self.register_variable(var)
            variables[var.value_reference] = row
        self._variables = variables
        self._names = tuple(row.name for row in variables.values())
        self._access = access_tables(variables, self._params, self._inputs)

    # --- the fast paths: one lookup per value reference ---------------------------------

    def set_real(self, vrs, values):
        slots = self._set_real
        try:
            if len(vrs) == 1:  # the coupling's usual call: no zip, no loop
                where, name = slots[vrs[0]]
                where[name] = values[0]
                return
            for vr, value in zip(vrs, values):
                where, name = slots[vr]
                where[name] = value
        except KeyError:
            self._set_checked("fmi2SetReal", "Real", vrs, values)

    def set_integer(self, vrs, values):
        slots = self._set_integer
        try:
            for vr, value in zip(vrs, values):
                where, name = slots[vr]
                where[name] = value
        except KeyError:
            self._set_checked("fmi2SetInteger", "Integer", vrs, values)

    def set_boolean(self, vrs, values):
        slots = self._set_boolean
        try:
            for vr, value in zip(vrs, values):
                where, name = slots[vr]
                where[name] = bool(value)
        except KeyError:
            self._set_checked("fmi2SetBoolean", "Boolean", vrs, values)

    def set_string(self, vrs, values):
        self._set_checked("fmi2SetString", "String", vrs, values)

    def get_real(self, vrs):
        # outputs: straight from the component's output dict; anything else: _get_values
        out = self._out
        names = self._get_real
        try:
            if len(vrs) == 1:  # the coupling's usual call: no comprehension
                return [out[names[vrs[0]]]]
            return [out[names[vr]] for vr in vrs]
        except KeyError:
            return self._get_values("fmi2GetReal", "Real", vrs, None)

    def get_integer(self, vrs):
        return self._get_values("fmi2GetInteger", "Integer", vrs, int)

    def get_boolean(self, vrs):
        return self._get_values("fmi2GetBoolean", "Boolean", vrs, bool)

    def get_string(self, vrs):
        self._get_checked("fmi2GetString", "String", vrs)

    # --- the slow paths: what is wrong ---------------------------------------------------

    def _get_values(self, call, fmi_type, vrs, convert):
        """The values of ``vrs`` of any causality (outputs, parameters, inputs), or the
        failure of :meth:`_get_checked` naming what is wrong."""
        access = self._access[fmi_type]
        outputs, slots = access["get"][self._state], access["get_var"][self._state]
        out = self._out
        try:
            values = [out[outputs[vr]] if vr in outputs else slots[vr][0][slots[vr][1]]
                      for vr in vrs]
        except KeyError:
            self._get_checked(call, fmi_type, vrs)
        return values if convert is None else [convert(v) for v in values]

    def _value(self, name):
        """The current value of variable ``name`` (no checks)."""
        for where in (self._params, self._inputs, self._out):
            if name in where:
                return where[name]
        raise KeyError(name)

    def _output_getter(self, name):
        # pythonfmu's ScalarVariable.getter of an output (its base class's get_* and
        # _get_fmu_state would call it; this class overrides those)
        return lambda: self._out[name]

    def _describe(self, call, fmi_type, vr):
        """Why ``call`` cannot reach value reference ``vr`` whatever the state, or None."""
        row = self._variables.get(vr)
        if row is None:
            return (f"value reference {vr!r}: expected one of {self.modelName}'s value "
                    f"references 0..{len(self._variables) - 1}")
        if row.type != fmi_type:
            return (f"{row.name} (value reference {vr}) is of type {row.type}: expected "
                    f"{call.replace(fmi_type, row.type)}, not {call}")
        return None

    def _set_checked(self, call, fmi_type, vrs, values):
        allowed = self._access[fmi_type]["set"][self._state]
        tuned = {}  # tunable parameters set in stepComplete: the component retunes first
        for vr, value in zip(vrs, values):
            reason = self._describe(call, fmi_type, vr)
            if reason is None and vr not in allowed:
                row = self._variables[vr]
                if row.causality == "output":
                    reason = (f"{row.name} (value reference {vr}) is an output: expected no "
                              f"{call} on outputs (fmi2DoStep computes them)")
                elif self._state not in SETTABLE:
                    self._reject_state(f"{call} of {row.name}", SETTABLE)
                elif value == self._value(row.name):
                    continue  # a fixed parameter set again to its value: nothing changes
                elif row.variability == "tunable":
                    tuned[row.name] = value
                    continue
                else:
                    reason = (f"{row.name} = {value!r}: expected no change after "
                              "fmi2ExitInitializationMode (a fixed parameter; the running "
                              f"component uses {self._value(row.name)!r})")
            if reason is not None:
                self._fail(call, FmiCallFailed(reason))
            where, name = self._access[fmi_type]["set"][INSTANTIATED][vr]
            where[name] = bool(value) if fmi_type == "Boolean" else value
        if tuned:  # checked by the component before anything changes (Component.retune)
            try:
                self.core.retune(**tuned)
            except Exception as exc:
                self._fail(call, exc)
            self._params.update(tuned)

    def _get_checked(self, call, fmi_type, vrs):
        for vr in vrs:
            reason = self._describe(call, fmi_type, vr)
            if reason is not None:
                self._fail(call, FmiCallFailed(reason))
        self._reject_state(call, GETTABLE)
