"""hosm_core.powers: which exponent maps to which roots and products, their accuracy, their
errors, and (integration tier) the C twin fmu_src/native/hosm_powers.c bit for bit."""
import math
import random
import subprocess
from decimal import Decimal, getcontext
from pathlib import Path

import pytest

from hosm_core import powers
from hosm_core.powers import cube, ipow, power, power_plan, rpow, square

REPO = Path(__file__).resolve().parent.parent
sqrt, cbrt = math.sqrt, math.cbrt

#: ((num, den), the documented expression) (module docstring of hosm_core.powers): a list,
#: since (1, 6.0) is a case of its own and a dict would merge it into (1, 6) (equal keys)
RULES = [
    ((1, 2), lambda x: sqrt(x)),
    ((1, 3), lambda x: cbrt(x)),
    ((2, 3), lambda x: x / cbrt(x)),
    ((1, 4), lambda x: sqrt(sqrt(x))),
    ((3, 4), lambda x: x / sqrt(sqrt(x))),
    ((1, 6), lambda x: sqrt(cbrt(x))),
    ((5, 6), lambda x: x / sqrt(cbrt(x))),
    ((1, 8), lambda x: sqrt(sqrt(sqrt(x)))),
    ((3, 8), lambda x: sqrt(x) / sqrt(sqrt(sqrt(x)))),
    ((5, 8), lambda x: sqrt(x) * sqrt(sqrt(sqrt(x)))),
    ((7, 8), lambda x: x / sqrt(sqrt(sqrt(x)))),
    ((1, 12), lambda x: sqrt(sqrt(cbrt(x)))),
    ((5, 12), lambda x: sqrt(x) / sqrt(sqrt(cbrt(x)))),
    ((7, 12), lambda x: sqrt(x) * sqrt(sqrt(cbrt(x)))),
    ((3, 2), lambda x: x * sqrt(x)),
    ((5, 3), lambda x: x * (x / cbrt(x))),
    ((2, 6.0), lambda x: cbrt(x)),          # S^((r-i)/p) with p = 6.0: reduced to 1/3
    ((1, 6.0), lambda x: sqrt(cbrt(x))),
    ((6.0, 1), lambda x: (x * x) * ((x * x) * (x * x))),
    ((2, 1), lambda x: x * x),
    ((1, 1), lambda x: x),
    ((0, 1), lambda x: 1.0),
]
EXPONENTS = [e for e, _ in RULES]

#: exponents that stay x ** (num / den): a factor 5 or 7, non-integers, large integers
FALLBACK = [(1, 5), (4, 5), (1, 7), (6, 7), (1, 60), (7, 840), (1, 2.5), (2.5, 1), (65, 1),
            (420.0, 1), (840.0, 1), (1, 24), (-1, 2), (1, 10**10), (10**10, 10**10)]

X = [3e-9, 1e-5, 0.3, 0.5, 1.0, 1.7, 2.0, 10.0, 12345.678, 3.5e7, 1e100]
SPECIAL = [0.0, 1.0, math.inf, math.nan, 5e-324, 1e-310]


def same(a, b):
    return a == b or (a != a and b != b)


def value(f, *args):
    """f(*args), or the text of the OverflowError it raises."""
    try:
        return f(*args)
    except OverflowError as exc:
        return f"OverflowError: {exc}"


@pytest.mark.parametrize("exponent, expression", RULES, ids=[str(e) for e in EXPONENTS])
def test_each_exponent_is_its_documented_expression(exponent, expression):
    num, den = exponent
    for x in X:
        want = value(expression, x)
        if isinstance(want, float) and math.isinf(want):  # the products overflowed
            want = value(lambda v: v ** (num / den), x)
        assert value(rpow, x, num, den) == want, (exponent, x)


@pytest.mark.parametrize("exponent", FALLBACK, ids=str)
def test_other_exponents_are_pow_itself(exponent):
    num, den = exponent
    assert power_plan(num, den) is None
    for x in X:
        assert value(rpow, x, num, den) == value(lambda v: v ** (num / den), x)


def test_plans():
    assert power_plan(1, 2) == (0, 2, 1)
    assert power_plan(2, 3) == (0, 3, 2)
    assert power_plan(4, 6.0) == (0, 3, 2)
    assert power_plan(6.0, 1) == (6, 1, 0)
    assert power_plan(3, 2) == (1, 2, 1)
    assert power_plan(64, 1) == (64, 1, 0) and power_plan(65, 1) is None


@pytest.mark.parametrize("exponent", EXPONENTS + FALLBACK[:6], ids=str)
def test_zero_inf_nan_are_the_values_of_pow(exponent):
    """At 0, inf, NaN (and subnormals) every form gives what x ** y gives, and the function
    of power() gives what rpow() gives."""
    num, den = exponent
    for x in SPECIAL:
        want = x ** (num / den)
        got = rpow(x, num, den)
        if x in (5e-324, 1e-310):  # not special for pow: only finite and >= 0
            assert got >= 0.0 and math.isfinite(got)
        else:
            assert same(got, want), (exponent, x, got, want)
        assert same(power(num, den)(x), got)


