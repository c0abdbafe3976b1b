"""Sphinx configuration of the holdlimit documentation.

Build with warnings as errors::

    python -m sphinx -W -b html docs docs/_build/html

The tutorials are MyST notebooks executed at build time (myst-nb, cached in
``docs/_build/.jupyter_cache``); an error in a cell fails the build. Math is
rendered by MathJax 3 from its CDN, or from a local copy: set
``HOLDLIMIT_MATHJAX`` to a directory holding ``tex-mml-chtml.js`` (the ``es5``
folder of the npm package ``mathjax@3``) for offline pages.
"""

import importlib.metadata
import os
import pathlib
import shutil

project = "holdlimit"
author = "holdlimit developers"
copyright = "2026, holdlimit developers"
release = version = importlib.metadata.version("holdlimit")

extensions = [
    "sphinx.ext.autodoc",
    "sphinx.ext.autosummary",
    "sphinx.ext.mathjax",
    "sphinx.ext.viewcode",
    "numpydoc",
    "myst_nb",
]

root_doc = "index"
exclude_patterns = ["_build", "**.ipynb_checkpoints"]
templates_path = ["_templates"]

# API reference: one page per public name, from its numpydoc docstring.
autosummary_generate = True
autodoc_typehints = "none"
numpydoc_show_class_members = False
numpydoc_class_members_toctree = False
default_role = "code"

# Executed tutorials: errors fail the build; outputs are cached between builds.
nb_execution_mode = "cache"
nb_execution_raise_on_error = True
nb_execution_timeout = 900
nb_execution_show_tb = True
nb_merge_streams = True
myst_enable_extensions = ["dollarmath"]
myst_heading_anchors = 3

html_theme = "pydata_sphinx_theme"
html_title = "holdlimit"
html_theme_options = {
    "navigation_with_keys": False,
    "show_toc_level": 2,
    "secondary_sidebar_items": ["page-toc"],
    "header_links_before_dropdown": 4,
}
html_static_path = ["_static"]
html_css_files = ["custom.css"]

# Offline math: MathJax copied into _static/mathjax instead of loaded from its CDN.
_mathjax = os.environ.get("HOLDLIMIT_MATHJAX")
if _mathjax:
    _mathjax = pathlib.Path(_mathjax).resolve()
    if not (_mathjax / "tex-mml-chtml.js").is_file():
        raise RuntimeError(f"HOLDLIMIT_MATHJAX={_mathjax} holds no tex-mml-chtml.js")
    mathjax_path = "mathjax/tex-mml-chtml.js"  # relative to _static


def _copy_mathjax(app, exception):
    if exception is None and app.builder.format == "html":
        shutil.copytree(_mathjax, pathlib.Path(app.outdir) / "_static" / "mathjax", dirs_exist_ok=True)


def setup(app):
    if _mathjax:
        app.connect("build-finished", _copy_mathjax)
