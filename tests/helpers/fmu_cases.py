"""Shared test data: for every model folder, parameters, the input it is driven by and that
input's signal.

By default a model runs its cross-check experiment (``[crosscheck]`` of its ``model.toml``:
default parameters, the first input's signal); :data:`CHOSEN` gives richer parameter sets
where the defaults exercise too little. Every test list iterates over :data:`CASES`, which
holds every model of :func:`hosm.models.names`.
"""
import math

from hosm import models

#: model -> (parameters, input, signal of t) where the cross-check experiment is too plain
CHOSEN = {
    "HosmController": (dict(r=3, alpha=2.0, differentiator=0, cascade_lambda_1=7.0,
                            cascade_mu_1=15.0, cascade_lambda_2=15.0, cascade_mu_2=50.0,
                            t_enable=0.05), "sigma", lambda t: math.sin(3 * t) + 0.2),
    "KinematicCar": (dict(solver=1, substeps=2, phi0=0.1), "u", lambda t: 0.3 * math.cos(2 * t)),
    "IntegratorChain": (dict(n=4, reference=1, disturbance_amplitude=0.5, x0_0=1.0), "u",
                        lambda t: -math.sin(t)),
    "LinearPlant": (dict(n=3, A_1_2=1.0, A_2_1=0.0, A_2_2=0.0, A_2_3=1.0, A_3_1=2.0,
                         A_3_2=-3.9, A_3_3=0.3, B_2=0.0, B_3=1.0, C_1=1.0, C_2=0.5, x0_1=0.2,
                         d_amplitude_1=0.5, d_frequency_1=3.0, ref_amplitude_1=1.0), "u",
                    lambda t: math.cos(2 * t)),
}


def _crosscheck_case(model):
    m = models.get(model)
    name, _ = next(iter(m.crosscheck["inputs"].items()))
    return {}, name, lambda t: float(m.input_signals(t)[name])


#: model -> (parameters, input name, signal), every model folder
CASES = {m: CHOSEN.get(m) or _crosscheck_case(m) for m in models.names()}
#: the models whose pythonfmu FMU is the shared adapter over a hosm_core component
ADAPTER_MODELS = [m for m in models.names() if models.get(m).pythonfmu == "adapter"]
