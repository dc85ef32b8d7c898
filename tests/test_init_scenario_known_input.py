"""``hosm init-scenario --input-gain G`` (issue 28 item 4): the scenario of a user's plant with
the known input.

The generated file holds ``input_gain = G`` in the controller's parameters and in its
``[tuning]`` table, the implicit differentiator and ``differentiator_gain = "rule"``, whose L
is that of ``hosm tune --input-gain G``: ``2 (C + max(K_M - g_n, g_n - K_m) alpha)``, the
bound of the unknown part only. The user's plant is the C mass-spring-damper of
tests/helpers/user_plants.py (r = 2, C = 5, g = 1 / m in [0.8, 1.25], g_n = 1.025 the centre;
the plant's own m = 1, so g_n / g = 1.025). A bad gain is one line, exit 2, no file written.
"""
import json
import re
import subprocess
import sys
import tomllib

import pytest

from helpers import user_plants
from hosm import scenario as sc
from hosm.tuning import suggest

B = user_plants.BOUNDS
GN = 1.025   # the centre of [K_m, K_M] = [0.8, 1.25]
INIT = ["init-scenario", "MassSpringDamper.fmu", "--sigma", "x", "--u", "F", "--r", "2",
        "--C", str(B["C"]), "--Km", str(B["Km"]), "--KM", str(B["KM"]), "--metrics", "x,v",
        "--stop", "6"]
TUNE = ["tune", "--r", "2", "--C", str(B["C"]), "--Km", str(B["Km"]), "--KM", str(B["KM"])]


def hosm(*args, cwd, build_dir=None):
    pre = ["--build-dir", str(build_dir)] if build_dir else []
    p = subprocess.run([sys.executable, "-m", "hosm.cli", *pre, *args], capture_output=True,
                       text=True, cwd=cwd, timeout=1200)
    return p.returncode, p.stdout, p.stderr


def printed(out, key):
    """The number after the last '=' of the line of ``hosm tune`` that starts with ``key``."""
    line = next(x for x in out.splitlines() if x.startswith(key))
    return line, float(re.search(r"= ([0-9.e+-]+)\s+\(", line).group(1))


def rule_text(input_gain=None):
    """chain4-output with L by the rule on chain4's bounds (g = 1 exactly: K_m = K_M = 1)."""
    text = sc.find("chain4-output")[0]
    text = re.sub(r"differentiator_gain = [0-9.]+", 'differentiator_gain = "rule"', text)
    extra = "" if input_gain is None else f"input_gain = {input_gain!r}\n"
    return text + f"\n[tuning]\nC = 7.66\nKm = 1.0\nKM = 1.0\n{extra}"


def test_the_tuning_table_input_gain_sets_the_rules_L():
    """[tuning] input_gain = g_n: L = 2 (C + max(K_M - g_n, g_n - K_m) alpha) at every alpha
    (chain4, alpha = 40: g_n = 1 gives 2 C = 15.32, g_n = 0.8 gives 2 (7.66 + 0.2 * 40)); the
    controller's input_gain changed by --set feeds another g_n and keeps L."""
    s = sc.loads(rule_text(1.0))
    assert s.parameters["controller"]["differentiator_gain"] == 2 * 7.66
    s = sc.loads(rule_text(0.8))
    assert s.parameters["controller"]["differentiator_gain"] == pytest.approx(
        2 * (7.66 + 0.2 * 40.0), rel=1e-12)
    moved = s.with_overrides(sets=["controller.input_gain=1.25", "controller.alpha=20"])
    assert moved.parameters["controller"]["input_gain"] == 1.25
    assert moved.parameters["controller"]["differentiator_gain"] == pytest.approx(
        2 * (7.66 + 0.2 * 20.0), rel=1e-12)
    assert sc.loads(rule_text()).parameters["controller"]["differentiator_gain"] == \
        2 * (7.66 + 40.0)   # no input_gain: today's rule


@pytest.mark.parametrize("value, message", [
    ("-1.0", "input_gain = -1.0: expected a finite number >= 0"),
    ("nan", "[tuning]: input_gain = nan: expected a finite number"),
])
def test_a_bad_tuning_input_gain_is_one_error(value, message):
    with pytest.raises(sc.ScenarioError, match=re.escape(message)):
        sc.loads(rule_text().replace("KM = 1.0\n", f"KM = 1.0\ninput_gain = {value}\n"))


