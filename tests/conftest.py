"""Shared fixtures, the test tiers and the marks by need.

Marks (pyproject.toml registers them; ``--strict-markers`` refuses any other):

- ``fmus``: builds FMUs or runs the built ones (any test that takes :func:`fmu_dir` or
  :func:`all_platforms_dir` gets it here);
- ``tools``: runs an external tool: wine, qemu, Chromium, Ecos, libcosim, gcc, valgrind
  (installed by ``make .venv/.installed``; a missing one fails the test, naming it);
- ``slow``: an in-process loop or computation of more than a few seconds;
- ``integration``: everything outside the fast tier. Every ``fmus``, ``tools`` or ``slow``
  test gets it here, so that a new test cannot slip into the fast tier by naming only its
  need; a test with none of the three needs (child processes, a wheel build) takes it alone.

Tiers::

    pytest -m "not integration"         # the fast tier: the numerical core, the tables, the
                                        # FMU slave classes called directly, the CLI's
                                        # bad-input lines in process (well under a minute)
    pytest -m "not tools"               # all but the external tools
    pytest -m fmus                      # the built FMUs only
    pytest -n 2 --dist loadgroup        # everything on both cores: make test

The built FMUs come from the FMU cache (:mod:`hosm.builder.cache`): each pytest-xdist worker
has its own session and builds :func:`fmu_dir` itself, which is a copy when the cache holds
the same inputs (the first worker to want an FMU builds it under a lock, the other copies).
Tests that share an expensive module fixture, or one that builds something other than an FMU
(the documentation site, the wheel), take ``pytest.mark.xdist_group`` so that one worker
runs them all.

Compatibility records: a test marked ``@pytest.mark.importer("NAME", ...)`` (one mark per
importer it runs the FMUs in) leaves its outcome, per importer, in
``build/compatibility/test-records.json`` (:class:`hosm.compatibility.TestRecords`; each
xdist worker merges its own under a file lock), which ``hosm compatibility`` turns into
``docs/compatibility.md`` and ``build/compatibility.json``. A failure in the test's setup
counts as failed; a skipped test leaves no record.
"""
import pytest

from hosm import builder
from hosm.compatibility import TestRecords

_RECORDS = pytest.StashKey()
_BARE_ID = pytest.StashKey()  # a test's node id without pytest-xdist's ``@group``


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
        item.config.stash[_RECORDS].add(item.stash.get(_BARE_ID, item.nodeid),
                                        report.outcome, values, params,
                                        report.duration)


def pytest_sessionfinish(session):
    session.config.stash[_RECORDS].save()


#: the marks by need; each puts its test in the integration tier
BY_NEED = ("fmus", "tools", "slow")


@pytest.hookimpl(wrapper=True)
def pytest_collection_modifyitems(config, items):
    # before every other implementation: the marks, which ``-m`` then selects by
    for item in items:
        fixtures = getattr(item, "fixturenames", ())
        if "fmu_dir" in fixtures or "all_platforms_dir" in fixtures:
            item.add_marker(pytest.mark.fmus)
        if any(item.get_closest_marker(m) for m in BY_NEED):
            item.add_marker(pytest.mark.integration)
    result = yield
    _keep_xdist_groups(items)  # after pytest-xdist's, which names the groups
    return result


def _keep_xdist_groups(items):
    """Make pytest-xdist's ``--dist loadgroup`` see the ``xdist_group`` marks on pytest 9.2.

    pytest-xdist 3.8 names a test's group by renaming the test ``<node id>@<group>`` on the
    worker, through the attribute ``_nodeid``, which pytest 9.2 no longer reads (its node id
    is a structured ``NodeId``; pytest-xdist issue 1386, open). The groups were then lost
    without a word: each worker built the documentation site, the wheel and the C masters
    itself. Here the rename is carried into the structured id; on a pytest that still reads
    ``_nodeid``, or a pytest-xdist that renames through the id, nothing changes.
    tests/test_xdist_groups.py holds a group to one worker.
    """
    for item in items:
        wanted = item.__dict__.get("_nodeid")
        if isinstance(wanted, str) and wanted != item.nodeid and hasattr(item, "_id"):
            from _pytest.nodeid import NodeId
            item.stash[_BARE_ID] = item.nodeid
            item._id = NodeId.parse(wanted)


@pytest.fixture(scope="session")
def fmu_dir(tmp_path_factory):
    """A folder holding the FMUs of both backends (every model folder), built by
    :func:`hosm.builder.build` (copies from the FMU cache where it holds the same inputs);
    the native ones with this machine's binary only (the quick build: the tests that run
    them here need no other)."""
    d = tmp_path_factory.mktemp("fmus")
    builder.build(d, quiet=True, platforms="host")
    return d


@pytest.fixture(scope="session")
def docs_site(fmu_dir, tmp_path_factory):
    """The documentation site built once (``tools/build_docs.py`` on :func:`fmu_dir`):
    (Sphinx's exit status, the output folder with ``html/``, ``src/`` and ``work/``). Its
    gallery runs every example once: tests/test_examples.py checks what the gallery printed
    and wrote (:mod:`helpers.gallery`), tests/test_docs_site.py the pages. Both take
    ``xdist_group("docs")``: one worker builds it."""
    import runpy
    site = runpy.run_path(str(builder.REPO / "tools" / "build_docs.py"))
    out = tmp_path_factory.mktemp("docs")
    status, seconds = site["build"](out, fmu_dir, fmus=False, quiet=True)
    print(f"site built in {seconds:.0f} s")
    return status, out


@pytest.fixture(scope="session")
def all_platforms_dir(tmp_path_factory):
    """A folder holding the native FMUs as ``hosm build`` makes them by default: a binary
    for every platform of :data:`hosm.builder.platforms.PLATFORMS` (built once per session).

    Its tests (tests/test_native_platforms.py) and the documentation's blocks (whose scratch
    folder is a ``hosm build`` of every platform) take ``xdist_group("all_platforms")``: on a
    fresh clone one worker builds the platforms' binaries (and the module's C masters), while
    the other runs other tests instead of waiting on the FMU cache's lock for the same
    build."""
    d = tmp_path_factory.mktemp("fmus_all")
    builder.build(d, quiet=True, backends=("native",), platforms="all")
    return d / builder.NATIVE_SUBDIR
