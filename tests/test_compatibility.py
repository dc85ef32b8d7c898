"""The compatibility information (hosm.compatibility, ``hosm compatibility``; fast tier).

- the importer tests' records: one per test and importer, a later run replacing the records
  of the tests it ran and keeping the others, each with the importer's version, the date and
  the commit;
- the by-hand file of the checkout loads: every entry names a known importer, model, result,
  date and commit, and OMSimulator, fmusim and the Compliance Checker are listed as not run
  here, with the reason;
- the page and the JSON: per model, FMU kind and platform the importers' verdicts (a failure
  wins over an issue, an issue over a pass), the by-hand runs marked, what ran with its
  version, date and commit;
- a bad record or by-hand entry is refused in one line naming it; the command exits 2.
"""
import json

import pytest

from hosm import cli, compatibility as compat, models


def _mark(**kw):
    return dict({"importer": "fmpy", "backend": "native", "what": "a check"}, **kw)


@pytest.fixture
def records(tmp_path):
    path = tmp_path / "records.json"
    r = compat.TestRecords(path)
    r.add("t.py::a[HosmController]", "passed", _mark(), {"model": "HosmController"}, 1.23)
    r.add("t.py::a[KinematicCar]", "failed", _mark(), {"model": "KinematicCar"})
    r.add("t.py::b[car3-libcosim]", "passed",
          _mark(importer=lambda p: p["tool"], backend="python"), {"name": "car3",
                                                                   "tool": "libcosim"})
    r.add("t.py::c", "passed", _mark(importer="wine", platform="x86_64-windows",
                                     models=["HosmController"], fmi=2), {})
    assert r.save() == path
    return path


def test_records_per_test_and_importer(records):
    saved = compat.TestRecords.load(records)
    assert sorted(saved) == ["t.py::a[HosmController] [fmpy]", "t.py::a[KinematicCar] [fmpy]",
                             "t.py::b[car3-libcosim] [libcosim]", "t.py::c [wine]"]
    a = saved["t.py::a[HosmController] [fmpy]"]
    assert a["models"] == ["HosmController"] and a["fmi"] == 2 and a["seconds"] == 1.2
    assert a["version"] == compat.importer_version("fmpy") != "not installed"
    assert a["how"] == "test" and a["result"] == "passed" and len(a["date"]) == 10
    assert a["commit"] not in ("", "unknown")
    b = saved["t.py::b[car3-libcosim] [libcosim]"]
    assert b["models"] == ["HosmController", "KinematicCar"] and b["backend"] == "python"
    assert saved["t.py::c [wine]"]["platform"] == "x86_64-windows"


def test_a_later_run_replaces_only_its_own_records(records):
    r = compat.TestRecords(records)
    r.add("t.py::a[KinematicCar]", "passed", _mark(), {"model": "KinematicCar"})
    r.save()
    saved = compat.TestRecords.load(records)
    assert len(saved) == 4
    assert saved["t.py::a[KinematicCar] [fmpy]"]["result"] == "passed"
    assert saved["t.py::a[HosmController] [fmpy]"]["seconds"] == 1.2


def test_the_checkouts_by_hand_file():
    runs = compat.by_hand()
    assert {r["importer"] for r in runs} == {"fmu-checker", "fmusim", "omsimulator"}
    assert all(r["how"] == "by hand" and r["date"] and r["commit"] for r in runs)
    fmusim3 = next(r for r in runs if r["importer"] == "fmusim" and r["fmi"] == 3)
    assert fmusim3["models"] == list(models.names("native"))  # models = ["*"]
    missing = {u["importer"]: u["reason"] for u in compat.not_run()}
    assert set(missing) == {"omsimulator", "fmusim", "fmu-checker"}
    assert "PyPI" in missing["omsimulator"] and "Debian" in missing["omsimulator"]


