"""One backend setting (hosm.backends): python takes the FMUs from the build folder, native
from <build-dir>/native; the bench's native rows run beside the pythonfmu rows in one run and
land in --json under the issue's names."""
import json
import subprocess
import sys
from pathlib import Path

import pytest

from hosm import backends, bench
from hosm import scenario as sc
from hosm_core.errors import HosmError

ISSUE_ROWS = {"car3-fmu-python", "car3-fmu-native", "floor-python", "floor-native",
              "car3-in-process"}


def test_fmu_dir_and_scenario_fmus_follow_the_backend(tmp_path):
    assert backends.fmu_dir(tmp_path, "python") == tmp_path
    assert backends.fmu_dir(tmp_path, "native") == tmp_path / "native"
    s = sc.load("car3")
    assert s.fmus(tmp_path) == {"controller": str(tmp_path / "HosmController.fmu"),
                                "plant": str(tmp_path / "KinematicCar.fmu")}
    assert s.fmus(tmp_path, "native") == {
        "controller": str(tmp_path / "native" / "HosmController.fmu"),
        "plant": str(tmp_path / "native" / "KinematicCar.fmu")}


def test_fmi3_is_native_only(tmp_path):
    from types import SimpleNamespace
    assert backends.fmu_dir(tmp_path, "native", 3) == tmp_path / "native" / "fmi3"
    assert sc.load("car3").fmus(tmp_path, "native", 3)["plant"] == str(
        tmp_path / "native" / "fmi3" / "KinematicCar.fmu")
    args = SimpleNamespace(backend=None, fmi=3)
    assert backends.resolve(args) == ("native", 3) and args.backend == "native"
    assert backends.resolve(SimpleNamespace(backend=None, fmi=None)) == ("python", 2)
    with pytest.raises(HosmError, match=r"^--fmi 3 with --backend python: the python "
                                        r"backend's FMUs are FMI 2\.0 only"):
        backends.fmu_dir(tmp_path, "python", 3)
    with pytest.raises(HosmError, match=r"^fmi = 4: expected one of 2, 3$"):
        backends.check("native", 4)


def test_an_unknown_backend_is_one_clear_error(tmp_path):
    with pytest.raises(HosmError, match=r"^backend = 'fortran': expected one of python, "
                                        r"native$"):
        sc.load("car3").fmus(tmp_path, "fortran")


def test_bench_rows_per_backend():
    python_rows = bench.rows_for("python")
    native_rows = bench.rows_for("native")
    assert not any(name.endswith("-native") for name in python_rows)
    assert ISSUE_ROWS <= set(native_rows)  # one run holds the pythonfmu and the native rows
    assert set(native_rows) - set(python_rows) == {"car3-fmu-native", "floor-native"}
    assert set(bench.rows_for("native", 3)) - set(native_rows) == {"car3-fmu-native3",
                                                                   "floor-native3"}


def test_bench_json_and_goals(tmp_path, monkeypatch, capsys):
    us = {"car3-in-process": 20.0, "car3-fmu-python": 60.0, "floor-python": 25.0,
          "car3-fmu-native": 16.0, "floor-native": 14.0}
    seen = {}

    def measure(steps, build_dir, repeats, rows=None):
        seen["rows"] = rows
        return {k: (us[k], 30.0) for k in rows if k in us}

    monkeypatch.setattr(bench, "measure", measure)
    monkeypatch.setattr(bench, "cmaster_rows", lambda build_dir, repeats: {
        "car3-cmaster-native": (0.25, 0.01), "floor-cmaster-native": (0.05, 0.01)})
    path = tmp_path / "b.json"
    bench.main(steps=10, json_path=path, core=False, backend="native")
    assert seen["rows"] == bench.rows_for("native")
    doc = json.loads(path.read_text())
    assert {r["name"] for r in doc["rows"]} == ISSUE_ROWS | set(bench.CMASTER_ROWS)
    assert all(set(r) == {"name", "what", "us_per_step", "setup_ms"} for r in doc["rows"])
    printed = capsys.readouterr().out
    assert "goal car3-fmu-native/floor-native" in printed and "1.14 <= 1.3: met" in printed
    assert "goal car3-fmu-native/car3-fmu-python" in printed and "0.27 <= 0.5: met" in printed
    assert "goal car3-cmaster-native/floor-cmaster-native" in printed
    assert "5.00 <= 3: NOT met" in printed


@pytest.mark.fmus
def test_bench_native_writes_every_row(tmp_path, fmu_dir):
    """`hosm bench --backend native --json FILE` measures the five rows of the issue (and
    the lean baseline) in one run; speed itself is the benchmark's, not asserted here."""
    path = tmp_path / "bench.json"
    p = subprocess.run([sys.executable, "-m", "hosm.cli", "--build-dir", str(fmu_dir), "-q",
                        "bench", "--backend", "native", "--steps", "3000", "--json", str(path)],
                       capture_output=True, text=True, timeout=600)
    assert p.returncode == 0, p.stderr
    rows = {r["name"]: r["us_per_step"] for r in json.loads(Path(path).read_text())["rows"]}
    assert ISSUE_ROWS | set(bench.CMASTER_ROWS) <= set(rows)  # a checkout with gcc
    assert all(v > 0 for v in rows.values())
    assert "ratio car3-fmu-native/floor-native" in p.stdout
