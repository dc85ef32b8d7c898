"""Every script in examples/ runs, on the session's FMUs, and prints what it claims.

The examples run once per session: in the documentation site's gallery (the ``docs_site``
fixture, tests/conftest.py; the command line of each is ``docs/_ext/hosm_docs.py``'s). What
the gallery printed and wrote is parsed and asserted here (:mod:`helpers.gallery`); only the
linear-plant example runs again, through the native FMUs, to compare its text.
"""
import re
import subprocess
import sys
from pathlib import Path

import pytest

from helpers.gallery import printed, work
from hosm import scenario as sc

EXAMPLES = Path(__file__).resolve().parent.parent / "examples"

pytestmark = [pytest.mark.fmus, pytest.mark.xdist_group("docs")]  # one worker: one site


def run_example(name, *args, cwd):
    proc = subprocess.run([sys.executable, str(EXAMPLES / name), *args], cwd=cwd,
                          capture_output=True, text=True, timeout=600)
    assert proc.returncode == 0, proc.stderr[-2000:]
    return proc.stdout


def figure(folder, name=None):
    """The one figure (or ``name``) the example wrote into ``folder``; its size in bytes."""
    found = [folder / name] if name else sorted(folder.glob("*.png"))
    assert len(found) == 1 and found[0].is_file(), (folder, list(folder.iterdir()))
    return found[0].stat().st_size


def figures(stdout, label):
    """The floats printed after ``label`` on each line that has it."""
    return [float(m.group(1)) for m in re.finditer(rf"{re.escape(label)}\s*([-+0-9.eE]+)", stdout)]


def test_car3_in_plain_fmpy_reproduces_the_paper_row(docs_site, fmu_dir):
    _, site = docs_site
    out = printed(site, "car3_plain_fmpy.py")
    ours = [float(m) for m in re.findall(r"\|sigma\^\(\d\)\|: ([-+0-9.eE]+)", out)]
    s = sc.load("car3")
    paper = s.paper_values()
    assert len(ours) == 3
    for o, p in zip(ours, paper):
        assert 1 / 3 <= o / p <= 3, (o, p)
    # the same loop as the project's master: the same figures, to the 3 digits printed
    master = sc.accuracy(sc.run_fmus(s, fmu_dir), s)
    assert [float(f"{m:.3g}") for m in master] == ours
    assert figure(work(site, "car3_plain_fmpy.py")) > 10_000


def test_own_plant_is_tracked_from_sigma_alone_at_two_taus(docs_site):
    """The gallery's run: --stop 4, the default taus 1e-3 and 1e-4."""
    from hosm.studies.gain_search import suggested_alpha
    _, site = docs_site
    out = printed(site, "own_plant_dc_motor.py")
    # the tuning printed is the project's rule on the printed bounds
    C, Km, KM = (float(x) for x in re.search(
        r"\|h\| <= C = ([-+0-9.eE]+), ([-+0-9.eE]+) <= g <= ([-+0-9.eE]+)", out).groups())
    assert re.search(r"^r = 2;", out, re.M)
    [alpha], [L] = figures(out, "alpha ="), figures(out, "alpha) =")
    assert alpha == pytest.approx(suggested_alpha(2) * C / Km, rel=1e-3)
    assert L == pytest.approx(2 * (C + KM * alpha), rel=1e-3)
    sigma, sigma_d1 = figures(out, "|sigma|"), figures(out, "|sigma'|")
    assert len(sigma) == len(sigma_d1) == 2
    # tau = 1e-3, then 1e-4, sup over [2, 4] s (converged at about 1.3 s)
    assert sigma[0] < 1e-2 and sigma[1] < 1e-4, sigma
    assert sigma_d1[0] < 2.0 and sigma_d1[1] < 0.2, sigma_d1
    # Levant's accuracy law tau^(r - j), fitted over the two taus
    s0, s1 = (float(x) for x in re.search(
        r"against tau: sigma ([-+0-9.eE]+) \(r = 2\), sigma' ([-+0-9.eE]+)", out).groups())
    assert abs(s0 - 2) < 0.3 and abs(s1 - 1) < 0.3, (s0, s1)
    # the run stayed in the operating region the bounds were computed for (|theta'| <= 2)
    assert all(w <= 2.0 for w in figures(out, "over the run"))
    folder = work(site, "own_plant_dc_motor.py")
    assert (folder / "DcMotorArm.fmu").is_file()
    assert figure(folder, "own_plant.png") > 10_000     # the one figure, under --out