def test_page_and_json(records, tmp_path):
    json_out, page = compat.write(records, json_out=tmp_path / "c.json", page=tmp_path / "c.md")
    doc = json.loads(json_out.read_text())
    assert doc["schema"] == compat.SCHEMA and doc["generated"].startswith(
        compat.TestRecords.load(records)["t.py::c [wine]"]["date"])
    fmus = {(f["model"], f["backend"], f["fmi"], f["platform"]): f for f in doc["fmus"]}
    car = {i["importer"]: i for i in fmus[("KinematicCar", "native", "3.0", "x86_64-linux")]
           ["importers"]}
    assert car["omsimulator"]["result"] == "issue"
    assert car["omsimulator"]["runs"][0]["how"] == "by hand"
    assert fmus[("KinematicCar", "native", "2.0", "x86_64-linux")]["importers"][0] == {
        "importer": "fmpy", "result": "failed", "runs": [{
            k: v for k, v in compat.TestRecords.load(records)["t.py::a[KinematicCar] [fmpy]"]
            .items() if k in ("version", "how", "what", "result", "date", "commit", "test")}]}
    assert ("HosmController", "native", "2.0", "x86_64-windows") in fmus
    assert {u["importer"] for u in doc["not_run"]} == {"omsimulator", "fmusim", "fmu-checker"}
    text = page.read_text()
    native2 = _table(text, compat.FMU_KINDS[("native", 2)])
    assert native2[("KinematicCar", "x86_64-linux")]["fmpy"] == "FAIL"  # failed wins
    assert native2[("HosmController", "x86_64-linux")]["fmpy"] == "pass"
    assert native2[("KinematicCar", "x86_64-linux")]["OMSimulator"] == "pass, issue (h)"
    assert native2[("HosmController", "x86_64-windows")]["wine (win64)"] == "pass"
    python2 = _table(text, compat.FMU_KINDS[("python", 2)])
    assert python2[("KinematicCar", "x86_64-linux")]["libcosim (libcosimpy)"] == "pass"
    assert python2[("KinematicCar", "x86_64-linux")]["fmpy"] == "-"
    assert "## Not run here" in text and "docs/fmusim-report.md" in text


def _table(text, title):
    """The page's table under ``## title``: (model, platform) -> {importer title: cell}."""
    lines = text.split(f"## {title}\n", 1)[1].split("\n\n", 1)[0].strip().splitlines()
    head = [c.strip() for c in lines[0].strip("|").split("|")]
    rows = [[c.strip() for c in line.strip("|").split("|")] for line in lines[2:]]
    return {(r[0], r[1]): dict(zip(head[2:], r[2:])) for r in rows}


@pytest.mark.parametrize("mark, params, match", [
    (_mark(importer="nope"), {"model": "HosmController"}, "importer 'nope': expected one of"),
    (_mark(), {"model": "Nope"}, "model 'Nope': expected one of"),
    (_mark(backend=None), {"model": "HosmController"}, "no backend"),
    (_mark(), {"x": 1}, "expected 'model' or a scenario 'name'"),
    (_mark(fmi=3, backend="python"), {"model": "HosmController"}, "backend 'python', fmi 3"),
])
def test_a_bad_record_is_refused_in_one_line(mark, params, match, tmp_path):
    with pytest.raises(compat.CompatibilityError, match=match) as e:
        compat.TestRecords(tmp_path / "r.json").add("t", "passed", mark, params)
    assert "\n" not in str(e.value)


@pytest.mark.parametrize("text, match", [
    ('[[run]]\nimporter = "fmusim"\n', r"run 1: no 'version'"),
    ("[[run]\n", "not TOML"),
    ('[[not_run]]\nimporter = "fmusim"\n', "not_run 1: keys"),
    ('[[not_run]]\nimporter = "x"\nreason = "y"\n', "importer 'x'"),
])
def test_a_bad_by_hand_entry_is_refused(text, match, tmp_path):
    path = tmp_path / "by-hand.toml"
    path.write_text(text)
    with pytest.raises(compat.CompatibilityError, match=match):
        compat.by_hand(path)
        compat.not_run(path)


def test_the_command(records, tmp_path, capsys):
    args = ["compatibility", "--records", str(records), "--json", str(tmp_path / "c.json"),
            "--page", str(tmp_path / "c.md")]
    assert cli.main(args) == 0
    assert (tmp_path / "c.md").is_file() and "written" in capsys.readouterr().out
    assert cli.main(["compatibility", "--records", str(tmp_path / "none.json"), "--json",
                     str(tmp_path / "d.json"), "--page", str(tmp_path / "d.md")]) == 2
    err = capsys.readouterr().err
    assert err.startswith("hosm: error: ") and "no test records" in err
    assert err.count("\n") == 1 and not (tmp_path / "d.md").exists()
