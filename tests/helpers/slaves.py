"""The FMU slave classes called directly, without building or loading an FMU (the fast tier).

Each script is staged as the build stages it (:func:`hosm.builder.pythonfmu.stage`), without
the bundled ``hosm_core`` so that it runs on the source tree's, and imported under a private
module name (never under its own module name, which would shadow the built FMUs' scripts in
the integration tier, since pythonfmu imports a script by its module name once per process).
Shared by tests/test_fmu_slaves.py and the per-model slave tests.
"""
import importlib.util
import math
from pathlib import Path

import pytest
from pythonfmu import Boolean, Integer, Real
from pythonfmu.enums import Fmi2Status

from hosm.builder import common, pythonfmu
from hosm import models

FMU_SRC = common.FMU_SRC
_modules = {}


_staged = []  # the one staging folder of this process


def slave_class(model):
    """The slave class of ``model``, from its script staged as the build stages it."""
    if model not in _modules:
        if not _staged:
            import tempfile
            _staged.append(tempfile.mkdtemp(prefix="hosm_test_slaves_"))
        script, _ = pythonfmu.stage(model, Path(_staged[0]) / model, core=False)
        name = "_test_fmu_src_" + script.stem
        spec = importlib.util.spec_from_file_location(name, script)
        module = importlib.util.module_from_spec(spec)
        spec.loader.exec_module(module)
        _modules[model] = module
    return getattr(_modules[model], model)


def slave_module(model):
    """The module of ``model``'s staged script (its ``_fmu``: the adapter it loaded)."""
    slave_class(model)
    return _modules[model]


def make(model, **params):
    """A slave with ``params`` set, initialized (exit_initialization_mode not yet called if
    the parameters are bad: the caller does it)."""
    s = slave_class(model)(instance_name="x", resources=str(FMU_SRC))
    s.setup_experiment(0.0, None, None)
    s.enter_initialization_mode()
    for name, value in params.items():
        set_var(s, name, value)
    return s


def var(s, name):
    return next(v for v in s.vars.values() if v.name == name)


def set_var(s, name, value):
    v = var(s, name)
    setter = {Real: s.set_real, Integer: s.set_integer, Boolean: s.set_boolean}[type(v)]
    setter([v.value_reference], [value])


def outputs(s):
    cls = models.component(type(s).__name__)
    vrs = [var(s, n).value_reference for n in cls.OUTPUTS]
    return dict(zip(cls.OUTPUTS, s.get_real(vrs)))


def step(s, t, tau, **inputs):
    for name, value in inputs.items():
        set_var(s, name, value)
    assert s.do_step(t, tau) is True
    return outputs(s)


def error_lines(s):
    lines = [m for m in s.log_queue if m.status == Fmi2Status.error]
    s.log_queue.clear()
    return [m.msg for m in lines]


def assert_failed_state(s):
    """Outputs NaN, and the next doStep fails again with one more line."""
    assert all(math.isnan(v) for v in outputs(s).values())
    with pytest.raises(RuntimeError, match=r"called in state error: expected state "
                                           r"stepComplete \(the instance failed before"):
        s.do_step(1.0, 0.1)
    assert len(error_lines(s)) == 1
    assert all(math.isnan(v) for v in outputs(s).values())
