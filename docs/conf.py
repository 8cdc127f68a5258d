"""Sphinx configuration of the hopfcochlea documentation site (``python -m sphinx -W docs docs/_build/html``)."""

from __future__ import annotations

import os
import sys
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))  # cli_reference

from hopfcochlea import __version__  # noqa: E402

project = "hopfcochlea"
author = "the hopfcochlea developers"
copyright = "2026, the hopfcochlea developers"
release = version = __version__

extensions = [
    "sphinx.ext.autodoc",
    "sphinx.ext.autosummary",
    "sphinx.ext.mathjax",
    "numpydoc",
    "myst_parser",
    "sphinx_gallery.gen_gallery",
]
source_suffix = {".rst": "restructuredtext", ".md": "markdown"}
exclude_patterns = ["_build", "gallery/README.txt", "generated/*.examples"]
root_doc = "index"

autosummary_generate = True
autodoc_typehints = "none"  # numpydoc lays out the signature; the hints stay in the code
numpydoc_show_class_members = False
numpydoc_validation_checks: set[str] = set()
myst_heading_anchors = 3

sphinx_gallery_conf = {
    "image_scrapers": ("figure_scraper",),  # docs/figure_scraper.py
    "examples_dirs": "gallery",
    "gallery_dirs": "auto_examples",
    "filename_pattern": r"/plot_",
    "download_all_examples": False,
    "remove_config_comments": True,
    "within_subsection_order": "FileNameSortKey",
    "matplotlib_animations": False,
    "capture_repr": (),
}

html_theme = "pydata_sphinx_theme"
html_title = f"hopfcochlea {__version__}"
html_theme_options = {"navigation_with_keys": False, "show_toc_level": 2}
html_static_path: list[str] = []

# the command line reference, generated from the app itself
os.environ.setdefault("COLUMNS", "100")
import cli_reference  # noqa: E402

cli_reference.write(HERE / "cli_reference.md")
