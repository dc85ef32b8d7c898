"""Co-simulation through the real FMUs with hosm.master: the paper's rows, equality with the
in-process loop, both orderings, and failures that keep the partial result."""

import numpy as np
import pytest

from hosm import scenario as sc
from hosm.master import FMUError, cosimulate
from hosm.report import within
from hosm_core.errors import ScenarioError

# (scenario, tau): the rows of the paper's table that must be within 3x through the FMUs.
ROWS = [("chain4", 1e-2), ("chain4", 1e-4), ("car4", 1e-4), ("car3", 1e-3)]


@pytest.mark.parametrize("name, tau", ROWS)
def test_paper_rows_through_the_fmus_within_3x(fmu_dir, name, tau):
    """Settings (tau, horizon, window, ICs, discretization) are those of the scenario files:
    chain4 [0, 12] s, window [10, 12]; car4 [0, 20] s, window [15, 20]; car3 [0, 30] s,
    window [25, 30]; Gauss-Seidel with the controller first."""
    s = sc.load(name).with_overrides(tau=tau)
    ours = sc.accuracy(sc.run_fmus(s, fmu_dir), s)
    paper = s.paper_values()
    ratio = [o / p for o, p in zip(ours, paper)]
    assert within(ratio, 3.0), (name, tau, ours, paper, ratio)


@pytest.mark.parametrize("name, tau, stop, ordering", [
    ("chain4", 1e-3, 12.0, "gauss-seidel"), ("chain4", 1e-3, 12.0, "jacobi"),
    ("car3", 1e-3, 15.0, "gauss-seidel"), ("car3", 1e-3, 15.0, "jacobi"),
    ("car4", 1e-3, 15.0, "gauss-seidel"),
])
def test_cosimulation_equals_the_in_process_loop(fmu_dir, name, tau, stop, ordering):
    """Same components, same ordering, same integer step counting: equal to 1e-9 (in fact
    bitwise: the FMUs run the same hosm_core code on the same doubles)."""
    s = sc.load(name).with_overrides(tau=tau, stop=stop,
                                     sets=[f"ordering={ordering}", f"window=0:{stop}"])
    a, b = sc.run_fmus(s, fmu_dir), sc.run_in_process(s)
    assert a.dtype.names == b.dtype.names and len(a) == len(b) == round(stop / tau) + 1
    for f in a.dtype.names:
        assert np.max(np.abs(a[f] - b[f])) <= 1e-9, f


def test_jacobi_is_less_accurate_than_gauss_seidel_on_chain4(fmu_dir):
    """Jacobi delays the control by one step: at tau = 1e-3 every sup|sigma^(j)| is worse."""
    s = sc.load("chain4").with_overrides(tau=1e-3)
    gs = sc.accuracy(sc.run_fmus(s, fmu_dir), s)
    jac = sc.accuracy(sc.run_fmus(s.with_overrides(sets=["ordering=jacobi"]), fmu_dir), s)
    assert all(j > 1.2 * g for g, j in zip(gs, jac)), (gs, jac)


def test_unknown_variable_is_named(fmu_dir):
    s = sc.load("chain4")
    fmus = s.fmus(fmu_dir)
    with pytest.raises(ScenarioError, match=r"unknown variable 'plant\.sigmaa' \(connection "
                                            r"source\) in FMU IntegratorChain: did you mean "
                                            r"'sigma'\? expected one of sigma, sigma_d1, .*"
                                            r"sigma_measured \(outputs\)$"):
        cosimulate(fmus, [("plant", "sigmaa", "controller", "sigma")], 1e-2, 1.0)


def test_missing_and_corrupt_fmus_say_how_to_build(tmp_path, fmu_dir):
    with pytest.raises(FMUError, match=r"does not exist: build it with `hosm build`"):
        cosimulate({"a": str(tmp_path / "Nope.fmu")}, [], 1e-2, 1.0)
    bad = tmp_path / "Bad.fmu"
    bad.write_bytes(b"not a zip file")
    with pytest.raises(FMUError, match=r"cannot be read .*rebuild it with `hosm build --force`"):
        cosimulate({"a": str(bad)}, [], 1e-2, 1.0)


def test_fmu_failing_mid_run_keeps_the_partial_result_and_shows_the_reason(fmu_dir):
    """x' = u + 1e308 overflows to inf after about 200 steps; the controller then refuses
    the non-finite sample: the logged reason is in the error and the rows so far are kept."""
    s = sc.load("chain4").with_overrides(
        tau=1e-2, stop=5.0,
        sets=["window=0:5", "plant.n=1", "plant.x0_1=0", "plant.x0_2=0", "plant.x0_3=0",
              "plant.disturbance_amplitude=1e308", "plant.disturbance_frequency=0",
              "controller.r=1", "controller.discrete_delta=false"])
    with pytest.raises(FMUError) as info:
        sc.run_fmus(s, fmu_dir)
    e = info.value
    assert "sigma = inf" in str(e) and "expected a finite measurement" in str(e)
    assert e.result is not None and 100 < len(e.result) < 500
    assert np.all(np.isfinite(e.result["plant.sigma"][:-1]))


LATER_LOGGER = """
import gc, sys
from fmpy import extract, read_model_description
from fmpy.fmi2 import FMU2Slave
from hosm import scenario as sc
s = sc.load("chain4").with_overrides(stop=0.1, tau=1e-2, sets=["window=0:0.1"])
sc.run_fmus(s, sys.argv[1])
gc.collect()
path = sys.argv[1] + "/HosmController.fmu"
md = read_model_description(path)
fmu = FMU2Slave(guid=md.guid, unzipDirectory=extract(path), instanceName="later",
                modelIdentifier=md.coSimulation.modelIdentifier)
fmu.instantiate(loggingOn=True)
try:
    fmu.setReal([99999], [1.0])  # logs one line through fmpy's process-wide logger proxy
except Exception:
    pass
print("survived")
"""


def test_an_fmu_that_logs_after_a_run_does_not_crash_the_process(fmu_dir):
    """fmpy's logger proxy forwards to the logger of its last registration, the master's: the
    master keeps it alive after the run (it was freed once, and this script then segfaulted)."""
    import subprocess
    import sys
    proc = subprocess.run([sys.executable, "-c", LATER_LOGGER, str(fmu_dir)],
                          capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, (proc.returncode, proc.stderr[-500:])
    assert proc.stdout.strip().endswith("survived")
