"""The documentation inside each FMU: ``documentation/index.html``, rendered from the model's
README.

FMI 2.0 (section 2.3) and FMI 3.0 (section 2.5) define an FMU's ``documentation/`` folder
with ``index.html`` as its entry point. Each FMU the build writes carries one, made from the
model folder's ``README.md`` (the variables table generated from ``interface.csv``, the
sampled-data semantics, the equations and their references) with the project's version, the
backend's host requirements and where the sources and the documentation site are, so that an
FMU handed to a colleague documents itself. The same README is the model's page of the
documentation site (``tools/build_docs.py``), so the two never differ.

The Markdown is rendered by markdown-it-py (CommonMark with GFM tables; the parser the site's
myst-parser uses too). The page decides the FMU: both backends add it to the FMU's GUID
digest, so an edited README gives a new GUID and a rebuild.
"""
import html
import string
from importlib import metadata
from pathlib import Path

#: the entry point FMI 2.0 and 3.0 define for an FMU's documentation
INDEX = "documentation/index.html"

#: what each backend's FMU needs on the host, for the page's header
HOST = {
    "python": ("pythonfmu FMU: its binary runs the bundled Python core (hosm_core) in the "
               "host process; the host needs CPython 3.11 with numpy >= 1.26 (a C or C++ host "
               "must also preload libpython)."),
    "native": ("native FMU (C99): the host needs nothing but this file; sources/ holds the C "
               "code to compile it for another platform (fmpy compile)."),
}

#: the page around the rendered README (``string.Template``: $model, $description, $version,
#: $host, $body, $site)
TEMPLATE = Path(__file__).with_name("fmu_docs.html")


def project_version():
    """The installed ``hosm`` version (the checkout's, for an editable install)."""
    try:
        return metadata.version("hosm")
    except metadata.PackageNotFoundError:
        return "unknown"


def project_url():
    """The ``Documentation`` (else ``Homepage``) URL of the project's metadata, or None."""
    try:
        urls = metadata.metadata("hosm").get_all("Project-URL") or []
    except metadata.PackageNotFoundError:
        return None
    found = dict(u.split(", ", 1) for u in urls if ", " in u)
    return found.get("Documentation") or found.get("Homepage")


def render_markdown(text, inline=False):
    """HTML of the Markdown ``text`` (CommonMark, GFM tables, raw HTML kept).

    Parameters
    ----------
    text : str
        Markdown, as the model READMEs are written.
    inline : bool
        Render one paragraph's content only (no enclosing ``<p>``).

    Returns
    -------
    str
        The HTML fragment.
    """
    from markdown_it import MarkdownIt
    md = MarkdownIt("commonmark", {"html": True}).enable("table")
    return md.renderInline(text) if inline else md.render(text)


def page(model, backend):
    """The ``documentation/index.html`` of ``model``'s FMU in ``backend``, as bytes.

    Parameters
    ----------
    model : str
        A model name (:func:`hosm.models.names`).
    backend : str
        ``"python"`` or ``"native"`` (:data:`HOST`).

    Returns
    -------
    bytes
        A standalone UTF-8 HTML page (no script, nothing loaded from elsewhere).
    """
    from .. import models
    m = models.get(model)
    version = project_version()
    url = project_url()
    site = render_markdown(f"<{url}>." if url else "the hosm sources' documentation site "
                           f"(`make docs`), page `models/{model}`.", inline=True)
    doc = string.Template(TEMPLATE.read_text(encoding="utf-8")).substitute(
        model=html.escape(model), description=html.escape(m.description),
        version=html.escape(version), host=html.escape(HOST[backend]),
        body=render_markdown(m.readme.read_text(encoding="utf-8")), site=site.strip())
    return doc.encode("utf-8")


def entries(model, backend):
    """Archive name -> bytes of the FMU's documentation (:data:`INDEX`).

    Parameters
    ----------
    model : str
        A model name.
    backend : str
        ``"python"`` or ``"native"``.

    Returns
    -------
    dict
        ``{INDEX: page(model, backend)}``.
    """
    return {INDEX: page(model, backend)}
