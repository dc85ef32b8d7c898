"""The co-simulation master: the one module that calls fmpy's FMI 2.0 and FMI 3.0 wrappers.

It couples FMI 2.0 or FMI 3.0 co-simulation FMUs (each FMU's own version, read from its
modelDescription; :class:`Slave` and :class:`Slave3`) by variable name at a fixed
communication step tau and reads as the FMI life cycle: read and extract, instantiate, set
up, set start values, initialize (propagating the connections), step, terminate, free
(always, in ``finally``). FMI 3.0 co-simulation here is the fixed-step kind: no Event Mode,
no clocks, no early return; tau is the communication step of fmi3DoStep.

Orderings (see :mod:`hosm_core.closed_loop`, which implements the same loop in process):

- ``gauss-seidel`` (default): the FMUs step one after the other in ``order``; each gets its
  inputs from the outputs current just before it steps. With the controller first, the plant
  receives the control computed from the same sample: no extra delay.
- ``jacobi``: all inputs are set from the outputs at t_i, then all FMUs step. A sampled
  controller's output reaches the plant one communication step later.

Time is ``start + i * tau`` with an integer i; it is never accumulated.

pythonfmu FMUs: every instance of one (``generationTool="PythonFMU ..."``) is instantiated
through :class:`hosm.pythonfmu_support.HostRepairs`, which applies the workarounds of
pythonfmu 0.7.0's runtime that its script may lack (the namespace reference, the exit
guard), and an instance that returned fmi2Fatal is freed only if its references were given
back (FMI 2.0 allows no further call after fmi2Fatal; pythonfmu's handler dropped references
that fmi2FreeInstance would drop again). So a user's pythonfmu FMU without
``keep_alive`` runs here, and one whose method raises fails with an :class:`FMUError`.

The schedule is :func:`hosm_core.closed_loop.couple`, the one the in-process loop runs; here
its units are :class:`Slave` objects whose per-step calls go straight to the FMU's
``fmi2GetReal`` / ``fmi2SetReal`` / ``fmi2DoStep`` (``fmi3GetFloat64`` / ``fmi3SetFloat64`` /
``fmi3DoStep``) with ctypes arrays built once (fmpy's wrappers build them on every call). A
unit's ``pull`` reads its inputs' sources; its ``step`` sets them and steps. So in Jacobi
order every read comes before any write, as FMI 3.0 asks ("Calling fmi3Get{VariableType}
is not allowed after fmi3Set{VariableType} without calling fmi3DoStep in between"). The
system is checked once by :func:`hosm.system.check_system`.

One system, many runs: :class:`Cosimulation` extracts and instantiates the FMUs once and
wires their connections; each :meth:`Cosimulation.run` resets them (``fmi2Reset`` /
``fmi3Reset``, which both backends implement as "back to the state after instantiation"),
sets that run's start values and goes through the life cycle from setting up to terminating.
:func:`cosimulate` is one run of a new one. A sweep's worker keeps one for all its points.

The FMUs' messages and the FMI 2.0 callbacks: :mod:`hosm.fmi_log`.
"""
import shutil
import tempfile
from ctypes import byref

from fmpy import extract, read_model_description
from fmpy.fmi1 import FMICallException
from fmpy.fmi2 import FMU2Slave, fmi2Real, fmi2True, fmi2ValueReference
from fmpy.fmi3 import FMU3Slave, fmi3Boolean, fmi3Float64

from hosm_core.closed_loop import Recorder, check_ordering, couple, hosm_times, step_count
from hosm_core.errors import ScenarioError

from .fmi_log import STATUS, FMI2Callbacks, FMUError, MasterLog  # noqa: F401 (hosm.master's API)
from .pythonfmu_support import HostRepairs
from .system import check_start_values, check_system, fmu_variables

def _load(name, path):
    try:
        md = read_model_description(path)
    except FileNotFoundError:
        raise FMUError(f"FMU file {path!r} for instance '{name}' does not exist: build it with "
                       "`hosm build`") from None
    except Exception as e:  # fmpy raises bare Exceptions on corrupt files
        raise FMUError(f"FMU file {path!r} for instance '{name}' cannot be read ({e}): rebuild "
                       "it with `hosm build --force`") from None
    if md.coSimulation is None:
        raise FMUError(f"FMU {path!r} for instance '{name}' has no co-simulation interface")
    if md.fmiVersion not in ("2.0", "3.0"):
        raise FMUError(f"FMU {path!r} for instance '{name}' is FMI {md.fmiVersion}: expected "
                       "FMI 2.0 or 3.0")
    return md


