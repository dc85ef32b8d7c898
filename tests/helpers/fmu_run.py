"""Run a built FMU with fmpy's FMU2Slave step by step, and the in-process reference it is
compared with: the communication points ``t_k = k h`` with ``h`` a power of two (every time
and step exact in binary), a logger that keeps the lines, the sample-and-hold input signal.
Shared by the FMU test modules (tests/test_fmu_integration.py and the per-model ones).
"""
import contextlib
import shutil
from ctypes import byref

import numpy as np
from fmpy import extract, read_model_description
from fmpy.fmi1 import calloc, free
from fmpy.fmi2 import (FMU2Slave, fmi2CallbackAllocateMemoryTYPE, fmi2CallbackFreeMemoryTYPE,
                       fmi2CallbackFunctions, fmi2CallbackLoggerTYPE)
from fmpy.logging import addLoggerProxy

from hosm import models

H = 2.0 ** -7
FATAL = 4
ERROR = 3


class Log:
    """An FMI logger callback that keeps (status, message) pairs."""

    def __init__(self):
        self.records = []

    def __call__(self, env, instance, status, category, message):
        self.records.append((status, message.decode("utf-8", errors="replace")))

    def errors(self):
        lines = [m for s, m in self.records if s == ERROR]
        self.records.clear()
        return lines


def reference(model, params, input_name, values):
    """Outputs after initialization and after each step, from the in-process component."""
    cls = models.component(model)
    core = cls(**params)
    rows = [core.outputs()]
    inputs = dict.fromkeys(cls.INPUTS, 0.0)
    for k, v in enumerate(values):
        inputs[input_name] = v
        rows.append(dict(core.do_step(k * H, H, inputs)))
    return rows


def stepwise_input(model, input_name, values):
    """An fmpy input signal holding values[k] over [t_k, t_(k+1)) for every input of ``model``.

    fmpy interpolates Real inputs linearly; at a time listed twice it takes the value after the
    jump (``after_event=True`` in co-simulation), so the sample at t_k is exactly values[k].
    """
    inputs = models.component(model).INPUTS
    rows = []
    for k, v in enumerate(values):
        row = [v if name == input_name else 0.0 for name in inputs]
        rows.append((k * H, *row))
        rows.append(((k + 1) * H, *row))
    return np.array(rows, dtype=[("time", float)] + [(n, float) for n in inputs])


@contextlib.contextmanager
def slave(path, params=None, log=None, name="inst", initialize=True):
    """An FMU2Slave of ``path`` with ``params`` set, freed (and its folder removed) on exit."""
    md = read_model_description(str(path))
    variables = {v.name: v for v in md.modelVariables}
    unzipdir = extract(str(path))
    fmu = FMU2Slave(guid=md.guid, unzipDirectory=unzipdir,
                    modelIdentifier=md.coSimulation.modelIdentifier, instanceName=name)
    callbacks = None
    if log is not None:
        callbacks = fmi2CallbackFunctions()
        callbacks.logger = fmi2CallbackLoggerTYPE(log)
        callbacks.allocateMemory = fmi2CallbackAllocateMemoryTYPE(calloc)
        callbacks.freeMemory = fmi2CallbackFreeMemoryTYPE(free)
        addLoggerProxy(byref(callbacks))
    fmu.instantiate(callbacks=callbacks, loggingOn=log is not None)
    fmu.variables = variables
    fmu.keep_callbacks = callbacks  # the C side holds a pointer to them
    try:
        if initialize:
            setup(fmu, params or {})
            fmu.exitInitializationMode()
        yield fmu
    finally:
        fmu.freeInstance()
        shutil.rmtree(unzipdir, ignore_errors=True)


def setup(fmu, params):
    fmu.setupExperiment(startTime=0.0)
    for name, value in params.items():
        v = fmu.variables[name]
        setter = {"Real": fmu.setReal, "Integer": fmu.setInteger, "Boolean": fmu.setBoolean}[v.type]
        setter([v.valueReference], [value])
    fmu.enterInitializationMode()


def read_outputs(fmu, model):
    names = models.component(model).OUTPUTS
    return dict(zip(names, fmu.getReal([fmu.variables[n].valueReference for n in names])))


def run_steps(fmu, model, input_name, values, k0=0):
    vr = [fmu.variables[input_name].valueReference]
    rows = []
    for k, v in enumerate(values, start=k0):
        fmu.setReal(vr, [v])
        fmu.doStep(k * H, H)
        rows.append(read_outputs(fmu, model))
    return rows
