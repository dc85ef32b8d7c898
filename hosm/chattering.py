"""The chattering of a run's control: TV(u) per second over the window and the share of the
window's steps at abs(u) = alpha (:func:`hosm_core.metrics.chattering`), the figures of
``hosm run``, ``hosm reproduce`` and the sweep's rows; with control integrators the same two
figures of the law's output u^(k) (the controller's ``law_output``) beside them."""
from hosm_core import metrics

from . import models

CONTROLLER = "HosmController"


def _controller(scenario):
    """``(instance, alpha, k)`` of the scenario's first HosmController, alpha and
    ``k = control_integrators`` as set, else the model's defaults; None when it has none."""
    ctrl = [i for i, m in scenario.models.items() if m == CONTROLLER]
    if not ctrl:
        return None
    defaults = models.component(CONTROLLER).PARAMETERS
    given = {**defaults, **scenario.parameters.get(ctrl[0], {})}
    return ctrl[0], float(given["alpha"]), int(given["control_integrators"])


def control_of(scenario):
    """The applied control of the scenario's controller and its magnitude: ``("inst.u",
    alpha)`` of its first HosmController (alpha as set, else the model's default); None when
    it has none.

    Parameters
    ----------
    scenario : hosm.scenario.Scenario
        The scenario.
    """
    found = _controller(scenario)
    return None if found is None else (f"{found[0]}.u", found[1])


def law_output_of(scenario):
    """The law's output u^(k) of the scenario's controller where it has control integrators:
    ``("inst.law_output", alpha, k)`` of its first HosmController with ``k =
    control_integrators > 0``; None without a controller or with k = 0 (then the law's output
    is the applied u itself).

    Parameters
    ----------
    scenario : hosm.scenario.Scenario
        The scenario.
    """
    found = _controller(scenario)
    if found is None or found[2] == 0:
        return None
    inst, alpha, k = found
    return f"{inst}.law_output", alpha, k


def monitored_controls(scenario):
    """The columns whose window samples the run's monitor keeps: the applied u and, with
    control integrators, the law's output u^(k).

    Parameters
    ----------
    scenario : hosm.scenario.Scenario
        The scenario.
    """
    control, law = control_of(scenario), law_output_of(scenario)
    return [c[0] for c in (control, law) if c is not None]


def _window_figures(result, scenario, name, alpha):
    """:func:`hosm_core.metrics.chattering` of column ``name`` over the scenario's window;
    None where the window holds fewer than two samples."""
    if isinstance(result, metrics.Monitor):
        t, u = result.window_samples(name)
    else:
        t, u = result["time"], result[name]
        inside = (t >= scenario.window[0]) & (t <= scenario.window[1])
        t, u = t[inside], u[inside]
    if t.size < 2 or not t[-1] > t[0]:   # no span: no rate (the sups still stand)
        return None
    return metrics.chattering(t, u, alpha)


def chattering(result, scenario):
    """The chattering figures of the scenario's control u over its window
    (:func:`hosm_core.metrics.chattering`: ``tv_per_s``, the total variation of u per second,
    and ``saturated_share``, the share of the window's steps at abs(u) = abs(alpha)); None
    when the scenario has no HosmController or its window holds fewer than two samples.
    ``result`` as in :func:`hosm.scenario.accuracy` (a monitor from
    :func:`hosm.scenario.monitor`, or a record of every step holding u).

    With ``k = control_integrators > 0`` the FMU integrates the law's output u^(k) k times
    into the applied u; the dict then also holds ``law_output``: ``{"k": k, "tv_per_s": ...,
    "saturated_share": ...}``, the same two figures of u^(k) (its output ``law_output``,
    the share at abs(u^(k)) = abs(alpha)). Without integrators there is no such key.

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
    out = _window_figures(result, scenario, *control)
    law = law_output_of(scenario)
    if out is not None and law is not None:
        name, alpha, k = law
        out["law_output"] = dict(k=k, **_window_figures(result, scenario, name, alpha))
    return out
