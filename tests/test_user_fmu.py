"""A user's own plant FMU is a first-class plant (issue 21), the newcomer's story end to end.

Outside the tree (a tmp folder), the user writes a mass-spring-damper as a pythonfmu FMU
(built with ``python -m pythonfmu build``) or in C (compiled with gcc against fmpy's FMI 2.0
headers), lets ``hosm init-scenario`` write the scenario beside it (the tuning rule's alpha and
L from the plant's bounds, sigma = x alone fed back), then ``hosm run`` and a 3x3 ``hosm sweep``
over tau and the differentiator's L with the slopes, through the CLI as subprocesses. The C
plant also goes through ``hosm ssp``, ``hosm crosscheck`` (libcosim, Ecos, fmpy's SSP runner
against hosm.master) and ``hosm reproduce``. Every mistake is one line.

The user's pythonfmu FMU carries no keep-alive workaround of its own: each co-simulation here
instantiates it once per process (``hosm run``; each sweep point in its own process), which
pythonfmu 0.7.0 survives.
"""
import json
import subprocess
import sys
import tomllib
import zipfile

import pytest

from helpers import user_plants
from hosm import cli
from hosm.tuning import suggest

pytestmark = [pytest.mark.fmus, pytest.mark.tools,  # gcc, libcosim, Ecos
              pytest.mark.xdist_group("user_fmu")]  # one worker: the module fixtures once (conftest)

BUILDERS = {"pythonfmu": user_plants.build_pythonfmu, "c": user_plants.build_c}
B = user_plants.BOUNDS
INIT = ["init-scenario", "MassSpringDamper.fmu", "--sigma", "x", "--u", "F", "--r", "2",
        "--C", str(B["C"]), "--Km", str(B["Km"]), "--KM", str(B["KM"]), "--metrics", "x,v",
        "--stop", "6"]
TAUS = "1e-3,5e-4,2.5e-4"
GAINS = "44,88.125,176"


def hosm(fmu_dir, *args, cwd):
    p = subprocess.run([sys.executable, "-m", "hosm.cli", "--build-dir", str(fmu_dir), *args],
                       capture_output=True, text=True, cwd=cwd, timeout=1200)
    return p.returncode, p.stdout, p.stderr


def one_line(err):
    lines = [x for x in err.splitlines() if x.startswith("hosm: error:")]
    assert len(lines) == 1 and "Traceback" not in err, err
    return lines[0]


@pytest.fixture(scope="module", params=sorted(BUILDERS))
def plant(request, tmp_path_factory):
    """(kind, folder): the user's FMU built in a folder of its own, outside the tree."""
    folder = tmp_path_factory.mktemp(f"mywork_{request.param}")
    BUILDERS[request.param](folder)
    return request.param, folder


def test_init_run_and_a_tau_by_L_sweep_of_a_users_plant(plant, fmu_dir):
    kind, work = plant
    rc, out, err = hosm(fmu_dir, *INIT, cwd=work)
    assert rc == 0, err
    assert (work / "MassSpringDamper.toml").is_file() and "hosm run" in out

    rc, out, err = hosm(fmu_dir, "run", "MassSpringDamper.toml", "--no-build", "-q", cwd=work)
    assert rc == 0, err
    assert ("through our FMU (controller) and your FMI 2.0 FMU MassSpringDamper.fmu (plant)"
            in out and "(every step)" in out)
    assert "\nconverged: yes (abs(sigma) < 0.01 from t = " in out
    summary = json.loads((work / "out" / "MassSpringDamper" / "summary.json").read_text())
    # tau = 1e-3, horizon 6 s, window [3, 6], x(0) = 1 m: sliding, |x| ~ tau^2, |v| ~ tau
    assert summary["ours"][0] < 1e-3 and summary["ours"][1] < 0.3, summary["ours"]
    # u in the plant input's unit where the FMU declares one (the C plant does)
    assert summary["units"]["controller.u"] == ("N" if kind == "c" else "u")
    assert {p.name for p in (work / "out" / "MassSpringDamper").glob("*.png")} == \
        {"sigma.png", "control.png"}

    rc, out, err = hosm(fmu_dir, "sweep", "MassSpringDamper.toml", "--grid", f"tau={TAUS}",
                        "--grid", f"controller.differentiator_gain={GAINS}", "--workers", "2",
                        "-q", "--out", "sweep", cwd=work)
    assert rc == 0, out + err
    assert "9 points, 9 run now" in out and "9 ok, 0 failed" in out
    summary = json.loads((work / "sweep" / "summary.json").read_text())
    fits = summary["slopes"]
    assert len(fits) == 3 * 2
    for gain in GAINS.split(","):
        label = f"controller.differentiator_gain={float(gain)!r}"
        assert f"  {label} (taus 0.001, 0.0005, 0.00025):" in out, out
        group = [f for f in fits if f["group"] == label]
        assert [f["j"] for f in group] == [0, 1]
        for f in group:   # Levant: sup |sigma^(j)| ~ tau^(r-j), r = 2
            assert f["expected"] == 2 - f["j"]
            assert abs(f["slope"] - f["expected"]) < 0.5, f
    assert (work / "sweep" / "loglog.png").stat().st_size > 0


