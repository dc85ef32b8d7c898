"""The seeded measurement noise: the generator's published values, its range and determinism,
and its place in the plants (sigma_measured = sigma + n_k; sigma and its derivatives exact)."""
import pytest

from hosm import models
from hosm_core.noise import UniformNoise, splitmix64, uniform

KinematicCar = models.component("KinematicCar")
IntegratorChain = models.component("IntegratorChain")


def test_splitmix64_gives_the_published_values():
    s, outs = 0, []
    for _ in range(3):
        s, z = splitmix64(s)
        outs.append(z)
    assert outs == [0xE220A8397B1DCDAF, 0x6E789E6AA1B965F4, 0x06C45D188009454F]
    assert uniform(0, 1.0) == -1.0 and uniform((1 << 64) - 1, 1.0) < 1.0


def test_uniform_noise_is_deterministic_bounded_and_centred():
    a = UniformNoise(1e-3, 7).samples(20000)
    b = UniformNoise(1e-3, 7)
    assert a == b.samples(20000)
    assert a != UniformNoise(1e-3, 8).samples(20000)
    assert all(-1e-3 <= x < 1e-3 for x in a)
    assert abs(sum(a) / len(a)) < 2e-5            # mean 0 to about 3 standard errors
    assert max(a) > 0.999e-3 and min(a) < -0.999e-3  # fills the interval
    b.reset()
    assert b.samples(5) == a[:5]
    assert UniformNoise(0.0, 7).samples(3) == [0.0, 0.0, 0.0]


@pytest.mark.parametrize("params,expected", [
    (dict(noise_amplitude=-1.0), "noise_amplitude = -1.0: expected a finite nonnegative number"),
    (dict(noise_seed=-1), "noise_seed = -1: expected an integer in 0..2147483647"),
])
@pytest.mark.parametrize("model", ["KinematicCar", "IntegratorChain"])
def test_bad_noise_parameters_are_rejected(model, params, expected):
    with pytest.raises(ValueError, match=expected):
        models.component(model)(**params)


@pytest.mark.parametrize("cls,params", [(KinematicCar, {}), (IntegratorChain, dict(n=4, reference=1, x0_0=1.0))])
def test_plant_adds_the_sequence_to_sigma_measured_only(cls, params):
    eps, seed = 1e-2, 42
    clean = cls(**params)
    noisy = cls(noise_amplitude=eps, noise_seed=seed, **params)
    seq = UniformNoise(eps, seed).samples(51)
    assert noisy.outputs()["sigma_measured"] == clean.outputs()["sigma"] + seq[0]
    for k in range(50):
        a = clean.do_step(k * 1e-3, 1e-3, {"u": 0.3})
        b = noisy.do_step(k * 1e-3, 1e-3, {"u": 0.3})
        assert {n: v for n, v in b.items() if n != "sigma_measured"} == \
            {n: v for n, v in a.items() if n != "sigma_measured"}
        assert b["sigma_measured"] == a["sigma"] + seq[k + 1]
        assert a["sigma_measured"] == a["sigma"]
    noisy.reset()
    assert noisy.outputs()["sigma_measured"] == clean.__class__(**params).outputs()["sigma"] + seq[0]


@pytest.mark.fmus
def test_noise_sweep_through_hosm_sweep_equals_the_study(fmu_dir, tmp_path):
    # the command of hosm/studies/noise.py's docstring, at tau = 5e-3 to keep it short: every
    # point through the FMUs equals the in-process study bit for bit, and the accuracy
    # coarsens with eps (measured: sup |sigma| 0.016, 0.20, 2.9 for eps = 1e-5, 1e-3, 1e-2)
    import json
    import subprocess
    import sys

    from hosm.studies.noise import noise_table
    eps = (1e-2, 1e-3, 1e-5)
    out = tmp_path / "sweep"
    cmd = [sys.executable, "-m", "hosm.cli", "sweep", "car3-output",
           "--grid", "plant.noise_amplitude=" + ",".join(repr(e) for e in eps),
           "--grid", "tau=5e-3", "--workers", "1", "--quiet", "--out", str(out),
           "--build-dir", str(fmu_dir)]
    done = subprocess.run(cmd, capture_output=True, text=True, timeout=600)
    assert done.returncode == 0, done.stderr
    rows = {r["overrides"]["plant.noise_amplitude"]: r
            for r in map(json.loads, (out / "results.jsonl").read_text().splitlines())}
    assert sorted(rows) == sorted(eps) and all(r["status"] == "ok" for r in rows.values())
    study, _ = noise_table(eps=eps, tau=5e-3)
    for e, sups in study:
        assert rows[e]["sup"] == sups, e
    assert rows[1e-5]["sup"][0] < rows[1e-3]["sup"][0] < rows[1e-2]["sup"][0]
