"""Instructions per call of the C implicit laws (fmu_src/native/hosm_implicit.c), counted by
callgrind.

    .venv/bin/python -m benchmarks.implicit_instructions

Builds tests/native/implicit_check.c with the native FMUs' flags (gcc -O2, C99, no
contraction), runs each case ``repeat`` 1000 and 3000 times under ``valgrind --tool=callgrind``
and prints the difference of the two totals over the 2000 calls between them (what a run
costs once cancels). The cases are states of the steady regime (each sigma^(j) at 0.3 times
the sampling scale g_n alpha tau^(r-j), alternating in sign) and one far from it, at the
paper's gains. Instruction counts do not depend on the machine's load. For scale:
a whole car3 step under the C master (two FMUs, the explicit nested law r = 3, the car)
takes 2060 instructions (docs/design/accuracy.md).
"""
import re
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

from hosm_core import implicit, laws

REPO = Path(__file__).resolve().parent.parent
SHORT, LONG = 1000, 3000

#: (label, law, r, tau, alpha, g_n, scale of the state in units of g_n alpha tau^(r-j))
CASES = (("car3: nested r = 3, tau = 1e-3", "nested", 3, 1e-3, 20.0, 22.37, 0.3),
         ("chain4: nested r = 4, tau = 1e-2", "nested", 4, 1e-2, 40.0, 1.0, 0.3),
         ("chain4, far from sliding", "nested", 4, 1e-2, 40.0, 1.0, 1e4),
         ("quasi-continuous r = 4, tau = 1e-2", "qc", 4, 1e-2, 40.0, 1.0, 0.3))


def _line(kind, r, tau, alpha, gain, scale):
    law = laws.NESTED if kind == "nested" else laws.QUASI_CONTINUOUS
    d = [scale * (-1.0) ** j * gain * alpha * tau ** (r - j) for j in range(r)]
    head = [r, float(laws.default_p(r)), alpha, tau, gain, 1.0]
    nums = head + list(laws.default_beta(r, law)) + list(implicit.default_reach(r)) + d
    return kind + " " + " ".join(float(x).hex() for x in nums)


def _total(exe, line, n, tmp):
    out = Path(tmp) / f"cg.{n}"
    subprocess.run(["valgrind", "--tool=callgrind", f"--callgrind-out-file={out}", str(exe)],
                   input=f"repeat {n} {line}\n", capture_output=True, text=True, check=True)
    txt = subprocess.run(["callgrind_annotate", str(out)], capture_output=True, text=True,
                         check=True).stdout
    return int(re.search(r"([\d,]+) \(100.0%\)\s+PROGRAM TOTALS", txt).group(1)
               .replace(",", ""))


def main(argv=None):
    for tool in ("gcc", "valgrind", "callgrind_annotate"):
        if shutil.which(tool) is None:
            print(f"benchmarks.implicit_instructions: {tool} not found", file=sys.stderr)
            return 2
    with tempfile.TemporaryDirectory() as tmp:
        exe = Path(tmp) / "implicit_check"
        subprocess.run(["gcc", "-std=c99", "-O2", "-Wall", "-Wextra", "-Werror", "-pedantic",
                        "-ffp-contract=off", "-I", str(REPO / "fmu_src" / "native"), "-o",
                        str(exe), str(REPO / "tests" / "native" / "implicit_check.c"), "-lm"],
                       check=True)
        print("| case | instructions per call |")
        print("|---|---|")
        for label, kind, r, tau, alpha, gain, scale in CASES:
            line = _line(kind, r, tau, alpha, gain, scale)
            per = (_total(exe, line, LONG, tmp) - _total(exe, line, SHORT, tmp)) / (LONG - SHORT)
            print(f"| {label} | {per:.0f} |")
    return 0


if __name__ == "__main__":
    sys.exit(main())
