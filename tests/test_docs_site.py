"""The documentation site is built, linked and rendered (integration): ``tools/build_docs.py``
builds it from the tree into a temporary folder with Sphinx's warnings as errors (the examples
of the gallery run on the session's FMUs: the session's one run of them, which
tests/test_examples.py checks), no internal link or anchor of the result is broken,
and headless chromium (Debian's, driven by Playwright; never a browser of its own) renders the
index, a model page, an API page and a gallery page with their figures. Screenshots of each go
to ``build/docs/screenshots/`` for a person to look at.
"""
import os
import runpy
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parent.parent
SITE = runpy.run_path(str(REPO / "tools" / "build_docs.py"))
CHROMIUM = os.environ.get("CHROMIUM", "/usr/bin/chromium")
SCREENSHOTS = REPO / "build" / "docs" / "screenshots"

#: page -> (what it must show, the least number of figures that must load)
PAGES = {
    "index.html": ("Quick answers", 1),
    "models/HosmController.html": ("differentiator_gain", 0),
    "api/hosm_core.laws.html": ("nested_phi", 0),
    "gallery/car3_plain_fmpy.html": ("sigma^(0)", 1),
}


pytestmark = pytest.mark.xdist_group("docs")  # one worker builds the site (conftest)


@pytest.fixture(scope="module")
def site(docs_site):
    status, out = docs_site
    return status, out / "html"


@pytest.mark.fmus
def test_the_site_builds_without_a_warning_and_no_internal_link_is_broken(site):
    status, html = site
    assert status == 0
    assert SITE["check_links"](html) == []
    pages = {p.relative_to(html).as_posix() for p in html.rglob("*.html")}
    for page in PAGES:
        assert page in pages
    # one page per model folder, one per API module, one per example
    from hosm import models
    assert {f"models/{n}.html" for n in models.names()} <= pages
    assert {f"api/{m}.html" for m in SITE["API_MODULES"]} <= pages
    assert {f"gallery/{p.stem}.html" for p in (REPO / "examples").glob("*.py")} <= pages


@pytest.mark.fmus
def test_the_api_reference_lists_every_public_function_of_hosm_core(site):
    import importlib
    import inspect
    status, html = site
    for name in [m for m in SITE["API_MODULES"] if m.startswith("hosm_core.")]:
        module = importlib.import_module(name)
        text = (html / "api" / f"{name}.html").read_text(encoding="utf-8")
        public = [n for n, o in vars(module).items() if not n.startswith("_")
                  and (inspect.isfunction(o) or inspect.isclass(o))
                  and o.__module__ == name]
        missing = [n for n in public if f'id="{name}.{n}"' not in text]
        assert missing == [], name


@pytest.mark.fmus
@pytest.mark.tools  # Chromium
def test_the_pages_render_in_a_real_browser_with_their_figures(site):
    status, html = site
    if not Path(CHROMIUM).is_file():
        pytest.fail(f"{CHROMIUM} is missing: run tools/install_chromium.sh (Debian's chromium)")
    from playwright.sync_api import sync_playwright
    SCREENSHOTS.mkdir(parents=True, exist_ok=True)
    with sync_playwright() as pw:
        browser = pw.chromium.launch(executable_path=CHROMIUM, args=[
            "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
            "--disable-background-networking", "--disable-component-update", "--disable-sync"])
        try:
            page = browser.new_page(viewport={"width": 1280, "height": 900})
            errors = []
            page.on("pageerror", lambda e: errors.append(str(e)))
            for rel, (text, figures) in PAGES.items():
                page.goto((html / rel).as_uri())
                page.wait_for_load_state("load")
                body = page.inner_text("article") if page.query_selector("article") \
                    else page.inner_text("body")
                assert text in body, rel
                images = page.eval_on_selector_all(
                    "article img", "els => els.map(e => [e.src, e.complete, e.naturalWidth])")
                assert all(ok and width > 0 for _, ok, width in images), (rel, images)
                assert len(images) >= figures, (rel, images)
                page.screenshot(path=str(SCREENSHOTS / (rel.replace("/", "_")[:-5] + ".png")),
                                full_page=False)
            assert errors == []
        finally:
            browser.close()
    assert len(list(SCREENSHOTS.glob("*.png"))) >= len(PAGES)


