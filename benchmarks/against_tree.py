"""car3 in process, car3 through the pythonfmu FMUs and the pythonfmu floor, measured on another
checkout of this project (an older commit), for before/after figures.

``TREE/.venv/bin/python -m benchmarks.against_tree TREE`` (run from this checkout, with the
other checkout's own interpreter, so that its ``hosm``, ``hosm_core`` and FMUs are the ones
measured), for example::

    git worktree add /tmp/before 0cd2f85
    (cd /tmp/before && make .venv/.installed && .venv/bin/hosm build)
    for i in 1 2; do
        /tmp/before/.venv/bin/python -m benchmarks.against_tree /tmp/before
        .venv/bin/python -m benchmarks.against_tree .
    done

Each row with the cost per step of ``hosm bench`` (the difference of a run of 20 000 and one
of 2 000 steps of tau = 1e-3, best of 5, the rows taking turns; car3 from the scenario's
initial state, nothing recorded but the last row), through the API that both old and new
trees have (``hosm.scenario.load/run_fmus``, ``hosm.master.cosimulate``,
``hosm_core.closed_loop.simulate``), with the tree's FMUs in ``TREE/build``. Prints one JSON
line of us per step. The timing loop is written here rather than taken from
:func:`hosm.bench.measure_rows`: ``hosm`` is the other tree's, which may not have it.
"""
import json
import math
import os
import sys
import time


def rows(tree, steps):
    from hosm import scenario as sc
    from hosm.master import cosimulate
    from hosm_core.closed_loop import simulate
    build = os.path.join(tree, "build")
    floor = os.path.join(build, "TrivialFloor.fmu")
    s = sc.load("car3").with_overrides(stop=steps * 1e-3, sets=[f"window=0:{steps * 1e-3}"])
    conns = [("a", "y", "b", "u"), ("b", "y", "a", "u")]
    return {
        "car3-in-process": lambda: simulate(s.components(), s.connections, s.tau, s.stop,
                                            order=s.order, record=s.record,
                                            record_every=steps),
        "car3-fmu-python": lambda: sc.run_fmus(s, build, record_every=steps),
        "floor-python": lambda: cosimulate({"a": floor, "b": floor}, conns, 1e-3,
                                           steps * 1e-3, record=[("a", "y")],
                                           record_every=steps),
    }


def main(argv=None):
    argv = sys.argv[1:] if argv is None else argv
    if len(argv) != 1 or not os.path.isdir(os.path.join(argv[0], "hosm_core")):
        print("usage: python -m benchmarks.against_tree TREE (a checkout of this project, "
              "with its FMUs built in TREE/build)", file=sys.stderr)
        return 2
    tree = os.path.abspath(argv[0])
    sys.path.insert(0, tree)
    os.chdir(tree)  # the tree's scenario files and build folder
    n, short = 20_000, 2_000
    long_rows, short_rows = rows(tree, n), rows(tree, short)
    best = {k: [math.inf, math.inf] for k in long_rows}
    for _ in range(5):
        for k in long_rows:
            for j, fn in enumerate((long_rows[k], short_rows[k])):
                t0 = time.perf_counter()
                fn()
                best[k][j] = min(best[k][j], time.perf_counter() - t0)
    us = {k: (a - b) / (n - short) * 1e6 for k, (a, b) in best.items()}
    us["car3-fmu-python/floor-python"] = us["car3-fmu-python"] / us["floor-python"]
    print(json.dumps({"tree": tree, **{k: round(v, 3) for k, v in us.items()}}))
    return 0


if __name__ == "__main__":
    sys.exit(main())