class Slave:
    """One FMU instance along the life cycle, and a unit of the coupling schedule.

    ``pull`` (read the connected outputs) and ``step`` (set them as inputs, then doStep) are
    the per-step path: raw FMI calls on ctypes arrays allocated once, status checked as fmpy
    does (above Warning raises FMICallException).

    Parameters
    ----------
    name : str
        The instance name.
    path : str or Path
        The .fmu file.
    md : fmpy.model_description.ModelDescription
        Its model description.
    """

    GET, SET, DO_STEP = "fmi2GetReal", "fmi2SetReal", "fmi2DoStep"

    def __init__(self, name, path, md):
        self.name, self.path, self.md = name, path, md
        self.vr = {v.name: v.valueReference for v in md.modelVariables}
        self.unzipdir = None
        self.fmu = None
        self.repairs = None   # HostRepairs of a pythonfmu FMU
        self.fatal = False    # an FMI call returned fmi2Fatal
        self.links = []       # (source Slave, its get arguments, our set arguments)
        self.readers = []     # (vr array, values, count) for recorded / monitored values

    def extract(self, unzip_root=None):
        """Extract the FMU (once) into a new folder of ``unzip_root`` (default: the system's
        temporary folder); :meth:`free` removes it.

        Parameters
        ----------
        unzip_root : str or Path, optional
            Where the extraction folder is made.
        """
        if self.unzipdir is None:
            self.unzipdir = extract(self.path, unzipdir=tempfile.mkdtemp(
                prefix="hosm_fmu_", dir=unzip_root) if unzip_root else None)
        return self.unzipdir

    def instantiate(self, log, logging_on):
        """Instantiate the FMU (extracted by :meth:`extract` if it was not) with fmpy's
        ``FMU2Slave``.

        Parameters
        ----------
        log : hosm.fmi_log.MasterLog
            The master's log (its ``callbacks``).
        logging_on : bool
            The FMU's ``loggingOn``.
        """
        callbacks = log.callbacks
        self.extract()
        fmu = FMU2Slave(guid=self.md.guid, unzipDirectory=self.unzipdir,
                        modelIdentifier=self.md.coSimulation.modelIdentifier,
                        instanceName=self.name)
        self.repairs = HostRepairs.for_unzipped(self.unzipdir, self.name)
        if self.repairs is None:
            fmu.instantiate(callbacks=callbacks, loggingOn=logging_on)
        else:
            self.repairs.instantiate(lambda: fmu.instantiate(callbacks=callbacks,
                                                             loggingOn=logging_on),
                                     resources=f"{self.unzipdir}/resources")
        self.fmu = fmu
        dll, self.c = fmu.dll, fmu.component
        self._get, self._set, self._do = dll.fmi2GetReal, dll.fmi2SetReal, dll.fmi2DoStep
        self._do_tail = (fmi2True,)  # noSetFMUStatePriorToCurrentPoint

    def _array_args(self, vrs, k, values):
        """The arguments of a get or set of ``k`` values: (instance, vrs, k, values)."""
        return (self.c, vrs, k, values)

    def setters(self):
        """Interface type -> fmpy's setter of that type."""
        return {"Real": self.fmu.setReal, "Integer": self.fmu.setInteger,
                "Boolean": self.fmu.setBoolean}

    def apply_start_values(self, values, variables):
        """Set the start values ``values`` (variable name -> value) through the typed setters.

        Parameters
        ----------
        values : dict
            Variable name -> value (parameters and inputs).
        variables : dict
            Variable name -> fmpy ``ScalarVariable`` of this FMU.

        Raises
        ------
        ScenarioError
            A variable of a type other than Real, Integer or Boolean.
        """
        setters = self.setters()
        by_type = {kind: ([], []) for kind in setters}
        for var, value in values.items():
            kind = variables[var].type
            if kind not in by_type:
                raise ScenarioError(f"'{self.name}.{var}' has type {kind}: expected Real, "
                                    "Integer or Boolean")
            by_type[kind][0].append(self.vr[var])
            by_type[kind][1].append(value)
        for kind, setter in setters.items():
            if by_type[kind][0]:
                setter(*by_type[kind])

    def enter_initialization(self, start, stop, values, variables):
        """Set up the experiment, set the start values, enter initialization mode.

        Parameters
        ----------
        start, stop : float
            ``startTime`` and ``stopTime``.
        values : dict
            variable name -> start value.
        variables : dict
            name -> variable (its interface type).
        """
        self.fmu.setupExperiment(startTime=start, stopTime=stop)
        self.apply_start_values(values, variables)
        self.fmu.enterInitializationMode()

    def connect(self, source, src_vars, dst_vars):
        """Take the Real outputs ``src_vars`` of ``source`` into this FMU's inputs ``dst_vars``.

        Parameters
        ----------
        source : Slave
            The FMU whose outputs are read.
        src_vars, dst_vars : sequence of str
            Output names of ``source`` and input names of this FMU, pairwise.
        """
        k = len(src_vars)
        values = (fmi2Real * k)()  # fmi3Float64 is the same C double
        self.links.append((source, source._array_args(_vrs(source, src_vars), k, values),
                           self._array_args(_vrs(self, dst_vars), k, values)))

    def reader(self, names):
        """A function returning the current values of ``names`` (one fmi2GetReal).

        Parameters
        ----------
        names : sequence of str
            Output names.
        """
        k = len(names)
        values = (fmi2Real * k)()
        get, args = self._get, self._array_args(_vrs(self, names), k, values)

        def read():
            st = get(*args)
            if st > 1:
                self.failed(st)
                raise FMICallException(self.GET, st)
            return values
        return read

    def pull(self):
        """Read the connected outputs of the source FMUs (one fmi2GetReal per source); the
        next :meth:`step` sets them as this FMU's inputs."""
        for src, get_args, _ in self.links:
            st = src._get(*get_args)
            if st > 1:
                src.failed(st)
                raise _Failed(self.name, FMICallException(src.GET, st))

    def push(self):
        """Set the inputs to the values the last :meth:`pull` read (one fmi2SetReal per
        source)."""
        for _, _, set_args in self.links:
            st = self._set(*set_args)
            if st > 1:
                self.failed(st)
                raise _Failed(self.name, FMICallException(self.SET, st))

    def step(self, t, h):
        """Set the inputs (:meth:`push`), then ``fmi2DoStep(t, h)``; a failed step raises
        with the time.

        Parameters
        ----------
        t : float
            The communication point.
        h : float
            The communication step.
        """
        if self.links:
            self.push()
        st = self._do(self.c, t, h, *self._do_tail)
        if st > 1:
            self.failed(st)
            raise _Failed(self.name, FMICallException(self.DO_STEP, st), t)

    def reset(self):
        """``fmi2Reset`` (``fmi3Reset``): the instance as it was just after instantiation,
        ready for another run (the connections and readers are kept)."""
        self.fmu.reset()

    def release(self):
        """Free the instance (once; errors ignored), keep the extracted folder: the next
        :meth:`instantiate` makes a new instance from it."""
        if self.fmu is not None:
            if self.repairs is None or self.repairs.may_free(self.fatal):
                try:
                    self.fmu.freeInstance()
                except Exception:  # the FMU is gone either way; the first error is the story
                    pass
            # else: a pythonfmu instance after fmi2Fatal with its references dropped: FMI
            # 2.0 allows no further call, and fmi2FreeInstance would drop them again
            self.fmu = None
        self.fatal = False

    def failed(self, status):
        """Note the status of a call that failed (fmi2Fatal decides :meth:`free`).

        Parameters
        ----------
        status : int
            The FMI status the call returned (4: fmi2Fatal).
        """
        self.fatal = self.fatal or status == 4

    def free(self):
        """Free the instance (:meth:`release`) and remove its unzipped folder."""
        self.release()
        if self.unzipdir:
            shutil.rmtree(self.unzipdir, ignore_errors=True)
            self.unzipdir = None


