"""What a new user does (issue 26), through real FMUs built by pythonfmu and the native build
and run by fmpy: the own-plant guide's plant (a mass-spring-damper behind a first-order
actuator, docs/guides/own-plant.md) built by ``hosm fmu`` and loaded where hosm cannot be
imported, coupled by ``hosm init-scenario``, run with ``--expect-converged``, and checked as
the tuning guide's "Bounds that follow the control" says; an FMI 3.0 plant of one's own beside
the controller of either FMI version; ``result.csv`` in one column order for every backend;
``--quiet``.

The guide's plant and settings: m = 1 kg, c = 0.5 N s/m, k = 2 N/m, T = 0.05 s, d0 = 0.5 N,
x(0) = 1 m, r = 3, C = 30, 16 <= g <= 25; tau = 1e-3 (and 5e-4), horizon 10 s, window [5, 10]
s, Gauss-Seidel with the controller first, explicit Euler, every step recorded.
"""
import json
import math
import os
import re
import shutil
import subprocess
import sys
import sysconfig
from pathlib import Path

import numpy as np
import pytest

REPO = Path(__file__).resolve().parent.parent
GUIDE = REPO / "docs" / "guides" / "own-plant.md"
HOSM = str(Path(sys.executable).parent / "hosm")
#: the guide's plant parameters
M, C_DAMP, K, T, D0 = 1.0, 0.5, 2.0, 0.05, 0.5


def guide_script():
    """The guide's ``ActuatedMSD.py``, as its first shell block writes it."""
    m = re.search(r"cat > ActuatedMSD\.py <<'EOF'\n(.*?\n)EOF\n", GUIDE.read_text(), re.S)
    assert m, "docs/guides/own-plant.md: no ActuatedMSD.py heredoc"
    return m[1]


def hosm(cwd, *args, build_dir=None):
    """``hosm ARGS`` in ``cwd`` (with ``--build-dir``): the completed process."""
    pre = ["--build-dir", str(build_dir)] if build_dir else []
    return subprocess.run([HOSM, *pre, *args], cwd=cwd, capture_output=True, text=True,
                          timeout=900)


#: fmpy in ``python -S`` with the site-packages only: hosm is installed editable through a
#: .pth file, which -S does not read; the FMU must run on what it carries
_PROBE = r'''
import importlib.util, json, sys
from fmpy import simulate_fmu
hidden = [m for m in ("hosm", "fmu_src") if importlib.util.find_spec(m) is not None]
r = simulate_fmu(sys.argv[1], stop_time=0.01, output_interval=1e-3, input=None)
print(json.dumps({"hidden": hidden, "rows": len(r), "x": float(r["x"][-1])}))
'''


def probe(fmu, cwd):
    """(exit status, printed) of :data:`_PROBE` on ``fmu``."""
    paths = dict.fromkeys([sysconfig.get_paths()["purelib"], sysconfig.get_paths()["platlib"]])
    env = {k: v for k, v in os.environ.items() if not k.startswith("PYTHON")}
    env["PYTHONPATH"] = os.pathsep.join(paths)
    p = subprocess.run([sys.executable, "-S", "-c", _PROBE, str(fmu)], cwd=cwd, env=env,
                       capture_output=True, text=True, timeout=300)
    return p.returncode, p.stdout + p.stderr


@pytest.fixture(scope="module")
def plant(tmp_path_factory):
    """A folder with the guide's script and the FMU ``hosm fmu`` built from it."""
    d = tmp_path_factory.mktemp("actuated")
    (d / "ActuatedMSD.py").write_text(guide_script())
    p = hosm(d, "fmu", "ActuatedMSD.py")
    assert p.returncode == 0, p.stderr
    assert p.stdout.startswith("wrote ") and "inputs F; outputs x, v, a" in p.stdout
    assert "checked: it instantiates and steps in a Python where hosm cannot be imported" \
        in p.stdout
    return d


@pytest.mark.fmus
@pytest.mark.xdist_group("guide_plant")  # one worker: the plant once
def test_hosm_fmu_makes_the_guides_plant_run_where_hosm_cannot_be_imported(plant, tmp_path):
    rc, out = probe(plant / "ActuatedMSD.fmu", tmp_path)
    assert rc == 0, out
    got = json.loads(out.strip().splitlines()[-1])
    assert got["hidden"] == [] and got["rows"] == 11
    assert 0.99 < got["x"] < 1.0       # x(0) = 1 m, F = 0: the spring pulls it back a little
    # the same script built as pythonfmu alone builds it: the workarounds file is not in the
    # FMU, and where hosm cannot be imported it does not instantiate (the finding)
    p = subprocess.run([sys.executable, "-m", "pythonfmu", "build", "-f",
                        str(plant / "ActuatedMSD.py"), "-d", str(tmp_path)],
                       capture_output=True, text=True, timeout=600)
    assert p.returncode == 0, p.stderr
    rc, out = probe(tmp_path / "ActuatedMSD.fmu", tmp_path)
    assert rc != 0 and "instantiate" in out, out


