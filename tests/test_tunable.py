"""Tunable alpha and L (the HosmController's ``alpha`` and ``differentiator_gain``) in the
Python core: the component's :meth:`HosmController.retune` between two steps.

- a new alpha: the law's magnitude lambda^r alpha changes, nothing else; in open loop a
  retuned core continues bit for bit as one built with the new alpha from the start (the
  differentiator does not see alpha), with and without eq. (4) and time scaling;
- a new L: the differentiator's gains become those a core built with the new L has (the
  arbitrary-order k_i, the cascade's default stages; set stages kept), its state is kept,
  and the estimates then differ from the run without the change;
- a value the constructor rejects is rejected with the constructor's message and leaves the
  core as it was (its continuation is the run without the call); a name that is not
  tunable is rejected.
The FMUs of both backends and FMI versions are held to the same figures in
tests/test_tunable_fmus.py.
"""
import copy
import math

import pytest

from hosm_core import differentiators as diff
from hosm_core import gains
from hosm import models
from hosm_core.errors import ParameterError

HosmController = models.component("HosmController")

TAU = 1e-3


def _sigma(k):
    return math.sin(3.0 * k * TAU) + 0.2 * math.cos(7.0 * k * TAU)


def _run(core, k0, n):
    """n open-loop steps from step k0: (u, phi, sigma_hat_1) per step."""
    rows = []
    for k in range(k0, k0 + n):
        out = core.do_step(k * TAU, TAU, {"sigma": _sigma(k)})
        rows.append((out["u"], out["phi"], out["sigma_hat_1"]))
    return rows


@pytest.mark.parametrize("params", [
    {"r": 3}, {"r": 4, "law": 1, "lambda_time": 2.0}, {"r": 3, "discrete_delta": True},
    {"r": 2, "differentiator": 1, "discretization": 2}])
def test_new_alpha_continues_as_a_core_built_with_it(params):
    old, new = HosmController(**params), HosmController(**params, alpha=-2.5)
    _run(old, 0, 300)
    _run(new, 0, 300)
    old.retune(alpha=-2.5)
    assert old.controller.alpha == -2.5
    assert old.controller._magnitude == new.controller._magnitude
    assert _run(old, 300, 300) == _run(new, 300, 300)
    magnitude = 2.5 * params.get("lambda_time", 1.0) ** params["r"]
    sizes = {abs(u) for u, _, _ in _run(old, 600, 50)}
    if params.get("law") == 1:  # quasi-continuous: |u| <= lambda^r |alpha|
        assert max(sizes) <= magnitude * (1 + 1e-15)  # phi / N rounds
    else:                       # nested, eq. (3) or (4): u = -lambda^r alpha sign(phi)
        assert sizes <= {0.0, magnitude} and magnitude in sizes


@pytest.mark.parametrize("params", [
    {"r": 3, "differentiator": 1, "discretization": 1},
    {"r": 4, "differentiator": 1, "discretization": 2},
    {"r": 3, "differentiator": 0},
    {"r": 4, "differentiator": 0, "cascade_lambda_2": 15.0, "cascade_mu_2": 50.0},
    {"r": 3, "differentiator": 2, "filtering_order": 2, "discretization": 1},
    {"r": 3, "differentiator": 2, "filtering_order": 1, "discretization": 2}])
def test_new_L_gives_the_gains_of_a_core_built_with_it(params):
    core, fresh = HosmController(**params), HosmController(**params, differentiator_gain=7.0)
    untouched = HosmController(**params)
    _run(core, 0, 200)
    _run(untouched, 0, 200)
    state = core.differentiator.state
    core.retune(differentiator_gain=7.0)
    assert core.differentiator_gain == 7.0
    assert (core.differentiator.state == state).all()  # the state is kept
    d, f = core.differentiator, fresh.differentiator
    if params["differentiator"] == 1:
        assert d._k == f._k == gains.nonrecursive_gains(diff.DEFAULT_GAINS[d.order], 7.0)
        assert d.lipschitz == 7.0
    elif params["differentiator"] == 2:  # the filtering differentiator (Levant-Livne)
        assert d._k == f._k and d.lipschitz == f.lipschitz == 7.0
    else:
        assert d.gains == f.gains
        assert d.gains[0] == gains.first_order_gains(7.0)
        if "cascade_lambda_2" in params:
            assert d.gains[1] == (15.0, 50.0)  # a stage set by hand keeps its gains
    after, without = _run(core, 200, 200), _run(untouched, 200, 200)
    assert [row[2] for row in after] != [row[2] for row in without]


def test_L_with_measured_derivatives_is_kept_and_unused():
    core = HosmController(r=3, derivative_source=1)
    assert core.differentiator is None
    core.retune(differentiator_gain=3.0)
    assert core.differentiator_gain == 3.0


@pytest.mark.parametrize("values, message", [
    ({"alpha": 0.0}, "alpha = 0.0: expected a finite nonzero number"),
    ({"alpha": math.nan}, "alpha = nan: expected a finite nonzero number"),
    ({"alpha": math.inf}, "alpha = inf: expected a finite nonzero number"),
    ({"differentiator_gain": 0.0}, "differentiator_gain = 0.0: expected a finite positive number"),
    ({"differentiator_gain": -1.0}, "differentiator_gain = -1.0: expected a finite positive number"),
    ({"differentiator_gain": math.nan}, "differentiator_gain = nan: expected a finite positive"),
    ({"alpha": 2.0, "differentiator_gain": 0.0}, "differentiator_gain = 0.0"),
    ({"r": 4}, "r: expected a tunable parameter of HosmController"),
])
def test_rejected_values_change_nothing(values, message):
    params = {"r": 3, "differentiator": 1, "discretization": 1}
    core, untouched = HosmController(**params), HosmController(**params)
    _run(core, 0, 100)
    _run(untouched, 0, 100)
    before = copy.deepcopy(core.__dict__)
    with pytest.raises(ParameterError, match=message.replace("(", r"\(")):
        core.retune(**values)
    assert core.controller.alpha == before["controller"].alpha
    assert core.differentiator_gain == before["differentiator_gain"]
    assert _run(core, 100, 100) == _run(untouched, 100, 100)
    # the constructor gives the same message for the same value
    if "r" not in values:
        with pytest.raises(ParameterError) as built:
            HosmController(**params, **values)
        with pytest.raises(ParameterError) as tuned:
            HosmController(**params).retune(**values)
        assert str(built.value) == str(tuned.value)


def test_implicit_scale_is_checked_at_the_held_step():
    """The implicit scheme divides by L tau^(n+1): a new L that leaves the doubles at the
    step the differentiator holds is rejected (the next sample would reuse it unchecked)."""
    core = HosmController(r=3, differentiator=1, discretization=2)  # n = 2
    core.do_step(0.0, 1e-99, {"sigma": 0.1})                     # L tau^3 = 1e-297
    with pytest.raises(ParameterError, match=r"differentiator_gain = 0\.0001: expected "
                                             r"1e-300 < L tau\^\(n\+1\) < 1e300"):
        core.retune(differentiator_gain=1e-4)
    assert core.differentiator.lipschitz == 1.0
    core.retune(differentiator_gain=2.0)
    assert core.differentiator.lipschitz == 2.0
