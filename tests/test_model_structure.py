"""The model structure the FMUs declare, held against what they do (hosm/builder/model_description.py).

Every model, as a pythonfmu FMU (FMI 2.0) and a native FMU (FMI 2.0 and 3.0):

- the modelDescription declares ``dependencies=""`` on every output (no output depends
  directly on an input), and FMI 3.0's InitialUnknowns list the parameters and no input;
- the dependencies derived from the FMU itself, one input at a time, equal the declared ones
  (none, for every model): an input perturbed in Initialization Mode moves no output after
  fmi*ExitInitializationMode (the initial unknowns), and one perturbed at a communication
  point moves no output until the next step (the outputs);
- and the perturbations are live: after the next step some output differs from the run with
  the base inputs (for at least one input: HosmController reads sigma_d1 .. only when it is
  given measured derivatives), so the checks above could have failed.

Two instances of one FMU run side by side: A with input j perturbed, B with the base inputs.
"""
import math
import shutil
import xml.etree.ElementTree as ET
import zipfile

import numpy as np
import pytest
from fmpy import extract, read_model_description
from fmpy.fmi2 import FMU2Slave
from fmpy.fmi3 import FMU3Slave

from hosm import models
from hosm.backends import fmu_dir as backend_dir

pytestmark = pytest.mark.integration

#: (backend, FMI version) of every FMU the build writes
KINDS = [("python", 2), ("native", 2), ("native", 3)]
TAU = 1e-3
STEPS = 3  # steps with the unperturbed inputs before the communication point checked


def _cases():
    for backend, fmi in KINDS:
        for model in models.names(backend):
            yield pytest.param(model, backend, fmi, id=f"{model}-{backend}-fmi{fmi}")


def _base(j):
    return 0.25 * (j + 1)


def _perturbed(j):
    return _base(j) + 1.0 + 0.5 * j


class Instance:
    """One FMU instance behind fmpy, with the calls of both FMI versions under one name."""

    def __init__(self, path, unzipdir, md, name):
        self.md, self.fmi = md, int(md.fmiVersion[0])
        cls = FMU2Slave if self.fmi == 2 else FMU3Slave
        self.fmu = cls(guid=md.guid, unzipDirectory=unzipdir,
                       modelIdentifier=md.coSimulation.modelIdentifier, instanceName=name)
        self.fmu.instantiate()
        if self.fmi == 2:
            self.fmu.setupExperiment(startTime=0.0)
            self.fmu.enterInitializationMode()
        else:
            self.fmu.enterInitializationMode(startTime=0.0)
        self.inputs = [v for v in md.modelVariables if v.causality == "input"]
        self.outputs = [v for v in md.modelVariables if v.causality == "output"]

    def set_inputs(self, value):
        """Every input j (Real) to ``value(j)``."""
        vrs = [v.valueReference for v in self.inputs]
        values = [value(j) for j in range(len(vrs))]
        if self.fmi == 2:
            self.fmu.setReal(vrs, values)
        else:
            self.fmu.setFloat64(vrs, values)

    def read(self):
        vrs = [v.valueReference for v in self.outputs]
        return np.array(self.fmu.getReal(vrs) if self.fmi == 2 else self.fmu.getFloat64(vrs))

    def step(self, k):
        self.fmu.doStep(k * TAU, TAU)

    def close(self):
        self.fmu.terminate()
        self.fmu.freeInstance()


@pytest.fixture(scope="module")
def unzipped(fmu_dir):
    made = {}
    yield lambda path: made.setdefault(path, extract(str(path)))
    for d in made.values():
        shutil.rmtree(d, ignore_errors=True)


def _same(a, b):
    """Equal to the bit (NaN where both are NaN)."""
    return a.shape == b.shape and bool(np.all((a == b) | (np.isnan(a) & np.isnan(b))))


@pytest.mark.importer("fmpy", what="read_model_description: every output's dependencies "
                       "and the initial unknowns as the equations are")