class Slave3(Slave):
    """One FMI 3.0 co-simulation FMU instance (fmpy's FMU3Slave): the life cycle and the
    per-step calls of :class:`Slave`, in FMI 3.0's functions (fmi3GetFloat64 and
    fmi3SetFloat64 take nValues; fmi3DoStep returns its flags through pointers)."""

    GET, SET, DO_STEP = "fmi3GetFloat64", "fmi3SetFloat64", "fmi3DoStep"

    def instantiate(self, log, logging_on):
        """Extract the FMU and instantiate it (fmi3InstantiateCoSimulation), logging to
        ``log``'s per-instance callback.

        Parameters
        ----------
        log : hosm.fmi_log.MasterLog
            Keeps the messages.
        logging_on : bool
            The FMU's ``loggingOn``.
        """
        self.extract()
        fmu = FMU3Slave(guid=self.md.guid, unzipDirectory=self.unzipdir,
                        modelIdentifier=self.md.coSimulation.modelIdentifier,
                        instanceName=self.name)
        fmu.instantiate(loggingOn=logging_on, logMessage=log.fmi3_logger(self.name))
        self.fmu = fmu
        dll, self.c = fmu.dll, fmu.component
        self._get, self._set, self._do = dll.fmi3GetFloat64, dll.fmi3SetFloat64, dll.fmi3DoStep
        # noSetFMUStatePriorToCurrentPoint, then the flags and the time fmi3DoStep returns
        self._flags = (fmi3Boolean(), fmi3Boolean(), fmi3Boolean(), fmi3Float64())
        self._do_tail = (fmi3Boolean(True),) + tuple(byref(f) for f in self._flags)

    def _array_args(self, vrs, k, values):
        """(instance, vrs, k, values, nValues = k): the values are scalars."""
        return (self.c, vrs, k, values, k)

    def setters(self):
        """Interface type -> fmpy's FMI 3.0 setter of that type."""
        return {"Real": self.fmu.setFloat64, "Integer": self.fmu.setInt32,
                "Boolean": self.fmu.setBoolean}

    def enter_initialization(self, start, stop, values, variables):
        """Set the start values (in Instantiated), enter initialization mode with the start
        and stop time.

        Parameters
        ----------
        start, stop : float
            ``startTime`` and ``stopTime`` (defined).
        values : dict
            variable name -> start value.
        variables : dict
            name -> variable (its interface type).
        """
        self.apply_start_values(values, variables)
        self.fmu.enterInitializationMode(startTime=start, stopTime=stop)


