"""Build the documentation site (``make docs``): stage ``docs/`` with its generated pages, run
Sphinx with warnings as errors, then check every internal link of the result.

    python tools/build_docs.py [--out build/docs] [--build-dir build] [--no-build]

Writes ``OUT/html`` (the site), ``OUT/src`` (the staged sources Sphinx reads) and
``OUT/work`` (what the gallery's examples write). Generated at every build, never committed:

- ``models/``: one page per model folder (:mod:`hosm.models`): the model's manifest at a
  glance, then its ``fmu_src/<Model>/README.md`` included (the README is the source: its
  variable table is generated from ``interface.csv`` by ``python -m hosm.modeldocs``);
- ``api/``: one page per module of :data:`API_MODULES` (autodoc + numpydoc);
- ``measurements/``: the committed measurement files (``docs/measurements/*.json``, written
  by the commands that measured them, with their date, commit, machine and load) as tables;
- ``gallery/``: sphinx-gallery runs every ``examples/*.py`` on the FMUs of ``--build-dir``
  (built first unless ``--no-build``) and shows its printed figures and its plot.

Exit status 0 when Sphinx reports no warning and no internal link or anchor is broken.
"""
import argparse
import html.parser
import importlib
import json
import os
import pkgutil
import shutil
import subprocess
import sys
import time
import urllib.parse
from pathlib import Path

REPO = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(REPO))

from hosm import models as _models  # noqa: E402 (the checkout's, found through sys.path)

#: the modules of the API reference (and of tests/test_docstrings.py): every module of
#: hosm_core, every model's component (its folder's model.py), and the public parts of hosm
#: a user scripts against
API_MODULES = (
    [f"hosm_core.{m.name}" for m in pkgutil.iter_modules([str(REPO / "hosm_core")])]
    + [_models.component(name).__module__ for name in _models.names()]
    + ["hosm.master", "hosm.fmi_log", "hosm.scenario", "hosm.chattering", "hosm.system",
       "hosm.models",
       "hosm.backends", "hosm.builder", "hosm.builder.common", "hosm.builder.pythonfmu",
       "hosm.builder.native", "hosm.builder.model_description", "hosm.builder.fmu_docs",
       "hosm.sweep", "hosm.sweep.plan", "hosm.sweep.points", "hosm.sweep.warm",
       "hosm.sweep.execute", "hosm.sweep.results", "hosm.sweep.analysis", "hosm.tuning"])

#: the API reference's sections: title -> module prefix
API_SECTIONS = {"The numerical core (hosm_core)": "hosm_core.",
                "The models' components (fmu_src/<Model>/model.py)": "fmu_src.",
                "Co-simulation: master, system, scenarios": ("hosm.master", "hosm.fmi_log",
                                                             "hosm.system", "hosm.scenario",
                                                             "hosm.chattering",
                                                             "hosm.backends"),
                "Models and the build": ("hosm.models", "hosm.builder"),
                "Sweeps on Dask": ("hosm.sweep",),
                "Tuning": ("hosm.tuning",)}


def _title(text, char="="):
    return f"{text}\n{char * len(text)}\n"


# -- generated pages ---------------------------------------------------------------------------

def model_page(name, folder):
    """The Markdown page of model ``name``, to be written into ``folder``: its manifest at a
    glance, then its README (included by a path relative to ``folder``)."""
    from hosm import models
    m = models.get(name)
    readme = m.readme.read_text(encoding="utf-8").splitlines()
    title = readme[0][2:].strip() if readme and readme[0].startswith("# ") else name
    fmus = [f"`build/{name}.fmu` (pythonfmu, FMI 2.0 co-simulation)"]
    if m.native:
        fmus.append(f"`build/native/{name}.fmu` (native C, FMI 2.0 co-simulation, with "
                    "binaries for linux64, aarch64-linux, win64 and darwin64, and `sources/` for "
                    f"other platforms); `build/native/fmi3/{name}.fmu` (FMI 3.0)")
    component = (f"{{py:class}}`{m.component.__module__}.{name}` (`model.py`), over "
                 "{doc}`hosm_core </api/index>`")
    lines = [f"(model-{name})=", f"# {title}", "", f"*{m.description}.*", "",
             f"| at a glance | {name} |", "|---|---|",
             f"| FMUs | {'; '.join(fmus)} |",
             f"| equations | {component} |",
             f"| source folder | `fmu_src/{name}/`: `model.toml`, `interface.csv`, "
             f"`model.py`, `README.md`{', `model.c`' if m.native else ''} |",
             "| inside each FMU | `documentation/index.html`: this page's README, rendered |",
             "",
             f"```{{include}} {os.path.relpath(m.readme, folder)}",
             ":start-line: 1" if readme and readme[0].startswith("# ") else "",
             "```", ""]
    return "\n".join(lines)


