"""The one contract of a co-simulation component: what every FMU wraps and what the in-process
loop couples.

A model is a subclass of :class:`Component` that receives its interface table
(``fmu_src/<Model>/interface.csv``, see :mod:`hosm_core.interface`) and writes three things:
its :meth:`~Component.setup` (build its objects from the checked parameters, write the outputs
of t = 0), its :meth:`~Component.step` (advance one communication step and write its outputs)
and, if its table has tunable parameters, its :meth:`~Component.tune`. Everything else is
here, once:

- ``PARAMETERS`` (name -> default), ``INPUTS``, ``OUTPUTS`` and ``TUNABLE`` (the parameters of
  variability tunable), read from the table;
- the defaults, the unknown-name check and every single-parameter check of the table
  (:func:`hosm_core.interface.check_value`), before the model sees a value;
- the once-per-step boundary: ``tau`` a float > 0, each input of the table that has a check
  (a finite measurement); the model's step then runs on trusted floats;
- ``outputs()``, ``reset()``, ``retune()`` and the FMU state (:meth:`~Component.get_state`,
  :meth:`~Component.set_state`).

The shape of an FMI 2.0 co-simulation slave: ``do_step(t, tau, inputs)`` advances from t to
t + tau reading the inputs sampled at t and returns the output dict. Sampled-data semantics:
the controller reads its inputs at t_i and its output ``u`` is the control held over
[t_i, t_i + tau); a plant integrates over [t_i, t_i + tau) with its input held and publishes
its outputs at t_i + tau. With the controller stepped first and its output passed on before
the plant steps (Gauss-Seidel), the control uses the sample of the same instant; in Jacobi
order the plant steps with the previous control (one communication step of delay).

A model class is named after its model and lives in its folder's ``model.py``; it pickles by
reference to that module like any class, so a component travels to a Dask worker or a
spawned child that can import the model folders (:mod:`hosm.models` finds them).
"""
import copy
import math

from .errors import MeasurementError, ParameterError
from .interface import check_value
from .validation import as_positive, finite_measurement

_INF = math.inf