#: the viewport widths at which a model page's variable table must fit its column (issue 26:
#: at 1280 px the HosmController table was 898 px wide in a 742 px column)
WIDTHS = (1280, 1920)

#: per variable table of the open page: its width, its wrapper's scroll width and width (the
#: page's column), the number of meaning rows and the narrowest of them [px]
_MEASURE = """() => [...document.querySelectorAll('article table.variable-table')].map(t => {
    const box = t.closest('.table-wrapper') || t.parentElement;
    const m = [...t.querySelectorAll('td.variable-meaning')].map(
        c => c.getBoundingClientRect().width);
    return {table: t.getBoundingClientRect().width, scroll: box.scrollWidth,
            column: box.clientWidth, meanings: m.length, narrowest: Math.min(...m)};
})"""


def variable_tables(html, widths=WIDTHS):
    """``{(model, viewport width): [table measures]}`` of every model page of the built
    site ``html``, measured in Chromium (:data:`_MEASURE`)."""
    from playwright.sync_api import sync_playwright

    from hosm import models
    out = {}
    with sync_playwright() as pw:
        browser = pw.chromium.launch(executable_path=CHROMIUM, args=[
            "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
            "--disable-background-networking", "--disable-component-update", "--disable-sync"])
        try:
            for width in widths:
                page = browser.new_page(viewport={"width": width, "height": 900})
                for name in models.names():
                    page.goto((Path(html) / "models" / f"{name}.html").as_uri())
                    page.wait_for_load_state("load")
                    out[name, width] = page.evaluate(_MEASURE)
                page.close()
        finally:
            browser.close()
    return out


@pytest.mark.fmus
@pytest.mark.tools  # Chromium
def test_each_variable_table_fits_the_page_column_with_its_meanings_below(site):
    """Measured in Chromium at 1280 and 1920 px: no model page's variable table is wider
    than the page's column (nothing to scroll sideways), and each variable's meaning is a
    row of its own across the whole table (docs/_ext/hosm_docs.py, meaning_below)."""
    status, html = site
    if not Path(CHROMIUM).is_file():
        pytest.fail(f"{CHROMIUM} is missing: run tools/install_chromium.sh (Debian's chromium)")
    from hosm import models
    measured = variable_tables(html)
    for (name, width), tables in sorted(measured.items()):
        described = sum(bool(v.description.strip()) for v in models.variables(name))
        assert len(tables) == 1, (name, width, tables)
        t = tables[0]
        print(f"{name} at {width} px: table {t['table']:.0f} px, column {t['column']} px, "
              f"{t['meanings']} meanings at least {t['narrowest']:.0f} px wide")
        assert t["scroll"] <= t["column"], (name, width, t)
        assert t["meanings"] == described, (name, width, t)
        assert t["narrowest"] >= 0.99 * t["table"], (name, width, t)
    assert {n for n, _ in measured} == set(models.names())


def test_the_link_checker_finds_a_broken_link_and_a_missing_anchor(tmp_path):
    (tmp_path / "a.html").write_text('<a href="b.html#here">ok</a> <a href="b.html#gone">x</a>'
                                     '<img src="missing.png"> <a href="https://example.org">e</a>')
    (tmp_path / "b.html").write_text('<h1 id="here">B</h1><a href="#">top</a>')
    assert sorted(SITE["check_links"](tmp_path)) == [("a.html", "b.html#gone"),
                                                    ("a.html", "missing.png")]


def test_chromium_is_installed_by_the_project():
    text = (REPO / "Makefile").read_text()
    assert "tools/install_chromium.sh" in text
    assert Path(CHROMIUM).is_file(), f"{CHROMIUM} missing: run tools/install_chromium.sh"
