"""The sweep's plan from --grid (no Dask, no FMUs): values parsed by the scenario's types."""
import pytest

from hosm import scenario as sc
from hosm.sweep import SweepError, parse_grid, plan


def test_grid_values_are_canonical_and_typed():
    s = sc.load("chain4")
    grid = parse_grid(s, ["tau=1e-2,5e-3", "window=10:12,9:12", "controller.r=4",
                          "controller.discrete_delta=on,off"])
    assert grid == {"tau": [1e-2, 5e-3], "window": ["10.0:12.0", "9.0:12.0"],
                    "controller.r": [4], "controller.discrete_delta": [True, False]}


def test_a_window_grid_makes_points_with_those_windows():
    p = plan("chain4", grid=["window=10:12,11:12"])
    windows = sorted(tuple(p.scenario.with_overrides(sets=pt.sets).window) for pt in p.points)
    assert windows == [(10.0, 12.0), (11.0, 12.0)]


@pytest.mark.parametrize("item, match", [
    ("window=10", "expected START:END"),
    ("window=a:12", "expected a number"),
    ("controller.r=2.5", "controller.r = '2.5': expected an integer"),
    ("controller.discrete_delta=maybe", "expected true or false"),
    ("tau=fast", "expected a number"),
])
def test_bad_grid_values_are_named(item, match):
    with pytest.raises(SweepError, match=match):
        parse_grid(sc.load("chain4"), [item])
