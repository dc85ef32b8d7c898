"""Sphinx configuration of the hosm documentation site.

Not run on the source folder itself: ``python tools/build_docs.py`` stages ``docs/`` with the
generated pages (the model pages, the API pages, the measurement pages, the examples) into a
staging folder and runs ``sphinx-build -c docs STAGE OUT`` there, so a build never writes into
the tree. The staging driver passes the build folder of the FMUs and the examples' work folder
in the environment (``HOSM_DOCS_FMUS``, ``HOSM_DOCS_WORK``; read by docs/_ext/hosm_docs.py). See docs/design/docs-site.md.
"""
import sys
from pathlib import Path

REPO = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(REPO))
sys.path.insert(0, str(Path(__file__).resolve().parent / "_ext"))

from importlib.metadata import version as _version  # noqa: E402

project = "hosm"
author = "the hosm authors"
copyright = "the hosm authors, MIT license"
release = _version("hosm")
version = release

extensions = [
    "myst_parser",
    "sphinx.ext.autodoc",
    "numpydoc",
    "sphinx_gallery.gen_gallery",
    "hosm_docs",
]

source_suffix = {".rst": "restructuredtext", ".md": "markdown"}
root_doc = "index"
exclude_patterns = ["_build", "_examples", "**/GALLERY_HEADER.rst",
                    "gallery/*.py", "gallery/*.ipynb", "gallery/*.md5", "gallery/*.codeobj.json",
                    "gallery/*.zip"]
#: no request leaves the machine when a page is opened: no web fonts, no MathJax
html_theme = "furo"
html_title = f"hosm {release}"
html_static_path = ["_static"]
#: the variable tables' layout (docs/_ext/hosm_docs.py, meaning_below)
html_css_files = ["hosm.css"]
html_show_sourcelink = False
html_copy_source = False
html_theme_options = {"navigation_with_keys": True}

#: ``--tau`` stays two hyphens, quotes stay straight; `x` in a docstring is code, as in Markdown
smartquotes = False
default_role = "literal"
myst_heading_anchors = 3
myst_enable_extensions = ["colon_fence", "deflist"]
# model READMEs start their sections at ##; numpydoc References list works the text does not
# cite by marker
suppress_warnings = ["myst.header", "ref.citation"]

autodoc_default_options = {"members": True, "undoc-members": False, "show-inheritance": True,
                           "member-order": "bysource",
                           "ignore-module-all": True}
autodoc_typehints = "none"
autodoc_mock_imports = []
numpydoc_show_class_members = False
numpydoc_class_members_toctree = False
numpydoc_xref_param_type = False
numpydoc_validation_checks = set()      # tests/test_docstrings.py does the checking

sphinx_gallery_conf = {
    "examples_dirs": "_examples",
    "gallery_dirs": "gallery",
    "filename_pattern": r".*\.py$",
    "ignore_pattern": r"__init__\.py",
    "reset_argv": "hosm_docs.example_argv",
    "image_scrapers": ("matplotlib",),
    "abort_on_example_error": True,
    "only_warn_on_example_error": False,
    "download_all_examples": False,
    "show_memory": False,
    "show_signature": False,
    "remove_config_comments": True,
    "capture_repr": (),
    "matplotlib_animations": False,
    "line_numbers": False,
    "min_reported_time": 0,
    "write_computation_times": False,
    "backreferences_dir": None,
    "copyfile_regex": "",
}
