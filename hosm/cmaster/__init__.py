"""car3 and the floor under a C master: the native FMUs with no Python in the loop.

    .venv/bin/python -m hosm.cmaster [--build-dir build] [--steps 200000] [--repeats 5]

``cmaster.c`` (beside this module, on the FMI host library ``fmi2_load.h``; compiled here by
the native build's compiler, zig, for this machine, :data:`CFLAGS`; a POSIX host) dlopens
the native FMUs of ``<build-dir>/native`` and couples them as
:mod:`hosm.master` does: Gauss-Seidel in the scenario's order, the controller first, each FMU
getting its inputs by ``fmi2GetReal`` + ``fmi2SetReal`` just before its ``fmi2DoStep``,
t_i = i tau. Two systems in one process, taking turns over the repeats:

- ``car3-cmaster-native``: scenario ``car3`` (tau = 1e-3, its parameters and initial state,
  nothing recorded);
- ``floor-cmaster-native``: two TrivialFloor FMUs y = u in a ring: what the FMI calls and
  the coupling cost, with no equations.

The cost per step is the stepping loop's time over its steps (instantiation and
initialization are timed apart and reported as setup), best of the repeats. ``hosm bench
--backend native`` shows the same two rows (:func:`rows`) with the ratio and its goal
(:data:`GOAL`: car3 at most 3x the floor). The same program runs one FMU driven by an input
``a sin(t)`` for ``tests/native/bench_native.py`` (:func:`single_fmu_us`), and
``python -m benchmarks.native_instructions`` runs it under callgrind. The product uses it:
``hosm bench --backend native`` (its C master rows) and the gain search's native backend
(:mod:`hosm.studies.gain_search`), so it ships in the package.
"""
import argparse
import os
import subprocess
import tempfile
from dataclasses import dataclass, field
from pathlib import Path
from typing import NamedTuple

HERE = Path(__file__).resolve().parent
SOURCE = HERE / "cmaster.c"
#: the FMI 2.0 host library under the project's C hosts (this master and the tests' hosts)
HOST_LIBRARY = HERE / "fmi2_load.h"
CFLAGS = ("-std=c99", "-O2", "-Wall", "-Wextra", "-Werror", "-pedantic")
TAU = 1e-3

#: car3-cmaster-native / floor-cmaster-native: at most (issue 19, item 4)
GOAL = 3.0


@dataclass
class System:
    """One coupled system for the C master: FMUs in stepping order, start values, Real
    connections, driven inputs, outputs read each step and outputs printed at the end."""
    name: str
    fmus: dict                                        # instance -> .fmu path (stepping order)
    start_values: dict = field(default_factory=dict)  # instance -> {variable: value}
    connections: list = field(default_factory=list)   # (src, src var, dst, dst var)
    drives: list = field(default_factory=list)        # (instance, input, amplitude)
    reads: list = field(default_factory=list)         # (instance, output)
    results: list = field(default_factory=list)       # (instance, output)
    window: tuple = None          # (t0, t1): sup |read| over t_i in [t0, t1] (a study run)
    record_every: int = 0         # record the reads every this many steps (and the last)
    stop: tuple = None            # per read: stop at a recorded point where |value| > limit


class Result(NamedTuple):
    """What the C master reports for one system."""
    us_per_step: float
    setup_ms: float
    results: list                 # the ``results`` outputs after the last step
    steps_done: int = 0           # study runs: the steps taken (fewer if stopped or failed)
    stopped: bool = False
    failed: bool = False
    sup: list = None              # sup |read| over the window
    rows: object = None           # numpy array (points, reads) of the record


def compile_master(out_dir):
    """Compile ``cmaster.c`` into ``out_dir`` with zig for this machine (the native FMUs'
    compiler: no system compiler needed); return the executable's path.

    Raises
    ------
    hosm.builder.platforms.PlatformError
        zig missing, this machine not a POSIX host, or the compile failed (zig's output).
    """
    from hosm.builder import platforms
    from hosm.builder.native import fmi_headers_dir
    host = platforms.host()
    if not available():
        raise platforms.PlatformError(f"the C master dlopens the FMUs: expected a POSIX host "
                                      f"(Linux or macOS), got {host.description}")
    exe = Path(out_dir) / "cmaster"
    cmd = [str(platforms.zig()), "cc", "-target", host.zig_target, *CFLAGS, "-I", str(HERE),
           "-I", str(fmi_headers_dir()), "-o", str(exe), str(SOURCE), "-ldl", "-lm"]
    proc = subprocess.run(cmd, capture_output=True, text=True, env=platforms.zig_env())
    if proc.returncode != 0:
        raise platforms.PlatformError(f"{' '.join(cmd)} failed:\n{proc.stderr}")
    return exe


