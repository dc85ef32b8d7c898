"""The hosm command line: bad input gets one clear line and a non-zero exit, never a
traceback; results and figures are written; partial results are kept."""
import json
import shutil
import subprocess
import sys

import pytest
from fmpy.util import read_csv

from helpers.cli import one_line_error
from hosm import scenario as sc

pytestmark = pytest.mark.fmus  # the hosm command in a subprocess, on built FMUs


def hosm(*args, cwd=None):
    p = subprocess.run([sys.executable, "-m", "hosm.cli", *args], capture_output=True,
                       text=True, cwd=cwd, timeout=600)
    return p.returncode, p.stdout, p.stderr


def test_missing_and_corrupt_fmu_say_how_to_build(tmp_path):
    rc, _, err = hosm("--build-dir", str(tmp_path), "run", "chain4", "--no-build",
                      "--out", str(tmp_path / "o"))
    one_line_error(rc, err, r"HosmController\.fmu.* does not exist: build it with `hosm build`")
    (tmp_path / "HosmController.fmu").write_bytes(b"garbage")
    (tmp_path / "IntegratorChain.fmu").write_bytes(b"garbage")
    rc, _, err = hosm("--build-dir", str(tmp_path), "run", "chain4", "--no-build",
                      "--out", str(tmp_path / "o"))
    one_line_error(rc, err, r"cannot be read .*rebuild it with `hosm build --force`")


def test_fmu_failing_mid_run_shows_reason_and_keeps_partial_results(tmp_path, fmu_dir):
    out = tmp_path / "o"
    rc, _, err = hosm("--build-dir", str(fmu_dir), "-q", "run", "chain4", "--no-build",
                      "--stop", "5", "--set", "window=0:5", "--set", "plant.n=1",
                      "--set", "plant.x0_1=0", "--set", "plant.x0_2=0", "--set", "plant.x0_3=0",
                      "--set", "plant.disturbance_amplitude=1e308",
                      "--set", "plant.disturbance_frequency=0", "--set", "controller.r=1",
                      "--set", "controller.discrete_delta=false", "--out", str(out))
    one_line_error(rc, err, r"sigma = inf at t = .*expected a finite measurement")
    partial = read_csv(str(out / "partial.csv"))
    assert 100 < len(partial) < 500 and partial["time"][0] == 0.0


def test_run_writes_table_csv_json_and_figures(tmp_path, fmu_dir):
    out = tmp_path / "o"
    rc, stdout, err = hosm("--build-dir", str(fmu_dir), "run", "chain4", "-q", "--no-build",
                           "--out", str(out))
    assert rc == 0, err
    assert "chain4      1e-02  0" in stdout and "result.csv (every step)" in stdout
    summary = json.loads((out / "summary.json").read_text())
    res = read_csv(str(out / "result.csv"))
    assert len(res) == 1201 and "plant.sigma" in res.dtype.names
    assert all(1 / 3 <= r <= 3 for r in summary["ratio"])
    assert {p.name for p in out.glob("*.png")} == {"sigma.png", "control.png"}
    rc, stdout, _ = hosm("plot", str(out / "result.csv"), "--out", str(tmp_path / "figs"))
    assert rc == 0 and len(list((tmp_path / "figs").glob("*.png"))) == 2


def test_reproduce_json_report(tmp_path, fmu_dir):
    report = tmp_path / "r.json"
    rc, stdout, err = hosm("--build-dir", str(fmu_dir), "-q", "reproduce", "--only", "chain4",
                           "--no-build", "--set", "stop=12", "--json", str(report))
    assert rc == 0, err
    data = json.loads(report.read_text())
    assert data["schema"] == "hosm-reproduce/1"
    cases = data["cases"]
    assert [(c["case"], c["tau"]) for c in cases] == [("chain4", 1e-2), ("chain4", 1e-4)]
    for c in cases:
        assert c["window"] == [10.0, 12.0] and c["ok"] is True and len(c["ours"]) == 4


