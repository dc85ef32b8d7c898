"""Tests of the differentiators' known input (issue 28, phase 1; docs/design/known-input.md).

What is asserted:

- with ``w = 0`` every double is the one of the code before the known input existed: the
  default path over 30 long random runs (every scheme, orders 1..7, filtering orders 0..3,
  noise, variable steps) hashes to the digest recorded with hosm_core at commit 8c1ca24, and a
  differentiator that takes a known input, fed ``w = 0``, gives the same arrays bit for bit;
- the equations: the explicit step adds the zero-order hold ``w tau^(m-i)/(m-i)!``; the
  implicit step satisfies its equations with ``w`` in the last one; the weights are the
  B-spline and Newton terms;
- the separation identity: with ``f = K + g``, ``K`` known (a switching input, every degree),
  the Taylor and implicit schemes give the estimates of ``g`` alone plus ``K``'s derivatives,
  to round-off; and the sampling law ``tau^(n+1-i)`` with ``L`` bounding ``g`` only;
- misuse fails loudly (estimate twice, hold without a sample, ``w`` without a known input,
  NaN), states round-trip bit for bit;
- the C twin (fmu_src/native/hosm_differentiator.c through tests/native/known_check.c) equals
  Python bit for bit over random orders, schemes, gains, degrees, signals and inputs;
- the study's figures (hosm.studies.known_input) at the larger paper taus: the chosen variants
  within 1.5x of the exact-derivative loop, car3 within 3x with g_n off by 25 %, and the
  margin that hosm tune --input-gain quotes.
"""
import hashlib
import math
import random
import shutil
import struct
import subprocess
from fractions import Fraction
from pathlib import Path

import numpy as np
import pytest

from hosm import scenario as sc
from hosm.studies import known_input as study
from hosm.studies.differentiators import SLOPE_TAUS, sine
from hosm_core.differentiators import (
    DEFAULT_GAINS,
    EULER,
    IMPLICIT,
    TAYLOR,
    RobustExactDifferentiator,
    implicit_step,
    known_input_weights,
    nonrecursive_step,
    zoh_weights,
)
from hosm_core.errors import MeasurementError, ParameterError, SimulationError
from hosm_core.filtering import FilteringDifferentiator, make_differentiator
from hosm_core.gains import nonrecursive_gains
from hosm_core.powers import ipow
from hosm_core.zoh import chain_step

REPO = Path(__file__).resolve().parents[1]
ULP = 2.0**-52


# --------------------------------------------------------------------------- w = 0


def _runs(count=30, steps=1000):
    """(label, differentiator factory, samples, taus): long random runs over every scheme,
    order and filtering order (the factory takes ``input_degree``)."""
    for seed in range(count):
        rng = random.Random(seed)
        nf = rng.choice((0, 0, 1, 2, 3))
        n = rng.randint(1, 7 if nf == 0 else 7 - 0)
        disc = rng.randint(0, 2)
        lip = math.exp(rng.uniform(math.log(0.1), math.log(1e4)))
        tau = math.exp(rng.uniform(math.log(1e-4), math.log(5e-2)))
        if disc == 2 and lip * tau ** (n + nf + 1) < 1e-290:
            tau = 1e-2

        def make(degree=None, n=n, nf=nf, disc=disc, lip=lip):
            if nf == 0:
                return RobustExactDifferentiator(n, lip, disc, input_degree=degree)
            return FilteringDifferentiator(n, lip, nf, disc, input_degree=degree)
        amps = [rng.uniform(-2, 2) for _ in range(3)]
        freqs = [rng.uniform(0.1, 5) for _ in range(3)]
        noise = rng.choice((0.0, 1e-3, 0.1))
        variable = rng.random() < 0.3 and disc != 2
        t = 0.0
        samples, taus = [], []
        for _ in range(steps):
            h = tau * (1 + 0.5 * rng.random()) if variable else tau
            samples.append(sum(a * math.sin(w * t) for a, w in zip(amps, freqs))
                           + noise * rng.uniform(-1, 1))
            taus.append(h)
            t += h
        yield f"seed {seed}: nf={nf} n={n} disc={disc}", make, samples, taus, n


