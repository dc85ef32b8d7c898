"""Compatibility information: which importer ran which FMU, with what result.

The FMI project names "compatibility information" as the successor of the FMI Cross-Check:
per FMU, FMI version and platform, the importers it was tested with, their versions, what was
run and the result. Two sources feed it:

- **the test suite**: every test marked ``@pytest.mark.importer(...)`` leaves a record (the
  importer, the FMUs, what the test checks, its outcome, the date and the commit) in
  ``build/compatibility/test-records.json``, written by the plugin in ``tests/conftest.py``
  through :class:`TestRecords` (a run updates the records of the tests it ran and keeps the
  others);
- **runs made by hand** (tools the project does not install: fmusim, the FMU Compliance
  Checker, OMSimulator): ``docs/compatibility/by-hand.toml``, each entry with its date and
  the commit of the FMUs it ran.

``hosm compatibility`` (:func:`write`) merges both into ``build/compatibility.json`` and
renders ``docs/compatibility.md``.
"""
import datetime
import importlib.metadata
import json
import subprocess
import tomllib
from dataclasses import dataclass
from pathlib import Path

from hosm_core.errors import HosmError

ROOT = Path(__file__).resolve().parent.parent
TEST_RECORDS = ROOT / "build" / "compatibility" / "test-records.json"
BY_HAND = ROOT / "docs" / "compatibility" / "by-hand.toml"
JSON_OUT = ROOT / "build" / "compatibility.json"
PAGE = ROOT / "docs" / "compatibility.md"
#: the format of the two JSON files
SCHEMA = "hosm-compatibility/1"

__all__ = ["CompatibilityError", "Importer", "IMPORTERS", "RESULTS", "FMU_KINDS",
           "importer_version", "TestRecords", "resolve", "by_hand", "not_run", "entries",
           "as_json", "render", "write"]


class CompatibilityError(HosmError, ValueError):
    """A record or the by-hand file names an unknown importer, model or result, or lacks a
    field."""


@dataclass(frozen=True)
class Importer:
    """One importing tool.

    Attributes
    ----------
    name : str
        The key the markers and the by-hand file use.
    title : str
        How the page names it.
    version : callable or None
        Returns its version where it runs (the tests' importers); None for a tool run by hand,
        whose entry states the version.
    """

    name: str
    title: str
    version: object = None


def _package(name):
    return lambda: importlib.metadata.version(name)


def _first_line(cmd):
    def version():
        try:
            out = subprocess.run(cmd, capture_output=True, text=True, timeout=60)
        except (OSError, subprocess.TimeoutExpired) as exc:
            return f"not runnable ({type(exc).__name__})"
        return (out.stdout or out.stderr).strip().splitlines()[0]
    return version


#: every importer of the page, in its column order
IMPORTERS = {i.name: i for i in (
    Importer("fmpy", "fmpy", _package("fmpy")),
    Importer("fmpy-ssp", "fmpy SSP", _package("fmpy")),
    Importer("libcosim", "libcosim (libcosimpy)", _package("libcosimpy")),
    Importer("ecos", "Ecos API (ecospy)", _package("ecospy")),
    Importer("ecos-cli", "Ecos CLI", _package("ecospy")),
    Importer("c-host", "our C hosts (gcc)", _first_line(["gcc", "--version"])),
    Importer("qemu", "qemu-aarch64", _first_line(["qemu-aarch64-static", "--version"])),
    Importer("wine", "wine (win64)", _first_line(["wine", "--version"])),
    Importer("fmusim", "fmusim"),
    Importer("fmu-checker", "FMU Compliance Checker"),
    Importer("omsimulator", "OMSimulator"),
)}

#: the results a record may have: the tests' outcomes, and "issue" for a by-hand run that
#: worked but found something (named in its details)
RESULTS = ("passed", "failed", "issue")

