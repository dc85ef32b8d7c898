"""Test support for the native FMUs: each FMU and each hosm_core component behind the one
component interface of :mod:`hosm_core.closed_loop` (``outputs()``, ``do_step(t, tau, inputs)``),
so that ``closed_loop.simulate`` runs both with the same loop, and random configurations.

A failure of either side is raised as :class:`Failure` with the one line the FMU logs
("<model> '<instance>': <call> failed: <reason>"); for the Python side that line is made the
way ``fmu_src/hosm_fmu_adapter.py`` makes it. The two backends agree on :func:`gist` of it:
which call failed and what the reason names, whatever digits each writes.
"""
import random
import re
import shutil

import numpy as np
from fmpy import extract, read_model_description
from fmpy.fmi1 import FMICallException
from fmpy.fmi2 import FMU2Slave
from fmpy.fmi3 import FMU3Slave

from hosm import models
from hosm.master import FMI2Callbacks
from hosm_core.closed_loop import simulate
from hosm_core.errors import HosmError


class Failure(Exception):
    """A component failed; ``str()`` is the FMU's logged line."""

    @property
    def gist(self):
        """:func:`gist` of the line."""
        return gist(str(self))


def gist(line):
    """(call, subject) of a logged failure line "<model> '<instance>': <call> failed:
    <reason>": the call without its time and FMI version ("fmi3DoStep at t = 0.5" ->
    "DoStep") and what the reason names first, the text before its first " = ", ": " or " ("
    ("alpha = nan: expected ..." -> "alpha", "OverflowError: ..." -> "OverflowError").

    Parameters
    ----------
    line : str
        A logged line, or None (no failure).
    """
    if line is None:
        return None
    head, _, reason = line.partition(" failed: ")
    call = head.split("': ", 1)[-1].split(" at t = ")[0]
    return re.sub(r"^fmi[23]", "", call), re.split(r" = |: | \(", reason, maxsplit=1)[0]


def same_reason(a, b):
    """Whether two logged failure lines (or None) give the same reason word for word, the text
    after " failed: ". An overflow in a power is the exception: Python's ``**`` says CPython's
    words and the C twin names abs(x) and y, so only the :func:`gist` is compared there.

    Parameters
    ----------
    a, b : str or None
        Logged lines, or None (no failure).
    """
    if a is None or b is None:
        return a is b
    reasons = a.partition(" failed: ")[2], b.partition(" failed: ")[2]
    if all(r.startswith("OverflowError: ") for r in reasons):
        return gist(a) == gist(b)
    return reasons[0] == reasons[1]


def _python_reason(exc):
    if isinstance(exc, (HosmError, ValueError)):
        return str(exc)
    return f"{type(exc).__name__}: {exc}"


class PyComponent:
    """A hosm_core component whose failures read like the pythonfmu FMU's logged line."""

    def __init__(self, model, params, name="c"):
        self.model, self.name = model, name
        cls = models.component(model)
        self.OUTPUTS = cls.OUTPUTS
        try:
            self.core = cls(**params)
            self.core.outputs()  # the pythonfmu FMU publishes them in exit_initialization_mode
        except Exception as exc:
            raise Failure(f"{model} {name!r}: fmi2ExitInitializationMode failed: "
                          f"{_python_reason(exc)}") from None

    def outputs(self):
        return self.core.outputs()

    def do_step(self, t, tau, inputs):
        try:
            return self.core.do_step(t, tau, inputs)
        except Exception as exc:
            raise Failure(f"{self.model} {self.name!r}: fmi2DoStep at t = {t!r} failed: "
                          f"{_python_reason(exc)}") from None


#: (status, message) of every line any native FMU logged in this process.
LOG = []


def _logger(instance, status, category, message):
    """The FMI 2.0 sink: into :data:`LOG`."""
    LOG.append((status, message.decode(errors="replace")))


def logger3(env, status, category, message):
    """The fmi3LogMessageCallback: into :data:`LOG` as well."""
    LOG.append((status, message.decode(errors="replace")))


#: the FMI 2.0 callbacks of every harness instance (their messages reach :data:`LOG`)
CALLBACKS = FMI2Callbacks(_logger)


