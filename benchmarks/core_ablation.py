"""Where the two car3 components' ``do_step`` spend their time: each public pure function in
turn replaced by a constant.

``python -m benchmarks.core_ablation [--steps N] [--repeats R]``

car3's controller (nested 3-sliding law, two cascaded first-order differentiators) and car
(explicit Euler) are stepped on the input sequences car3 itself gives them (recorded first:
tau = 1e-3, N steps from the scenario's initial state), each ``do_step`` alone, best of R,
the variants taking turns. A variant replaces one function by one that returns a constant
of the same shape, so the drop from the full row is what that function costs in place:

- ``nested_law`` (:func:`hosm_core.laws.nested_law`),
- ``cascade`` (:meth:`hosm_core.differentiators.CascadeDifferentiator.advance`, which calls
  :func:`~hosm_core.differentiators.cascade_step`),
- ``car_sigma`` (:func:`hosm_core.plants.car_sigma`), ``car_step``
  (:func:`hosm_core.plants.car_step`).

What is left when all are replaced is the components' own part: the boundary checks, the
thin wrappers, the output dicts. A benchmark, not a test: compare the rows of one run.
"""
import argparse
import contextlib
import math
import sys
import time
from unittest import mock

from hosm import scenario as sc
from hosm_core import differentiators, laws, plants

TAU = 1e-3

#: variant -> the patches it applies (target, replacement)
VARIANTS = {
    "full": (),
    "nested_law": ((laws, "nested_law", lambda d, alpha, beta, p: (-alpha, 0.1)),),
    "cascade": ((differentiators.CascadeDifferentiator, "advance",
                 lambda self, f, tau: (f, 0.1, 0.2)),),
    "car_sigma": ((plants, "car_sigma",
                   lambda state, v, l, a, w, o, u: (0.1, 0.2, 0.3, 0.4)),),
    "car_step": ((plants, "car_step",
                  lambda state, u, tau, v, l, solver=0, substeps=1: state),),
}
VARIANTS["all four"] = sum(VARIANTS.values(), ())


def car3_inputs(steps):
    """car3's own sigma and u sequences over ``steps`` steps from the scenario's initial
    state."""
    ctrl, car = sc.load("car3").components().values()
    sigmas, controls = [], []
    out = car.outputs()
    for i in range(steps):
        sigmas.append(out["sigma"])
        u = ctrl.do_step(i * TAU, TAU, {"sigma": out["sigma"]})["u"]
        controls.append(u)
        out = car.do_step(i * TAU, TAU, {"u": u})
    return sigmas, controls


def time_components(sigmas, controls):
    """Seconds of the controller's and the car's do_step (fresh car3 components) over the
    sequences."""
    ctrl, car = sc.load("car3").components().values()
    ci, ki = {"sigma": 0.0}, {"u": 0.0}
    t0 = time.perf_counter()
    for i, s in enumerate(sigmas):
        ci["sigma"] = s
        ctrl.do_step(i * TAU, TAU, ci)
    t1 = time.perf_counter()
    for i, u in enumerate(controls):
        ki["u"] = u
        car.do_step(i * TAU, TAU, ki)
    return t1 - t0, time.perf_counter() - t1


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--steps", type=int, default=20_000)
    ap.add_argument("--repeats", type=int, default=7)
    args = ap.parse_args(argv)
    sigmas, controls = car3_inputs(args.steps)
    best = {v: [math.inf, math.inf] for v in VARIANTS}
    for _ in range(args.repeats):
        for name, patches in VARIANTS.items():
            with contextlib.ExitStack() as stack:
                for target, attribute, replacement in patches:
                    stack.enter_context(mock.patch.object(target, attribute, replacement))
                c, k = time_components(sigmas, controls)
            best[name] = [min(best[name][0], c), min(best[name][1], k)]
    us = {v: (c / args.steps * 1e6, k / args.steps * 1e6) for v, (c, k) in best.items()}
    full_c, full_k = us["full"]
    print(f"core_ablation: car3's inputs, {args.steps} steps of tau = {TAU:g} s, best of "
          f"{args.repeats}; us per do_step (the drop from 'full' = that function in place)")
    print(f"{'variant':<12} {'controller':>10} {'car':>8} {'drop':>8}")
    for v, (c, k) in us.items():
        print(f"{v:<12} {c:>10.2f} {k:>8.2f} {full_c + full_k - c - k:>8.2f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
