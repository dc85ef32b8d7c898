"""The hosm command's bad input, in process (the fast tier): ``hosm.cli.main(argv)`` gives one
line naming the thing, the value and what is allowed, and exit status 2, before any FMU is
built or run (tests/test_cli.py runs the command in a subprocess on built FMUs)."""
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
    (["run", "car9"], r"unknown scenario 'car9': expected one of car3, car3-output, car4, chain4, chain4-output"),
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
])
def test_bad_input_is_one_line(tmp_path, capsys, args, pattern):
    rc, out, err = hosm_in_process(capsys, *args, *(["--out", str(tmp_path)] if args[0] == "run"
                                                    else []))
    one_line_error(rc, err, pattern)
    assert not any(tmp_path.iterdir())  # nothing written
