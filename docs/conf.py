"""Sphinx configuration of the ctrsim documentation.

Build: pip install ".[docs]" && sphinx-build -W -b html docs docs/_build/html
"""

from __future__ import annotations

import importlib.util
import os
import sys
from pathlib import Path

DOCS = Path(__file__).resolve().parent
sys.path.insert(0, str(DOCS / "_ext"))
os.environ.setdefault("MPLBACKEND", "Agg")

import ctrsim  # noqa: E402

project = "ctrsim"
author = "ctrsim developers"
copyright = "2026, ctrsim developers"
release = ctrsim.__version__
version = release

extensions = [
    "myst_parser",
    "numpydoc",
    "sphinx.ext.autodoc",
    "sphinx.ext.autosummary",
    "sphinx.ext.mathjax",
    "sphinx.ext.viewcode",
    "sphinx_gallery.gen_gallery",
    "ctrsim_docs",
]

smartquotes = False  # "--set" stays two hyphens, quotes stay as written
source_suffix = {".rst": "restructuredtext", ".md": "markdown"}
root_doc = "index"
exclude_patterns = [
    "_build",
    "_ext",
    "**/report.md",  # the stored sweep reports: included by the study pages
    "auto_examples/*.ipynb",
    "auto_examples/*.py",
    "auto_examples/*.zip",
    "auto_examples/*.md5",
    "auto_examples/*.json",
    "on-the-map",
    "make_pictures.py",
]

myst_enable_extensions = ["colon_fence", "deflist", "dollarmath"]
myst_heading_anchors = 3

# the optional extras are imported inside the functions that need them; the API pages
# document modules that import them at the top, so they are mocked when absent
autodoc_mock_imports = [
    m
    for m in ("pettingzoo", "gymnasium", "pymavlink", "pymap3d", "shapely")
    if importlib.util.find_spec(m) is None
]
autodoc_default_options = {"members": True, "member-order": "bysource"}
autodoc_typehints = "none"  # numpydoc sections carry the types
autosummary_generate = False

numpydoc_show_class_members = False
numpydoc_xref_param_type = False
numpydoc_validation_checks: set[str] = set()

# examples that need an extra are left out of the gallery when it is not installed (the
# build says which), so a build with the docs extra alone still passes
_NEEDS = {"plot_12_pettingzoo": "pettingzoo", "plot_13_geojson": "pymap3d"}
_MISSING = [name for name, module in _NEEDS.items() if importlib.util.find_spec(module) is None]
if _MISSING:
    print(f"ctrsim docs: left out of the gallery for want of their extra: {', '.join(_MISSING)}")

sphinx_gallery_conf = {
    "examples_dirs": str(DOCS.parent / "examples"),
    "gallery_dirs": "auto_examples",
    "filename_pattern": r"/plot_",
    "ignore_pattern": "|".join([r"__init__\.py", *(rf"{name}\.py" for name in _MISSING)]),
    "download_all_examples": False,
    "remove_config_comments": True,
    "within_subsection_order": "FileNameSortKey",
    "matplotlib_animations": False,
    "image_scrapers": ("ctrsim_gallery.figure_scraper", "matplotlib"),  # ours first: it
    # leaves the pyplot figures, which the matplotlib scraper closes once saved
    "reset_modules": ("matplotlib",),
    "show_memory": False,
    "capture_repr": (),  # no repr of a block's last expression (a legend, an axis)
    "plot_gallery": "True",
}

html_theme = "pydata_sphinx_theme"
html_title = f"ctrsim {release}"
html_theme_options = {
    "navigation_depth": 2,
    "show_toc_level": 2,
    "secondary_sidebar_items": ["page-toc"],
}
html_static_path: list[str] = []
html_show_sourcelink = False
