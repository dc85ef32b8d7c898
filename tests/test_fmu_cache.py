"""The FMU cache (:mod:`hosm.builder.cache`): a rebuild of the same inputs is a copy.

- fast: the key holds what the GUID leaves out (platforms, FMI version, SOURCE_DATE_EPOCH);
  two processes that want the same missing entry at once build it once (the lock), and each
  gets the whole file (the rename); ``HOSM_FMU_CACHE=off`` builds every time;
- FMUs: a second build of TrivialFloor (pythonfmu, native FMI 2.0 and 3.0) into another
  folder is a copy, byte-identical to a fresh build (``force``); in a copy of the tree, a
  changed ``model.c`` and pythonfmu script miss the cache (new GUIDs, built again).
"""
import multiprocessing
import os
import shutil
import subprocess
import sys
import time
import zipfile

import pytest

from hosm import builder
from hosm.builder import cache


def _fake_fmu(path, guid):
    """The least FMU that fmpy's reader takes: its modelDescription with ``guid``."""
    xml = (f'<?xml version="1.0" encoding="UTF-8"?>\n<fmiModelDescription fmiVersion="2.0" '
           f'modelName="M" guid="{guid}"><CoSimulation modelIdentifier="M"/>'
           '<ModelVariables/><ModelStructure/></fmiModelDescription>')
    with zipfile.ZipFile(path, "w") as z:
        z.writestr("modelDescription.xml", xml)


def _counted_build(log, guid, seconds):
    def build(target):
        with open(log, "a") as f:
            f.write(f"{os.getpid()}\n")
        time.sleep(seconds)  # long enough for the other process to want the same entry
        _fake_fmu(target, guid)
    return build


def _provide_in_child(cache_folder, log, target, guid):
    os.environ["HOSM_FMU_CACHE"] = str(cache_folder)
    how = cache.provide("M-python-0", guid, target, _counted_build(log, guid, 1.0))
    print(how)


def test_the_key_holds_what_the_guid_leaves_out(monkeypatch):
    guid = "0e2b4c3a-0000-4000-8000-000000000000"
    base = cache.key("M", guid, "native", "fmi2", "x86_64-linux")
    assert base == cache.key("M", guid, "native", "fmi2", "x86_64-linux")
    assert base.startswith("M-native-") and len(base) == len("M-native-") + 40
    others = {cache.key("M", guid, "native", "fmi3", "x86_64-linux"),
              cache.key("M", guid, "native", "fmi2", "x86_64-linux", "aarch64-linux"),
              cache.key("M", guid.replace("0e", "0f"), "native", "fmi2", "x86_64-linux"),
              cache.key("M", guid, "python")}
    monkeypatch.setenv("SOURCE_DATE_EPOCH", "1700000000")
    others.add(cache.key("M", guid, "native", "fmi2", "x86_64-linux"))
    assert base not in others and len(others) == 5


def test_two_processes_wanting_one_entry_build_it_once(tmp_path):
    folder, log, guid = tmp_path / "cache", tmp_path / "builds.log", "1a2b3c4d-0000-4000-8000-0"
    ctx = multiprocessing.get_context("spawn")
    kids = [ctx.Process(target=_provide_in_child, args=(folder, log, tmp_path / f"{i}.fmu",
                                                        guid)) for i in range(2)]
    for k in kids:
        k.start()
    for k in kids:
        k.join(60)
    assert [k.exitcode for k in kids] == [0, 0]
    assert len(log.read_text().splitlines()) == 1          # one build, one copy
    assert (tmp_path / "0.fmu").read_bytes() == (tmp_path / "1.fmu").read_bytes()
    assert [p.name for p in folder.glob("*.fmu")] == ["M-python-0.fmu"]
    assert not list(folder.glob("*.tmp")) and not list(tmp_path.glob(".*.tmp"))


