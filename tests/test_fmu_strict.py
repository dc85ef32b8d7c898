"""The built FMUs as strict FMI 2.0 citizens, through fmpy with logging on (integration tier).

* Each misuse case of ``tests/helpers/fmu_misuse.py`` fails, logs one line at fmi2Error naming the call
  and what is wrong, and leaves the instance in the error state (outputs NaN).
* doStep's time check admits the time a master computes (float accumulation, integer
  nanoseconds, ``t0 + k h``) over 1e7 steps, and rejects a skipped or repeated point.
* A serialized FMU state continues bitwise like the state it was made from, in the same
  instance and in an instance of another extraction of the FMU.
* No failure path crashes the host: every case, and every case of the shared reproducer
  ``tests/repro/fmi_abuse.py`` (an unchanged copy of ``shared/repro/fmi_abuse.py``), runs
  :data:`CRASH_RUNS` times in a fresh process that exits without fmi2FreeInstance. The same
  command with ``-n 50`` is the soak (``PYTHONPATH=tests python -m helpers.fmu_misuse soak
  build -n 50 --repro tests/repro/fmi_abuse.py``).

pythonfmu 0.7.0 cannot return fmi2Error from Python (see ``fmu_src/hosm_fmu_machine.py``): each
rejected call returns fmi2Fatal, the closest status it allows, with the reason logged at fmi2Error.
"""
import math
import sys
from pathlib import Path

import numpy as np
import pytest

from helpers.fmu_cases import ADAPTER_MODELS, CASES as RUN_CASES
from fmu_src import hosm_fmu_adapter as adapter
from hosm import models

from helpers import fmu_misuse

pytestmark = pytest.mark.fmus

REPRO = Path(__file__).resolve().parent / "repro" / "fmi_abuse.py"
#: fresh processes per failure path in this test (the soak command runs 50)
CRASH_RUNS = 3


@pytest.fixture(scope="module")
def unzipped(fmu_dir, tmp_path_factory):
    """Each model's FMU extracted once: model name -> folder."""
    root = fmu_misuse.extract_all(fmu_dir, tmp_path_factory.mktemp("unzipped"))
    return {p.name: p for p in root.iterdir()}


def _free(*units):
    for u in units:
        if u is not None:
            u.fmu.freeInstance()


# --- misuse: one case per forbidden call -----------------------------------------------------

@pytest.mark.parametrize("case", sorted(fmu_misuse.CASES))
def test_misuse_fails_with_one_logged_line(unzipped, case):
    model, _, call, expected = fmu_misuse.CASES[case]
    fmu_misuse.LOG.clear()
    u, exc = fmu_misuse.run_case(unzipped, case)
    try:
        assert exc is not None, f"{case}: the forbidden call returned fmi2OK"
        assert f"status {fmu_misuse.FATAL} (fatal)" in str(exc)
        lines = u.errors()
        # one line per failed call (the "after_failure" cases fail one call on purpose first)
        assert len(lines) == (2 if case.endswith("after_failure") else 1), lines
        line = lines[-1]
        assert "\n" not in line
        assert line.startswith(f"{model} 'c': {call}")
        assert f"{call} failed: " in line or f"{call} at t = " in line
        assert expected in line
        # the error state: values can be read, and none looks valid
        first_output = models.component(model).OUTPUTS[0]
        assert math.isnan(u.get(first_output))
        assert len(u.errors()) == len(lines)  # reading in the error state is allowed
        with pytest.raises(Exception, match="fatal"):
            u.fmu.doStep(0.0, 1e-3)
        assert "called in state error" in u.errors()[-1]
    finally:
        _free(u, getattr(u, "keep", None))


def test_reset_after_a_failure_starts_again(unzipped):
    fmu_misuse.LOG.clear()
    u, exc = fmu_misuse.run_case(unzipped, "zero_step")
    try:
        assert exc is not None
        u.fmu.reset()
        u.init()
        u.set(sigma=1.0)
        u.fmu.doStep(0.0, 1e-3)
        assert u.get("u") == -1.0  # -alpha sign(sigma) at the defaults
    finally:
        _free(u)


def test_a_state_saved_before_a_failure_restores_the_run(unzipped):
    fmu_misuse.LOG.clear()
    u = fmu_misuse.Unit(unzipped["HosmController"])
    try:
        u.init()
        u.set(sigma=0.5)
        u.fmu.doStep(0.0, 1e-3)
        saved = u.fmu.getFMUstate()
        u.fmu.doStep(1e-3, 1e-3)
        expected = (u.get("u"), u.get("phi"))
        with pytest.raises(Exception, match="fatal"):
            u.fmu.doStep(5.0, 1e-3)
        assert math.isnan(u.get("u"))
        u.fmu.setFMUstate(saved)
        u.fmu.doStep(1e-3, 1e-3)
        assert (u.get("u"), u.get("phi")) == expected
    finally:
        _free(u)


# --- doStep's time check --------------------------------------------------------------------

N_STEPS = 10_000_000


def _max_ratio(t, h):
    """max over the run of |t_k - (t_(k-1) + h_(k-1))| / (|t_(k-1)| + |h_(k-1)|), and the check."""
    prev, step = t[:-1], h[:-1] if np.ndim(h) else h
    ok = adapter.communication_point_ok(t[1:], prev, step)
    ratio = np.abs(t[1:] - (prev + step)) / (np.abs(prev) + np.abs(step))
    return float(ratio.max()), bool(np.all(ok))