def _fmu_info(path, workdir, extracted):
    """(fmu line tail, {name: vr}, {name: type}) of the FMU ``path``, extracted into
    ``workdir`` once per path and ``extracted`` dict (a process-wide one for repeated runs)."""
    from fmpy import extract, read_model_description
    path = str(path)
    if path not in extracted:
        md = read_model_description(path)
        unzip = Path(extract(path, unzipdir=tempfile.mkdtemp(dir=workdir)))
        so = unzip / "binaries" / "linux64" / f"{md.coSimulation.modelIdentifier}.so"
        extracted[path] = (f"{so} {md.guid} {(unzip / 'resources').as_uri()}",
                           {v.name: v.valueReference for v in md.modelVariables},
                           {v.name: v.type for v in md.modelVariables})
    return extracted[path]


def _spec(system, workdir, extracted, record_dir):
    """The directive lines of ``system`` (see cmaster.c); its record goes to ``record_dir``."""
    lines = [f"system {system.name}"]
    vrs, types = {}, {}
    for inst, path in system.fmus.items():
        tail, vrs[inst], types[inst] = _fmu_info(path, workdir, extracted)
        lines.append(f"fmu {inst} {tail}")
    for inst, values in system.start_values.items():
        for var, value in values.items():
            kind = types[inst][var].lower()
            lines.append(f"{kind} {inst} {vrs[inst][var]} {float(value)!r}")
    for s, sv, d, dv in system.connections:
        lines.append(f"connect {s} {vrs[s][sv]} {d} {vrs[d][dv]}")
    lines += [f"drive {i} {vrs[i][v]} {a!r}" for i, v, a in system.drives]
    lines += [f"read {i} {vrs[i][v]}" for i, v in system.reads]
    lines += [f"result {i} {vrs[i][v]}" for i, v in system.results]
    if system.window is not None:
        lines.append(f"window {float(system.window[0])!r} {float(system.window[1])!r}")
    if system.record_every:
        lines.append(f"record {Path(record_dir) / (system.name + '.rec')} "
                     f"{int(system.record_every)}")
    if system.stop is not None:
        lines.append("stop " + " ".join(repr(float(v)) for v in system.stop))
    return lines


def run(systems, steps, repeats=5, tau=TAU, tool=None, exe=None, cache=None):
    """Run ``systems`` (taking turns over ``repeats``) under the C master.

    Returns {name: :class:`Result`}; ``tool`` (a list, e.g. ``["valgrind",
    "--tool=callgrind", ...]``) prefixes the command; ``exe`` is a compiled master
    (:func:`compile_master`), compiled here if None; ``cache`` (a dict and a folder that
    outlive the call, for many runs) keeps the extracted FMUs: ``(dict, folder)``."""
    with tempfile.TemporaryDirectory(prefix="hosm_cmaster_") as work:
        exe = exe or compile_master(work)
        extracted, fmu_dir = cache if cache is not None else ({}, work)
        lines = []
        for s in systems:
            lines += _spec(s, fmu_dir, extracted, work)
        lines.append(f"run {tau!r} {int(steps)} {int(repeats)}")
        proc = subprocess.run([*(tool or []), str(exe)], input="\n".join(lines) + "\n",
                              capture_output=True, text=True)
        if proc.returncode != 0:
            raise RuntimeError(f"cmaster failed ({proc.returncode}): {proc.stderr.strip()}")
        out = {}
        for line in proc.stdout.splitlines():
            name, us, setup, *res = line.split()
            if us == "monitor":
                import numpy as np
                system = next(x for x in systems if x.name == name)
                done, (stopped, failed, *sup) = setup, res
                rows = None
                if system.record_every:
                    rows = np.fromfile(Path(work) / (name + ".rec"), dtype=float)
                    rows = rows.reshape(-1, len(system.reads))
                out[name] = out[name]._replace(
                    steps_done=int(done), stopped=stopped == "1", failed=failed == "1",
                    sup=[float.fromhex(v) for v in sup], rows=rows)
            else:
                out[name] = Result(float(us), float(setup), [float.fromhex(v) for v in res])
    return out


