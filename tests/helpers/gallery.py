"""What the documentation site's gallery showed for each example: the text the example printed
(sphinx-gallery puts it in the generated page's ``sphx-glr-script-out`` blocks) and the files
it wrote into its work folder (``tools/build_docs.py``'s ``work/<example>``, the
``--out``/``--figure`` that ``docs/_ext/hosm_docs.py`` gives it). The gallery is the one run
of the examples in a test session (the ``docs_site`` fixture of tests/conftest.py).
"""
from pathlib import Path

#: the marker of a block of an example's printed output in a gallery page
OUTPUT = ".. rst-class:: sphx-glr-script-out"


def printed(site_out, example):
    """The text ``example`` (a file name under examples/) printed in the gallery, all of its
    output blocks joined.

    Parameters
    ----------
    site_out : Path
        The site build's output folder (``src/gallery/<stem>.rst`` inside).
    example : str
        The example's file name.
    """
    page = Path(site_out) / "src" / "gallery" / f"{Path(example).stem}.rst"
    lines = page.read_text(encoding="utf-8").splitlines()
    out, k = [], 0
    while k < len(lines):
        if lines[k].strip() == OUTPUT:
            k += 1
            while k < len(lines) and not lines[k].strip().startswith(".. code-block::"):
                k += 1
            k += 1
            while k < len(lines) and (not lines[k].strip() or lines[k].startswith("    ")):
                out.append(lines[k][4:])
                k += 1
        else:
            k += 1
    text = "\n".join(out).strip("\n")
    assert text, f"{page}: no printed output"
    return text + "\n"


def work(site_out, example):
    """The folder the gallery's run of ``example`` wrote into.

    Parameters
    ----------
    site_out : Path
        The site build's output folder.
    example : str
        The example's file name.
    """
    return Path(site_out) / "work" / Path(example).stem
