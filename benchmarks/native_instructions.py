"""Instructions per step of car3 and the floor under the C master, counted by callgrind.

    .venv/bin/python -m benchmarks.native_instructions [--build-dir build] [--other DIR]
                                                       [--top 15]

Runs ``hosm/cmaster/cmaster.c`` (:mod:`hosm.cmaster`) under ``valgrind --tool=callgrind``
on car3 (scenario ``car3``, tau = 1e-3, the native FMUs of ``<build-dir>/native``) and on the
floor (two TrivialFloor FMUs), each for 10 000 and 30 000 steps; the instructions per step
are the difference of the two totals over the 20 000 steps between them (what a run costs
once cancels), and so is the table of the functions that take the most of a car3 step.
``--other DIR`` counts another checkout's native FMUs (``DIR/native``, as found) the same
way, for before/after figures. Instruction counts do not depend on the machine's load.
"""
import argparse
import re
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

from hosm import cmaster

SHORT, LONG = 10_000, 30_000


def _annotate(out_file):
    """(total, {function: instructions}) of a callgrind output file."""
    txt = subprocess.run(["callgrind_annotate", "--inclusive=no", str(out_file)],
                         capture_output=True, text=True, check=True).stdout
    total = int(re.search(r"([\d,]+) \(100.0%\)\s+PROGRAM TOTALS", txt).group(1)
                .replace(",", ""))
    funcs = {}
    for line in txt.splitlines():
        m = re.match(r"\s*([\d,]+) \([\s\d.]+%\)\s+(\S.*)$", line)
        if m and "PROGRAM TOTALS" not in line:
            funcs[m.group(2).split(" [")[0]] = int(m.group(1).replace(",", ""))
    return total, funcs


def per_step(system, work):
    """(instructions per step, {function: instructions per step}) of ``system``."""
    counts = {}
    for n in (SHORT, LONG):
        out = Path(work) / f"{system.name}.{n}.callgrind"
        cmaster.run([system], n, 1, tool=["valgrind", "--tool=callgrind",
                                          f"--callgrind-out-file={out}"])
        counts[n] = _annotate(out)
    (t0, f0), (t1, f1) = counts[SHORT], counts[LONG]
    steps = LONG - SHORT
    return (t1 - t0) / steps, {k: (v - f0.get(k, 0)) / steps for k, v in f1.items()}


def main(argv=None):
    ap = argparse.ArgumentParser(prog="python -m benchmarks.native_instructions",
                                 description=__doc__.split("\n")[0])
    ap.add_argument("--build-dir")
    ap.add_argument("--other", help="another checkout's build folder (its native FMUs as found)")
    ap.add_argument("--top", type=int, default=15)
    args = ap.parse_args(argv)
    if shutil.which("valgrind") is None or shutil.which("callgrind_annotate") is None:
        print("needs valgrind (callgrind, callgrind_annotate)", file=sys.stderr)
        return 2
    trees = [("this checkout", args.build_dir, True)]
    if args.other:
        trees.append((args.other, args.other, False))
    with tempfile.TemporaryDirectory(prefix="hosm_callgrind_") as work:
        for label, build_dir, build in trees:
            car, funcs = per_step(cmaster.car3_system(build_dir, build=build), work)
            floor, _ = per_step(cmaster.floor_system(build_dir, build=build), work)
            print(f"{label}: instructions per step under the C master (callgrind, "
                  f"{LONG} - {SHORT} steps): car3 {car:.0f}, floor {floor:.0f}, "
                  f"car3/floor {car / floor:.2f}")
            for name, v in sorted(funcs.items(), key=lambda kv: -kv[1])[:args.top]:
                print(f"  {v:8.1f} {100 * v / car:5.1f} %  {name}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
