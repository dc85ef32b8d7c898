"""control.png's panels: with control integrators the law's output u^(k) is drawn and zoomed
(issue 29, item 4), and with k = 0 (law_output equal to u) the figure is the one before."""
import numpy as np

from hosm import figures


def _result(law):
    t = np.arange(0.0, 1.0, 0.01)
    u = np.cos(t)
    cols = [("time", t), ("plant.theta", np.sin(t)), ("controller.u", u),
            ("controller.law_output", law(u))]
    out = np.zeros(len(t), dtype=[(n, float) for n, _ in cols])
    for n, v in cols:
        out[n] = v
    return out


def test_with_integrators_u_k_is_drawn_and_is_the_zoomed_signal(tmp_path):
    res = _result(lambda u: 40.0 * np.sign(np.sin(300 * u)))
    panels = figures.control_panels(res, "plant.theta", "controller.u", "controller.law_output")
    assert panels == [("plant.theta", False), ("controller.u", False),
                      ("controller.law_output", False), ("controller.law_output", True)]
    rec = {"window": [0.5, 1.0], "tau": 0.01, "chattering": {"law_output": {"k": 1}}}
    paths = figures.make_figures(res, tmp_path, "t", record=rec)
    assert (tmp_path / "control.png") in paths and (tmp_path / "control.png").stat().st_size > 0


def test_without_integrators_the_panels_are_u_and_its_zoom():
    res = _result(lambda u: u.copy())   # k = 0: the controller's law_output is u
    panels = figures.control_panels(res, "plant.theta", "controller.u", "controller.law_output")
    assert panels == [("plant.theta", False), ("controller.u", False), ("controller.u", True)]
    assert figures.control_panels(res, None, "controller.u", None) == [
        ("controller.u", False), ("controller.u", True)]