#: sha256 of the estimates and final states of :func:`_runs` (default differentiators, fed
#: with ``update(f, tau)``) computed with hosm_core at commit 8c1ca24, before the known input
#: (glibc's libm: the roots are sqrt and cbrt)
REFERENCE_DIGEST = "6420e1051ed87025801dd3cdb7561ef65ce5e32eac5735e573f16494160f3839"


def test_default_path_gives_the_doubles_from_before_the_known_input():
    h = hashlib.sha256()
    for _, make, samples, taus, _ in _runs():
        d = make()
        for f, tau in zip(samples, taus):
            out = d.update(f, tau)
            h.update(struct.pack(f"{len(out)}d", *out))
        h.update(d.state.tobytes())
    assert h.hexdigest() == REFERENCE_DIGEST


def _bits(values):
    return struct.pack(f"{len(values)}d", *values)


def test_zero_input_gives_the_same_arrays_as_no_input():
    """Every degree m = 1..n+1, fed w = 0 through update, advance, and estimate + hold: the
    estimates bit for bit those without a known input, and the same z in the state."""
    for label, make, samples, taus, n in _runs(count=8):
        plain = make()
        ref = [_bits(plain.update(f, tau)) for f, tau in zip(samples, taus)]
        for degree, how in ((n + 1, "update"), (n, "advance"), (1, "split")):
            d = make(degree)
            got = []
            for f, tau in zip(samples, taus):
                if how == "update":
                    got.append(_bits(d.update(f, tau, 0.0)))
                elif how == "advance":
                    got.append(_bits(d.advance(f, tau, 0.0)))
                else:
                    got.append(_bits(d.estimate(f, tau)))
                    d.hold(0.0)
            assert got == ref, (label, degree, how)
            size = plain.state.size - 1
            assert d.state[:size].tobytes() == plain.state[:size].tobytes(), (label, degree)


# --------------------------------------------------------------------------- equations


def test_zoh_weights_and_the_explicit_step():
    """w adds w tau^(m-i)/(m-i)! to z_i (i <= min(m, n)), after the step without input."""
    rng = random.Random(3)
    for n in range(1, 8):
        lip, tau = 3.0, 0.01
        k = nonrecursive_gains(DEFAULT_GAINS[n], lip)
        z = [rng.uniform(-1, 1) for _ in range(n + 1)]
        c = [tau**j / math.factorial(j) for j in range(n + 1)]
        base = nonrecursive_step(z, 0.3, tau, k, c)
        for m in range(1, n + 2):
            b = zoh_weights(tau, m, n)
            assert len(b) == min(m, n) + 1
            assert b == tuple(ipow(tau, m - i) / math.factorial(m - i) for i in range(len(b)))
            new = nonrecursive_step(z, 0.3, tau, k, c, 7.0, b)
            for i in range(n + 1):
                added = 7.0 * b[i] if i < len(b) else 0.0
                assert new[i] == base[i] + added
        assert nonrecursive_step(z, 0.3, tau, k, c, 7.0) == \
            nonrecursive_step(z, 0.3, tau, k, c, 7.0, zoh_weights(tau, n + 1, n))


@pytest.mark.parametrize("n", [1, 3, 6])
@pytest.mark.parametrize("offset", [0.3, -0.02, 1e-9])
def test_implicit_step_with_w_satisfies_its_equations(n, offset):
    """z_n(k) = z_n(k-1) + h w - h k_n s and z_i(k) = z_i(k-1) + h z_(i+1)(k) - h k_i
    |e|^((n-i)/(n+1)) s with s = sign(e), or |s| <= 1 at e = 0; w in the prediction only
    (dead zone: offset 1e-9 against lt_0 L h^(n+1) = 2.2e-(n+1) with w h^(n+1) added)."""
    lip, h, f, w = 2.0, 0.1, 0.4, 5.0
    z = [f + offset] + [0.1 * j for j in range(1, n + 1)]
    new = implicit_step(z, f, h, DEFAULT_GAINS[n], lip, w)
    k = nonrecursive_gains(DEFAULT_GAINS[n], lip)
    e = new[0] - f
    if abs(e) < 1e-12:
        s = (z[n] + h * w - new[n]) / (h * k[n])
        assert abs(s) <= 1.0 + 1e-12
    else:
        s = math.copysign(1.0, e)
        assert new[n] == pytest.approx(z[n] + h * w - h * k[n] * s, rel=1e-12, abs=1e-12)
    for i in range(n):
        rhs = z[i] + h * new[i + 1] - h * k[i] * abs(e) ** ((n - i) / (n + 1)) * s
        assert new[i] == pytest.approx(rhs, rel=1e-10, abs=1e-12)
    shifted = list(z)
    shifted[n] = z[n] + h * w  # w is z_n(k-1) + h w in the solve
    assert implicit_step(shifted, f, h, DEFAULT_GAINS[n], lip) == new