def models_index(names):
    from hosm import models
    lines = ["# The FMUs", "",
             "One page per model folder `fmu_src/<Model>/`, generated at every build from the "
             "folder itself: the variables come from `interface.csv`, the semantics, "
             "equations and references from the model's `README.md`. Which file to take for "
             "which host: {doc}`/guides/toolchains`.", "",
             "| model | what it is | native FMU |", "|---|---|---|"]
    for n in names:
        m = models.get(n)
        lines.append(f"| [{n}]({n}.md) | {m.description} | {'yes' if m.native else 'no'} |")
    lines += ["", "```{toctree}", ":hidden:", "", *names, "```", ""]
    return "\n".join(lines)


def api_page(module):
    return "\n".join([_title(module), f".. automodule:: {module}", ""])


def api_index(modules):
    lines = [_title("API reference"),
             "Every public function and class of :mod:`hosm_core` (the numerical core every FMU "
             "bundles), of each model's component (``fmu_src/<Model>/model.py``) and the "
             "public parts of :mod:`hosm`, from their numpydoc docstrings. "
             "``tests/test_docstrings.py`` fails on a public function without a docstring or "
             "with a parameter its docstring does not document.", ""]
    for section, prefix in API_SECTIONS.items():
        mods = [m for m in modules if m.startswith(prefix)]
        lines += [_title(section, "-"), ".. toctree::", "   :maxdepth: 1", "",
                  *[f"   {m}" for m in mods], ""]
    return "\n".join(lines)


def _fmt(value):
    if isinstance(value, float):
        return f"{value:.3g}"
    if isinstance(value, (list, tuple)):
        return ", ".join(_fmt(v) for v in value)
    return "" if value is None else str(value)


def _chattering_cells(c):
    """TV(u)/s and the saturated share of an implicit-law record, explicit -> implicit."""
    e, i = c.get("explicit_chattering"), c.get("chattering")
    if not (e and i):
        return "", ""
    return (f"{e['tv_per_s']:.3g} -> {i['tv_per_s']:.3g}",
            f"{100 * e['saturated_share']:.1f} % -> {100 * i['saturated_share']:.1f} %")


def _implicit_table(cases):
    """The implicit-law rows of a reproduce report (``hosm.report.implicit_record``)."""
    rows = []
    for c in cases:
        for j, o in enumerate(c["ours"]):
            cells = _chattering_cells(c) if j == 0 else ("", "")
            rows.append([c["case"], c["tau"], c["window"], j, c["explicit"][j], o,
                         c["explicit_over_implicit"][j], *cells,
                         c.get("plant", "") if j == 0 else ""])
    return {"title": "Beyond the paper: the implicit law",
            "text": "The loops with law_discretization = 1 beside the same loops with the "
                    "explicit law; TV(u)/s and the share of the window's steps at "
                    "abs(u) = alpha, explicit -> implicit; how the plant is stepped (the "
                    "car: explicit Euler as the paper, or classical RK4).",
            "columns": ["case", "tau", "window [s]", "j", "explicit", "implicit",
                        "explicit / implicit", "TV(u)/s", "at alpha", "plant"], "rows": rows}


