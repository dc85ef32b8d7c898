"""The hosm command's bad input, in process (the fast tier): ``hosm.cli.main(argv)`` gives one
line naming the thing, the value and what is allowed, and exit status 2, before any FMU is
built or run (tests/test_cli.py runs the command in a subprocess on built FMUs)."""
import re

import pytest

from helpers.cli import one_line_error
from hosm import cli


def hosm_in_process(capsys, *argv):
    """(exit status, stdout, stderr) of ``hosm ARGV`` in this process: argparse's refusals
    are a SystemExit, the command's own a return value."""
    try:
        rc = cli.main(list(argv))
    except SystemExit as exc:
        rc = exc.code
    out, err = capsys.readouterr()
    return rc, out, err


@pytest.mark.parametrize("args, pattern", [
    (["run", "car9"], r"unknown scenario 'car9': expected one of car3, car3-implicit, car3-implicit-output, car3-implicit-rk4, car3-output, car3-output-known, car4, car4-implicit, chain4, chain4-implicit, chain4-implicit-output, chain4-output, chain4-output-known"),
    (["run", "chain4", "--set", "controller.gain=2"],
     r"unknown parameter 'gain' of controller \(HosmController\): expected one of alpha"),
    (["run", "chain4", "--set", "brake.alpha=2"], r"unknown instance 'brake'"),
    (["run", "chain4", "--tau", "0"], r"tau = 0\.0: expected a finite number > 0"),
    (["run", "chain4", "--tau=-1e-3"], r"tau = -0\.001: expected a finite number > 0"),
    (["run", "chain4", "--tau", "20"], r"tau = 20\.0: expected a step no larger than the horizon"),
    (["run", "chain4", "--set", "controller.alpha=0", "--in-process"], r"alpha = 0\.0"),
    (["plot", "nope.csv"], r"result file 'nope\.csv' does not exist"),
    (["run", "chain4", "--backend", "native", "--in-process"],
     r"--backend native with --in-process: expected one of them"),
    (["run", "chain4", "--fmi", "3", "--in-process"],
     r"--fmi 3 with --in-process: expected one of them"),
    (["run", "chain4", "--fmi", "3", "--backend", "python"],
     r"--fmi 3 with --backend python: the python backend's FMUs are FMI 2\.0 only"),
    (["reproduce", "--fmi", "3", "--backend", "python"], r"--fmi 3 with --backend python"),
    (["bench", "--fmi", "3", "--backend", "python"], r"--fmi 3 with --backend python"),
    (["reproduce", "--only", "car3-implcit", "--in-process"],
     r"--only car3-implcit: expected one of chain4, car4, car3, car3-output, "
     r"car3-output-known, chain4-output, chain4-output-known, chain4-implicit, car3-implicit, "
     r"car3-implicit-rk4, chain4-implicit-output, car3-implicit-output, car4-implicit$"),
])
def test_bad_input_is_one_line(tmp_path, capsys, args, pattern):
    rc, out, err = hosm_in_process(capsys, *args, *(["--out", str(tmp_path)] if args[0] == "run"
                                                    else []))
    one_line_error(rc, err, pattern)
    assert not any(tmp_path.iterdir())  # nothing written


def test_a_misspelt_key_of_a_scenario_file_is_one_line_before_anything_runs(tmp_path, capsys):
    """Issue 26: ``odering = "jacobi"`` ran Gauss-Seidel with exit status 0 and no word."""
    from hosm import scenario
    text = scenario.find("chain4")[0].replace('ordering = "gauss-seidel"',
                                                'odering = "jacobi"', 1)
    (tmp_path / "my.toml").write_text(text)
    rc, out, err = hosm_in_process(capsys, "run", str(tmp_path / "my.toml"), "--out",
                                   str(tmp_path / "out"))
    one_line_error(rc, err, r"my\.toml: unknown key 'odering': did you mean 'ordering'\? "
                            r"expected one of name, description, tau")
    assert not (tmp_path / "out").exists() and out == ""


@pytest.mark.parametrize("args, pattern", [
    # a user's FMU script that imports hosm without a fallback: refused before pythonfmu runs
    (["fmu", "{tmp}/Bad.py"], r"Bad\.py:1: imports hosm, which an FMU does not carry: .* "
                              r"with hosm\.pythonfmu_support only as the `except ImportError` "
                              r"fallback"),
    (["fmu", "{tmp}/missing.py"], r"missing\.py: the script does not exist"),
    (["fmu", "{tmp}/x.fmu"], r"x\.fmu: expected a Python script \(\.py\)"),
    (["init-scenario", "{tmp}/x.fmu", "--sigma", "x", "--u", "F", "--r", "3", "--C", "1",
      "--Km", "1", "--KM", "1"], r"x\.fmu is a folder: expected an FMU file"),
    (["sweep", "chain4", "--set", "controller.alpha=1,2"],
     r"--set 'controller\.alpha=1,2': expected one value \(several: --grid"),
    (["tune", "--r", "3", "--C", "2", "--Km", "16", "--KM", "25", "--C-alpha", "25"],
     r"C_alpha = 25\.0: expected a_r C_alpha < Km \(a_r = 10, so 250 >= Km = 16\)"),
])
def test_a_new_users_mistakes_are_one_line(tmp_path, capsys, args, pattern):
    (tmp_path / "Bad.py").write_text("from hosm.pythonfmu_support import keep_alive\n"
                                     "from pythonfmu import Fmi2Slave\n")
    (tmp_path / "x.fmu").mkdir()
    before = sorted(tmp_path.iterdir())
    rc, out, err = hosm_in_process(capsys, *[a.format(tmp=tmp_path) for a in args])
    one_line_error(rc, err, pattern)
    assert sorted(tmp_path.iterdir()) == before    # nothing built or written


@pytest.mark.parametrize("sets, message", [
    (["controller.alpha=nan"], "controller.alpha = nan: expected a finite nonzero number"),
    (["controller.alpha=0"], "controller.alpha = 0.0: expected a finite nonzero number"),
    (["plant.n=9"], "plant.n = 9: expected an integer in 1..8"),
    (["controller.differentiator_gain=-inf"],
     "controller.differentiator_gain = -inf: expected a finite positive number"),
])
@pytest.mark.parametrize("backend", [[], ["--backend", "native"], ["--in-process"]])
def test_a_value_the_table_refuses_stops_the_run_before_any_fmu(tmp_path, capsys, sets,
                                                                 message, backend):
    """The scenario checks every value against the interface tables before anything is built,
    extracted or written: one line, exit 2, and neither the build folder nor the output
    folder exists afterwards (the FMUs would refuse it only at ExitInitializationMode)."""
    build, out = tmp_path / "build", tmp_path / "out"
    argv = ["--build-dir", str(build), "run", "chain4", "--out", str(out), *backend]
    for s in sets:
        argv += ["--set", s]
    rc, _, err = hosm_in_process(capsys, *argv)
    one_line_error(rc, err, "^hosm: error: " + re.escape(message) + "$")
    assert not build.exists() and not out.exists()