def _newton_column(j):
    """A_ij = i! c(j, i) / j!, i = 0..j, from the coefficients of s (s+1) ... (s+j-1)."""
    poly = [Fraction(1)]
    for q in range(j):  # times (s + q)
        poly = [(poly[i - 1] if i else 0) + q * (poly[i] if i < len(poly) else 0)
                for i in range(len(poly) + 1)]
    return [math.factorial(i) * poly[i] / math.factorial(j) for i in range(j + 1)]


def test_known_input_weights_are_the_b_spline_and_newton_terms():
    """m = n + 1: beta_j = Eulerian numbers / (n+1)! (the integrals of the cardinal B-spline
    of degree n), sum 1; sum_j gamma_ij = A_(i,n+1), the next term of Newton's formula;
    m <= n: sum beta = sum_j gamma_ij = 0 (a constant held value of f^(m) has no
    (n+1)-th difference and is differentiated exactly); gamma_in = 0."""
    eulerian = {1: (1, 1), 2: (1, 4, 1), 3: (1, 11, 11, 1), 4: (1, 26, 66, 26, 1)}
    for n in range(1, 8):
        a_next = _newton_column(n + 1)
        for m in range(1, n + 2):
            beta, gamma = known_input_weights(n, m)
            assert len(beta) == n + 1 and all(len(row) == n + 1 for row in gamma)
            assert sum(beta) == (1 if m == n + 1 else 0)
            for i in range(n + 1):
                assert sum(gamma[i]) == (a_next[i] if m == n + 1 else 0)
                assert gamma[i][n] == 0
            if m == n + 1 and n in eulerian:
                assert beta == tuple(Fraction(x, math.factorial(n + 1)) for x in eulerian[n])


# --------------------------------------------------------------------------- separation


def _separation(n, degree, disc, tau, horizon=12.0):
    """Estimates on f = K + g with the known input, and on g alone plus K^(i), over the run."""
    steps = int(round(horizon / tau))
    t = np.arange(steps) * tau
    v, k = study.known_signal(tau, steps, degree)
    g = sine(t, 0)
    with_input = RobustExactDifferentiator(n, 1.0, disc, input_degree=degree)
    alone = RobustExactDifferentiator(n, 1.0, disc)
    top = min(degree, n)
    a, b = [], []
    for j in range(steps):
        a.append(with_input.estimate(float(k[j, 0] + g[j]), tau))
        with_input.hold(float(v[j]))
        y = list(alone.update(float(g[j]), tau))
        for i in range(top + 1):
            y[i] += k[j, i]
        b.append(y)
    return t, np.array(a), np.array(b), k


