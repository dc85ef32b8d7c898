"""The cost of a native car3 step with the implicit law against the explicit one, under the
C master (hosm.cmaster: the native FMUs, no Python in the loop), measured in one run.

    .venv/bin/python -m benchmarks.implicit_cmaster [--build-dir build] [--steps 200000]
                                                    [--repeats 5]

Three systems take turns over the repeats (best of the repeats, us per step of the stepping
loop, tau = 1e-3):

- ``car3-implicit``: scenario car3-implicit (exact derivatives sigma', sigma'' from the car,
  law_discretization = 1, input_gain = 22.37);
- ``car3-implicit@explicit``: the same loop with law_discretization = 0, the explicit law:
  the ratio of the two is what the implicit law adds to a step;
- ``car3``: the shipped car3 (explicit law and its cascade differentiator), for scale.

Issue 29's goal: the implicit step at most 3x the explicit one (:data:`GOAL`). The figure
is a wall time on this machine and its load; the ratio of systems measured in one run is the
figure to compare.
"""
import argparse

from hosm import cmaster

#: car3-implicit / car3-implicit@explicit: at most (issue 29, "Done when")
GOAL = 3.0


def systems(build_dir=None, build=True):
    """The three systems of the benchmark (:func:`hosm.cmaster.car3_system`)."""
    return [cmaster.car3_system(build_dir, "car3-implicit", build, "car3-implicit"),
            cmaster.car3_system(build_dir, "car3-implicit@explicit", False, "car3-implicit",
                                ["controller.law_discretization=0"]),
            cmaster.car3_system(build_dir, "car3", False)]


def main(argv=None):
    ap = argparse.ArgumentParser(prog="python -m benchmarks.implicit_cmaster",
                                 description=__doc__.split("\n")[0])
    ap.add_argument("--build-dir")
    ap.add_argument("--steps", type=int, default=200_000)
    ap.add_argument("--repeats", type=int, default=5)
    args = ap.parse_args(argv)
    res = cmaster.run(systems(args.build_dir), args.steps, args.repeats)
    print(f"C master, tau = {cmaster.TAU:g} s, {args.steps} steps from t = 0 (car3's horizon "
          f"is 30 s), best of {args.repeats}, the systems taking turns")
    for name, r in res.items():
        print(f"{name:<24} {r.us_per_step:8.3f} us/step  setup {r.setup_ms:7.3f} ms  last "
              + " ".join(f"{v:.6g}" for v in r.results))
    ratio = res["car3-implicit"].us_per_step / res["car3-implicit@explicit"].us_per_step
    print(f"ratio car3-implicit/car3-implicit@explicit {ratio:.2f}  (goal <= {GOAL:g}: "
          f"{'met' if ratio <= GOAL else 'NOT met'})")
    print(f"ratio car3-implicit/car3 "
          f"{res['car3-implicit'].us_per_step / res['car3'].us_per_step:.2f}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
