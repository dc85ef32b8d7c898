"""How much of car3-through-the-pythonfmu-FMUs is the two components' own Python.

``python -m benchmarks.fmu_core_share [--steps N] [--repeats R]``

Builds a second set of pythonfmu FMUs from a copy of ``fmu_src/`` and ``hosm_core/`` in
which the ``do_step`` of the HosmController and KinematicCar components returns their output
dict at once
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
import os
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

from hosm import bench
from hosm import scenario as sc
from hosm import builder as hosm_build
from hosm.builder import CORE, FMU_SRC, ROOT

from .core_ablation import TAU, car3_inputs, time_components


#: appended to each stubbed model's copied model.py: the component keeps its variables and
#: its outputs' start values, and a step computes nothing
STUB = "\n\n{model}.do_step = lambda self, t, tau, inputs: self._out\n"
STUBBED = ("HosmController", "KinematicCar")


def build_stubbed(dest):
    """Copy hosm_core/, fmu_src/ and hosm/ under ``dest``, stub the two components, build
    the pythonfmu FMUs there (``hosm build --backend python``-like, in a subprocess whose
    ``hosm_core`` is the copy); return the build folder."""
    src = Path(dest) / "src"
    for pkg in (CORE, FMU_SRC, ROOT / "hosm"):
        shutil.copytree(pkg, src / pkg.name, ignore=shutil.ignore_patterns("__pycache__"))
    for model in STUBBED:
        with open(src / "fmu_src" / model / "model.py", "a", encoding="utf-8") as f:
            f.write(STUB.format(model=model))
    build = Path(dest) / "build"
    code = ("from hosm import builder; "
            f"builder.build({str(build)!r}, names={list(STUBBED)!r}, "
            "backends=('python',), quiet=True)")
    env = dict(os.environ, PYTHONPATH=str(src))
    subprocess.run([sys.executable, "-c", code], check=True, env=env, cwd=dest)
    return build


def stubbed_row(stub_dir):
    """The bench factory of car3 through the stubbed FMUs in ``stub_dir`` (not
    :func:`hosm.bench.car3_fmu_row`: its check that the FMUs match the sources would
    rebuild them)."""
    def factory(steps, build_dir):
        s = bench.car3_scenario(steps)
        return lambda: sc.run_fmus(s, stub_dir, record_every=steps)
    return factory


def cores_row(steps, build_dir):
    """The bench factory of the two components' do_step alone on car3's own inputs."""
    sigmas, controls = car3_inputs(steps)
    return lambda: time_components(sigmas, controls)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--steps", type=int, default=20_000)
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--build-dir", default="build")
    args = ap.parse_args(argv)
    hosm_build.ensure(args.build_dir)
    with tempfile.TemporaryDirectory(prefix="hosm-stub-") as tmp:
        rows = {"car3-fmu-python": bench.car3_fmu_row("python"),
                "car3-fmu-stubbed": stubbed_row(build_stubbed(tmp)),
                "floor-python": bench.floor_row("python"),
                "cores-in-process": cores_row}
        us = {k: v for k, (v, _) in
              bench.measure_rows(rows, args.steps, args.build_dir, args.repeats).items()}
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