def test_taylor_step_is_the_step_on_the_unknown_part():
    """One Taylor step with the known input equals the step run on x - K with the sample
    f - K_0, plus K after the step (K^(m) = v_old before, v_new over the step; every n and m),
    to 1e-13: the zero-order-hold terms are exactly what folding K into the state adds."""
    rng = random.Random(21)
    tau = 0.02
    for n in range(1, 8):
        k = nonrecursive_gains(DEFAULT_GAINS[n], 3.0)
        c = [tau**j / math.factorial(j) for j in range(n + 1)]
        for m in range(1, n + 2):
            x = [rng.uniform(-1, 1) for _ in range(n + 1)]
            known = [rng.uniform(-1, 1) for _ in range(m)]  # K_0..K_(m-1) at t_k
            v_old, v_new, f = rng.uniform(-9, 9), rng.uniform(-9, 9), rng.uniform(-1, 1)
            dw = v_new if m == n + 1 else v_new - v_old
            got = nonrecursive_step(x, f, tau, k, c, dw, zoh_weights(tau, m, n))
            before = (known + [v_old] + [0.0] * n)[:n + 1]
            after = list(chain_step(known, v_new, tau)) + [v_new] + [0.0] * n
            alone = nonrecursive_step([a - b for a, b in zip(x, before)], f - known[0], tau, k, c)
            want = [a + b for a, b in zip(alone, after)]
            assert got == pytest.approx(want, rel=1e-13, abs=1e-13), (n, m)


@pytest.mark.parametrize("n,degree", [(1, 2), (2, 3), (2, 1), (3, 4), (3, 3), (4, 5), (4, 2),
                                      (5, 6)])
def test_implicit_known_input_is_the_differentiator_of_the_unknown_part(n, degree):
    """f = K + g, K^(m) a switching input (amplitude 20; L = 1 bounds g only): after the
    transient (the start differs: the differentiator takes K's past as constant), the implicit
    estimates are those of g alone plus K's derivatives, to the round-off of the output
    formula (2^(n+4) ulp of the signal over tau^i)."""
    tau = 4e-3 if n <= 3 else 1.6e-2
    t, a, b, k = _separation(n, degree, IMPLICIT, tau)
    late = t >= 8.0
    scale = 1.0 + np.abs(k[:, 0]).max()
    for i in range(n + 1):
        tol = 2.0**(n + 4) * ULP * scale / tau**i
        assert np.max(np.abs(a[late, i] - b[late, i])) <= tol, i


@pytest.mark.parametrize("disc", [TAYLOR, IMPLICIT])
@pytest.mark.parametrize("n", [1, pytest.param(2, marks=pytest.mark.slow),
                               pytest.param(3, marks=pytest.mark.slow)])
def test_sampling_law_with_a_known_input(n, disc):
    """sup |y_i - f^(i)| ~ tau^(n+1-i) within 0.1 (i >= 1 for the implicit scheme, whose y_0
    is f(t_k) to round-off) with a switching known input of amplitude 20 and L = 1 bounding
    only the unknown part, m = n + 1, tau = SLOPE_TAUS[n]. Measured: Taylor 1.99 1.00;
    3.01 2.01 1.00; 4.00 3.00 2.00 0.93; implicit 1.00; 2.00 1.00; 3.00 2.00 1.00."""
    slopes, sups = study.known_sampling_slopes(n, n + 1, disc, SLOPE_TAUS[n])
    first = 1 if disc == IMPLICIT else 0
    for i in range(first, n + 1):
        assert abs(slopes[i] - (n + 1 - i)) < 0.1, (i, slopes, sups)
    if disc == IMPLICIT:
        assert np.all(sups[:, 0] <= 16 * ULP)


# --------------------------------------------------------------------------- misuse, state


@pytest.mark.parametrize("make", [
    lambda: RobustExactDifferentiator(3, 2.0, TAYLOR, input_degree=4),
    lambda: RobustExactDifferentiator(3, 2.0, IMPLICIT, input_degree=3),
    lambda: FilteringDifferentiator(2, 2.0, 1, IMPLICIT, input_degree=3),
])
def test_misuse_fails_loudly(make):
    d = make()
    with pytest.raises(SimulationError, match=r"hold\(w = 1.0\): expected a sample first"):
        d.hold(1.0)
    d.estimate(0.5, 1e-2)
    with pytest.raises(SimulationError, match="expected hold\\(\\) for the previous sample"):
        d.estimate(0.6, 1e-2)
    with pytest.raises(SimulationError, match="state between estimate\\(\\) and hold\\(\\)"):
        _ = d.state
    d.hold(2.0)
    before = d.state.tobytes()
    with pytest.raises(MeasurementError, match="w = nan: expected a finite measurement"):
        d.update(0.5, 1e-2, math.nan)
    assert d.state.tobytes() == before


