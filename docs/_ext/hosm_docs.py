"""The site's own Sphinx extension: the gallery's command lines, and docstrings read as the
project writes them.

- :func:`example_argv`: the command line each example runs with in the gallery
  (``sphinx_gallery_conf["reset_argv"]``): the FMUs of the docs build, a work folder per
  example, a shorter horizon where the default takes long.
- :func:`escape_pipes`: the project's docstrings and example docstrings write an absolute
  value as ``|sigma|``; reStructuredText would read that as a substitution reference. The
  pipes of prose are escaped before docutils sees them (never inside literals, literal
  blocks, directives' content or tables), for autodoc's docstrings (after numpydoc) and for
  the gallery's pages.
- :func:`meaning_below`: a model page's variable table (generated into each model's README
  by ``python -m hosm.modeldocs``, eight columns) gets each variable's meaning on a row of
  its own under the variable, across the table, so that the table fits the page's column
  and a meaning reads as a sentence (tests/test_docs_site.py measures it in Chromium).
"""
import os
import re
from pathlib import Path

REPO = Path(__file__).resolve().parent.parent.parent
FMUS = Path(os.environ.get("HOSM_DOCS_FMUS", REPO / "build")).resolve()
WORK = Path(os.environ.get("HOSM_DOCS_WORK", REPO / "out" / "gallery")).resolve()

#: per example, arguments beyond the generic ones (a shorter run where the default takes
#: long; tests/test_examples.py runs the same settings)
EXAMPLE_ARGS = {
    "own_plant_dc_motor.py": ["--stop", "4"],
    "differentiator_on_a_signal.py": ["--stop", "10"],
    "sweep_to_numpy.py": ["--workers", "2"],
}


def example_argv(gallery_conf, script_vars):
    """The command line of an example run for the gallery: for each option the script
    defines, ``--build-dir`` (the docs build's FMUs), ``--fmu`` (the FMU its default names,
    there), ``--out`` (its work folder), ``--figure`` (in its work folder); then
    :data:`EXAMPLE_ARGS`."""
    src = Path(script_vars["src_file"])
    text = src.read_text(encoding="utf-8")
    work = WORK / src.stem
    work.mkdir(parents=True, exist_ok=True)

    def has(opt):
        return re.search(rf"""["']{re.escape(opt)}["']""", text) is not None

    args = []
    if has("--build-dir"):
        args += ["--build-dir", str(FMUS)]
    if has("--fmu"):
        fmu = re.search(r'"--fmu",\s*default="build/(\w+\.fmu)"', text)
        args += ["--fmu", str(FMUS / (fmu.group(1) if fmu else "HosmController.fmu"))]
    if has("--out"):
        args += ["--out", str(work)]
    if has("--figure"):
        fig = re.search(r'"--figure",\s*default="([\w.-]+)"', text)
        args += ["--figure", str(work / (fig.group(1) if fig else f"{src.stem}.png"))]
    return args + EXAMPLE_ARGS.get(src.name, [])


_LITERAL = re.compile(r"(``.*?``|(?<![\w`]):?[\w:]*`[^`]+`_?)")


def _escape_line(line):
    parts = _LITERAL.split(line)
    return "".join(p if i % 2 else re.sub(r"(?<!\\)\|", r"\\|", p) for i, p in enumerate(parts))


def escape_pipes(lines):
    """``lines`` of reStructuredText with the pipes of prose escaped (``\\|``), in place.

    Left alone: inline literals and roles, the content of directives and literal blocks
    (``::``), line blocks and grid tables (a line starting with ``|`` or ``+``)."""
    block_indent = None
    for k, line in enumerate(lines):
        stripped = line.lstrip()
        indent = len(line) - len(stripped)
        if block_indent is not None:
            if not stripped or indent > block_indent:
                continue
            block_indent = None
        if stripped.startswith((".. ", "+")) or stripped.startswith("| ") or stripped == "|":
            if stripped.startswith(".. "):
                block_indent = indent
            continue
        lines[k] = _escape_line(line)
        if stripped.endswith("::"):
            block_indent = indent
    return lines


def _docstring(app, what, name, obj, options, lines):
    escape_pipes(lines)


def title_first_paragraph(lines):
    """A gallery page whose example's docstring starts with a sentence, not a heading: that
    first paragraph (after sphinx-gallery's label) becomes the page's title."""
    for k, line in enumerate(lines):
        if line.startswith(".. _sphx_glr_") and line.endswith(".py:"):
            start = k + 1
            while start < len(lines) and not lines[start].strip():
                start += 1
            end = start
            while end < len(lines) and lines[end].strip():
                end += 1
            if end == start or (end > start + 1 and lines[start + 1].strip()
                                 and set(lines[start + 1].strip()) <= set("=-~")):
                return lines                            # empty, or already a heading
            title = " ".join(x.strip() for x in lines[start:end])
            return lines[:start] + [title, "=" * len(title)] + lines[end:]
    return lines


def _source(app, docname, source):
    if docname.startswith("gallery/") and docname != "gallery/index":
        lines = title_first_paragraph(source[0].split("\n"))
        source[0] = "\n".join(escape_pipes(lines))




def meaning_below(app, doctree, docname):
    """Rewrite each variable table of ``doctree`` (the header :data:`hosm.modeldocs.HEADER`)
    into seven columns, each variable's row followed by a row holding its meaning across all
    seven (an entry with ``morecols = 6``, docutils' column span), marked with the class
    ``variable-meaning``."""
    from docutils import nodes

    from hosm.modeldocs import HEADER
    for table in list(doctree.findall(nodes.table)):
        group = next(iter(table.findall(nodes.tgroup)), None)
        head = next(iter(group.findall(nodes.thead)), None) if group else None
        if head is None or tuple(e.astext().strip() for e in head.findall(nodes.entry)) != \
                HEADER:
            continue
        width = len(HEADER) - 1
        specs = [c for c in group.children if isinstance(c, nodes.colspec)]
        group.remove(specs[-1])
        group["cols"] = width
        for row in head.findall(nodes.row):
            row.remove(row.children[-1])
        body = next(iter(group.findall(nodes.tbody)))
        rows = list(body.children)
        body.clear()
        for row in rows:
            meaning = row.children[-1]
            row.remove(meaning)
            body += row
            if meaning.astext().strip():
                meaning["morecols"] = width - 1
                meaning["classes"].append("variable-meaning")
                body += nodes.row("", meaning)
        table["classes"].append("variable-table")


def setup(app):
    app.connect("doctree-resolved", meaning_below)
    app.connect("autodoc-process-docstring", _docstring, priority=900)
    app.connect("source-read", _source)
    return {"parallel_read_safe": True, "parallel_write_safe": True}