@pytest.mark.parametrize("model, backend, fmi", list(_cases()))
def test_declared_structure(model, backend, fmi, fmu_dir):
    md = read_model_description(str(backend_dir(fmu_dir, backend, fmi) / f"{model}.fmu"))
    outputs = [v for v in md.modelVariables if v.causality == "output"]
    assert [u.variable for u in md.outputs] == outputs
    assert all(u.dependencies == [] and u.dependenciesKind is None for u in md.outputs)
    if fmi == 2:
        assert md.initialUnknowns == []  # the outputs are initial="exact"
    else:
        parameters = {v for v in md.modelVariables if v.causality == "parameter"}
        assert [u.variable for u in md.initialUnknowns] == outputs
        for u in md.initialUnknowns:
            assert set(u.dependencies) == parameters and u.dependenciesKind is None
        assert md.coSimulation.providesIntermediateUpdate
        with zipfile.ZipFile(backend_dir(fmu_dir, backend, fmi) / f"{model}.fmu") as z:
            root = ET.fromstring(z.read("modelDescription.xml"))
        flagged = {e.get("name") for e in root.find("ModelVariables")
                   if e.get("intermediateUpdate") == "true"}
        assert flagged == {v.name for v in outputs}  # fmpy 0.3.32 does not read the flag


@pytest.mark.importer("fmpy", what="FMU2Slave / FMU3Slave, two instances per input: the "
                       "input perturbed in Initialization Mode and at a communication point "
                       "moves no output before the next step, and some output after it")
@pytest.mark.parametrize("model, backend, fmi", list(_cases()))
def test_dependencies_derived_from_a_perturbed_input(model, backend, fmi, fmu_dir, unzipped):
    """Per input, which outputs it moves at once (at a communication point, and as initial
    unknowns in Initialization Mode): derived from the FMU, equal to what it declares. Inputs
    1.0 + 0.5 j above their base 0.25 (j + 1); tau = 1e-3 s, 3 steps before the point."""
    path = backend_dir(fmu_dir, backend, fmi) / f"{model}.fmu"
    md = read_model_description(str(path))
    inputs = [v for v in md.modelVariables if v.causality == "input"]
    assert inputs, f"{model} has no input"
    declared = {u.variable.name: {v.name for v in u.dependencies if v in inputs}
                for u in md.outputs}
    declared_initial = {u.variable.name: {v.name for v in u.dependencies if v in inputs}
                        for u in md.initialUnknowns}
    direct, initial = {name: set() for name in declared}, {name: set() for name in declared}
    live = []  # the inputs that move some output one step later
    for j, var in enumerate(inputs):
        def perturbed(i, j=j):
            return _perturbed(i) if i == j else _base(i)
        a = Instance(path, unzipped(path), md, "a")
        b = Instance(path, unzipped(path), md, "b")
        try:
            a.set_inputs(perturbed)  # Initialization Mode: input j perturbed in A only
            b.set_inputs(_base)
            a.fmu.exitInitializationMode()
            b.fmu.exitInitializationMode()
            for name in _moved(a, a.read(), b.read()):
                initial[name].add(var.name)
            a.set_inputs(_base)
            for k in range(STEPS):
                a.step(k)
                b.step(k)
            before = a.read()
            assert _same(before, b.read())
            a.set_inputs(perturbed)  # a communication point: no step yet
            for name in _moved(a, a.read(), before):
                direct[name].add(var.name)
            a.step(STEPS)
            b.step(STEPS)
            if _moved(a, a.read(), b.read()):
                live.append(var.name)
        finally:
            a.close()
            b.close()
    assert live, f"{model}: no input moved any output one step later (a dead check)"
    assert direct == declared
    if fmi == 3:
        assert initial == declared_initial
    else:  # FMI 2.0 outputs are initial="exact": their start values, no input involved
        assert all(not names for names in initial.values())


def _moved(instance, x, y):
    """The names of the outputs whose values differ (NaN equal to NaN)."""
    return [v.name for v, p, q in zip(instance.outputs, x, y)
            if not (p == q or (math.isnan(p) and math.isnan(q)))]