#: (backend, FMI version) -> how the page names the FMU files
FMU_KINDS = {("python", 2): "pythonfmu, FMI 2.0 (build/)",
             ("native", 2): "native, FMI 2.0 (build/native/)",
             ("native", 3): "native, FMI 3.0 (build/native/fmi3/)"}

_MARK = {"passed": "pass", "failed": "FAIL", "issue": "pass, issue"}


_VERSIONS = {}


def importer_version(name):
    """The version of importer ``name`` on this machine (read once per process).

    Parameters
    ----------
    name : str
        A key of :data:`IMPORTERS` whose version can be read here.
    """
    if name not in _VERSIONS:
        imp = _importer(name)
        if imp.version is None:
            raise CompatibilityError(f"importer {name!r} is run by hand: its entry in "
                                     f"{BY_HAND.name} states the version")
        try:
            _VERSIONS[name] = imp.version()
        except importlib.metadata.PackageNotFoundError:
            _VERSIONS[name] = "not installed"
    return _VERSIONS[name]


def _importer(name):
    if name not in IMPORTERS:
        raise CompatibilityError(f"importer {name!r}: expected one of {', '.join(IMPORTERS)}")
    return IMPORTERS[name]


def _git(*args):
    try:
        out = subprocess.run(["git", "-C", str(ROOT), *args], capture_output=True, text=True,
                             timeout=30)
    except (OSError, subprocess.TimeoutExpired):
        return None
    return out.stdout.strip() if out.returncode == 0 else None


def _commit():
    """The checkout's commit, ``+changes`` when tracked files differ from it."""
    head = _git("rev-parse", "--short=12", "HEAD")
    if head is None:
        return "unknown"
    return head + ("+changes" if _git("status", "--porcelain", "--untracked-files=no") else "")


def _check_entry(entry, where):
    from . import models
    for key in ("importer", "version", "models", "backend", "fmi", "platform", "what",
                "result", "date", "commit"):
        if key not in entry:
            raise CompatibilityError(f"{where}: no {key!r} (expected importer, version, models, "
                                     "backend, fmi, platform, what, result, date, commit)")
    _importer(entry["importer"])
    if (entry["backend"], entry["fmi"]) not in FMU_KINDS:
        raise CompatibilityError(f"{where}: backend {entry['backend']!r}, fmi {entry['fmi']!r}: "
                                 f"expected one of {sorted(FMU_KINDS)}")
    known = models.names(entry["backend"])
    for m in entry["models"]:
        if m not in known:
            raise CompatibilityError(f"{where}: model {m!r}: expected one of {', '.join(known)}")
    if entry["result"] not in RESULTS:
        raise CompatibilityError(f"{where}: result {entry['result']!r}: expected one of "
                                 f"{', '.join(RESULTS)}")
    return entry


