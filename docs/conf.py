"""Sphinx configuration: the Markdown pages (MyST), the API reference (autodoc) and the example
gallery (sphinx-gallery). Build: ``.venv/bin/python -m sphinx -b html docs docs/_build``."""
import re

import nohands

project = "nohands"
author = "the nohands developers"
copyright = "the nohands developers"
release = version = nohands.__version__

extensions = [
    "myst_parser",
    "sphinx.ext.autodoc",
    "sphinx.ext.autosummary",
    "sphinx.ext.mathjax",
    "sphinx_gallery.gen_gallery",
]
source_suffix = {".rst": "restructuredtext", ".md": "markdown"}
root_doc = "index"
exclude_patterns = ["_build", "**/GALLERY_HEADER.rst", "auto_examples/*.ipynb",
                    "auto_examples/*.py", "auto_examples/*.zip"]

myst_heading_anchors = 3
myst_enable_extensions = ["dollarmath"]

autodoc_member_order = "bysource"
autodoc_typehints = "description"
autodoc_default_options = {"members": True, "undoc-members": False}
autosummary_generate = False

# The gallery runs the fast examples (examples/plot_*.py); the optimal-control ones (minutes
# to hours each) are shown with their code only.
sphinx_gallery_conf = {
    "examples_dirs": "../examples",
    "gallery_dirs": "auto_examples",
    "filename_pattern": r"/plot_",
    "within_subsection_order": "FileNameSortKey",
    "abort_on_example_error": True,
    "only_warn_on_example_error": False,
    "download_all_examples": False,
    "write_computation_times": False,
    "remove_config_comments": True,
    "show_memory": False,
}

html_theme = "alabaster"
html_title = f"nohands {release}"
html_theme_options = {"description": "Riding a bicycle without hands", "fixed_sidebar": True}
sphinx_gallery_conf["run_stale_examples"] = True  # always re-run: the gallery cannot go stale


def _link_files_outside_docs(app, docname, source):
    """Links from a page to files outside docs/ (``../benchmarks/RESULTS.md``) become
    downloads of those files; the pages themselves stay plain Markdown that GitHub renders."""
    source[0] = re.sub(r"\]\((\.\./[^)#\s]+)\)", r"](path:\1)", source[0])


def setup(app):
    app.connect("source-read", _link_files_outside_docs)