def test_an_entry_without_the_guid_is_rebuilt_and_off_means_no_cache(tmp_path, monkeypatch):
    log, guid = tmp_path / "builds.log", "5e6f7a8b-0000-4000-8000-0"
    monkeypatch.setenv("HOSM_FMU_CACHE", str(tmp_path / "cache"))
    (tmp_path / "cache").mkdir()
    _fake_fmu(tmp_path / "cache" / "M-python-0.fmu", "another-guid")  # stale or foreign
    build = _counted_build(log, guid, 0.0)
    assert cache.provide("M-python-0", guid, tmp_path / "a.fmu", build) == "built"
    assert cache.provide("M-python-0", guid, tmp_path / "b.fmu", build) == "cached"
    assert cache.provide("M-python-0", guid, tmp_path / "c.fmu", build, force=True) == "built"
    monkeypatch.setenv("HOSM_FMU_CACHE", "off")
    assert cache.cache_dir() is None
    assert cache.provide("M-python-0", guid, tmp_path / "d.fmu", build) == "built"
    assert len(log.read_text().splitlines()) == 3


def test_prune_keeps_the_most_recently_used(tmp_path):
    for i in range(5):
        _fake_fmu(tmp_path / f"M-python-{i}.fmu", "g")
        os.utime(tmp_path / f"M-python-{i}.fmu", (1000 + i, 1000 + i))
    os.utime(tmp_path / "M-python-0.fmu")  # used now
    cache.prune(tmp_path, keep=2)
    assert sorted(p.name for p in tmp_path.glob("*.fmu")) == ["M-python-0.fmu",
                                                              "M-python-4.fmu"]


def _fmus(d):
    return {p.relative_to(d).as_posix(): p.read_bytes() for p in sorted(d.rglob("*.fmu"))}


@pytest.mark.fmus
def test_a_cached_copy_is_byte_identical_to_a_fresh_build(tmp_path, monkeypatch, capsys):
    monkeypatch.setenv("HOSM_FMU_CACHE", str(tmp_path / "cache"))
    names = ["TrivialFloor"]
    builder.build(tmp_path / "a", names, platforms="host")
    first = capsys.readouterr().out
    assert first.count(": built ") == 3 and "FMU cache" not in first, first
    builder.build(tmp_path / "b", names, platforms="host")
    second = capsys.readouterr().out
    assert second.count("(a copy from the FMU cache)") == 3, second
    builder.build(tmp_path / "c", names, platforms="host", force=True)
    assert "FMU cache" not in capsys.readouterr().out
    a, b, c = (_fmus(tmp_path / x) for x in "abc")
    assert sorted(a) == ["TrivialFloor.fmu", "native/TrivialFloor.fmu",
                         "native/fmi3/TrivialFloor.fmu"]
    assert a == b == c


def _hosm_build(src, out, cache_folder):
    env = dict(os.environ, PYTHONPATH=str(src), HOSM_FMU_CACHE=str(cache_folder))
    proc = subprocess.run([sys.executable, "-m", "hosm.cli", "--build-dir", str(out), "build",
                           "TrivialFloor", "--platforms", "host"], cwd=src, env=env,
                          capture_output=True, text=True)
    assert proc.returncode == 0, proc.stderr
    lines = [x for x in proc.stdout.splitlines() if x.startswith("TrivialFloor") and ": " in x]
    assert len(lines) == 3, proc.stdout
    return lines


@pytest.mark.fmus
def test_a_changed_source_misses_the_cache(tmp_path):
    src, folder = tmp_path / "src", tmp_path / "cache"
    for pkg in (builder.CORE, builder.FMU_SRC, builder.ROOT / "hosm"):
        shutil.copytree(pkg, src / pkg.name, ignore=shutil.ignore_patterns("__pycache__"))
    first = _hosm_build(src, tmp_path / "a", folder)
    assert not any("FMU cache" in x for x in first), first
    guids = {p: builder.fmu_guid(p) for p in (tmp_path / "a").rglob("TrivialFloor.fmu")}
    assert all("FMU cache" in x for x in _hosm_build(src, tmp_path / "b", folder))
    # a comment in the C equations and in the pythonfmu script: new inputs, new GUIDs
    floor = src / "fmu_src" / "TrivialFloor"
    for f in (floor / "model.c", floor / "trivial_floor_fmu.py"):
        f.write_text(f.read_text() + ("\n/* edited */\n" if f.suffix == ".c" else "\n# edited\n"))
    again = _hosm_build(src, tmp_path / "a", folder)
    assert not any("FMU cache" in x or "up to date" in x for x in again), again
    for p, g in guids.items():
        assert builder.fmu_guid(p) not in (None, g), p
