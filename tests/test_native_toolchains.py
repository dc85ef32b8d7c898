"""The native FMUs in C masters: libcosim and Ecos (library) against hosm.master in Jacobi
order, and the Ecos command-line tool from a clean environment (no Python variables).

car3 and chain4, horizon cut to 3 s (tau as in the scenario files: 1e-3 and 1e-2 s).
"""
import subprocess

import numpy as np
import pytest

from hosm import scenario as sc
from hosm.toolchains import ecos
from hosm.toolchains.registry import run_system
from hosm.toolchains.ssp import parameter_set_names, write_scenario_ssp

pytestmark = [pytest.mark.fmus, pytest.mark.tools]  # libcosim, Ecos

STOP = 3.0


def _short(name):
    return sc.load(name).with_overrides(stop=STOP, sets=[f"window=0:{STOP!r}"])


@pytest.mark.importer(lambda p: p["tool"], backend="native", what="the scenario in Jacobi "
                       "order against hosm.master")
@pytest.mark.parametrize("name", ["car3", "chain4"])
@pytest.mark.parametrize("tool", ["libcosim", "ecos"])
def test_c_masters_match_jacobi(name, tool, fmu_dir):
    s = _short(name)
    ref = sc.run_fmus(s.with_overrides(sets=["ordering=jacobi"]), fmu_dir / "native")
    got = run_system(tool, s, fmu_dir / "native")
    keys = [k for k in got if k.endswith(".sigma")]
    assert keys
    for k in keys:
        assert np.max(np.abs(np.asarray(got[k]) - ref[k])) <= 1e-9, k


@pytest.mark.importer("ecos-cli", backend="native", what="`env -i ecos simulate` on the "
                       "scenario's SSP: within the CLI's six decimals of hosm.master")
@pytest.mark.parametrize("name", ["car3", "chain4"])
def test_ecos_cli_clean_environment(name, fmu_dir, tmp_path):
    """`env -i PATH=/usr/bin:/bin ecos simulate` on an SSP of native FMUs: it runs (the
    pythonfmu SSP segfaults so), and its CSV (six decimals) matches hosm.master's Jacobi run
    to the print resolution."""
    s = _short(name)
    ssp = write_scenario_ssp(s, fmu_dir / "native", tmp_path / f"{name}.ssp")
    n = round(s.stop / s.tau)
    cmd = ["env", "-i", "PATH=/usr/bin:/bin", str(ecos.ecos_executable()), "simulate",
           "--path", str(ssp), "--stepSize", repr(s.tau), "--startTime", "0",
           "--stopTime", repr(n * s.tau + 0.5 * s.tau), "--logLevel", "warn", "--noParallel"]
    sets = parameter_set_names(ssp)
    if sets:
        cmd += ["--parameterSet", next(iter(sets))]
    proc = subprocess.run(cmd, cwd=tmp_path, capture_output=True, text=True, timeout=600)
    assert proc.returncode == 0, proc.stdout[-2000:] + proc.stderr[-2000:]
    got = ecos.read_ecos_csv(tmp_path / f"{ssp.stem}.csv", n, s.tau, s.record)
    ref = sc.run_fmus(s.with_overrides(sets=["ordering=jacobi"]), fmu_dir / "native")
    for k in (f"{i}.{v}" for i, v in s.record):
        assert np.max(np.abs(got[k] - ref[k])) <= 5.0000001e-7, k