@pytest.mark.parametrize("h", [1e-3, 1e-4, 0.1])
def test_master_time_over_1e7_steps_is_accepted(h):
    """1e7 steps of h from t = 0: float accumulation ``t += h`` (Ecos, fmpy's SSP runner),
    integer nanoseconds ``k h_ns / 1e9`` (libcosim) and ``t0 + k h`` (the project's master)."""
    eps = sys.float_info.epsilon
    # np.cumsum adds in order, as a master's ``t += h`` does (checked on the first 1e5 steps)
    accumulated = np.concatenate(([0.0], np.cumsum(np.full(N_STEPS, h))))
    t = 0.0
    for k in range(1, 100_001):
        t += h
        assert accumulated[k] == t
    h_ns = round(h * 1e9)
    nanoseconds = (np.arange(N_STEPS + 1, dtype=np.int64) * h_ns) / 1e9
    multiplied = np.arange(N_STEPS + 1) * h
    for name, times, step in [("accumulated", accumulated, h),
                              ("nanoseconds", nanoseconds, h_ns / 1e9),
                              ("t0 + k h", multiplied, h)]:
        ratio, ok = _max_ratio(times, step)
        assert ok, f"{name}: rejected (max ratio {ratio / eps:.1f} eps)"
        assert ratio <= adapter.TIME_RTOL / 8, f"{name}: {ratio / eps:.1f} eps leaves < 8x margin"
    # a skipped step, a repeated point and a shift of 1e-9 s at the end of the horizon fail
    t_end, t_last = accumulated[-1], accumulated[-2]
    assert adapter.communication_point_ok(t_end, t_last, h)
    assert not adapter.communication_point_ok(t_end + h, t_last, h)
    assert not adapter.communication_point_ok(t_last, t_last, h)
    assert not adapter.communication_point_ok(t_end + 1e-9 * max(1.0, t_end / 1e3), t_last, h)
    assert not adapter.communication_point_ok(math.nan, t_last, h)


@pytest.mark.parametrize("kind", ["accumulated", "nanoseconds"])
def test_the_fmu_accepts_master_time_far_from_zero(unzipped, kind):
    """20000 steps of 1e-4 s from t = 1e4 s (where one rounding of t is 1.8e-12 s), through fmpy."""
    fmu_misuse.LOG.clear()
    u = fmu_misuse.Unit(unzipped["HosmController"])
    h_ns, start_ns, n = 100_000, 10 ** 13, 20_000
    h = h_ns / 1e9
    t = start_ns / 1e9
    try:
        u.fmu.setupExperiment(startTime=t)
        u.fmu.enterInitializationMode()
        u.fmu.exitInitializationMode()
        u.set(sigma=0.25)
        for k in range(n):
            u.fmu.doStep(t, h)
            t = t + h if kind == "accumulated" else (start_ns + (k + 1) * h_ns) / 1e9
        assert u.errors() == []
        assert u.get("u") == -1.0
    finally:
        _free(u)


# --- FMU state to bytes and back --------------------------------------------------------------

@pytest.mark.parametrize("model", ADAPTER_MODELS)
def test_serialized_state_continues_bitwise(fmu_dir, unzipped, tmp_path, model):
    params, input_name, signal = RUN_CASES[model]
    h = 2.0 ** -7

    def run(unit, k0, k1):
        rows = []
        for k in range(k0, k1):
            unit.set(**{input_name: signal(k * h)})
            unit.fmu.doStep(k * h, h)
            rows.append(unit.fmu.getReal([unit.vr[o] for o in models.component(model).OUTPUTS]))
        return rows

    fmu_misuse.LOG.clear()
    u = fmu_misuse.Unit(unzipped[model])
    other = None
    try:
        u.init(**params)
        run(u, 0, 40)
        raw = u.fmu.serializeFMUstate(u.fmu.getFMUstate())
        assert raw[:8] == b"HOSMFMUS" and raw[12:12 + len(model)] == model.encode()
        first = run(u, 40, 80)
        u.fmu.setFMUstate(u.fmu.deSerializeFMUstate(raw))
        again = run(u, 40, 80)
        # another extraction of the FMU: its bundled hosm_core has another private module name
        copy_dir = fmu_misuse.extract_all(fmu_dir, tmp_path)
        other = fmu_misuse.Unit(copy_dir / model, name="c2")
        other.init(**params)
        other.fmu.setFMUstate(other.fmu.deSerializeFMUstate(raw))
        elsewhere = run(other, 40, 80)
        assert first == again == elsewhere
        assert u.errors() == [] and other.errors() == []
    finally:
        _free(u, other)


# --- no crash of the host ------------------------------------------------------------------

def test_no_failure_path_crashes_a_host_that_exits_without_freeing(fmu_dir, unzipped):
    root = Path(unzipped["HosmController"]).parent
    rows = fmu_misuse.soak(fmu_dir, CRASH_RUNS, jobs=2, repro=REPRO, unzip_root=root)
    bad = [r for r in rows if r["crashes"]]
    assert not bad, bad
    assert len(rows) == len(fmu_misuse.CASES) + 20
    assert all(r["runs"] == CRASH_RUNS for r in rows)
    for name, (_, _, _, expected) in fmu_misuse.CASES.items():
        line = next(r["line"] for r in rows if r["case"] == name)
        assert line.startswith(f"{name}: raised | ") and expected in line, line