def _vrs(slave, names):
    return (fmi2ValueReference * len(names))(*(slave.vr[n] for n in names))


class _Failed(Exception):
    def __init__(self, name, error, t=None):
        super().__init__(str(error))
        self.name, self.error, self.t = name, error, t


def read_system(fmus, connections, start_values=None, record=None, order=None):
    """Read the model descriptions and check the system once: ``(slaves, system)``.

    Parameters
    ----------
    fmus : dict
        Instance name -> path of the .fmu file.
    connections : sequence of (str, str, str, str)
        (src_instance, src_var, dst_instance, dst_var).
    start_values : dict, optional
        Instance -> {variable: value}.
    record : sequence of (str, str), optional
        (instance, variable) to record (default: every Real output).
    order : sequence of str, optional
        The Gauss-Seidel order (default: the order of ``fmus``).
    """
    mds = {name: _load(name, str(path)) for name, path in fmus.items()}
    system = check_system(fmu_variables(mds), connections, start_values, record, order,
                          models={n: f"FMU {md.modelName}" for n, md in mds.items()})
    for s, sv, d, dv in system.connections:
        if system.variables[s][sv].type != "Real":
            raise ScenarioError(f"connection {s}.{sv} -> {d}.{dv}: only Real connections "
                                "are supported")
    for inst, var in system.record:
        if system.variables[inst][var].type != "Real":
            raise ScenarioError(f"record '{inst}.{var}': only Real variables are recorded")
    slaves = {name: (Slave3 if mds[name].fmiVersion == "3.0" else Slave)(name, str(path),
                                                                          mds[name])
              for name, path in fmus.items()}
    return slaves, system