def test_run_and_reproduce_through_the_native_fmus_equal_the_pythonfmu_ones(tmp_path, fmu_dir):
    """--backend native takes the FMUs from <build-dir>/native; the figures are the same
    doubles as through the pythonfmu FMUs (chain4, tau = 1e-2, 12 s, window [10, 12])."""
    results = {}
    for backend in ("python", "native"):
        out = tmp_path / backend
        rc, stdout, err = hosm("--build-dir", str(fmu_dir), "run", "chain4", "-q", "--no-build",
                               "--backend", backend, "--out", str(out))
        assert rc == 0, err
        assert ("through the native FMUs" in stdout) == (backend == "native")
        results[backend] = (json.loads((out / "summary.json").read_text()),
                            read_csv(str(out / "result.csv")))
    (py_sum, py_res), (nat_sum, nat_res) = results["python"], results["native"]
    assert nat_sum["ours"] == py_sum["ours"]
    for name in py_res.dtype.names:
        assert (nat_res[name] == py_res[name]).all(), name
    reports = {}
    for backend in ("python", "native"):
        path = tmp_path / f"{backend}.json"
        rc, _, err = hosm("--build-dir", str(fmu_dir), "-q", "reproduce", "--only", "chain4",
                          "--paper-only", "--no-build", "--set", "stop=12", "--backend",
                          backend, "--json", str(path))
        assert rc == 0, err
        reports[backend] = [c["ours"] for c in json.loads(path.read_text())["cases"]]
    assert len(reports["native"]) == 2 and reports["native"] == reports["python"]


def test_run_and_reproduce_through_fmi3_equal_fmi2(tmp_path, fmu_dir):
    """--fmi 3 (the native backend implied) takes the FMUs from <build-dir>/native/fmi3; the
    paper's chain4 rows (tau = 1e-2 and 1e-4, 12 s, window [10, 12]) through them are the
    FMI 2.0 native FMUs' figures bit for bit, and so is a run's CSV."""
    reports, runs = {}, {}
    for label, args in (("fmi2", ["--backend", "native"]), ("fmi3", ["--fmi", "3"])):
        path = tmp_path / f"{label}.json"
        rc, _, err = hosm("--build-dir", str(fmu_dir), "-q", "reproduce", "--only", "chain4",
                          "--paper-only", "--no-build", *args, "--json", str(path))
        assert rc == 0, err
        reports[label] = [{k: v for k, v in c.items() if k != "seconds"}
                          for c in json.loads(path.read_text())["cases"]]
        out = tmp_path / label
        rc, stdout, err = hosm("--build-dir", str(fmu_dir), "run", "chain4", "-q", "--no-build",
                               "--set", "ordering=jacobi", *args, "--out", str(out))
        assert rc == 0, err
        assert ("through the native FMI 3.0 FMUs" in stdout) == (label == "fmi3")
        runs[label] = read_csv(str(out / "result.csv"))
    assert len(reports["fmi3"]) == 2 and reports["fmi3"] == reports["fmi2"]
    for name in runs["fmi2"].dtype.names:
        assert (runs["fmi3"][name] == runs["fmi2"][name]).all(), name


def test_run_linear3_on_both_backends(tmp_path, fmu_dir):
    """`hosm run linear3` (the LinearPlant FMU, r = 3, tau = 1e-3, 20 s, window [10, 20]):
    both backends write the same result, and the sups are the in-process loop's."""
    results = {}
    for backend in ("python", "native"):
        out = tmp_path / backend
        rc, stdout, err = hosm("--build-dir", str(fmu_dir), "run", "linear3", "-q",
                               "--no-build", "--backend", backend, "--out", str(out))
        assert rc == 0, err
        assert "linear3: tau = 0.001 s, horizon [0, 20] s, window [10, 20] s" in stdout
        results[backend] = (json.loads((out / "summary.json").read_text())["ours"],
                            (out / "result.csv").read_bytes())
    assert results["native"] == results["python"]
    s = sc.load("linear3")
    assert results["python"][0] == list(sc.accuracy(sc.run_in_process(s), s))


def test_native_backend_without_native_fmus_says_how_to_build(tmp_path, fmu_dir):
    """The python FMUs alone are there: --backend native --no-build names the missing file."""
    d = tmp_path / "build"
    d.mkdir()
    for f in fmu_dir.glob("*.fmu"):
        shutil.copy(f, d)
    rc, _, err = hosm("--build-dir", str(d), "run", "chain4", "--no-build", "--backend",
                      "native", "--out", str(tmp_path / "o"))
    one_line_error(rc, err, r"native/HosmController\.fmu.* does not exist: build it with "
                            r"`hosm build`")
