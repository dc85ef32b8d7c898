"""A sweep's results read well when more than tau is swept (fast tier, no cluster): every
label carries the swept names and values in full, the slopes say which setting they belong
to, and loglog.png has one panel per setting with one legend outside the data."""
import matplotlib
import pytest

matplotlib.use("Agg")

from hosm import sweep  # noqa: E402

GRID = ["tau=1e-2,5e-3,4e-3", "controller.alpha=30,40.5,61.25",
        "controller.discretization=0,1"]


def _rows(plan):
    """A row per point whose sups follow tau^(r-j) exactly (r = 4), scaled by the setting."""
    rows = {}
    for p in plan.points:
        o = dict(p.overrides)
        scale = o["controller.alpha"] * (1 + o["controller.discretization"])
        rows[p.id] = dict(status="ok", sup=[scale * o["tau"] ** (4 - j) for j in range(4)],
                          r=4, convergence_time=7.0, converged=True, message=None)
    return rows


def test_slopes_name_their_setting_in_full():
    plan = sweep.plan("chain4", grid=GRID)
    rows = _rows(plan)
    fits = sweep.tau_slopes(plan, rows)
    assert len(fits) == 3 * 2 * 4
    text = sweep.format_slopes(fits)
    for alpha in ("30.0", "40.5", "61.25"):
        for disc in ("0", "1"):
            label = f"controller.alpha={alpha}, controller.discretization={disc}"
            assert f"  {label} (taus 0.01, 0.005, 0.004):" in text, text
    assert "controller.differentiato " not in text and "contr " not in text
    for f in fits:
        assert abs(f["slope"] - (4 - f["j"])) < 1e-9
    table = sweep.format_rows(plan, rows)
    assert "controller.alpha" in table.splitlines()[0] and "61.25" in table


@pytest.mark.slow  # drawing six panels takes seconds on a loaded machine
def test_loglog_has_one_panel_per_setting_and_the_legend_outside():
    plan = sweep.plan("chain4", grid=GRID)
    fig = sweep.loglog_figure(plan, sweep.tau_slopes(plan, _rows(plan)))
    axes = [ax for ax in fig.axes if ax.get_visible()]
    assert len(axes) == 6                                  # 3 alphas x 2 discretizations
    titles = [ax.get_title() for ax in axes]
    assert "controller.alpha=61.25\ncontroller.discretization=1\nslopes 4.00 (4), 3.00 (3), " \
           "2.00 (2), 1.00 (1)" in titles, titles
    for ax in axes:                                        # one colour per j in a panel
        colours = {tuple(l.get_color()) if not isinstance(l.get_color(), str) else l.get_color()
                   for l in ax.get_lines() if l.get_marker() == "o"}
        assert len(colours) == 4
        assert ax.get_legend() is None
    (legend,) = fig.legends
    fig.canvas.draw()
    box = legend.get_window_extent()
    for ax in axes:
        assert not box.overlaps(ax.get_window_extent()), "the legend covers a panel"