class NativeComponent:
    """One FMU instance (fmpy's FMU2Slave, or FMU3Slave for an FMI 3.0 FMU) as a closed-loop
    component."""

    def __init__(self, path, params, name="c", start=0.0):
        self.md = read_model_description(str(path))
        self.unzipdir = extract(str(path))
        self.model = self.md.coSimulation.modelIdentifier
        self.fmi3 = self.md.fmiVersion == "3.0"
        self.vars = {v.name: v for v in self.md.modelVariables}
        self.OUTPUTS = tuple(v.name for v in self.md.modelVariables if v.causality == "output")
        self._out_vrs = [self.vars[n].valueReference for n in self.OUTPUTS]
        self.fmu_log = LOG
        kind = FMU3Slave if self.fmi3 else FMU2Slave
        self.fmu = kind(guid=self.md.guid, unzipDirectory=self.unzipdir,
                        modelIdentifier=self.model, instanceName=name)
        if self.fmi3:
            self.fmu.instantiate(loggingOn=True, logMessage=logger3)
            self.set(params)
            self.fmu.enterInitializationMode(startTime=start)
            self.getReal, self.setReal = self.fmu.getFloat64, self.fmu.setFloat64
        else:
            FMI2Callbacks.claim()
            self.fmu.instantiate(callbacks=CALLBACKS.struct, loggingOn=True)
            self.fmu.setupExperiment(startTime=start)
            self.set(params)
            self.fmu.enterInitializationMode()
            self.getReal, self.setReal = self.fmu.getReal, self.fmu.setReal
        self.live = True
        self._call(self.fmu.exitInitializationMode)

    def setters(self):
        """FMI 2.0 type name -> the setter of this FMU's version."""
        f = self.fmu
        if self.fmi3:
            return {"Real": f.setFloat64, "Float64": f.setFloat64, "Integer": f.setInt32,
                    "Int32": f.setInt32, "Boolean": f.setBoolean}
        return {"Real": f.setReal, "Integer": f.setInteger, "Boolean": f.setBoolean}

    def set(self, values):
        setters = self.setters()
        for name, value in values.items():
            v = self.vars[name]
            convert = {"Boolean": bool, "Integer": int, "Int32": int}.get(v.type, float)
            self._call(setters[v.type], [v.valueReference], [convert(value)])

    def _call(self, fn, *args):
        FMI2Callbacks.claim()  # a test's fmpy FMU with default callbacks may have taken it
        mark = len(LOG)
        try:
            return fn(*args)
        except FMICallException:
            errors = [m for s, m in LOG[mark:] if s == 3]
            raise Failure(errors[-1] if errors else "no message logged") from None

    def outputs(self):
        return dict(zip(self.OUTPUTS, self.getReal(self._out_vrs)))

    def do_step(self, t, tau, inputs):
        if inputs:
            self._call(self.setReal, [self.vars[n].valueReference for n in inputs],
                       [float(x) for x in inputs.values()])
        self._call(self.fmu.doStep, t, tau)
        return self.outputs()

    def close(self):
        if self.live:
            self.fmu.freeInstance()
            self.live = False
        shutil.rmtree(self.unzipdir, ignore_errors=True)


def rebuilt_from_sources(fmu, work):
    """``fmu`` with its binaries/ removed and made again by fmpy's build_platform_binary
    (what `fmpy compile` does) from its sources/ alone: (the unzipped folder, the new .fmu
    in ``work``)."""
    from pathlib import Path
    import zipfile
    from fmpy.build import build_platform_binary
    work = Path(work)
    unzipdir = Path(extract(str(fmu), unzipdir=str(work / "fmu")))
    shutil.rmtree(unzipdir / "binaries")
    (work / "cmake-build").mkdir()
    build_platform_binary(unzipdir, work / "cmake-build")
    rebuilt = work / Path(fmu).name
    with zipfile.ZipFile(rebuilt, "w") as z:
        for p in sorted(unzipdir.rglob("*")):
            if p.is_file():
                z.write(p, p.relative_to(unzipdir).as_posix())
    return unzipdir, rebuilt


def same_bits(a, b):
    """True when two float arrays hold the same doubles bit for bit."""
    a, b = np.ascontiguousarray(a, dtype=float), np.ascontiguousarray(b, dtype=float)
    return a.shape == b.shape and np.array_equal(a.view(np.uint64), b.view(np.uint64))


def max_rel_diff(a, b):
    a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    both = np.isfinite(a) & np.isfinite(b)
    if not np.array_equal(np.isfinite(a), np.isfinite(b)):
        return np.inf
    if not both.any():
        return 0.0
    d = np.abs(a[both] - b[both]) / np.maximum(np.maximum(np.abs(a[both]), np.abs(b[both])),
                                               1e-300)
    return float(d.max())


