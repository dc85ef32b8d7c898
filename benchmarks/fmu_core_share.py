"""How much of car3-through-the-pythonfmu-FMUs is the two components' own Python.

``python -m benchmarks.fmu_core_share [--steps N] [--repeats R]``

Builds a second set of pythonfmu FMUs from a copy of ``fmu_src/`` and ``hosm_core/`` in
which ``ControllerCore.do_step`` and ``CarCore.do_step`` return their output dict at once
(the adapter, the FMI calls and the master are unchanged; only the equations are gone), then
measures in one run, the rows taking turns, best of R, with the cost per step of
``hosm bench`` (the difference of a run of N and one of N // 10 steps, tau = 1e-3, car3 from
the scenario's initial state, nothing recorded but the last row):

- ``car3-fmu-python``: car3 through the real FMUs;
- ``car3-fmu-stubbed``: the same co-simulation through the FMUs whose components do nothing;
- ``floor-python``: two TrivialFloor FMUs (y = u);
- ``cores-in-process``: the two components' ``do_step`` alone, called in process on car3's
  own input sequence (no coupling, no FMI).

If the stubbed row is at the floor, the adapter costs what bare pythonfmu costs and the gap
car3-fmu-python - floor-python is the components' own Python, which the last row shows
outside the FMUs. A benchmark, not a test: compare the rows of one run.
"""
import argparse
import math
import os
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from hosm import scenario as sc
from hosm.build import CORE, FMU_SRC, ROOT, ensure_fmus
from hosm.master import cosimulate

TAU = 1e-3

#: appended to the copied hosm_core/components.py: the components keep their variables and
#: their outputs' start values, and a step computes nothing
STUB = '''

def _stubbed_do_step(self, t, tau, inputs):
    return self._out


ControllerCore.do_step = _stubbed_do_step
CarCore.do_step = _stubbed_do_step
'''


def build_stubbed(dest):
    """Copy hosm_core/, fmu_src/ and hosm/ under ``dest``, stub the two components, build
    the pythonfmu FMUs there (``hosm build --no-native``-like, in a subprocess whose
    ``hosm_core`` is the copy); return the build folder."""
    src = Path(dest) / "src"
    for pkg in (CORE, FMU_SRC, ROOT / "hosm"):
        shutil.copytree(pkg, src / pkg.name, ignore=shutil.ignore_patterns("__pycache__"))
    with open(src / "hosm_core" / "components.py", "a", encoding="utf-8") as f:
        f.write(STUB)
    build = Path(dest) / "build"
    code = ("from hosm.build import build_fmus; "
            f"build_fmus({str(build)!r}, names=['HosmController', 'KinematicCar'], "
            "quiet=True, native=False)")
    env = dict(os.environ, PYTHONPATH=str(src))
    subprocess.run([sys.executable, "-c", code], check=True, env=env, cwd=dest)
    return build


def _car3(steps):
    return sc.load("car3").with_overrides(stop=steps * TAU, sets=[f"window=0:{steps * TAU}"])


def _fmu_row(fmus):
    def factory(steps):
        s = _car3(steps)
        paths = {"controller": fmus["HosmController"], "plant": fmus["KinematicCar"]}
        return lambda: cosimulate(paths, s.connections, s.tau, s.stop,
                                  start_values=s.parameters, order=s.order,
                                  record=s.record, record_every=steps)
    return factory


def _floor_row(floor):
    def factory(steps):
        conns = [("a", "y", "b", "u"), ("b", "y", "a", "u")]
        return lambda: cosimulate({"a": floor, "b": floor}, conns, TAU, steps * TAU,
                                  record=[("a", "y")], record_every=steps)
    return factory


def _cores_row(steps):
    """The two components' do_step on the input sequence car3 gives them."""
    s = _car3(steps)
    comps = s.components()
    ctrl, car = comps["controller"], comps["plant"]
    sigmas, controls = [], []
    out = car.outputs()
    for i in range(steps):
        sigmas.append(out["sigma"])
        u = ctrl.do_step(i * TAU, TAU, {"sigma": out["sigma"]})["u"]
        controls.append(u)
        out = car.do_step(i * TAU, TAU, {"u": u})

    def run():
        c, k = _car3(steps).components().values()
        ci, ki = {"sigma": 0.0}, {"u": 0.0}
        for i in range(steps):
            t = i * TAU
            ci["sigma"] = sigmas[i]
            c.do_step(t, TAU, ci)
            ki["u"] = controls[i]
            k.do_step(t, TAU, ki)
    return run


def measure(rows, steps, repeats):
    """{row: us per step}: runs of ``steps`` and ``steps // 10``, their difference, best of
    ``repeats``, the rows taking turns."""
    short = max(1, steps // 10)
    runs = {k: (f(steps), f(short)) for k, f in rows.items()}
    best = {k: [math.inf, math.inf] for k in runs}
    for _ in range(repeats):
        for k, fns in runs.items():
            for j, fn in enumerate(fns):
                t0 = time.perf_counter()
                fn()
                best[k][j] = min(best[k][j], time.perf_counter() - t0)
    return {k: (a - b) / (steps - short) * 1e6 for k, (a, b) in best.items()}


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--steps", type=int, default=20_000)
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--build-dir", default="build")
    args = ap.parse_args(argv)
    real = ensure_fmus(args.build_dir, quiet=True)
    with tempfile.TemporaryDirectory(prefix="hosm-stub-") as tmp:
        stub = build_stubbed(tmp)
        stubbed = {m: str(stub / f"{m}.fmu") for m in ("HosmController", "KinematicCar")}
        rows = {"car3-fmu-python": _fmu_row(real), "car3-fmu-stubbed": _fmu_row(stubbed),
                "floor-python": _floor_row(real["TrivialFloor"]),
                "cores-in-process": _cores_row}
        us = measure(rows, args.steps, args.repeats)
    print(f"fmu_core_share: tau = {TAU:g} s, us per step from runs of {args.steps} and "
          f"{max(1, args.steps // 10)} steps, best of {args.repeats}")
    for k, v in us.items():
        print(f"{k:<20} {v:8.2f}")
    floor = us["floor-python"]
    print(f"gap car3-fmu-python - floor-python           {us['car3-fmu-python'] - floor:6.2f} us")
    print(f"gap car3-fmu-stubbed - floor (the adapter)   {us['car3-fmu-stubbed'] - floor:6.2f} us")
    print(f"the two cores alone, in process              {us['cores-in-process']:6.2f} us")
    return 0


if __name__ == "__main__":
    sys.exit(main())
