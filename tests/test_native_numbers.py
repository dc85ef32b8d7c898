"""The numbers in the native FMUs' messages: ``hosm_num`` (fmu_src/native/hosm_model.h) writes
each double as Python's ``repr`` does, so that the C and the Python backends log the same line
for the same mistake (tests/test_native_equal.py compares the lines word for word)."""

import math
import random
import struct
import subprocess
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parent.parent


def _doubles():
    """Random bit patterns, every power of 2 and its neighbours (where the gap between doubles
    changes and the shortest text can lie above the nearest), round decimals, integers near
    2^53 and 1e16, the switch points of the notation, zeros and subnormals."""
    rng = random.Random(29)
    xs = [0.0, -0.0, 1.0, -1.0, 0.5, 0.55, 0.1, 1e-4, 1e-5, 9.999e-5, 1e15, 1e16,
          9999999999999998.0, 1e22, 5e-324, 2.2250738585072014e-308, 1.7976931348623157e308,
          2.0 ** 53, 2.0 ** 53 + 2.0, 123.456, 2 / 3, 100.0, 99.99]
    xs += [struct.unpack("<d", struct.pack("<Q", rng.getrandbits(64)))[0]
           for _ in range(200000)]
    for e in range(-1074, 1024):
        p = 2.0 ** e
        xs += [p, -p, math.nextafter(p, 0.0), math.nextafter(p, math.inf), 3.0 * p]
    xs += [round(rng.uniform(-1e6, 1e6), rng.randint(0, 8)) for _ in range(50000)]
    xs += [float(rng.randint(-10 ** 17, 10 ** 17)) for _ in range(20000)]
    xs += [rng.random() * 10.0 ** rng.randint(-20, 20) for _ in range(20000)]
    return [x for x in xs if math.isfinite(x)] + [math.inf, -math.inf, math.nan]


@pytest.mark.tools  # gcc
def test_hosm_num_is_pythons_repr(tmp_path):
    """hosm_num built with the FMUs' warnings on (-Wall -Wextra -Werror -pedantic, C99) gives
    repr(x) for every one of about 300000 doubles, nan and the infinities included."""
    exe = tmp_path / "num_check"
    subprocess.run(["gcc", "-std=c99", "-O2", "-Wall", "-Wextra", "-Werror", "-pedantic",
                    "-I", str(REPO / "fmu_src" / "native"), "-o", str(exe),
                    str(REPO / "tests" / "native" / "num_check.c"), "-lm"], check=True)
    xs = _doubles()
    out = subprocess.run([str(exe)], input="".join(f"{x.hex()}\n" for x in xs),
                         capture_output=True, text=True, check=True).stdout.splitlines()
    assert len(out) == len(xs)
    wrong = [(x, repr(x), c) for x, c in zip(xs, out) if c != repr(x)]
    assert not wrong, (len(wrong), wrong[:10])
    assert len(xs) > 250000
