"""Shared fixtures, and the two test tiers.

Tiers: ``pytest -m "not integration"`` is the fast tier (the numerical core, the interface
tables, the FMU slave classes called directly; well under 30 s on 2 cores). Everything that
builds or runs FMUs, runs another master, or runs a long closed loop is ``integration``: a test
module marks itself, and any test that uses the built FMUs (:func:`fmu_dir`) or takes the
``slow_loop`` marker is marked here as well, so a new test cannot slip into the fast tier by
forgetting the marker.

Compatibility records: a test marked ``@pytest.mark.importer("NAME", ...)`` (one mark per
importer it runs the FMUs in) leaves its outcome, per importer, in
``build/compatibility/test-records.json`` (:class:`hosm.compatibility.TestRecords`), which
``hosm compatibility`` turns into ``docs/compatibility.md`` and ``build/compatibility.json``.
A failure in the test's setup counts as failed; a skipped test leaves no record.
"""
import pytest

from hosm import builder
from hosm.compatibility import TestRecords

_RECORDS = pytest.StashKey()


def pytest_configure(config):
    config.stash[_RECORDS] = TestRecords()


@pytest.hookimpl(hookwrapper=True)
def pytest_runtest_makereport(item, call):
    report = (yield).get_result()
    marks = list(item.iter_markers("importer"))
    if not marks or report.skipped or not (report.when == "call" or report.failed):
        return
    params = dict(getattr(getattr(item, "callspec", None), "params", {}))
    for mark in marks:
        values = dict(mark.kwargs, importer=mark.args[0])
        item.config.stash[_RECORDS].add(item.nodeid, report.outcome, values, params,
                                        report.duration)


def pytest_sessionfinish(session):
    session.config.stash[_RECORDS].save()


def pytest_collection_modifyitems(config, items):
    for item in items:
        fixtures = getattr(item, "fixturenames", ())
        if ("fmu_dir" in fixtures or "all_platforms_dir" in fixtures
                or item.get_closest_marker("slow_loop")):
            item.add_marker(pytest.mark.integration)


@pytest.fixture(scope="session")
def fmu_dir(tmp_path_factory):
    """A folder holding freshly built FMUs of both backends (every model folder), built by
    :func:`hosm.builder.build`; the native ones with this machine's binary only (the quick
    build: the tests that run them here need no other)."""
    d = tmp_path_factory.mktemp("fmus")
    builder.build(d, quiet=True, platforms="host")
    return d


@pytest.fixture(scope="session")
def all_platforms_dir(tmp_path_factory):
    """A folder holding the native FMUs as ``hosm build`` makes them by default: a binary
    for every platform of :data:`hosm.builder.platforms.PLATFORMS` (built once per session)."""
    d = tmp_path_factory.mktemp("fmus_all")
    builder.build(d, quiet=True, backends=("native",), platforms="all")
    return d / builder.NATIVE_SUBDIR