def instantiate(slaves, log, logging_on, unzip_root=None):
    """Extract (if not yet) and instantiate every FMU of ``slaves``; a failure names the
    instance.

    Parameters
    ----------
    slaves : dict
        Instance name -> :class:`Slave`.
    log : object
        The master's log (its ``callbacks`` and ``failure``).
    logging_on : bool
        The FMUs' ``loggingOn``.
    unzip_root : str or Path, optional
        Where the extraction folders are made (default: the system's temporary folder).
    """
    for slave in slaves.values():
        try:
            slave.extract(unzip_root)
            slave.instantiate(log, logging_on)
        except Exception as e:
            raise log.failure(f"instantiating '{slave.name}'", e) from None


def connect(slaves, system):
    """Wire the connections of ``system`` between instantiated ``slaves``: each destination
    reads all it takes from one source with one get (again after any new instantiation: the
    links hold the instances' handles).

    Parameters
    ----------
    slaves : dict
        Instance name -> :class:`Slave`, instantiated.
    system : hosm.system.System
        The checked system.
    """
    for slave in slaves.values():
        slave.links = []
    grouped = {}
    for s, sv, d, dv in system.connections:
        src, dst = grouped.setdefault((d, s), ([], []))
        src.append(sv)
        dst.append(dv)
    for (d, s), (src, dst) in grouped.items():
        slaves[d].connect(slaves[s], src, dst)


def _reset(slaves, log):
    """``fmi2Reset`` / ``fmi3Reset`` every FMU (of ``slaves``, with ``log`` as for
    :func:`terminate`): back to the state after instantiation; a failure names the
    instance."""
    _each(slaves, log, "resetting", lambda slave: slave.reset())


def initialize(slaves, system, values, start, stop, log):
    """Set up, apply start values, enter initialization, propagate the connections in the
    stepping order, exit initialization.

    Parameters
    ----------
    slaves : dict
        Instance name -> :class:`Slave`, instantiated and connected (:func:`connect`).
    system : hosm.system.System
        The checked system (connections, order).
    values : dict
        Instance -> {variable: start value of its type}
        (:func:`hosm.system.check_start_values`).
    start, stop : float
        The experiment's start and stop time [s].
    log : object
        The master's log.
    """
    where, current = "setting up", None
    try:
        for name, slave in slaves.items():
            where, current = f"setting up '{name}'", slave
            slave.enter_initialization(start, stop, values.get(name, {}),
                                       system.variables[name])
        current = None
        for name in system.order:
            slaves[name].pull()
            slaves[name].push()
        for name, slave in slaves.items():
            where, current = f"initializing '{name}'", slave
            slave.fmu.exitInitializationMode()
    except (FMICallException, _Failed) as e:
        if isinstance(e, FMICallException) and current is not None:
            current.failed(e.status)
        raise log.failure(where, getattr(e, "error", e)) from None


def recorder(slaves, system, n, tau, start, every, monitor, progress):
    """A :class:`Recorder` reading each instance's recorded (and monitored) outputs with one
    fmi2GetReal per instance.

    Parameters
    ----------
    slaves : dict
        Instance name -> :class:`Slave`.
    system : hosm.system.System
        The checked system.
    n : int
        The number of steps.
    tau, start : float
        The communication step and the start time [s].
    every : int
        Keep every k-th communication point.
    monitor : hosm_core.metrics.Monitor or None
        Fed after every step.
    progress : callable or None
        Called as ``progress(steps_done)``.
    """
    def reading(pairs):
        """(names, read): read() gives the values of ``pairs``, one call per instance;
        names in the order read() gives them (grouped by instance)."""
        by_inst = {}
        for inst, var in pairs:
            by_inst.setdefault(inst, []).append(var)
        names = [f"{i}.{v}" for i, vs in by_inst.items() for v in vs]
        reads = [slaves[i].reader(vs) for i, vs in by_inst.items()]
        if len(reads) == 1:
            return names, reads[0]

        def read():
            out = []
            for r in reads:
                out.extend(r())
            return out
        return names, read

    names, read_row = reading(system.record)
    read_watch = None
    if monitor is not None:
        watch = [tuple(m.split(".", 1)) for m in monitor.names]
        watch_names, read_grouped = reading(watch)
        if watch_names == list(monitor.names):
            read_watch = read_grouped
        else:
            perm = [watch_names.index(m) for m in monitor.names]

            def read_watch():
                v = read_grouped()
                return [v[k] for k in perm]
    return Recorder(names, read_row, n, tau, start, every, monitor, read_watch, progress)