def random_config(seed):
    """One seeded random closed loop: (controller params, plant model, plant params,
    connections, tau, steps). Covers r = 1..8, both laws, eq. (4), both differentiators and
    discretizations (and the implicit one), the filtering differentiator, control integrators,
    measured and estimated derivatives, both plants, with and without the plants' seeded
    measurement noise."""
    rng = random.Random(seed)
    plant = "KinematicCar" if rng.random() < 0.3 else "IntegratorChain"
    if plant == "KinematicCar":
        k = rng.choice([0, 0, 1, 2])
        r = 3 + k
    else:
        r = rng.randint(1, 8)
        k = rng.randint(0, r - 1) if rng.random() < 0.4 else 0
    law = rng.randint(0, 1)
    discrete = law == 0 and r >= 2 and rng.random() < 0.35
    used = r - 1 if discrete else r
    measured = rng.random() < 0.3 and used - 1 <= (3 if plant == "KinematicCar" else 7)
    if plant == "KinematicCar" and k > 0:
        measured = False  # the car's sigma derivatives are those of the plant, not of the loop
    ctrl = {"r": r, "law": law, "discrete_delta": discrete, "control_integrators": k,
            "derivative_source": 1 if measured else 0,
            "differentiator": rng.randint(0, 1), "discretization": rng.randint(0, 2),
            "alpha": rng.choice([1.0, 2.0, 5.0, 20.0, 50.0]) * rng.choice([1, 1, 1, -1]),
            "differentiator_gain": rng.choice([1.0, 5.0, 20.0, 100.0]),
            "t_enable": rng.choice([0.0, 0.0, 0.05, 0.5])}
    if ctrl["differentiator"] == 0 and ctrl["discretization"] == 2:
        ctrl["discretization"] = rng.randint(0, 1)  # the implicit scheme is for the other one
    if rng.random() < 0.3:
        ctrl["lambda_time"] = rng.choice([0.5, 2.0, 3.0])
    if rng.random() < 0.3:
        ctrl["p"] = rng.choice([1.0, 2.0, 7.5])
    if rng.random() < 0.3:
        for j in range(1, r):
            ctrl[f"beta_{j}"] = rng.choice([0.0, 0.5, 1.0, 2.5])
    if rng.random() < 0.3 and used > 1:
        ctrl["differentiator_order"] = rng.randint(used - 1, 7)
    if ctrl["differentiator"] == 0 and rng.random() < 0.4:
        for j in range(1, 8):
            ctrl[f"cascade_lambda_{j}"] = rng.choice([0.0, 7.0, 15.0])
            ctrl[f"cascade_mu_{j}"] = rng.choice([0.0, 15.0, 50.0])
    noisy = rng.random() < 0.3
    source = "sigma_measured" if noisy else "sigma"
    connections = [("plant", source, "controller", "sigma"), ("controller", "u", "plant", "u")]
    if measured:
        connections += [("plant", f"sigma_d{j}", "controller", f"sigma_d{j}")
                        for j in range(1, used)]
    if plant == "KinematicCar":
        pp = {"solver": rng.randint(0, 1), "substeps": rng.choice([1, 1, 2, 5]),
              "v": rng.choice([10.0, 5.0]), "y0": rng.uniform(-2.0, 2.0),
              "phi0": rng.uniform(-0.2, 0.2)}
        ctrl["alpha"] = abs(ctrl["alpha"])
    else:
        n = r - k
        pp = {"n": n, "reference": rng.randint(0, 1),
              "disturbance_amplitude": rng.choice([0.0, 0.0, 0.5]),
              "disturbance_frequency": rng.choice([0.0, 1.0, 2.0])}
        for j in range(n):
            pp[f"x0_{j}"] = rng.uniform(-1.0, 1.0)
    if noisy:
        pp["noise_amplitude"] = rng.choice([1e-6, 1e-3, 0.0])
        pp["noise_seed"] = rng.randint(0, 2**31 - 1)
    tau = rng.choice([1e-3, 2e-3, 5e-3, 1e-2])
    steps = rng.choice([200, 400, 600])
    # half the arbitrary-order differentiators become filtering ones (differentiator = 2,
    # filtering_order 0..3), drawn apart so that the draws above stay those of each seed
    extra = random.Random(1_000_003 + seed)
    if ctrl["differentiator"] == 1 and extra.random() < 0.5:
        ctrl["differentiator"] = 2
        ctrl["filtering_order"] = extra.randint(0, 3)
    return ctrl, plant, pp, connections, tau, steps