def _tables(doc):
    """The tables of a measurement file: its own ``tables``, or those of a known format
    (``hosm reproduce --json``, ``hosm bench --json``)."""
    if "tables" in doc:
        return doc["tables"]
    if doc.get("schema") == "hosm-reproduce/1":
        paper = [c for c in doc["cases"] if "exact" not in c and "explicit" not in c]
        beyond = [c for c in doc["cases"] if "exact" in c]
        implicit = [c for c in doc["cases"] if "explicit" in c]
        out = [{"title": "The paper's table",
                "text": "sup abs(sigma^(j)) over the window, through the FMUs: ours / the "
                        "paper's (ratio); within 3x is the target.",
                "columns": ["case", "tau", "window [s]", "ordering", "j", "ours", "paper",
                            "ratio"],
                "rows": [[c["case"], c["tau"], c["window"], c["ordering"], j, o,
                          (c["paper"] or [None] * 9)[j], c["ratio"][j]]
                         for c in paper for j, o in enumerate(c["ours"])]}]
        if beyond:
            out.append({"title": "Beyond the paper: output feedback from sigma alone",
                        "text": "The same loops fed sigma alone (the controller's own "
                                "differentiator), beside the paper and the loop fed the "
                                "exact derivatives.",
                        "columns": ["case", "tau", "window [s]", "j", "ours", "paper",
                                    "ours / paper", "exact", "ours / exact"],
                        "rows": [[c["case"], c["tau"], c["window"], j, o,
                                  (c["paper"] or [None] * 9)[j], c["ratio"][j], c["exact"][j],
                                  c["exact_ratio"][j]]
                                 for c in beyond for j, o in enumerate(c["ours"])]})
        if implicit:
            out.append(_implicit_table(implicit))
        return out
    if "rows" in doc and "ratios" in doc:
        return [{"title": "Rows", "text": f"{doc['steps']} and {doc['steps'] // 10} steps of "
                 f"tau = {doc['tau']:g} s, best of {doc['repeats']}.",
                 "columns": ["row", "what", "us per step", "setup ms"],
                 "rows": [[r["name"], r.get("what", ""), r["us_per_step"], r["setup_ms"]]
                          for r in doc["rows"]]},
                {"title": "Ratios", "text": "Each ratio within this one run.",
                 "columns": ["ratio", "measured"],
                 "rows": [[k, v] for k, v in doc["ratios"].items()]}]
    return []


def measurement_page(path):
    """A measurement file (written by a command with ``--json``) as a Markdown page: its
    metadata, then each table it holds."""
    doc = json.loads(path.read_text(encoding="utf-8"))
    meta = doc.get("meta", {})
    title = meta.get("title", path.stem)
    lines = [f"# {title}", "", meta.get("what", ""), "",
             "| measured | |", "|---|---|",
             f"| command | `{meta.get('command', '?')}` |",
             f"| date (UTC) | {meta.get('date', '?')} |",
             f"| commit | `{meta.get('commit', '?')}`{' (with local changes)' if meta.get('dirty') else ''} |",
             f"| machine | {meta.get('machine', '?')} |",
             f"| load average (1, 5, 15 min) at the start | {_fmt(meta.get('load'))} |",
             f"| Python, numpy, fmpy, pythonfmu | {_fmt(meta.get('versions'))} |",
             "", f"The file: `docs/measurements/{path.name}`, written by the command above; "
             "this page is generated from it at every docs build (no figure here is typed).", ""]
    for table in _tables(doc):
        cols = table["columns"]
        lines += [f"## {table['title']}", "", table.get("text", ""), "",
                  "| " + " | ".join(cols) + " |", "|" + "---|" * len(cols)]
        lines += ["| " + " | ".join(_fmt(c) for c in row) + " |" for row in table["rows"]]
        lines.append("")
    return "\n".join(lines)


def measurements_index(paths):
    lines = ["# Benchmarks and measurements", "",
             "Each page below is generated from a file that a benchmark command wrote with its "
             "metadata (date, commit, machine, load, the exact command). Machines are noisy: "
             "compare the ratios of one run, and rerun the command on your own machine. Speed "
             "is never asserted in a test (see {doc}`/design/index`).", "",
             "To refresh a page, run its command again from the repository root and commit the "
             "file: the next docs build shows it.", "",
             "```{toctree}", ":maxdepth: 1", "", *[p.stem for p in paths], "```", ""]
    return "\n".join(lines)


def stage(dest):
    """Copy ``docs/`` and ``examples/`` into ``dest`` and write the generated pages."""
    from hosm import models
    if dest.exists():
        shutil.rmtree(dest)
    shutil.copytree(REPO / "docs", dest, ignore=shutil.ignore_patterns(
        "__pycache__", "conf.py", "_build", "_ext"))
    for script in sorted((REPO / "examples").glob("*.py")):
        shutil.copyfile(script, dest / "_examples" / script.name)
    names = models.names()
    (dest / "models").mkdir()
    (dest / "models" / "index.md").write_text(models_index(names), encoding="utf-8")
    for n in names:
        (dest / "models" / f"{n}.md").write_text(model_page(n, dest / "models"), encoding="utf-8")
    (dest / "api").mkdir()
    (dest / "api" / "index.rst").write_text(api_index(API_MODULES), encoding="utf-8")
    for mod in API_MODULES:
        importlib.import_module(mod)        # a module that does not import fails here
        (dest / "api" / f"{mod}.rst").write_text(api_page(mod), encoding="utf-8")
    paths = sorted((REPO / "docs" / "measurements").glob("*.json"))
    out = dest / "measurements"
    for p in out.glob("*.json"):
        p.unlink()
    (out / "index.md").write_text(measurements_index(paths), encoding="utf-8")
    for p in paths:
        (out / f"{p.stem}.md").write_text(measurement_page(p), encoding="utf-8")
    return dest