@pytest.fixture(scope="module")
def work(tmp_path_factory):
    folder = tmp_path_factory.mktemp("mywork_known")
    user_plants.build_c(folder)
    return folder


@pytest.mark.fmus
@pytest.mark.tools   # gcc
def test_init_scenario_with_input_gain_writes_the_rule_of_tune_and_runs(work, fmu_dir):
    rc, out, err = hosm(*INIT, "--input-gain", str(GN), "--out", "known.toml", cwd=work)
    assert rc == 0, err
    d = tomllib.loads((work / "known.toml").read_text())
    rec = suggest(B["r"], B["C"], B["Km"], B["KM"], input_gain=GN)
    assert d["components"]["controller"]["parameters"] == dict(
        r=2, law=0, alpha=rec["alpha"], derivative_source=0, differentiator=1,
        differentiator_order=1, differentiator_gain="rule", discretization=2, input_gain=GN)
    assert d["tuning"] == {"C": B["C"], "Km": B["Km"], "KM": B["KM"], "margin": 2.0,
                           "input_gain": GN}
    # L by the rule of the unknown part: 2 (5 + 0.225 * 31.25) = 24.06
    L = sc.load(str(work / "known.toml")).parameters["controller"]["differentiator_gain"]
    assert L == pytest.approx(2 * (B["C"] + (B["KM"] - GN) * rec["alpha"]), rel=1e-12)
    assert L == rec["L"]

    # what hosm tune --input-gain prints: the same L_rule and L, in the file's comment too
    rc, tune, err = hosm(*TUNE, "--input-gain", str(GN), cwd=work)
    assert rc == 0, err
    line, L_rule = printed(tune, "L_rule")
    assert "max(K_M - g_n, g_n - K_m) alpha" in line
    assert L_rule == float(f"{rec['L_rule']:.4g}") and printed(tune, "L   ")[1] == \
        float(f"{L:.4g}")
    text = (work / "known.toml").read_text()
    assert f"--input-gain {GN:g}): alpha = {rec['alpha']:.4g}," in text
    assert f"# L_rule = C + max(K_M - g_n, g_n - K_m) alpha = {L_rule:.4g}: it bounds" in text
    assert f"{line}\n" in out + "\n"   # init-scenario prints tune's block

    # it runs through the FMUs, and the controller FMU got the gain: the loop differs from
    # the one with input_gain = 0 (same L); both converge (horizon 6 s, window [3, 6],
    # x(0) = 1 m, tau = 1e-3, Gauss-Seidel, implicit differentiator)
    sups = {}
    for gain in (GN, 0.0):
        rc, out, err = hosm("run", "known.toml", "--no-build", "-q", "--out", f"o{gain}",
                            "--set", f"controller.input_gain={gain}", cwd=work,
                            build_dir=fmu_dir)
        assert rc == 0, err
        assert "\nconverged: yes" in out, out
        sups[gain] = json.loads((work / f"o{gain}" / "summary.json").read_text())[
            "ours"]
    assert sups[GN][0] < 1e-3 and sups[GN][1] < 0.3, sups
    assert sups[GN] != sups[0.0], sups


@pytest.mark.fmus
@pytest.mark.tools   # gcc
@pytest.mark.parametrize("args, message", [
    (["--input-gain", "-1"], "input_gain = -1.0: expected a finite number >= 0"),
    (["--input-gain", "nan"], "input_gain = nan: expected a finite real number"),
    (["--input-gain", "1", "--derivatives", "v"],
     "--input-gain 1 with --derivatives: expected one of them"),
])
def test_a_bad_input_gain_is_one_line_and_writes_nothing(work, args, message):
    rc, out, err = hosm(*INIT, *args, "--out", "bad.toml", cwd=work)
    lines = [x for x in err.splitlines() if x.startswith("hosm: error:")]
    assert rc == 2 and len(lines) == 1 and "Traceback" not in err, err
    assert message in lines[0], err
    assert not (work / "bad.toml").exists()
