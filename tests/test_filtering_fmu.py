"""The filtering differentiator through the built RobustDifferentiator FMUs (pythonfmu and native,
run by fmpy's FMU2Slave) on the study's square-wave case: the outputs equal the in-process
RobustDifferentiator bit for bit, and they reject the noise (hosm.studies.filtering)."""
import math

import numpy as np
import pytest

from helpers import fmu_run as fmi
from hosm import builder
from hosm.studies import filtering as study
from hosm import models
RobustDifferentiator = models.component('RobustDifferentiator')

pytestmark = pytest.mark.fmus

MODEL = "RobustDifferentiator"
TAU = study.TAU
HORIZON = 12.0
WINDOW = (10.0, 12.0)


def samples():
    t = study.times(TAU, HORIZON)
    return t, (np.sin(t) + study.square_noise(t)).tolist()


def core_rows(params, values):
    core = RobustDifferentiator(**params)
    rows = []
    for k, v in enumerate(values):
        out = core.do_step(k * TAU, TAU, {"f": v, "w": 0.0})
        rows.append([out[f"z_{i}"] for i in range(3)])
    return rows


def fmu_rows(path, params, values):
    with fmi.slave(path, params) as fmu:
        vr_in = [fmu.variables["f"].valueReference]
        vr_out = [fmu.variables[f"z_{i}"].valueReference for i in range(3)]
        rows = []
        for k, v in enumerate(values):
            fmu.setReal(vr_in, [v])
            fmu.doStep(k * TAU, TAU)
            rows.append(fmu.getReal(vr_out))
    return rows


@pytest.fixture(scope="module")
def paths(fmu_dir):
    py = builder.ensure(fmu_dir, names=[MODEL])[MODEL]
    return {"python": py, "native": fmu_dir / "native" / f"{MODEL}.fmu"}


@pytest.mark.parametrize("backend", ["python", "native"])
@pytest.mark.parametrize("disc", [1, 2])
def test_square_wave_through_the_fmus_equals_the_core_and_is_rejected(paths, backend, disc):
    # n = 2, L = 1.5, n_f = 2, tau = 1e-4, 12 s of sin t + 0.1 sign(cos 2000 pi t); the FMU
    # publishes the estimates at t_k + tau, so the errors are taken against sin^(i)(t_k + tau)
    t, values = samples()
    params = dict(order=2, L=1.5, discretization=disc, filtering_order=2)
    got = fmu_rows(paths[backend], params, values)
    want = core_rows(params, values)
    assert np.array_equal(np.array(got), np.array(want))
    standard = core_rows(dict(params, filtering_order=0), values)
    t1 = t + TAU
    sel = t1 >= WINDOW[0]

    def sups(rows):
        y = np.array(rows)
        return [float(np.max(np.abs(y[sel, i] - np.sin(t1[sel] + i * math.pi / 2))))
                for i in range(3)]
    filtered, std = sups(got), sups(standard)
    # measured (Taylor and implicit alike): z_1 0.539 -> 3.16e-3 (170x), z_2 1.16 -> 7.6e-2 (15x)
    assert filtered[1] * 10 <= std[1] and filtered[2] * 10 <= std[2], (filtered, std)