def random_linear_config(seed):
    """One seeded random closed loop of HosmController on LinearPlant, in the shape of
    :func:`random_config`: n = 1..8 in controllable canonical form (last row of A random,
    B = e_n) with C chosen for a relative degree r = 1..n, or a dense random A, B, C
    (relative degree 1 as a rule); disturbance and reference terms (w = 0 among them), the
    controller of order r with measured or estimated derivatives, both laws."""
    rng = random.Random(10_000 + seed)
    n = rng.randint(1, 8)
    pp = {"n": n}
    for i in range(1, 9):  # clear the defaults (the damped oscillator)
        for j in range(1, 9):
            pp[f"A_{i}_{j}"] = 0.0
        pp[f"B_{i}"] = pp[f"C_{i}"] = 0.0
    if rng.random() < 0.75:
        r = rng.randint(1, n)
        for i in range(1, n):
            pp[f"A_{i}_{i + 1}"] = 1.0
        for j in range(1, n + 1):
            pp[f"A_{n}_{j}"] = rng.choice([0.0, rng.uniform(-1.0, 1.0)])
        pp[f"B_{n}"] = 1.0
        top = n - r + 1  # C_top != 0 and C_j = 0 beyond it: relative degree r
        pp[f"C_{top}"] = rng.choice([1.0, -1.0]) * rng.uniform(0.5, 1.5)
        for j in range(1, top):
            pp[f"C_{j}"] = rng.choice([0.0, rng.uniform(-1.0, 1.0)])
    else:
        for i in range(1, n + 1):
            for j in range(1, n + 1):
                pp[f"A_{i}_{j}"] = rng.uniform(-1.0, 1.0) / n
            pp[f"B_{i}"] = rng.uniform(-1.0, 1.0)
            pp[f"C_{i}"] = rng.uniform(-1.0, 1.0)
        r = 1  # the plant computes it (below)
    for i in range(1, n + 1):
        pp[f"x0_{i}"] = rng.uniform(-0.5, 0.5)
    for kind in ("d", "ref"):
        for k in range(1, 4):
            if rng.random() < 0.5:
                pp[f"{kind}_amplitude_{k}"] = rng.uniform(-1.0, 1.0)
                pp[f"{kind}_frequency_{k}"] = rng.choice([0.0, 0.5, 1.0, 3.0])
                pp[f"{kind}_phase_{k}"] = rng.uniform(-3.0, 3.0)
    law = rng.randint(0, 1)
    measured = rng.random() < 0.5
    ctrl = {"r": r, "law": law, "alpha": rng.choice([2.0, 5.0, 20.0, 50.0]),
            "derivative_source": 1 if measured else 0, "differentiator": rng.randint(0, 1),
            "differentiator_gain": rng.choice([5.0, 20.0, 100.0])}
    try:
        plant = models.component("LinearPlant")(**pp).plant
        ctrl["r"] = plant.r
        if plant.gain < 0.0:
            ctrl["alpha"] = -ctrl["alpha"]  # d sigma^(r)/du < 0: the law's orientation
    except HosmError:
        pass  # the plant fails at initialization: both backends must say the same
    connections = [("plant", "sigma", "controller", "sigma"), ("controller", "u", "plant", "u")]
    if measured:
        connections += [("plant", f"sigma_d{j}", "controller", f"sigma_d{j}")
                        for j in range(1, ctrl["r"])]
    tau = rng.choice([1e-3, 2e-3, 5e-3, 1e-2])
    steps = rng.choice([200, 400, 600])
    return ctrl, "LinearPlant", pp, connections, tau, steps


#: what a :func:`controller_loop` records and the bit-equality tests compare: the applied u,
#: the law's output u^(k) (``law_output``; u itself without control integrators) and sigma
LOOP_SIGNALS = ("controller.u", "controller.law_output", "plant.sigma")


def controller_loop(make, config):
    """One closed loop of :func:`random_config`'s shape, the components made by
    ``make(model, params)`` (:class:`PyComponent` or a :class:`NativeComponent` factory):
    ``(record of controller.u, controller.law_output (the law's u^(k)) and plant.sigma,
    None)`` or ``(None, the failure's line)``."""
    ctrl, plant, pp, connections, tau, steps = config
    comps = {}
    try:
        comps["controller"] = make("HosmController", ctrl)
        comps["plant"] = make(plant, pp)
        res = simulate(comps, connections, tau, steps * tau,
                       record=[tuple(n.split(".")) for n in LOOP_SIGNALS])
        return res, None
    except Failure as f:
        return None, str(f)
    finally:
        for c in comps.values():
            if hasattr(c, "close"):
                c.close()


class TunedCore:
    """A hosm_core component behind the harness's component calls; ``set()`` is its
    ``retune()`` (the FMU's setReal between two steps)."""

    def __init__(self, model, params):
        self.core = models.component(model)(**params)

    def set(self, values):
        self.core.retune(**values)

    def do_step(self, t, tau, inputs):
        return self.core.do_step(t, tau, inputs)

    def close(self):
        pass


def tuned_open_loop(c, changes, steps, tau, signal, outputs):
    """``steps`` steps of ``c`` fed ``{"sigma": signal(k)}``, ``changes[k]`` set before step
    k: the array of ``outputs`` per step (``c`` closed at the end)."""
    rows = []
    try:
        for k in range(steps):
            if k in changes:
                c.set(changes[k])
            out = c.do_step(k * tau, tau, {"sigma": signal(k)})
            rows.append([out[name] for name in outputs])
    finally:
        c.close()
    return np.array(rows)