def _h(result):
    """h of x''' = h + g F along a recorded run, at the plant's own mass (the tuning guide's
    "Bounds that follow the control"), and x''' itself."""
    t, x, v, a, u = (result[n] for n in ("time", "plant.x", "plant.v", "plant.a",
                                         "controller.u"))
    acc = (a - C_DAMP * v - K * x + D0 * np.sin(t)) / M
    h = -(a / T + C_DAMP * acc + K * v - D0 * np.cos(t)) / M
    return t, h, h + u / (M * T)


def _run(plant, fmu_dir, out, *extra):
    p = hosm(plant, "run", "ActuatedMSD.toml", "--csv-rows", "1000000", "--out", out, *extra,
             build_dir=fmu_dir)
    summary = json.loads((plant / out / "summary.json").read_text()) if \
        (plant / out / "summary.json").is_file() else None
    result = None
    if (plant / out / "result.csv").is_file():
        from fmpy.util import read_csv
        result = read_csv(str(plant / out / "result.csv"))
    return p, summary, result


@pytest.mark.fmus
@pytest.mark.xdist_group("guide_plant")  # one worker: the plant once
def test_the_guides_actuated_plant_converges_with_the_bounds_the_tuning_guide_gives(plant,
                                                                                   fmu_dir):
    p = hosm(plant, "init-scenario", "ActuatedMSD.fmu", "--sigma", "x", "--u", "F", "--r", "3",
             "--C", "30", "--Km", "16", "--KM", "25", "--metrics", "x,v", "--force")
    assert p.returncode == 0, p.stderr
    from hosm import scenario as sc
    s = sc.load(str(plant / "ActuatedMSD.toml"))
    alpha = s.parameters["controller"]["alpha"]
    L = s.parameters["controller"]["differentiator_gain"]
    L_rule = 30.0 + 25.0 * alpha
    assert alpha == 18.75 and L == 2 * L_rule          # a_3 C / K_m = 10 * 30 / 16
    excess = {}
    for tau in (1e-3, 5e-4):
        p, summary, result = _run(plant, fmu_dir, f"out/tau{tau:g}", "--tau", repr(tau),
                                  "--expect-converged")
        assert p.returncode == 0, p.stdout + p.stderr
        assert re.search(r"^converged: yes \(abs\(sigma\) < 0\.01 from t = 2\.\d+ s on",
                         p.stdout, re.M), p.stdout
        assert summary["converged"] is True and 2.0 < summary["convergence_time"] < 3.0
        t, h, x3 = _h(result)
        window = t >= 5.0
        # what the differentiator needs, L >= sup |x'''|, holds at the rule's L_rule already
        assert np.max(np.abs(x3)) < L_rule
        # the transient exceeds C = 30, and the loop converges all the same
        assert np.max(np.abs(h[t < 1.0])) > 30.0
        # in the window: h's sliding-set value (d0 sqrt(1/T^2 + 1) / m = 10.0) and a ripple
        sliding = D0 * math.sqrt(1 / T ** 2 + 1) / M
        excess[tau] = np.max(np.abs(h[window])) - sliding
        assert excess[tau] > 0
    # ... which shrinks in proportion to tau (35 at 1e-3 in the guide's table)
    assert 1.6 < excess[1e-3] / excess[5e-4] < 2.5, excess
    # a loop that cannot converge: alpha = 0.3 N below the disturbance's 0.5 N
    p, summary, _ = _run(plant, fmu_dir, "out/weak", "--set", "controller.alpha=0.3",
                         "--expect-converged")
    assert p.returncode == 1, p.stdout + p.stderr
    assert "converged: NO (abs(sigma) < 0.01 does not hold" in p.stdout
    assert summary["converged"] is False and summary["convergence_time"] is None


