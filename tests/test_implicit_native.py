"""The C twin of hosm_core.implicit (fmu_src/native/hosm_implicit.c) bit for bit.

tests/native/implicit_check.c is built with the native FMUs' flags (C99, warnings as errors,
no contraction) and once more under AddressSanitizer and UndefinedBehaviorSanitizer; it is fed

- 6000 random single steps of each law (nested r = 1..8, quasi-continuous r = 1..8): states at
  every scale around the sampling scale g alpha tau^(r-j) and far from it, exact zeros, both
  signs of alpha, random tau, g_n, beta, p (nested), reach and relaxation;
- 120 random closed loops of 200 steps: the chain x^(r-k) = u under the implicit law with k
  control integrators, eq. (4) or not, lambda = 1 or not, both laws, against
  :class:`hosm_core.controller.SlidingController` with ``law_discretization = 1``;

and every double it prints (u, phi, the evaluation count, the chain's final state) must equal
Python's exactly (``==`` on the doubles read back from C99 hex).
"""
import random
import subprocess
from pathlib import Path

import pytest

from hosm_core import implicit, laws
from hosm_core.controller import SlidingController
from hosm_core.zoh import chain_step

REPO = Path(__file__).resolve().parent.parent
FLAGS = ["-std=c99", "-Wall", "-Wextra", "-Werror", "-pedantic", "-ffp-contract=off",
         "-I", str(REPO / "fmu_src" / "native")]
SANITIZE = ["-O1", "-g", "-fsanitize=address,undefined", "-fno-sanitize-recover=all",
            "-fno-omit-frame-pointer"]

pytestmark = pytest.mark.tools  # gcc


@pytest.fixture(scope="module", params=["O2", "sanitizers"])
def check_exe(request, tmp_path_factory):
    exe = tmp_path_factory.mktemp("implicit") / f"implicit_check_{request.param}"
    extra = ["-O2"] if request.param == "O2" else SANITIZE
    subprocess.run(["gcc", *FLAGS, *extra, "-o", str(exe),
                    str(REPO / "tests" / "native" / "implicit_check.c"), "-lm"], check=True)
    return exe


def _run(exe, lines):
    out = subprocess.run([str(exe)], input="\n".join(lines) + "\n", capture_output=True,
                         text=True, check=True).stdout.splitlines()
    assert len(out) == len(lines)
    return out


def _hex(values):
    return " ".join(float(v).hex() for v in values)


def _state(rng, r, tau, gain, mag):
    d = []
    for j in range(r):
        kind = rng.randrange(6)
        if kind == 0:
            d.append(0.0)
        else:
            scale = gain * mag * tau ** (r - j) * 10.0 ** rng.uniform(-4, 4)
            d.append(rng.uniform(-1.0, 1.0) * scale)
    return d


def _law_cases(rng, n):
    cases = []
    for _ in range(n):
        kind = rng.choice(("nested", "qc"))
        r = rng.randint(1, 8)
        law = laws.NESTED if kind == "nested" else laws.QUASI_CONTINUOUS
        tau = 10.0 ** rng.uniform(-5, -1)
        gain = 10.0 ** rng.uniform(-1, 2)
        mag = 10.0 ** rng.uniform(-1, 4)
        alpha = mag if rng.random() < 0.5 else -mag
        beta = [b * rng.uniform(0.5, 2.0) for b in laws.default_beta(r, law)]
        p = float(laws.default_p(r)) if rng.random() < 0.7 else float(rng.randint(1, 8))
        reach = (list(implicit.default_reach(r)) if rng.random() < 0.5
                 else [rng.uniform(0.05, 3.0) for _ in range(r - 1)])
        kappa = 1.0 if rng.random() < 0.5 else rng.uniform(0.1, 1.0)
        d = _state(rng, r, tau, gain, mag)
        cases.append((kind, r, p, alpha, tau, gain, kappa, beta, reach, d))
    return cases


