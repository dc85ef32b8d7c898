"""The chattering of a run's control: TV(u) per second over the window and the share of the
window's steps at abs(u) = alpha (:func:`hosm_core.metrics.chattering`), the figures of
``hosm run``, ``hosm reproduce`` and the sweep's rows."""
from hosm_core import metrics

from . import models


def control_of(scenario):
    """The applied control of the scenario's controller and its magnitude: ``("inst.u",
    alpha)`` of its first HosmController (alpha as set, else the model's default); None when
    it has none.

    Parameters
    ----------
    scenario : hosm.scenario.Scenario
        The scenario.
    """
    ctrl = [i for i, m in scenario.models.items() if m == "HosmController"]
    if not ctrl:
        return None
    alpha = scenario.parameters.get(ctrl[0], {}).get(
        "alpha", models.component("HosmController").PARAMETERS["alpha"])
    return f"{ctrl[0]}.u", float(alpha)


def chattering(result, scenario):
    """The chattering figures of the scenario's control u over its window
    (:func:`hosm_core.metrics.chattering`: ``tv_per_s``, the total variation of u per second,
    and ``saturated_share``, the share of the window's steps at abs(u) = abs(alpha)); None
    when the scenario has no HosmController or its window holds fewer than two samples. ``result`` as in :func:`hosm.scenario.accuracy` (a
    monitor from :func:`hosm.scenario.monitor`, or a record of every step holding u).

    The controller's k control integrators are inside the FMU, whose output is the applied u;
    the law's output u^(k) is not an output of the FMU, so its figures are not given here.

    Parameters
    ----------
    result : numpy.ndarray or hosm_core.metrics.Monitor
        A run's record (every step), or the monitor fed during it.
    scenario : hosm.scenario.Scenario
        The scenario it ran.
    """
    control = control_of(scenario)
    if control is None:
        return None
    name, alpha = control
    if isinstance(result, metrics.Monitor):
        t, u = result.window_samples(name)
    else:
        t, u = result["time"], result[name]
        inside = (t >= scenario.window[0]) & (t <= scenario.window[1])
        t, u = t[inside], u[inside]
    if t.size < 2 or not t[-1] > t[0]:   # no span: no rate (the sups still stand)
        return None
    return metrics.chattering(t, u, alpha)