def test_differentiator_on_a_noisy_signal(docs_site):
    """The gallery's run: --stop 10, the default eps 0 and 1e-3."""
    _, site = docs_site
    out = printed(site, "differentiator_on_a_signal.py")
    err = {}
    for m in re.finditer(r"(\w+)\s+\(discretization (\d)\), eps ([-+0-9.eE]+): (.*)", out):
        err[m.group(1), float(m.group(3))] = [float(x) for x in re.findall(
            r"\|z_\d - f\^\(\d\)\| ([-+0-9.eE]+)", m.group(4))]
    assert len(err) == 6 and all(len(v) == 3 for v in err.values()), out
    # no noise: Taylor removes Euler's O(tau) bias on z_1 (about tau/2 |f''| = 1.3e-3)
    assert 1e-3 < err["Euler", 0.0][1] < 2e-3
    assert err["Taylor", 0.0][1] < err["Euler", 0.0][1] / 10
    assert max(err["Euler", 0.0][0], err["Taylor", 0.0][0]) < 1e-6
    # eps = 1e-3: every scheme within a small factor of the noise law's scale
    # L^(i/3) eps^((3-i)/3) (its error is noise, not discretization)
    scale = [5.0 ** (i / 3) * 1e-3 ** ((3 - i) / 3) for i in range(3)]
    assert figures(out, "scale_0") == [float(f"{scale[0]:.3g}")]
    for name in ("Euler", "Taylor", "implicit"):
        for e, s in zip(err[name, 1e-3], scale):
            assert 0.5 * s < e < 4 * s, (name, e, s)
    assert figure(work(site, "differentiator_on_a_signal.py")) > 10_000


def test_sweep_from_a_script_gives_levants_slopes(docs_site):
    """The gallery's run: two Dask workers, the default taus."""
    import numpy as np
    _, site = docs_site
    out = printed(site, "sweep_to_numpy.py")
    folder = work(site, "sweep_to_numpy.py")
    fits = re.findall(r"sigma\^\((\d)\): slope ([-+0-9.eE]+)\s+tau_slopes ([-+0-9.eE]+)\s+"
                      r"Levant r - j = (\d)", out)
    assert [int(j) for j, *_ in fits] == [0, 1, 2, 3]
    for j, numpy_slope, project_slope, expected in fits:
        assert numpy_slope == project_slope       # the array holds the sweep's figures
        assert abs(float(numpy_slope) - int(expected)) <= 0.5, (j, numpy_slope)
    table = np.loadtxt(folder / "table.csv", delimiter=",")
    assert table.shape == (3, 5) and list(table[:, 0]) == [2.5e-3, 5e-3, 1e-2]
    assert figure(folder, "slopes.png") > 10_000


def test_linear_plant_from_a_transfer_function(docs_site, fmu_dir, tmp_path):
    """G(s) = (s + 2) / ((s - 0.5)(s^2 + 0.2 s + 4)) through LinearPlant.fmu: r = 2 from the
    FMU, the tuning rule on the printed bound, sigma and sigma' at tau = 1e-3 and 5e-4 with
    Levant's slopes; the native FMUs print the same figures."""
    from hosm.studies.gain_search import suggested_alpha
    _, site = docs_site
    out = printed(site, "linear_plant.py")
    assert re.search(r"^relative degree r = 2 \(from the FMU\); g = C A\^\(r-1\) B = 1$", out,
                     re.M), out
    # |h| <= |g| (|d| + |y_ref| / |G(j)|) on the sliding set, d = 0.5 sin 3t, y_ref = sin t
    G = (1j + 2) / ((1j - 0.5) * (1j ** 2 + 0.2j + 4))
    [bound] = figures(out, "|G(j)|) =")
    assert bound == pytest.approx(0.5 + 1 / abs(G), rel=1e-3)
    [C] = figures(out, "C = 2 x that =")
    [alpha] = figures(out, "alpha =")
    assert alpha == pytest.approx(suggested_alpha(2) * C, rel=1e-3)
    sigma, sigma_d1 = figures(out, "|sigma^(0)|"), figures(out, "|sigma^(1)|")
    assert len(sigma) == len(sigma_d1) == 2
    assert sigma[0] < 1e-4 and sigma[1] < 3e-5, sigma          # tau = 1e-3, 5e-4, on [5, 10]
    assert sigma_d1[0] < 0.05 and sigma_d1[1] < 0.025, sigma_d1
    s0, s1 = (float(x) for x in re.search(r"sigma\^\(0\) ([-+0-9.eE]+) \(r - j = 2\), "
                                          r"sigma\^\(1\) ([-+0-9.eE]+)", out).groups())
    assert abs(s0 - 2) < 0.5 and abs(s1 - 1) < 0.5, (s0, s1)
    assert figure(work(site, "linear_plant.py"), "linear_plant.png") > 10_000
    native = run_example("linear_plant.py", "--build-dir", str(fmu_dir), "--native", "--out",
                         str(tmp_path / "lpn"), cwd=tmp_path)
    assert [line for line in native.splitlines() if "wrote" not in line] == \
        [line for line in out.splitlines() if "wrote" not in line]