def test_init_scenario_writes_the_rule_and_the_connections(tmp_path, fmu_dir):
    work = tmp_path / "w"
    user_plants.build_c(work)
    rc, out, err = hosm(fmu_dir, *INIT, cwd=work)
    assert rc == 0, err
    d = tomllib.loads((work / "MassSpringDamper.toml").read_text())
    rec = suggest(B["r"], B["C"], B["Km"], B["KM"])
    ctrl = d["components"]["controller"]
    assert ctrl["model"] == "HosmController"
    assert ctrl["parameters"] == dict(r=2, law=0, alpha=rec["alpha"], derivative_source=0,
                                      differentiator=1, differentiator_order=1,
                                      differentiator_gain="rule", discretization=0)
    assert rec["alpha"] == 31.25 and rec["L"] == 88.125   # a_2 C / K_m, 2 (C + K_M alpha)
    # L follows alpha by the rule on the file's [tuning] bounds
    assert d["tuning"] == {"C": B["C"], "Km": B["Km"], "KM": B["KM"], "margin": 2.0}
    from hosm import scenario as sc
    s = sc.load(str(work / "MassSpringDamper.toml"))
    assert s.parameters["controller"]["differentiator_gain"] == rec["L"]
    assert s.with_overrides(sets=["controller.alpha=20"]).parameters["controller"][
        "differentiator_gain"] == 2 * (B["C"] + B["KM"] * 20)
    assert d["components"]["plant"] == {"fmu": "MassSpringDamper.fmu",
                                        "parameters": user_plants.PARAMETERS}
    assert d["connections"] == [["plant.x", "controller.sigma"], ["controller.u", "plant.F"]]
    assert d["order"] == ["controller", "plant"] and d["metrics"] == ["plant.x", "plant.v"]
    assert (d["tau"], d["stop"], d["window"]) == (1e-3, 6.0, [3.0, 6.0])
    assert f"alpha       = {rec['alpha']:g}" in out

    # the plant's own derivative: measured, no differentiator
    rc, _, err = hosm(fmu_dir, *INIT, "--derivatives", "v", "--out", "exact.toml", cwd=work)
    assert rc == 0, err
    d = tomllib.loads((work / "exact.toml").read_text())
    assert d["components"]["controller"]["parameters"] == dict(r=2, law=0, alpha=31.25,
                                                               derivative_source=1)
    assert ["plant.v", "controller.sigma_d1"] in d["connections"]

    for args, pattern in [
        (["--sigma", "y"], "unknown variable 'plant.y' (connection source) in FMU "
                           "MassSpringDamper"),
        (["--u", "x"], "connection controller.u -> plant.x: expected an output to an input, "
                       "got output -> output"),
        (["--derivatives", "v,x"], "expected r - 1 = 1 plant outputs"),
        (["--out", "MassSpringDamper.toml"], "exists: expected a new file"),
    ]:
        argv = [*INIT, "--out", "new.toml"]
        for flag, value in zip(args[::2], args[1::2]):
            if flag in argv:
                argv[argv.index(flag) + 1] = value
            else:
                argv += [flag, value]
        rc, _, err = hosm(fmu_dir, *argv, cwd=work)
        assert rc == 2 and pattern in one_line(err), (args, err)
        assert not (work / "new.toml").exists()