# -- the internal link check ---------------------------------------------------------------------

class _Links(html.parser.HTMLParser):
    def __init__(self):
        super().__init__()
        self.ids, self.links = set(), []

    def handle_starttag(self, tag, attrs):
        a = dict(attrs)
        if a.get("id"):
            self.ids.add(a["id"])
        if tag == "a" and a.get("name"):
            self.ids.add(a["name"])
        for key in ("href", "src"):
            if a.get(key) and not (tag == "link" and a.get("rel") == "canonical"):
                self.links.append((tag, key, a[key]))


def check_links(html_dir):
    """The broken internal links of the built site: ``(page, link)`` for every ``href`` or
    ``src`` to a file of the site that does not exist, or to an anchor (``#id``) that the
    target page does not define. External links (with a scheme) are not followed."""
    html_dir = Path(html_dir)
    pages = {p: _parse(p) for p in html_dir.rglob("*.html")}
    broken = []
    for page, parsed in sorted(pages.items()):
        for _, _, link in parsed.links:
            url = urllib.parse.urlsplit(link)
            if url.scheme or link.startswith("//"):
                continue
            target = page if not url.path else (page.parent / urllib.parse.unquote(url.path))
            target = Path(os.path.normpath(target))
            if target.is_dir():
                target = target / "index.html"
            rel = page.relative_to(html_dir).as_posix()
            if not target.exists():
                broken.append((rel, link))
            elif url.fragment and target.suffix == ".html":
                ids = pages[target].ids if target in pages else _parse(target).ids
                if urllib.parse.unquote(url.fragment) not in ids:
                    broken.append((rel, link))
    return broken


def _parse(path):
    p = _Links()
    p.feed(path.read_text(encoding="utf-8", errors="replace"))
    return p


# -- the build ----------------------------------------------------------------------------------

def build(out, build_dir=None, fmus=True, quiet=False):
    """Stage, run Sphinx (``-W --keep-going``) and check the links; returns (exit status,
    seconds). ``build_dir``: where the FMUs are (built there first when ``fmus``)."""
    from hosm import builder as hosm_build
    t0 = time.monotonic()
    out = Path(out).resolve()
    fmu_folder = hosm_build.common.resolve_dest(build_dir)
    if fmus:
        hosm_build.build(fmu_folder, quiet=True)
    src = stage(out / "src")
    work = out / "work"
    env = dict(os.environ, HOSM_DOCS_FMUS=str(fmu_folder), HOSM_DOCS_WORK=str(work),
               MPLBACKEND="Agg", DASK_LOGGING__DISTRIBUTED="error", PYTHONPATH=os.pathsep.join(
                   [str(REPO)] + [p for p in [os.environ.get("PYTHONPATH")] if p]))
    cmd = [sys.executable, "-m", "sphinx", "-W", "--keep-going", "-b", "html", "-c",
           str(REPO / "docs"), "-d", str(out / "doctrees"), str(src), str(out / "html")]
    if quiet:
        cmd.insert(3, "-q")
    status = subprocess.run(cmd, env=env, cwd=REPO).returncode
    if status == 0:
        broken = check_links(out / "html")
        for page, link in broken:
            print(f"build_docs: broken internal link in {page}: {link}", file=sys.stderr)
        status = 1 if broken else 0
    return status, time.monotonic() - t0


def main(argv=None):
    ap = argparse.ArgumentParser(prog="tools/build_docs.py", description=__doc__.split("\n")[0])
    ap.add_argument("--out", default=str(REPO / "build" / "docs"),
                    help="output folder (html/, src/, work/ inside; default build/docs)")
    ap.add_argument("--build-dir", default=None, help="the FMUs' build folder (default build/)")
    ap.add_argument("--no-build", action="store_true", help="do not run hosm build first")
    ap.add_argument("--quiet", action="store_true", help="Sphinx's -q")
    args = ap.parse_args(argv)
    status, seconds = build(args.out, args.build_dir, fmus=not args.no_build, quiet=args.quiet)
    print(f"build_docs: {'ok' if status == 0 else 'FAILED'} in {seconds:.0f} s: "
          f"{Path(args.out) / 'html' / 'index.html'}")
    return status


if __name__ == "__main__":
    sys.exit(main())