def test_no_known_input_refuses_a_nonzero_w():
    d = RobustExactDifferentiator(2, 1.0)
    with pytest.raises(ParameterError, match=r"w = 3.0: expected 0 \(this differentiator has "
                                             r"no known input: input_degree = None\)"):
        d.update(0.1, 1e-3, 3.0)
    assert d.update(0.1, 1e-3, 0.0) == (0.1, 0.0, 0.0)


@pytest.mark.parametrize("degree,match", [(5, r"input_degree = 5: expected an integer in 1..4"),
                                          (-1, r"input_degree = -1: expected an integer"),
                                          (2.5, r"input_degree = 2.5: expected an integer")])
def test_bad_input_degree(degree, match):
    with pytest.raises(ParameterError, match=match):
        RobustExactDifferentiator(3, 1.0, input_degree=degree)


@pytest.mark.parametrize("nf", [0, 2])
@pytest.mark.parametrize("disc", [EULER, TAYLOR, IMPLICIT])
@pytest.mark.parametrize("degree", [1, 3])
def test_state_round_trip_continues_bit_for_bit(nf, disc, degree):
    """[z, (tau,) v_0..v_n, flag]: a copy restored from the state continues as the original."""
    a = make_differentiator(2, 5.0, nf, disc, input_degree=degree)
    rng = random.Random(9)
    for k in range(300):
        a.update(math.sin(0.01 * k), 1e-2, rng.choice((-4.0, 4.0)))
    assert a.state.size == 3 + nf + (disc == IMPLICIT) + 3 + 1
    b = make_differentiator(2, 5.0, nf, disc, input_degree=degree)
    b.set_state(a.state)
    for k in range(300, 400):
        w = rng.choice((-4.0, 4.0))
        assert _bits(a.update(math.sin(0.01 * k), 1e-2, w)) == \
            _bits(b.update(math.sin(0.01 * k), 1e-2, w))
    with pytest.raises(ParameterError, match="expected"):
        b.set_state(a.state[:-2])


# --------------------------------------------------------------------------- the C twin


def _c_cases(count=120, steps=700):
    """Random configurations: kind, order, filtering order, scheme, L, degree (0: none),
    step (variable for the explicit schemes), signal with or without noise, and a known
    input that is 0, a switching control or random."""
    for seed in range(count):
        rng = random.Random(1000 + seed)
        nf = rng.choice((0, 0, 1, 2, 3))
        n = rng.randint(1, 7)
        disc = rng.randint(0, 2)
        degree = rng.choice([0] + list(range(1, n + 2)) + [n + 1] * 2)
        lip = math.exp(rng.uniform(math.log(0.5), math.log(1e4)))
        tau = math.exp(rng.uniform(math.log(1e-4), math.log(2e-2)))
        if disc == IMPLICIT and not 1e-300 < lip * tau ** (n + nf + 1):
            tau = 1e-2
        kind = rng.choice(("zero", "switch", "random"))
        amp = rng.uniform(0.1, 50)
        t, rows = 0.0, []
        for _ in range(steps):
            h = tau if disc == IMPLICIT else tau * (1 + 0.3 * rng.random())
            f = math.sin(1.3 * t) + 0.3 * math.cos(5 * t)
            if seed % 3 == 0:
                f += 1e-3 * rng.uniform(-1, 1)
            if degree == 0 or kind == "zero":
                w = 0.0
            elif kind == "switch":
                w = amp * (1.0 if math.sin(7 * t + rng.random()) > 0 else -1.0)
            else:
                w = rng.uniform(-amp, amp)
            rows.append((f, h, w))
            t += h
        yield (nf, n, disc, lip, degree), rows


def _python_lines(cfg, rows, update=False):
    nf, n, disc, lip, degree = cfg
    d = make_differentiator(n, lip, nf, disc, input_degree=degree)
    out = []
    for f, h, w in rows:
        if update:
            y = d.advance(f, h)
        else:
            y = d.estimate(f, h)
            d.hold(w)
        out.append(" ".join(float(v).hex() for v in y))
    return out