def test_integer_powers_are_binary_powering():
    """ipow: the factors x, x^2, x^4, ... multiplied in from the lowest bit up (the
    written-out n <= 6 are the same products)."""
    def loop(x, n):
        base, k, out = x, n, None
        while True:
            if k & 1:
                out = base if out is None else out * base
            k >>= 1
            if not k:
                return out
            base = base * base
    rng = random.Random(3)
    for _ in range(3000):
        x, n = rng.uniform(-3.0, 3.0), rng.randint(1, powers.MAX_MULTIPLY)
        assert ipow(x, n) == loop(x, n)
    assert ipow(math.nan, 0) == 1.0 and ipow(-0.0, 1) == -0.0 and math.copysign(1, ipow(-0.0, 1)) < 0
    assert square(1.7) == ipow(1.7, 2) and cube(-1.7) == ipow(-1.7, 3)
    assert ipow(2.0, 65) == 2.0 ** 65 and ipow(2.0, -3) == 0.125


@pytest.mark.parametrize("call", [lambda: ipow(1e200, 2), lambda: square(-1e200),
                                  lambda: cube(1e110), lambda: ipow(1e50, 7),
                                  lambda: rpow(1e300, 3, 2), lambda: rpow(1e200, 5, 3)],
                         ids=["ipow", "square", "cube", "ipow7", "rpow3/2", "rpow5/3"])
def test_overflow_raises_like_pow(call):
    """A finite x whose power overflows raises Python's OverflowError, as x ** y does."""
    with pytest.raises(OverflowError, match="Numerical result out of range"):
        call()


def _ulps(y, x, num, den):
    getcontext().prec = 60
    exact = Decimal(x) ** (Decimal(num) / Decimal(den))
    return float(abs(Decimal(y) - exact) / Decimal(math.ulp(float(exact))))


#: measured max error in ulp over the sample of the test below (+ a margin of ~25 %)
MAX_ULP = {(1, 2): 0.5, (1, 3): 3.6, (2, 3): 4.7, (1, 4): 1.0, (3, 4): 1.7, (1, 6): 2.5,
           (5, 6): 3.0, (1, 8): 1.1, (7, 8): 1.9, (3, 2): 1.5, (6.0, 1): 4.0}


@pytest.mark.parametrize("exponent", sorted(MAX_ULP, key=str), ids=str)
def test_accuracy_in_ulp(exponent):
    """Against a 60-digit reference on 400 log-uniform x in [e^-40, e^40]: the error
    bounds the module docstring states (sqrt is correctly rounded: 0.5 ulp)."""
    num, den = exponent
    rng = random.Random(11)
    worst = max(_ulps(rpow(x, num, den), x, num, den)
                for x in (math.exp(rng.uniform(-40, 40)) for _ in range(400)))
    assert worst <= MAX_ULP[exponent], worst


# --- the C twin ----------------------------------------------------------------------------

def _cases():
    rng = random.Random(5)
    xs = X + SPECIAL + [1e150, 1e200, 1e300, 1.7976931348623157e308, 2.2250738585072014e-308]
    xs += [math.exp(rng.uniform(-700, 700)) for _ in range(60)]
    exps = EXPONENTS + FALLBACK + [(n, d) for d in range(1, 14) for n in range(0, 27)]
    out = []
    for num, den in exps:
        for x in xs:
            out.append(("rpow", num, den, x))
            out.append(("plan", num, den, x))
    ints = list(range(0, 70)) + [-2]
    for n in ints:
        for x in xs + [-x for x in xs[:12]]:
            out.append(("ipow", n, None, x))
    return out


def _python(op, num, den, x):
    try:
        return ipow(x, num) if op == "ipow" else rpow(x, num, den)
    except (OverflowError, ZeroDivisionError) as exc:
        return f"ERROR {type(exc).__name__}: {exc}"


@pytest.mark.tools  # gcc
def test_c_twin_bit_for_bit(tmp_path):
    """hosm_rpow, hosm_power_plan + hosm_power_apply and hosm_ipow (fmu_src/native/
    hosm_powers.c, built with the native FMUs' flags) against rpow and ipow: every plan, every
    fallback, 0, subnormals, huge values, inf, NaN and the overflow errors: the same doubles
    (or the same error class) on every case."""
    exe = tmp_path / "powers_check"
    subprocess.run(["gcc", "-std=c99", "-O2", "-Wall", "-Wextra", "-Werror", "-pedantic",
                    "-ffp-contract=off", "-I", str(REPO / "fmu_src" / "native"), "-o", str(exe),
                    str(REPO / "tests" / "native" / "powers_check.c"), "-lm"], check=True)
    cases = _cases()
    lines = [f"ipow {a} {float(x).hex()}" if op == "ipow" else
             f"{op} {float(a).hex()} {float(b).hex()} {float(x).hex()}"
             for op, a, b, x in cases]
    out = subprocess.run([str(exe)], input="\n".join(lines) + "\n", capture_output=True,
                         text=True, check=True).stdout.splitlines()
    assert len(out) == len(cases)
    bad = []
    for (op, num, den, x), c_line in zip(cases, out):
        py = _python(op, num, den, x)
        if isinstance(py, str) or c_line.startswith("ERROR"):
            # the same error class ("ERROR OverflowError"); the texts differ by design: the C
            # side names |x| and y, Python's ** says CPython's words (issue 27: no py_repr)
            ok = isinstance(py, str) and py.split(":")[0] == c_line.split(":")[0]
        else:
            c = float.fromhex(c_line)
            ok = same(py, c) and (py != py or math.copysign(1.0, py) == math.copysign(1.0, c))
        if not ok:
            bad.append((op, num, den, x, py, c_line))
    assert not bad, bad[:10]
    assert sum(1 for c in out if c.startswith("ERROR")) > 20  # the overflow paths ran