@pytest.mark.fmus
def test_an_fmi3_plant_of_ones_own_runs_beside_the_controller_of_either_version(tmp_path,
                                                                              fmu_dir):
    """The native FMI 3.0 LinearPlant stands for a user's FMI 3.0 FMU (was refused), and
    the FMI 2.0 one for a user's FMI 2.0 FMU under --fmi 3 (was called "native FMI 3.0
    FMUs"): the header names each FMU with its version, and the figures are the same."""
    shutil.copyfile(fmu_dir / "native" / "fmi3" / "LinearPlant.fmu", tmp_path / "Mine3.fmu")
    shutil.copyfile(fmu_dir / "native" / "LinearPlant.fmu", tmp_path / "Mine2.fmu")
    runs = {}
    for plant in ("Mine3", "Mine2"):
        p = hosm(tmp_path, "-q", "init-scenario", f"{plant}.fmu", "--sigma", "sigma", "--u",
                 "u", "--r", "2", "--C", "2", "--Km", "1", "--KM", "1")
        assert p.returncode == 0 and p.stdout.startswith("wrote "), p.stderr
        for how in (["--backend", "python"], ["--backend", "native"],
                    ["--backend", "native", "--fmi", "3"]):
            p = hosm(tmp_path, "-q", "run", f"{plant}.toml", *how, "--set", "plant.x0_1=1",
                     "--out", f"out/{plant}{len(runs)}", build_dir=fmu_dir)
            assert p.returncode == 0, p.stderr
            runs[plant, " ".join(how)] = p.stdout.splitlines()
    version = {"Mine3": "3.0", "Mine2": "2.0"}
    ours = {"--backend python": "our FMU", "--backend native": "our native FMU",
            "--backend native --fmi 3": "our native FMI 3.0 FMU"}
    sups = set()
    for (plant, how), lines in runs.items():
        assert (f"through {ours[how]} (controller) and your FMI {version[plant]} FMU "
                f"{plant}.fmu (plant)") in lines[0], lines[0]
        sups.add(lines[2].split()[3])
    assert sups == {"7.222e-05"}       # sup abs(sigma) over [5, 10] s, every combination


@pytest.mark.fmus
def test_result_csv_has_one_column_order_for_every_backend(tmp_path, fmu_dir):
    heads = {}
    for how in (["--backend", "python"], ["--backend", "native"],
                ["--backend", "native", "--fmi", "3"], ["--in-process"]):
        out = tmp_path / "_".join(how).strip("-")
        p = hosm(tmp_path, "-q", "run", "car3", *how, "--set", "stop=0.05", "--set",
                 "window=0.025:0.05", "--out", str(out), build_dir=fmu_dir)
        assert p.returncode == 0, p.stderr
        heads[" ".join(how)] = (out / "result.csv").read_text().splitlines()[0]
    from hosm import scenario as sc
    record = ",".join(f'"{i}.{v}"' for i, v in sc.load("car3").record)
    assert set(heads.values()) == {f'"time",{record}'}, heads


@pytest.mark.fmus
def test_quiet_keeps_the_results_and_the_files_written_only(tmp_path, fmu_dir):
    loud = hosm(tmp_path, "build", "--backend", "python", build_dir=tmp_path / "b")
    quiet = hosm(tmp_path, "-q", "build", "--backend", "python", build_dir=tmp_path / "b")
    assert loud.returncode == quiet.returncode == 0, loud.stderr + quiet.stderr
    assert "HosmController" in loud.stdout and quiet.stdout == ""
    shutil.copyfile(fmu_dir / "native" / "LinearPlant.fmu", tmp_path / "Mine.fmu")
    args = ["init-scenario", "Mine.fmu", "--sigma", "sigma", "--u", "u", "--r", "2", "--C", "2",
            "--Km", "1", "--KM", "1", "--force"]
    loud, quiet = hosm(tmp_path, *args), hosm(tmp_path, "-q", *args)
    assert "alpha       = 10" in loud.stdout
    assert quiet.stdout == "wrote Mine.toml: next, hosm run Mine.toml\n"


def test_the_own_plant_path_comes_first_and_the_index_answers_it():
    """Issue 26 item 8 (fast): the guide opens with write -> hosm fmu -> init-scenario -> run
    (its first section and first shell block; the block itself runs in
    tests/test_doc_blocks.py), and the index's quick answers and its user guides lead there."""
    guide = GUIDE.read_text()
    sections = re.findall(r"^## (.+)$", guide, re.M)
    assert sections[0] == "Write, build, couple, run"
    block = re.search(r"```sh\n(.*?)```", guide, re.S)[1]
    steps = [block.index(c) for c in ("cat > ActuatedMSD.py", "hosm fmu ActuatedMSD.py",
                                      "hosm init-scenario ActuatedMSD.fmu",
                                      "hosm run ActuatedMSD.toml --expect-converged")]
    assert steps == sorted(steps)
    assert guide.index(block) < guide.index(f"## {sections[1]}")
    index = (REPO / "docs" / "index.md").read_text()
    quick = index[index.index("**Quick answers**"):index.index("![")]
    rows = [r for r in quick.splitlines() if r.startswith("| ") and "guides/own-plant" in r]
    assert len(rows) == 1 and "plant of your own" in rows[0], rows
    guides = index[index.index(":caption: User guides"):].split("```")[0].split()
    assert [g for g in guides if g.startswith("guides/")][0] == "guides/own-plant"