class TestRecords:
    """The records of the importer tests, kept in a JSON file keyed by test id and importer
    (a run replaces the records of the tests it ran and keeps the others).

    Parameters
    ----------
    path : path-like, optional
        The file (default :data:`TEST_RECORDS`).
    """

    __test__ = False  # not a pytest test class

    def __init__(self, path=None):
        self.path = Path(path or TEST_RECORDS)
        self.new = {}
        self.date = datetime.datetime.now(datetime.timezone.utc).strftime("%Y-%m-%d")
        self.commit = None

    def add(self, test_id, outcome, mark, params, duration=0.0):
        """Record one test's outcome.

        Parameters
        ----------
        test_id : str
            The test's node id.
        outcome : str
            ``"passed"`` or ``"failed"``.
        mark : dict
            The marker's values: ``importer`` (required), ``models``, ``backend``, ``fmi``,
            ``platform``, ``what``; each a value or a callable of ``params``.
        params : dict
            The test's parameters (its callspec).
        duration : float, optional
            Seconds the test took.
        """
        if self.commit is None:
            self.commit = _commit()
        value = resolve(mark, params)
        importer = value["importer"]
        entry = {"importer": importer, "version": importer_version(importer),
                 "models": value["models"], "backend": value["backend"], "fmi": value["fmi"],
                 "platform": value["platform"],
                 "what": value.get("what", ""), "result": outcome, "date": self.date,
                 "commit": self.commit, "how": "test", "test": test_id,
                 "seconds": round(float(duration), 1)}
        self.new[f"{test_id} [{importer}]"] = _check_entry(entry, test_id)

    def save(self):
        """Merge the new records into the file (created with its folder if missing), under a
        file lock: pytest-xdist's workers each merge their own."""
        from filelock import FileLock
        if not self.new:
            return None
        self.path.parent.mkdir(parents=True, exist_ok=True)
        with FileLock(str(self.path) + ".lock"):
            old = self.load(self.path)
            old.update(self.new)
            tmp = self.path.with_suffix(".tmp")
            tmp.write_text(json.dumps({"schema": SCHEMA, "records": old}, indent=1,
                                      sort_keys=True) + "\n")
            tmp.replace(self.path)
        return self.path

    @staticmethod
    def load(path):
        """``{test id: record}`` of a records file ({} when there is none).

        Parameters
        ----------
        path : path-like
            The file.
        """
        path = Path(path)
        if not path.is_file():
            return {}
        doc = json.loads(path.read_text())
        if doc.get("schema") != SCHEMA:
            raise CompatibilityError(f"{path}: schema {doc.get('schema')!r}, expected {SCHEMA}")
        return doc["records"]


def resolve(mark, params):
    """A marker's values for one test: each callable applied to the test's parameters; the
    models the marker's ``models``, else those of its ``scenario``, else the test's ``model``
    or the models of its scenario ``name``; the backend from ``backend``, the FMI version
    from ``fmi`` (default 2), the platform x86_64-linux.

    Parameters
    ----------
    mark : dict
        The ``importer`` marker's keyword arguments (and ``importer``).
    params : dict
        The test's parameters.
    """
    value = {k: (v(params) if callable(v) else v) for k, v in mark.items()}
    backend = value.get("backend") or params.get("backend")
    if backend is None:
        raise CompatibilityError(f"importer {value.get('importer')!r}: no backend (expected "
                                 "the marker's backend or a 'backend' parameter)")
    models = value.get("models") or (_models_of({"name": value["scenario"]})
                                     if value.get("scenario") else _models_of(params))
    return {"importer": value["importer"], "models": sorted(models), "backend": backend,
            "fmi": int(value.get("fmi") or params.get("fmi") or 2),
            "platform": value.get("platform", "x86_64-linux"), "what": value.get("what", "")}


def _models_of(params):
    """A test's models from its parameters: ``model``, or the models of scenario ``name``."""
    from . import scenario as sc
    if "model" in params:
        return [params["model"]]
    if "name" in params:
        return sorted(set(sc.load(params["name"]).models.values()))
    raise CompatibilityError(f"parameters {sorted(params)}: expected 'model' or a scenario "
                             "'name', or the marker's models")


def by_hand(path=None):
    """The runs made by hand: the ``[[run]]`` entries of ``docs/compatibility/by-hand.toml``,
    checked.

    Parameters
    ----------
    path : path-like, optional
        The file (default :data:`BY_HAND`).
    """
    runs = _by_hand_file(path).get("run", [])
    path = Path(path or BY_HAND)
    out = []
    for i, run in enumerate(runs):
        entry = dict(run, how="by hand")
        if entry.get("models") == ["*"]:
            from . import models
            entry["models"] = list(models.names(entry.get("backend", "native")))
        out.append(_check_entry(entry, f"{path.name} run {i + 1}"))
    return out


