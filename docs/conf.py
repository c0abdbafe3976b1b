"""Sphinx configuration of the holdlimit documentation.

Build with warnings as errors::

    python -m sphinx -W -b html docs docs/_build/html

The tutorials are MyST notebooks executed at build time (myst-nb, cached in
``docs/_build/.jupyter_cache``); an error in a cell fails the build. Before
Sphinx reads them, the notebooks not in the cache yet are executed side by side,
one kernel per core (``HOLDLIMIT_DOCS_JOBS`` overrides the count), the longest
first by the seconds ``docs/execution_seconds.json`` recorded, and cached;
myst-nb then finds them there. A notebook that fails there is left to myst-nb,
which executes it again and reports the error as usual. Math is
rendered by MathJax 3 from its CDN, or from a local copy: set
``HOLDLIMIT_MATHJAX`` to a directory holding ``tex-mml-chtml.js`` (the ``es5``
folder of the npm package ``mathjax@3``) for offline pages.
"""

import importlib.metadata
import json
import math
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


def _run_notebook(job):
    """Execute one notebook in its own kernel (in its folder); ``(notebook, failed, seconds)``."""
    from jupyter_cache.executors.utils import single_nb_execution

    path, nb = job
    result = single_nb_execution(nb, cwd=str(path.parent), timeout=nb_execution_timeout, allow_errors=False)
    return nb, result.err is not None, result.time


def _execute_side_by_side(app):
    """Fill myst-nb's cache with every notebook it lacks, several kernels at once."""
    from concurrent.futures import ThreadPoolExecutor

    from jupyter_cache import get_cache
    from jupyter_cache.base import CacheBundleIn
    from myst_nb.core.read import is_myst_markdown_notebook, read_myst_markdown_notebook

    cache = get_cache(app.env.mystnb_config.execution_cache_path)
    jobs = []
    for path in sorted(pathlib.Path(app.srcdir).rglob("*.md")):
        text = path.read_text()
        if "_build" in path.relative_to(app.srcdir).parts or not is_myst_markdown_notebook(text):
            continue
        nb = read_myst_markdown_notebook(text, add_source_map=True, path=str(path))
        try:
            cache.match_cache_notebook(nb)
        except KeyError:
            jobs.append((path, nb))
    workers = int(os.environ.get("HOLDLIMIT_DOCS_JOBS", 0)) or os.cpu_count() or 1
    if len(jobs) < 2 or workers < 2:
        return
    # one core per kernel: BLAS and numba threads of side-by-side kernels would oversubscribe the cores
    # (OpenBLAS's small products slow down a hundredfold), so each kernel gets one thread of each
    for name in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS", "NUMBA_NUM_THREADS"):
        os.environ[name] = "1"
    # the longest notebooks first, so that the last one to finish is a short one: longest by the seconds the
    # last build measured (a new notebook counts as the longest)
    known = _measured()
    srcdir = pathlib.Path(app.srcdir)
    jobs.sort(key=lambda job: -known.get(job[0].relative_to(srcdir).as_posix(), math.inf))
    measured = {}
    # the kernels are processes: threads only wait on them
    with ThreadPoolExecutor(workers) as pool:
        for (path, _), (nb, failed, seconds) in zip(jobs, pool.map(_run_notebook, jobs)):
            if not failed:
                measured[path.relative_to(srcdir).as_posix()] = seconds
                cache.cache_notebook_bundle(CacheBundleIn(nb, str(path), data={"execution_seconds": seconds}),
                                            check_validity=False, overwrite=True)
    _record(known, measured)


#: The seconds each notebook took when last executed from nothing, for the order of the next build.
SECONDS = pathlib.Path(__file__).with_name("execution_seconds.json")


def _measured() -> dict:
    try:
        return json.loads(SECONDS.read_text())
    except (OSError, ValueError):
        return {}


def _record(known: dict, measured: dict) -> None:
    """Keep the measured seconds when a notebook is new or its time moved by more than a quarter."""
    moved = {k: round(v, 1) for k, v in measured.items()
             if k not in known or not 0.75 <= v / max(known[k], 1e-9) <= 1.25}
    if moved:
        try:
            SECONDS.write_text(json.dumps(dict(sorted({**known, **moved}.items())), indent=1) + "\n")
        except OSError:  # a read-only checkout: the order is only a hint
            pass


def setup(app):
    app.connect("builder-inited", _execute_side_by_side)
    if _mathjax:
        app.connect("build-finished", _copy_mathjax)