def _c_input(cfg, rows, update=False):
    nf, n, disc, lip, degree = cfg
    head = (f"red {n} {disc} {lip.hex()} {degree}" if nf == 0 else
            f"rfd {n} {nf} {disc} {lip.hex()} {degree}")
    steps = [f"update {f.hex()} {h.hex()}" if update else f"step {f.hex()} {h.hex()} {w.hex()}"
             for f, h, w in rows]
    return "\n".join([head] + steps) + "\n"


def _build_known_check(directory, flags):
    """tests/native/known_check.c built with gcc, warnings as errors, no contraction, and
    ``flags``."""
    if shutil.which("gcc") is None:
        pytest.fail("gcc is needed to build tests/native/known_check.c (apt install gcc)")
    exe = directory / "known_check"
    subprocess.run(["gcc", "-std=c99", *flags, "-Wall", "-Wextra", "-Werror", "-pedantic",
                    "-ffp-contract=off", "-I", str(REPO / "fmu_src" / "native"), "-o", str(exe),
                    str(REPO / "tests" / "native" / "known_check.c"), "-lm"], check=True)
    return exe


@pytest.fixture(scope="module")
def known_check(tmp_path_factory):
    """tests/native/known_check.c built with the native FMUs' flags."""
    return _build_known_check(tmp_path_factory.mktemp("known_check"), ["-O2"])


def _c_lines(exe, text):
    out = subprocess.run([str(exe)], input=text, capture_output=True, text=True,
                         check=True).stdout.splitlines()
    assert out[0] == "ok", out[0]
    return [" ".join(float.fromhex(x).hex() for x in line.split()) for line in out[1:]]


@pytest.mark.tools  # gcc
def test_c_twin_bit_for_bit(known_check):
    """hosm_red/hosm_rfd _estimate + _hold against estimate + hold over 120 random
    configurations of 700 steps: the same doubles at every step; every scheme, the standard
    and the filtering differentiator, every degree with w = 0 and w != 0 all occur."""
    seen = set()
    for cfg, rows in _c_cases():
        py = _python_lines(cfg, rows)
        c = _c_lines(known_check, _c_input(cfg, rows))
        assert len(c) == len(py)
        bad = [k for k, (a, b) in enumerate(zip(py, c)) if a != b]
        assert not bad, (cfg, bad[0], py[bad[0]], c[bad[0]])
        nf, n, disc, _, degree = cfg
        nonzero = any(w for _, _, w in rows)
        seen.add((nf > 0, disc, degree == n + 1 if degree else None, nonzero))
    for filtering in (False, True):
        for disc in (EULER, TAYLOR, IMPLICIT):
            assert (filtering, disc, True, True) in seen
            assert (filtering, disc, False, True) in seen  # a degree m <= n
    assert any(key[2] is None for key in seen)  # no known input at all


@pytest.mark.tools  # gcc
def test_c_update_without_input_is_the_python_advance(known_check):
    """hosm_*_update (the call the FMUs make today) equals advance(f, tau) bit for bit."""
    for cfg, rows in list(_c_cases(count=30, steps=500)):
        cfg = cfg[:4] + (0,)
        assert _c_lines(known_check, _c_input(cfg, rows, update=True)) == \
            _python_lines(cfg, rows, update=True), cfg


@pytest.mark.tools  # gcc
def test_c_twin_fails_as_python(known_check):
    """The same message for a bad degree, w without an input, and calls out of turn."""
    text = "red 3 0 0x1p+0 5\n"
    assert subprocess.run([str(known_check)], input=text, capture_output=True, text=True,
                          check=True).stdout.strip() == \
        "ERROR input_degree = 5: expected an integer in 1..4"
    with pytest.raises(ParameterError, match="input_degree = 5: expected an integer in 1..4"):
        RobustExactDifferentiator(3, 1.0, input_degree=5)
    text = "red 2 1 0x1p+0 0\nstep 0x1p-1 0x1p-7 0x1.8p+1\n"
    out = subprocess.run([str(known_check)], input=text, capture_output=True, text=True,
                         check=True).stdout.splitlines()
    with pytest.raises(ParameterError) as err:
        d = RobustExactDifferentiator(2, 1.0, TAYLOR)
        d.estimate(0.5, 2.0**-7)
        d.hold(3.0)
    assert out[1] == f"ERROR {err.value}"