def _by_hand_file(path):
    path = Path(path or BY_HAND)
    try:
        return tomllib.loads(path.read_text(encoding="utf-8"))
    except OSError as exc:
        raise CompatibilityError(f"{path}: cannot be read ({exc.strerror})") from None
    except tomllib.TOMLDecodeError as exc:
        raise CompatibilityError(f"{path}: not TOML ({exc})") from None


def not_run(path=None):
    """The importers that could not be run here: the ``[[not_run]]`` entries (``importer``,
    ``reason``) of the by-hand file.

    Parameters
    ----------
    path : path-like, optional
        The file (default :data:`BY_HAND`).
    """
    out = []
    for i, entry in enumerate(_by_hand_file(path).get("not_run", [])):
        where = f"{Path(path or BY_HAND).name} not_run {i + 1}"
        if set(entry) != {"importer", "reason"}:
            raise CompatibilityError(f"{where}: keys {sorted(entry)}: expected importer, reason")
        _importer(entry["importer"])
        out.append(dict(entry))
    return out


def entries(test_records=None, by_hand_file=None):
    """Every record, the tests' and the by-hand runs', as dicts (see :class:`TestRecords`).

    Parameters
    ----------
    test_records : path-like, optional
        The tests' records (default :data:`TEST_RECORDS`).
    by_hand_file : path-like, optional
        The by-hand runs (default :data:`BY_HAND`).
    """
    return list(TestRecords.load(test_records or TEST_RECORDS).values()) + by_hand(by_hand_file)


def _fmus(records):
    """``{(model, backend, fmi, platform): {importer: [records]}}``."""
    table = {}
    for r in records:
        for m in r["models"]:
            key = (m, r["backend"], r["fmi"], r["platform"])
            table.setdefault(key, {}).setdefault(r["importer"], []).append(r)
    return table


def _verdict(records):
    results = {r["result"] for r in records}
    return "failed" if "failed" in results else "issue" if "issue" in results else "passed"


def as_json(records, generated, unavailable=()):
    """The machine-readable document (``build/compatibility.json``).

    Parameters
    ----------
    records : list of dict
        :func:`entries`.
    generated : str
        When it was made (ISO date) and from which commit.
    unavailable : list of dict, optional
        :func:`not_run`.
    """
    fmus = []
    for (model, backend, fmi, platform), by_importer in sorted(_fmus(records).items()):
        fmus.append({"model": model, "backend": backend, "fmi": f"{fmi}.0",
                     "platform": platform, "importers": [
                         {"importer": name, "result": _verdict(rs), "runs": [
                             {k: r[k] for k in ("version", "how", "what", "result", "date",
                                                "commit", "test", "source", "details")
                              if k in r}
                             for r in rs]}
                         for name, rs in sorted(by_importer.items(),
                                                key=lambda x: list(IMPORTERS).index(x[0]))]})
    return {"schema": SCHEMA, "generated": generated, "fmus": fmus,
            "not_run": [dict(u, title=IMPORTERS[u["importer"]].title) for u in unavailable]}


def _cell(rs):
    if not rs:
        return "-"
    return _MARK[_verdict(rs)] + ("" if all(r["how"] == "test" for r in rs) else " (h)")