def _native_fmus(build_dir, build):
    """model -> the native .fmu of ``build_dir``, built first if missing or stale (``build``
    False: as found, e.g. another checkout's FMUs for a before/after figure)."""
    from hosm.backends import ensure, fmu_dir
    if build:
        return ensure(build_dir, "native", quiet=True)
    return {p.stem: p for p in fmu_dir(build_dir, "native").glob("*.fmu")}


def car3_system(build_dir=None, name="car3-cmaster-native", build=True, scenario="car3",
                sets=()):
    """Scenario car3 (or another car scenario, with ``NAME=VALUE`` overrides ``sets``) on the
    native FMUs, its order and parameters; prints the last sigma, sigma', sigma'',
    sigma''' and u."""
    from hosm import scenario as sc
    s = sc.load(scenario).with_overrides(sets=list(sets))
    models = _native_fmus(build_dir, build)
    fmus = {inst: models[model] for inst, model in s.models.items()}
    conns = [tuple(c) for c in s.connections]
    return System(name, {inst: fmus[inst] for inst in s.order}, s.parameters, conns,
                  results=[("plant", v) for v in ("sigma", "sigma_d1", "sigma_d2",
                                                  "sigma_d3")] + [("controller", "u")])


def floor_system(build_dir=None, name="floor-cmaster-native", build=True):
    """Two native TrivialFloor FMUs in a ring (a.y -> b.u, b.y -> a.u)."""
    floor = _native_fmus(build_dir, build)["TrivialFloor"]
    return System(name, {"a": floor, "b": floor},
                  connections=[("a", "y", "b", "u"), ("b", "y", "a", "u")],
                  results=[("a", "y")])


def available():
    """The C master runs on a POSIX host (dlopen); zig, the FMI headers (fmpy's) and the
    sources come with the package."""
    return os.name == "posix"


def rows(build_dir=None, steps=200_000, repeats=5):
    """{row: (us per step, setup ms)} of ``car3-cmaster-native`` and
    ``floor-cmaster-native``, measured in one run of the C master."""
    res = run([car3_system(build_dir), floor_system(build_dir)], steps, repeats)
    return {k: v[:2] for k, v in res.items()}


def single_fmu_us(fmu_path, inp, out, steps=2_000_000, repeats=1):
    """us per step of one FMU under the C master: setReal of ``inp`` (0.01 sin t) +
    doStep + getReal of ``out``, default parameters."""
    s = System("fmu", {"c": fmu_path}, drives=[("c", inp, 0.01)], reads=[("c", out)])
    return run([s], steps, repeats)["fmu"][0]


def main(argv=None):
    ap = argparse.ArgumentParser(prog="python -m hosm.cmaster", description=__doc__
                                 .split("\n")[0])
    ap.add_argument("--build-dir")
    ap.add_argument("--steps", type=int, default=200_000)
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--no-build", action="store_true", help="take the native FMUs of "
                    "<build-dir>/native as they are (another checkout's, for before/after)")
    ap.add_argument("--other", help="also run another checkout's native FMUs, as found in "
                    "OTHER/native, in the same run (rows suffixed @other)")
    args = ap.parse_args(argv)
    build = not args.no_build
    systems = [car3_system(args.build_dir, build=build),
               floor_system(args.build_dir, build=build)]
    if args.other:
        systems += [car3_system(args.other, "car3-cmaster-native@other", build=False),
                    floor_system(args.other, "floor-cmaster-native@other", build=False)]
    res = run(systems, args.steps, args.repeats)
    print(f"C master, tau = {TAU:g} s, {args.steps} steps, best of {args.repeats} "
          "(the systems take turns)")
    for name, (us, setup, values, *_) in res.items():
        print(f"{name:<28} {us:8.3f} us/step  setup {setup:7.3f} ms  last "
              + " ".join(f"{v:.6g}" for v in values))
    for tag in ("", "@other") if args.other else ("",):
        ratio = res["car3-cmaster-native" + tag][0] / res["floor-cmaster-native" + tag][0]
        print(f"ratio car3-cmaster-native{tag}/floor-cmaster-native{tag} {ratio:.2f}  "
              f"(goal <= {GOAL:g}: {'met' if ratio <= GOAL else 'NOT met'})")
    return 0

