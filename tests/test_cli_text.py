"""What the command line says (fast tier): plurals, progress without a terminal, the
scenarios --help lists, the global options before or after the command."""
import io
from pathlib import Path

import pytest

from hosm import cli, scenario
from hosm.progress import Progress, every, plural


def test_plurals():
    assert every(1) == "every step" and every(2) == "every 2 steps"
    assert every(30) == "every 30 steps" and every(1, "run") == "every run"
    assert plural(0, "point") == "0 points" and plural(1, "point") == "1 point"
    assert plural(2, "process", "processes") == "2 processes"


def test_progress_without_a_terminal_is_a_few_plain_lines():
    log = io.StringIO()
    bar = Progress(100, "sweep chain4", "run", lines=4, stream=log)
    for _ in range(100):
        bar.update()
    bar.close()
    assert log.getvalue().splitlines() == [
        "sweep chain4: 100 runs ...", "sweep chain4: 25/100 runs", "sweep chain4: 50/100 runs",
        "sweep chain4: 75/100 runs", "sweep chain4: 100/100 runs"]
    log = io.StringIO()
    steps = Progress(1_500_000, "car3 tau=2e-05", "step", stream=log)
    for k in range(0, 1_500_001, 5000):
        steps.set(k)
    assert log.getvalue() == "car3 tau=2e-05: 1500000 steps ...\n"   # no bar, no redraws
    quiet = io.StringIO()
    Progress(10, "x", quiet=True, lines=10, stream=quiet).update(10)
    assert quiet.getvalue() == ""


@pytest.mark.parametrize("command", ["run", "sweep", "reproduce", "ssp", "crosscheck"])
def test_help_lists_every_shipped_scenario(command, capsys):
    with pytest.raises(SystemExit):
        cli.main([command, "--help"])
    text = " ".join(capsys.readouterr().out.split())
    shipped = scenario.available()
    assert len(shipped) >= 5
    assert ", ".join(shipped) + ", or a path to a scenario .toml" in text


def test_global_options_before_or_after_the_command():
    p = cli.parser()
    for argv in (["--quiet", "--build-dir", "B", "run", "car3"],
                 ["run", "car3", "--quiet", "--build-dir", "B"],
                 ["-q", "sweep", "chain4", "--build-dir", "B"]):
        args = p.parse_args(argv)
        assert args.quiet is True and args.build_dir == "B", argv
    args = p.parse_args(["run", "car3"])
    assert args.quiet is False and Path(args.build_dir).name == "build"
    source = (Path(cli.__file__)).read_text()
    assert "_actions" not in source   # no reading of argparse's private attributes


@pytest.mark.parametrize("argv, value", [
    (["run", "chain4", "--tau", "-1e-3"], -1e-3),        # argparse took -1e-3 for an option
    (["run", "chain4", "--tau", "-1.5E+2"], -150.0),
    (["run", "chain4", "--tau", "-2"], -2.0),
    (["run", "chain4", "--tau=-1e-3"], -1e-3)])
def test_a_negative_number_in_scientific_notation_is_a_value(argv, value):
    assert cli.parser().parse_args(argv).tau == value


def test_a_negative_tau_is_one_line_naming_it(capsys):
    assert cli.main(["run", "chain4", "--tau", "-1e-3", "--no-build"]) == 2
    err = capsys.readouterr().err
    assert err == "hosm: error: tau = -0.001: expected a finite number > 0\n"


def test_an_unknown_option_prints_the_usage_of_its_command(capsys):
    with pytest.raises(SystemExit) as e:
        cli.parser().parse_args(["sweep", "chain4", "--sett", "controller.alpha=3"])
    assert e.value.code == 2
    err = capsys.readouterr().err
    assert err.startswith("usage: hosm sweep ") and "--set NAME=VALUE" in err
    assert err.rstrip().endswith("hosm sweep: error: unrecognized arguments: --sett "
                                 "controller.alpha=3")
    with pytest.raises(SystemExit):
        cli.parser().parse_args(["--bogus"])
    assert capsys.readouterr().err.startswith("usage: hosm [-h]")
    assert cli.parser().parse_args(["sweep", "chain4", "--set", "controller.alpha=3",
                                    "--grid", "tau=1e-2,5e-3"]).set == ["controller.alpha=3"]


def test_progress_lines_say_each_count_once():
    """A sweep of 3 runs printed "1/3 runs" three times: one update passed several of the
    ten marks."""
    log = io.StringIO()
    bar = Progress(3, "sweep msd", "run", lines=10, stream=log)
    for _ in range(3):
        bar.update()
    assert log.getvalue().splitlines() == ["sweep msd: 3 runs ...", "sweep msd: 1/3 runs",
                                           "sweep msd: 2/3 runs", "sweep msd: 3/3 runs"]


def test_tau_is_printed_as_it_is():
    from hosm.report import format_table, format_tau
    assert [format_tau(t) for t in (1e-3, 2.5e-4, 2e-5, 1.25e-4, 1e-2, 1 / 3)] == [
        "1e-03", "2.5e-04", "2e-05", "1.25e-04", "1e-02", "3.333e-01"]
    rec = dict(case="msd", tau=2.5e-4, ours=[2.719e-6], paper=None, ratio=[None],
               window=[5.0, 10.0])
    assert format_table([rec]).splitlines()[1].split()[:2] == ["msd", "2.5e-04"]   # was 3e-04


def test_a_heartbeat_is_due_once_per_period():
    from hosm.progress import HEARTBEAT, Heartbeat
    assert HEARTBEAT <= 15.0         # issue 26: make demo's rows say where they are
    now = [100.0]
    beat = Heartbeat(15.0, clock=lambda: now[0])
    due = []
    for _ in range(40):              # 40 looks 1 s apart
        now[0] += 1.0
        due.append(beat.due())
    assert [k + 1 for k, d in enumerate(due) if d] == [15, 30]
    assert beat.elapsed == 40.0


def test_make_demo_builds_this_machines_binaries_only():
    """make demo needs the host's native FMUs only (all five platforms took 6 min 10 s on a
    loaded machine, the host 22 s); make fmus keeps every platform."""
    import subprocess
    repo = Path(cli.__file__).resolve().parent.parent
    out = subprocess.run(["make", "-n", "-o", ".venv/.installed",
                          "demo", "fmus"], cwd=repo, capture_output=True, text=True, check=True)
    builds = [line.split() for line in out.stdout.splitlines() if " build" in line]
    assert [b[1:] for b in builds] == [["build", "--quiet", "--platforms", "host"], ["build"]]


def test_a_folder_named_like_an_fmu_is_called_a_folder(tmp_path):
    from hosm import userfmu
    from hosm_core.errors import ScenarioError
    (tmp_path / "x.fmu").mkdir()
    with pytest.raises(ScenarioError, match=r"x\.fmu is a folder: expected an FMU file \(the "
                                            r"zip archive"):
        userfmu.resolve("x.fmu", tmp_path)
    with pytest.raises(ScenarioError, match=r"y\.fmu does not exist"):
        userfmu.resolve("y.fmu", tmp_path)