def test_a_users_fmu_mistakes_are_one_line(tmp_path, fmu_dir, capsys):
    work = tmp_path / "w"
    user_plants.build_c(work)
    assert cli.main(["--build-dir", str(fmu_dir), *INIT[:1], str(work / INIT[1]), *INIT[2:]]) == 0
    scenario = work / "MassSpringDamper.toml"
    text = scenario.read_text()
    bad = {
        "wrong_model.toml": (text.replace('fmu = "MassSpringDamper.fmu"',
                                          'model = "Damper"\nfmu = "MassSpringDamper.fmu"'),
                             "model = 'Damper' but the FMU .* is model 'MassSpringDamper'"),
        "no_file.toml": (text.replace('fmu = "MassSpringDamper.fmu"', 'fmu = "nope/Msd.fmu"'),
                         r"fmu = 'nope/Msd.fmu': .*nope/Msd\.fmu does not exist"),
        "typo_key.toml": (text.replace('fmu = "MassSpringDamper.fmu"',
                                       'fmu_path = "MassSpringDamper.fmu"'),
                          "unknown key 'fmu_path': expected one of model, fmu, parameters"),
        "start_on_output.toml": (text.replace("x0 = 1.0", "x = 1.0"),
                                 r"'plant\.x' is an output: start values may be set on "
                                 "parameters and inputs only"),
        "bad_type.toml": (text.replace("m = 1.0", 'm = "heavy"'),
                          r"plant\.m = 'heavy': expected a real number"),
    }
    import re
    for name, (body, pattern) in bad.items():
        (work / name).write_text(body)
        capsys.readouterr()
        assert cli.main(["--build-dir", str(fmu_dir), "run", str(work / name), "--no-build"]) == 2
        assert re.search(pattern, one_line(capsys.readouterr().err)), name
    for argv, pattern in [
        (["--set", "plant.mass=2"], r"unknown parameter 'mass' of plant \(MassSpringDamper\): "
                                    "expected one of c, d0, k, m, v0, w, x0"),
        (["--in-process"], "instance 'plant' is the FMU .*MassSpringDamper.fmu: in process runs "
                           "the project's components only"),
    ]:
        capsys.readouterr()
        assert cli.main(["--build-dir", str(fmu_dir), "run", str(scenario), "--no-build",
                         "--out", str(work / "o"), *argv]) == 2
        assert re.search(pattern, one_line(capsys.readouterr().err)), argv


def test_a_users_c_plant_in_ssp_crosscheck_and_reproduce(tmp_path, fmu_dir):
    from hosm.toolchains import compare
    work = tmp_path / "w"
    user_plants.build_c(work)
    rc, _, err = hosm(fmu_dir, *INIT, "--stop", "2", cwd=work)
    assert rc == 0, err

    rc, out, err = hosm(fmu_dir, "ssp", "MassSpringDamper.toml", "--out", "msd.ssp", cwd=work)
    assert rc == 0, err
    names = zipfile.ZipFile(work / "msd.ssp").namelist()
    assert {"resources/MassSpringDamper.fmu", "resources/HosmController.fmu"} <= set(names)
    from fmpy.ssp.ssd import read_ssd
    ssd = read_ssd(str(work / "msd.ssp"))
    assert {c.name for c in ssd.system.elements} == {"controller", "plant"}

    # every tool on the user's system, Jacobi, against hosm.master (no in-process twin)
    s = compare.cross_master_scenario(str(work / "MassSpringDamper.toml"))
    rows = {c.tool: c for c in compare.compare_scenario(s, fmu_dir, tmp_path / "cc")}
    assert set(rows) == {"libcosim", "ecos", "ecos-cli", "fmpy-ssp"}
    assert rows["libcosim"].sigma_diff < 1e-9 and rows["ecos"].sigma_diff < 1e-9
    assert rows["ecos-cli"].printed_diff["plant.x"] == 0.0   # six decimals, digit for digit
    assert all(c.reproduced_diff == {} for c in rows.values())
    rc, out, err = hosm(fmu_dir, "-q", "crosscheck", "MassSpringDamper.toml", "--out", "cc",
                        cwd=work)
    assert rc == 0, err
    assert "MassSpringDamper tau=0.001" in out and "libcosim" in out
    assert "a user's FMU has no in-process twin" in out

    rc, out, err = hosm(fmu_dir, "reproduce", "MassSpringDamper.toml", "--serial", "--no-build",
                        cwd=work)
    assert rc == 0, err
    assert "MassSpringDamper    1e-03  0" in out
    assert "No row has a paper figure: no verdict on the paper's table" in out