class Component:
    """Base class of the models' components; a subclass passes its table.

    ``class MyPlant(Component, table=table_beside(__file__))`` declares the model MyPlant
    with the variables of the ``interface.csv`` beside its ``model.py``.

    Parameters
    ----------
    **params
        The model's parameters by name (its table's ``parameter`` rows); a missing one takes
        its default (the row's ``start``).

    Raises
    ------
    ParameterError
        An unknown name, a value the table's rule refuses (``"<name> = <value>: expected
        <rule>"``), or one the model's setup refuses (a rule that relates parameters).
    """

    #: the model's name (the class's: the model folder's)
    MODEL = None
    #: the rows of the model's interface table
    TABLE = ()
    #: parameter name -> default
    PARAMETERS = {}
    INPUTS = ()
    OUTPUTS = ()
    #: the parameters :meth:`retune` changes between steps (variability tunable)
    TUNABLE = ()

    def __init_subclass__(cls, table=None, **kwargs):
        super().__init_subclass__(**kwargs)
        if table is None:
            return
        rows = tuple(table)
        cls.MODEL = cls.__name__
        cls.TABLE = rows
        cls.PARAMETERS = {v.name: v.start for v in rows if v.causality == "parameter"}
        cls.INPUTS = tuple(v.name for v in rows if v.causality == "input")
        cls.OUTPUTS = tuple(v.name for v in rows if v.causality == "output")
        cls.TUNABLE = tuple(v.name for v in rows
                            if v.causality == "parameter" and v.variability == "tunable")
        cls._rows = {v.name: v for v in rows if v.causality == "parameter"}
        # the inputs the boundary checks once per step (their table's check, "finite")
        cls._checked_inputs = tuple(v.name for v in rows if v.causality == "input" and v.check)
        cls._input_rows = {v.name: v for v in rows if v.causality == "input"}

    @classmethod
    def check_parameters(cls, params, prefix=""):
        """``params`` with the defaults filled in, each value checked against its table row
        and converted to its type (the single-parameter rules; the model's setup checks the
        rules that relate parameters).

        Parameters
        ----------
        params : dict
            Parameter name -> value.
        prefix : str
            Put before each name in the messages (a scenario's ``"controller."``).

        Raises
        ------
        ParameterError
            An unknown name, or the first value (in table order) its rule refuses.
        """
        unknown = sorted(set(params) - set(cls.PARAMETERS))
        if unknown:
            raise ParameterError(f"unknown parameter(s) {unknown} of {cls.MODEL}: expected "
                                 f"names among {sorted(cls.PARAMETERS)}")
        return {name: check_value(row, params[name], prefix + name) if name in params
                else row.start for name, row in cls._rows.items()}

    def __init__(self, **params):
        self.parameters = self.check_parameters(params)
        self.reset()

    # --- what a model writes -----------------------------------------------------------------

    def setup(self, p):
        """Build the model from the checked parameters ``p`` (name -> value, every parameter)
        and write the outputs of t = 0 into ``self._out`` (0 where it writes none); raise
        :class:`ParameterError` for a rule that relates parameters.

        Parameters
        ----------
        p : dict
            Every parameter, checked and typed.
        """
        raise NotImplementedError(f"{type(self).__name__}.setup")

    def step(self, t, tau, inputs):
        """Advance from ``t`` to ``t + tau`` and write the outputs into ``self._out``.

        Called by :meth:`do_step` after the boundary checks: ``tau`` is a float > 0 and every
        input that the table checks is a finite float.

        Parameters
        ----------
        t : float
            The communication point [s].
        tau : float
            The communication step [s].
        inputs : dict
            Input name -> its value sampled at ``t``.
        """
        raise NotImplementedError(f"{type(self).__name__}.step")

    def tune(self, values):
        """Take new values of tunable parameters (checked against the table) between two
        steps, keeping the state; raise to refuse them, before changing anything.

        Parameters
        ----------
        values : dict
            Tunable parameter name -> new value.
        """
        raise NotImplementedError(f"{type(self).__name__}.tune")

    # --- what every component does the same way --------------------------------------------

    def reset(self):
        """Back to the state of construction (with the current parameter values): every
        output 0, then the model's :meth:`setup`."""
        self._out = dict.fromkeys(self.OUTPUTS, 0.0)
        self.setup(dict(self.parameters))

    def outputs(self):
        """The outputs published last, as a new dict."""
        return dict(self._out)

    def do_step(self, t, tau, inputs):
        """Check ``tau`` and the inputs once (the boundary), then :meth:`step`; return the
        output dict (the component's own: read it before the next step).

        Parameters
        ----------
        t : float
            The communication point t_i [s].
        tau : float
            The communication step [s], > 0.
        inputs : dict
            Input name -> its value sampled at ``t``.

        Raises
        ------
        ParameterError
            ``tau`` is not a finite number > 0.
        MeasurementError
            An input the table checks is not a finite number.
        """
        if tau.__class__ is not float or not 0.0 < tau < _INF:
            tau = as_positive("tau", tau)
        for name in self._checked_inputs:
            v = inputs[name]
            if v.__class__ is not float or v - v != 0.0:  # NaN for NaN and +-inf
                inputs = self._checked(t, inputs)
                break
        self.step(t, tau, inputs)
        return self._out

    def _checked(self, t, inputs):
        """The inputs with each checked one a finite float; MeasurementError naming the
        first that is not (the table's rule, at ``t``)."""
        out = dict(inputs)
        for name in self._checked_inputs:
            out[name] = check_value(self._input_rows[name], inputs[name], t=t)
        return out

    def retune(self, **values):
        """Change tunable parameters between two steps (:data:`TUNABLE`); the next
        :meth:`do_step` uses them and the state is kept.

        Each value is checked against its table row, then by the model's :meth:`tune`,
        before anything changes: a failure leaves the component as it was.

        Parameters
        ----------
        **values
            Tunable parameter name -> new value.

        Raises
        ------
        ParameterError
            A name that is not tunable, or a value its rule or the model refuses.
        """
        unknown = sorted(set(values) - set(self.TUNABLE))
        if unknown:
            raise ParameterError(f"{', '.join(unknown)}: expected a tunable parameter of "
                                 f"{self.MODEL} ({', '.join(self.TUNABLE)}); the others are "
                                 "fixed")
        checked = {name: check_value(self._rows[name], v) for name, v in values.items()}
        self.tune(checked)
        self.parameters.update(checked)

    def get_state(self):
        """The FMU state: a deep copy of everything the component holds (plain values and
        hosm_core objects), for :meth:`set_state`."""
        return copy.deepcopy(self.__dict__)

    def set_state(self, state):
        """Restore a state of :meth:`get_state` (of a component of the same model).

        Parameters
        ----------
        state : dict
            What :meth:`get_state` returned.
        """
        self.__dict__.clear()
        self.__dict__.update(copy.deepcopy(state))


def measurement(name, value, t):
    """A finite measurement as a float (plain finite floats pass at once), for an input whose
    check the model makes itself (one that only some parameter values read).

    Parameters
    ----------
    name : str
        The input's name, for the message.
    value : object
        Its value.
    t : float
        The sampling instant, for the message.
    """
    if value.__class__ is float and value - value == 0.0:
        return value
    try:
        return finite_measurement(name, value)
    except MeasurementError:
        raise MeasurementError(f"{name} = {value!r} at t = {t!r}: expected a finite "
                               "measurement") from None