def run(slaves, system, rec, times, ordering, log, record):
    """Step with the coupling schedule; an FMI failure keeps the rows recorded so far.

    Parameters
    ----------
    slaves : dict
        Instance name -> :class:`Slave`, initialized.
    system : hosm.system.System
        The checked system.
    rec : hosm_core.closed_loop.Recorder
        Where the rows go.
    times : (numpy.ndarray, numpy.ndarray)
        The (t_k, h_k) of each step (:func:`hosm_core.closed_loop.hosm_times`).
    ordering : str
        ``"gauss-seidel"`` or ``"jacobi"``.
    log : object
        The master's log.
    record : sequence of (str, str)
        The recorded (instance, variable) pairs.
    """
    rec.begin()
    try:
        couple([(slaves[n].pull, slaves[n].step) for n in system.order], times, ordering,
               after_step=rec.after_step)
    except (_Failed, FMICallException) as e:
        name, err = getattr(e, "name", None), getattr(e, "error", e)
        t = getattr(e, "t", None)
        if t is None:
            t = rec.start + rec.k * rec.tau
        i = round((t - rec.start) / rec.tau)
        raise log.failure(f"step {i} at t = {t:.9g} of '{name}'", err,
                          rec.result(record) if rec.kept else None) from None


def terminate(slaves, log):
    """``fmi2Terminate`` every FMU; a failure names the instance.

    Parameters
    ----------
    slaves : dict
        Instance name -> :class:`Slave`.
    log : object
        The master's log.
    """
    _each(slaves, log, "terminating", lambda slave: slave.fmu.terminate())


def _each(slaves, log, what, call):
    """``call(slave)`` for every slave; a failed FMI call is noted and raised as the log's
    failure, "``what`` 'instance'"."""
    for name, slave in slaves.items():
        try:
            call(slave)
        except FMICallException as e:
            slave.failed(e.status)
            raise log.failure(f"{what} '{name}'", e) from None