SANITIZERS = ["-O1", "-g", "-fsanitize=address,undefined", "-fno-sanitize-recover=all",
              "-fno-omit-frame-pointer"]


@pytest.mark.tools  # gcc
def test_c_twin_under_sanitizers(tmp_path):
    """The known-input paths of the C twin under AddressSanitizer (leaks on) and
    UndefinedBehaviorSanitizer: no report, and still Python's doubles (24 random
    configurations, the failures of a bad degree and of calls out of turn)."""
    exe = _build_known_check(tmp_path, SANITIZERS)
    env = {"PATH": "/usr/bin:/bin", "ASAN_OPTIONS": "detect_leaks=1:abort_on_error=0",
           "UBSAN_OPTIONS": "print_stacktrace=1"}
    cases = list(_c_cases(count=24, steps=300))
    text = "".join(_c_input(cfg, rows) for cfg, rows in cases)
    text += "red 3 0 0x1p+0 5\nred 2 1 0x1p+0 2\nstep 0x1p-1 0x1p-7 0x1p+0\n"
    proc = subprocess.run([str(exe)], input=text, capture_output=True, text=True, env=env,
                          timeout=600)
    assert proc.returncode == 0 and proc.stderr == "", proc.stderr[-3000:]
    lines = proc.stdout.splitlines()
    at = 0
    for cfg, rows in cases:
        assert lines[at] == "ok", (cfg, lines[at])
        got = [" ".join(float.fromhex(x).hex() for x in line.split())
               for line in lines[at + 1:at + 1 + len(rows)]]
        assert got == _python_lines(cfg, rows), cfg
        at += 1 + len(rows)
    assert lines[at].startswith("ERROR input_degree = 5")
    assert lines[at + 1] == "ok"
    assert [float.fromhex(x) for x in lines[at + 2].split()] == [0.5, 0.0, 0.0]
    assert len(lines) == at + 3


# --------------------------------------------------------------------------- the study


def test_shipped_loop_is_the_study_loop_without_input():
    """The study's loop with g_n = 0 and the scenario's own L and scheme is the shipped
    controller to the bit (chain4-output, tau = 1e-2): the 'no w' rows compare like with
    like."""
    name, tau = "chain4-output", 1e-2
    v = study.Variant("shipped", 0, IMPLICIT, lipschitz=95.31)
    assert study.known_input_sups(name, tau, v, gn=0.0) == \
        study.sups(sc.load(name).with_overrides(tau=tau))


@pytest.mark.parametrize("name,tau", [("chain4-output", 1e-2), ("car3-output", 1e-3)])
def test_chosen_variant_within_goal_of_the_exact_loop(name, tau):
    """Every sup |sigma^(j)| of the chosen variant within 1.5x of the exact-derivative loop at
    the larger paper tau (window and horizon of the scenario). Measured: chain4 n = 4
    filtering n_f = 1 implicit L = 1000: 0.39 0.78 0.97 0.96; car3 n = 2 implicit L = 71.1:
    0.67 1.06 1.22."""
    exact = study.exact_sups(name, tau)
    rs = study.ratios(study.known_input_sups(name, tau, study.CHOSEN[name]), exact)
    assert study.meets(rs, study.GOAL), rs


def test_known_input_beats_the_shipped_loop_on_the_top_estimate():
    """car3-output at tau = 1e-3: the top derivative sigma'' goes from 3.31x (the shipped
    loop) to within 1.5x of exact with the known input (n = 2, implicit, L = 2 L_rule)."""
    name, tau = "car3-output", 1e-3
    exact = study.exact_sups(name, tau)
    shipped = study.shipped_ratios(name, tau, exact)
    known = study.ratios(study.known_input_sups(name, tau, study.CHOSEN[name]), exact)
    assert shipped[2] > 3.0 and known[2] <= study.GOAL, (shipped, known)