def render(records, generated, unavailable=()):
    """The Markdown page (``docs/compatibility.md``).

    Parameters
    ----------
    records : list of dict
        :func:`entries`.
    generated : str
        When it was made (ISO date) and from which commit.
    unavailable : list of dict, optional
        :func:`not_run`.
    """
    table = _fmus(records)
    used = [n for n in IMPORTERS if any(n in v for v in table.values())]
    lines = ["# Compatibility information", "",
             "Which importers ran the project's FMUs, with which version, what was run and the "
             "result: per model, FMU kind (backend and FMI version) and platform. Generated by "
             "`hosm compatibility` from the test suite's records "
             "(`build/compatibility/test-records.json`, written by every test marked "
             "`importer`) and from the runs made by hand (`docs/compatibility/by-hand.toml`); "
             "the same as JSON: `build/compatibility.json`. (h): run by hand.", "",
             f"Generated {generated}.", ""]
    for (backend, fmi), title in FMU_KINDS.items():
        keys = sorted(k for k in table if (k[1], k[2]) == (backend, fmi))
        if not keys:
            continue
        lines += [f"## {title}", "",
                  "| model | platform | " + " | ".join(IMPORTERS[n].title for n in used) + " |",
                  "|---|---|" + "---|" * len(used)]
        for key in keys:
            lines.append(f"| {key[0]} | {key[3]} | "
                         + " | ".join(_cell(table[key].get(n, [])) for n in used) + " |")
        lines.append("")
    lines += ["## What was run", ""]
    for name in used:
        runs = [r for r in records if r["importer"] == name]
        lines += [f"### {IMPORTERS[name].title}", ""]
        groups = {}
        for r in runs:
            what = r["what"] or r.get("test", "")
            groups.setdefault((r["how"], r["version"], what, r["result"], r.get("details", "")),
                              []).append(r)
        for (how, version, what, result, details), rs in sorted(groups.items()):
            kinds = sorted({(r["backend"], r["fmi"], r["platform"]) for r in rs})
            models = sorted({m for r in rs for m in r["models"]})
            dates = sorted({f"{r['date']} at {r['commit']}" if r["commit"] != r["date"]
                            else f"date and commit {r['date']}" for r in rs})
            kind_text = "; ".join(f"{b} FMI {f}.0 {p}" for b, f, p in kinds)
            sources = sorted({r["source"] for r in rs if r.get("source")})
            lines.append(f"- **{_MARK[result]}** ({how}; {version}): {what}. "
                         f"{', '.join(models)} ({kind_text}); {', '.join(dates)}."
                         + (f" {details}" if details else "")
                         + (f" Source: {'; '.join(sources)}." if sources else ""))
            tests = sorted({r["test"] for r in rs if "test" in r})
            if tests:
                shown = ", ".join(f"`{t}`" for t in tests[:3])
                more = f" and {len(tests) - 3} more" if len(tests) > 3 else ""
                lines.append(f"  Tests: {shown}{more}.")
        lines.append("")
    if unavailable:
        lines += ["## Not run here", "",
                  "Importers that the project's own install scripts cannot install on this "
                  "machine or in CI; what is listed above for them was run by hand elsewhere.",
                  ""]
        lines += [f"- **{IMPORTERS[u['importer']].title}**: {u['reason']}" for u in unavailable]
        lines.append("")
    return "\n".join(lines).rstrip() + "\n"


def write(test_records=None, by_hand_file=None, json_out=None, page=None):
    """``hosm compatibility``: write ``build/compatibility.json`` and ``docs/compatibility.md``
    from the test records and the by-hand runs; return the two paths.

    Parameters
    ----------
    test_records, by_hand_file : path-like, optional
        As for :func:`entries`.
    json_out : path-like, optional
        The JSON file (default :data:`JSON_OUT`).
    page : path-like, optional
        The Markdown page (default :data:`PAGE`).
    """
    records = entries(test_records, by_hand_file)
    if not any(r["how"] == "test" for r in records):
        raise CompatibilityError(f"{test_records or TEST_RECORDS}: no test records: run the "
                                 f"importer tests first (pytest -m importer)")
    unavailable = not_run(by_hand_file)
    tested = [r for r in records if r["how"] == "test"]
    generated = (f"{max(r['date'] for r in tested)} from the tests' records at commit "
                 f"{', '.join(sorted({r['commit'] for r in tested}))}")
    json_out, page = Path(json_out or JSON_OUT), Path(page or PAGE)
    json_out.parent.mkdir(parents=True, exist_ok=True)
    json_out.write_text(json.dumps(as_json(records, generated, unavailable), indent=1) + "\n")
    page.write_text(render(records, generated, unavailable), encoding="utf-8")
    return json_out, page