class Cosimulation:
    """A system of FMI 2.0 or 3.0 co-simulation FMUs, extracted, instantiated and wired
    once, run any number of times at a fixed communication step.

    The life cycle, split in two: the constructor reads the model descriptions and checks
    the system (instances, connections, record, order); the first :meth:`run` extracts and
    instantiates the FMUs and wires the connections. Each run then sets up, sets its start
    values, initializes, steps and terminates; every run after the first starts with
    ``fmi2Reset`` / ``fmi3Reset`` (an instance named in ``renew``, say a user's FMU whose
    reset is not known to be complete, is freed and instantiated again from its extracted
    folder instead). So a run equals the same run on new instances bit for bit when the
    FMUs' reset restores the state after instantiation, as both backends of hosm do
    (``tests/test_warm.py`` holds it).

    A run that fails in an FMI call frees the instances (FMI 2.0 allows no call after
    fmi2Fatal) and raises :class:`FMUError`; the next run instantiates them again. Anything
    else that interrupts a run (its ``progress`` callback raising, say) leaves them to the
    next run's reset. :meth:`close` (or leaving a ``with`` block) frees them and removes the
    extracted folders.

    Parameters
    ----------
    fmus : dict
        Instance name -> path of the .fmu file.
    connections : sequence of (src_instance, src_var, dst_instance, dst_var)
        Real outputs to Real inputs.
    record : sequence of (instance, var), optional
        Real variables to record (default: every Real output).
    order : sequence of str, optional
        The Gauss-Seidel stepping order (default: the order of ``fmus``).
    logging_on : bool
        Turn the FMUs' logging on; messages are kept and shown with any failure.
    renew : iterable of str
        Instances instantiated anew for every run instead of reset.
    unzip_root : str or Path, optional
        Where the FMUs are extracted (default: the system's temporary folder).

    Raises
    ------
    ScenarioError
        An unknown instance or variable name.
    FMUError
        A missing or corrupt FMU.
    """

    def __init__(self, fmus, connections, record=None, order=None, logging_on=True,
                 renew=(), unzip_root=None):
        self.slaves, self.system = read_system(fmus, connections, None, record, order)
        self.renew = tuple(renew)
        unknown = sorted(set(self.renew) - set(self.slaves))
        if unknown:
            raise ScenarioError(f"renew: unknown instance '{unknown[0]}': expected one of "
                                f"{', '.join(self.slaves)}")
        self.logging_on = logging_on
        self.unzip_root = unzip_root
        self.log = MasterLog()
        self.runs = 0          # runs on the current instances
        self._live = False     # instantiated and wired

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()

    def _prepare(self):
        """Instances ready for a run: instantiated the first time, after that reset (or, for
        ``renew``, instantiated again)."""
        if not self._live:
            instantiate(self.slaves, self.log, self.logging_on, self.unzip_root)
            connect(self.slaves, self.system)
            self._live, self.runs = True, 0
        elif self.runs:
            if self.renew:
                again = {n: self.slaves[n] for n in self.renew}
                for slave in again.values():
                    slave.release()
                instantiate(again, self.log, self.logging_on, self.unzip_root)
                connect(self.slaves, self.system)
            _reset({n: s for n, s in self.slaves.items() if n not in self.renew}, self.log)
        self.runs += 1

    def run(self, tau, stop, start_values=None, ordering="gauss-seidel", record_every=1,
            start=0.0, progress=None, monitor=None):
        """One co-simulation from ``start`` to ``stop`` at the step ``tau``.

        Parameters
        ----------
        tau, stop, start : float
            Communication step, stop and start time; (stop - start) must be a multiple of
            tau.
        start_values : dict, optional
            instance -> {variable: value}, set before initialization (the rest keep the
            FMUs' start values).
        ordering : str
            "gauss-seidel" (default) or "jacobi".
        record_every : int
            Keep every k-th communication point (t = start is always kept).
        progress : callable, optional
            Called as ``progress(steps_done)`` every 1 % of the steps (at most every 5000).
        monitor : hosm_core.metrics.Monitor, optional
            Fed with its columns ("inst.var", grouped by instance) after every step.

        Returns
        -------
        numpy.ndarray
            Structured array with ``time`` and ``"<instance>.<var>"`` fields.

        Raises
        ------
        ScenarioError
            A bad ordering or start value.
        FMUError
            An FMI call that failed; ``.result`` keeps the rows recorded up to the failure
            and ``.log`` the FMUs' messages.
        """
        n = step_count(tau, stop, start)
        ordering = check_ordering(ordering)
        values = check_start_values(self.system.variables, start_values)
        self.log.lines.clear()
        FMI2Callbacks.claim()
        try:
            self._prepare()
            # the stop time the FMUs get is the end of the last step as the master counts
            # it: an FMI 3.0 FMU refuses a step past it
            initialize(self.slaves, self.system, values, start, start + n * tau, self.log)
            rec = recorder(self.slaves, self.system, n, tau, start, record_every, monitor,
                           progress)
            run(self.slaves, self.system, rec, hosm_times(tau, n, start), ordering, self.log,
                self.system.record)
            terminate(self.slaves, self.log)
        except FMUError:
            self._release()
            raise
        return rec.result(self.system.record)

    def _release(self):
        for slave in self.slaves.values():
            slave.release()
        self._live = False

    def close(self):
        """Free every instance and remove the extracted folders (once)."""
        for slave in self.slaves.values():
            slave.free()
        self._live = False


def cosimulate(fmus, connections, tau, stop, start_values=None, ordering="gauss-seidel",
               order=None, record=None, record_every=1, start=0.0, logging_on=True,
               progress=None, monitor=None):
    """Co-simulate FMI 2.0 or 3.0 co-simulation FMUs at the fixed communication step ``tau``:
    one run of a new :class:`Cosimulation`, freed after it.

    Parameters
    ----------
    fmus, connections, order, record, logging_on
        The system, as for :class:`Cosimulation`.
    tau, stop, start_values, ordering, record_every, start, progress, monitor
        The run, as for :meth:`Cosimulation.run`.

    Returns
    -------
    numpy.ndarray
        Structured array with ``time`` and ``"<instance>.<var>"`` fields.

    Raises
    ------
    ScenarioError, FMUError
        As for :class:`Cosimulation` and :meth:`Cosimulation.run`.
    """
    step_count(tau, stop, start)
    ordering = check_ordering(ordering)
    with Cosimulation(fmus, connections, record, order, logging_on) as system:
        return system.run(tau, stop, start_values, ordering, record_every, start, progress,
                          monitor)