def test_single_steps_bit_for_bit(check_exe):
    rng = random.Random(20261224)
    cases = _law_cases(rng, 6000)
    lines = [f"{kind} {_hex([r, p, alpha, tau, gain, kappa])} {_hex(beta)} {_hex(reach)} "
             f"{_hex(d)}" for kind, r, p, alpha, tau, gain, kappa, beta, reach, d in cases]
    out = _run(check_exe, lines)
    bad, saturated, inner = [], 0, 0
    for case, line in zip(cases, out):
        kind, r, p, alpha, tau, gain, kappa, beta, reach, d = case
        if kind == "nested":
            want = implicit.implicit_nested_solve(d, tau, alpha, beta, p, gain, reach, kappa)
            fields = line.split()
            got = (float.fromhex(fields[0]), float.fromhex(fields[1]), int(fields[2]))
        else:
            want = implicit.implicit_qc_law(d, tau, alpha, beta, gain, reach, kappa)
            got = tuple(float.fromhex(f) for f in line.split())
        if got != tuple(want):
            bad.append((case, want, line))
        saturated += abs(want[0]) == abs(alpha)
        inner += abs(want[0]) < abs(alpha)
    assert not bad, bad[:5]
    # both regimes were exercised
    assert saturated > 500 and inner > 1500


def _python_loop(r, law, discrete, k, lam, alpha, gain, kappa, p, tau, steps, beta, reach, x):
    ctrl = SlidingController(r, alpha, law=law, beta=beta, p=p if law == laws.NESTED else None,
                             time_scale=lam, discrete=discrete, control_integrators=k,
                             law_discretization=implicit.IMPLICIT, input_gain=gain,
                             reach=reach, relaxation=kappa)
    x = list(x)
    u = phi = 0.0
    for _ in range(steps):
        d = x + list(ctrl._integrators)
        u, phi = ctrl.step(d, tau)
        x = list(chain_step(x, u, tau))
    return [u, phi] + x


def test_closed_loops_bit_for_bit(check_exe):
    rng = random.Random(7)
    cases, lines = [], []
    for _ in range(120):
        r = rng.randint(1, 7)
        law = rng.choice((laws.NESTED, laws.QUASI_CONTINUOUS))
        discrete = law == laws.NESTED and r >= 2 and rng.random() < 0.5
        k = rng.randint(0, r - 1)
        lam = 1.0 if rng.random() < 0.5 else rng.uniform(0.5, 3.0)
        alpha = rng.choice((1.0, -1.0)) * 10.0 ** rng.uniform(0, 2)
        gain = 10.0 ** rng.uniform(-0.5, 0.5)
        kappa = 1.0 if rng.random() < 0.5 else rng.uniform(0.3, 1.0)
        p = float(laws.default_p(r))
        tau = 10.0 ** rng.uniform(-3, -1.5)
        beta = list(laws.default_beta(r, law))
        reach = list(implicit.default_reach(r))
        x = [rng.uniform(-1, 1) for _ in range(r - k)]
        case = (r, law, discrete, k, lam, alpha, gain, kappa, p, tau, 200, beta, reach, x)
        cases.append(case)
        lines.append(f"loop {_hex([r, law, int(discrete), k, lam, alpha, gain, kappa, p, tau])} "
                     f"{_hex([200])} {_hex(beta)} {_hex(reach)} {_hex(x)}")
    out = _run(check_exe, lines)
    bad = []
    for case, line in zip(cases, out):
        want = _python_loop(*case)
        got = [float.fromhex(f) for f in line.split()]
        if got != want:
            bad.append((case, want, line))
    assert not bad, bad[:3]


def test_default_reach_table(check_exe):
    """HOSM_IMPLICIT_REACH (the FMU's default c_i) holds implicit.default_reach's doubles."""
    out = _run(check_exe, [f"reach {r}" for r in range(1, 9)])
    for r, line in zip(range(1, 9), out):
        assert tuple(float.fromhex(f) for f in line.split()) == implicit.default_reach(r)


def test_reach_of_a_pole(check_exe):
    """hosm_implicit_reach_of_pole equals implicit.reach_of_pole bit for bit: every r = 1..8
    at poles k / 40 (k = 0..39, 1/2 from the table) and 300 random poles in [0, 1)."""
    rng = random.Random(29)
    cases = [(r, k / 40) for r in range(1, 9) for k in range(40)]
    cases += [(rng.randint(1, 8), rng.random()) for _ in range(300)]
    out = _run(check_exe, [f"pole {r} {z.hex()}" for r, z in cases])
    for (r, z), line in zip(cases, out):
        got = tuple(float.fromhex(f) for f in line.split())
        assert got == implicit.reach_of_pole(r, z), (r, z)