@pytest.mark.slow  # car3 runs of 30000 steps
def test_car_gain_off_by_25_percent_within_3x():
    """car3-output at tau = 1e-3, g_n / g = 0.8 and 1.25 with L kept: every ratio <= 3
    (measured 0.71 0.77 1.38 and 1.42 1.36 1.07)."""
    name, tau = "car3-output", 1e-3
    exact = study.exact_sups(name, tau)
    for q, rs in study.robustness_table(name, tau, exact, (0.8, 1.25)):
        assert study.meets(rs, study.ROBUST_GOAL), (q, rs)


@pytest.mark.parametrize("tau", [1e-2, pytest.param(1e-4, marks=pytest.mark.slow)])
def test_chain4_gain_off_by_25_percent_within_3x(tau):
    """chain4-output, the chosen variant (n = 4, filtering n_f = 1, implicit, L = 1000 kept),
    g_n / g = 0.8 and 1.25: every ratio <= 3 (measured at 1e-2: 0.76 0.67 0.83 0.83 and
    0.31 0.47 0.75 0.79; at 1e-4: 1.29 1.48 1.19 1.33 and 2.87 1.94 1.48 1.12). The variant
    chosen before (n = 4, implicit, L = 2 C1 = 20) is lost at 0.8: its L bounds |z^(5)| and not
    the (g - g_n) u' impulses (6.27x on sigma at 1e-2)."""
    name = "chain4-output"
    exact = study.exact_sups(name, tau)
    for q, rs in study.robustness_table(name, tau, exact, (0.8, 1.25)):
        assert study.meets(rs, study.ROBUST_GOAL), (q, rs)
    if tau == 1e-2:
        before = study.ROBUST_CANDIDATES[name][0]
        assert before.gain(name) == 20.0
        rs = study.ratios(study.known_input_sups(name, tau, before, gn=0.8), exact)
        assert rs[0] > 2 * study.ROBUST_GOAL, rs


def test_tune_rule_with_input_gain():
    """hosm tune --input-gain: L_rule = C + max(K_M - g_n, g_n - K_m) alpha (car3: 1.56 +
    1.7 * 20 = 35.56), 0 gives today's rule, a negative gain is refused."""
    from hosm import tuning
    p = tuning.PLANTS["car3"]
    rec = tuning.suggest(p["r"], p["C"], p["Km"], p["KM"], alpha=20.0, input_gain=21.6)
    assert rec["L_rule"] == pytest.approx(1.56 + 1.7 * 20.0, rel=1e-12)
    assert rec["L_rule"] == study.lipschitz_rule("car3-output", 2)
    assert tuning.suggest(3, 1.56, 19.9, 23.3, alpha=20.0, input_gain=0.0)["L_rule"] == \
        tuning.suggest(3, 1.56, 19.9, 23.3, alpha=20.0)["L_rule"] == 1.56 + 23.3 * 20.0
    text = tuning.format_suggestion(rec)
    assert "L_rule      = C + max(K_M - g_n, g_n - K_m) alpha = 35.56" in text
    assert tuning.MEASURED_KNOWN_MARGIN in text
    with pytest.raises(ParameterError, match=r"input_gain = -1.0: expected a finite number >= 0"):
        tuning.suggest(3, 1.56, 19.9, 23.3, alpha=20.0, input_gain=-1.0)


@pytest.mark.slow  # car3 runs of 30000 steps
def test_measured_known_margin_is_what_the_study_measures():
    """The quote of hosm tune --input-gain (MEASURED_KNOWN_MARGIN): car3-output at tau = 1e-3,
    L / L_rule 0.5, 1, 2 within 1.5x of exact; 4 beyond it but within 1.6x; 8 beyond it but
    within 1.9x."""
    name, tau = "car3-output", 1e-3
    exact = study.exact_sups(name, tau)
    rows = study.margin_table(name, tau, exact, (0.5, 1.0, 2.0, 4.0, 8.0))
    for m, _, rs in rows[:3]:
        assert study.meets(rs, study.GOAL), (m, rs)
    for (m, _, rs), within in zip(rows[3:], (1.6, 1.9)):
        assert not study.meets(rs, study.GOAL) and study.meets(rs, within), (m, rs)
