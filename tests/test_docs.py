"""The documentation's sources cover the public API and every page.

The tutorials are executed by the Sphinx build itself (myst-nb; an error in a
cell fails it), which ``.ci/run`` runs with warnings as errors; the built site
is opened in a browser by ``tests/test_site.py``.
"""

import importlib
import inspect
import pathlib
import re

import pytest

from public_api import MODULES

DOCS = pathlib.Path(__file__).resolve().parents[1] / "docs"
TUTORIALS = ["certify", "robustness", "design", "timing", "ring", "open_road", "mixed", "as_they_are"]


def documented() -> list[str]:
    """Every ``module.name`` listed under an autosummary of the API reference."""
    names = []
    for page in sorted((DOCS / "api").glob("*.rst")):
        module = None
        for line in page.read_text().splitlines():
            if m := re.match(r"\.\. currentmodule:: (\S+)", line):
                module = m.group(1)
            elif m := re.match(r"   ([A-Za-z_][\w.]*)$", line):
                names.append(f"{module}.{m.group(1)}")
    return names


def public() -> set[str]:
    names = set()
    for modname in MODULES:
        mod = importlib.import_module(modname)
        names |= {f"{modname}.{n}" for n in mod.__all__ if not inspect.ismodule(getattr(mod, n))}
    return names


def resolve(name: str):
    module, _, attr = name.rpartition(".")
    return getattr(importlib.import_module(module), attr)


def undocumented() -> set[str]:
    """Public names with no API page; a re-exported function or class may have its page under another name."""
    names = set(documented())
    pages = {id(resolve(name)) for name in names}
    return {name for name in public()
            if name not in names and not (callable(resolve(name)) and id(resolve(name)) in pages)}


def test_every_public_name_has_an_api_page():
    missing = undocumented()
    assert not missing, f"not in docs/api/*.rst: {sorted(missing)}"


def test_the_api_reference_lists_only_public_names_once():
    names = documented()
    assert len(names) == len(set(names)), "a name is listed twice"
    assert set(names) <= public(), f"not public: {sorted(set(names) - public())}"


def test_the_reference_check_sees_a_missing_name(monkeypatch):
    tables = importlib.import_module("traffic.tables")
    monkeypatch.setattr(tables, "extra", lambda: None, raising=False)
    monkeypatch.setattr(tables, "__all__", ["write_csv", "to_frame", "extra"])
    assert undocumented() == {"traffic.tables.extra"}


def _toctree_entries(page: pathlib.Path) -> set[pathlib.Path]:
    entries = set()
    for block in re.findall(r"```\{toctree\}\n(.*?)```", page.read_text(), flags=re.S):
        for line in block.splitlines():
            if line.strip() and not line.startswith(":"):
                entries.add((page.parent / line.strip()).with_suffix(".md").resolve())
    return entries


def test_every_page_is_in_a_toctree():
    pages = {p.resolve() for p in DOCS.rglob("*.md") if "_build" not in p.parts}
    linked = {DOCS.joinpath("index.md").resolve()}
    for page in pages:
        linked |= _toctree_entries(page)
    linked |= {p.with_suffix(".md") for p in linked}
    assert pages <= linked, f"not in any toctree: {sorted(str(p) for p in pages - linked)}"


@pytest.mark.parametrize("name", [*TUTORIALS, "../theory", "../conventions"])
def test_pages_are_executed_notebooks(name):
    text = (DOCS / "tutorials" / f"{name}.md").resolve().read_text()
    assert text.startswith("---\nfile_format: mystnb\n"), "myst-nb executes only pages with its front matter"
    assert len(re.findall(r"^```\{code-cell\} ipython3$", text, flags=re.M)) >= 3


def test_the_package_namespaces_are_explicit():
    # every public name is imported by name (IDEs and type checkers can follow it), none is missing
    import ast
    import pathlib

    import sampledata

    for path, package in ((pathlib.Path(sampledata.__file__), sampledata), (
            pathlib.Path(sampledata.lmi.__file__), sampledata.lmi)):
        tree = ast.parse(path.read_text())
        imported = {alias.asname or alias.name for node in ast.walk(tree) if isinstance(node, ast.ImportFrom)
                    for alias in node.names}
        assert "globals" not in path.read_text()
        assert set(package.__all__) <= imported, set(package.__all__) - imported
    # and the lists are each module's __all__, in order (nothing added or forgotten by hand)
    mods = ("loop", "system", "digital", "exact", "staggered", "multirate", "specs", "timing", "jitter", "lyapunov",
            "lmi", "cost", "design", "safety", "results", "errors")
    assert sampledata.__all__ == [n for m in mods for n in getattr(sampledata, m).__all__] + [
        "one_blas_thread", "scaling", "search", "validation", "specs", "laws"]
    lmi = ("krasovskii", "limit", "delay", "lifted", "hinf", "jitter", "robust", "staggered", "multirate",
           "synthesis", "guaranteed", "lifted_synthesis", "recheck")
    assert sampledata.lmi.__all__ == [n for m in lmi for n in getattr(sampledata.lmi, m).__all__]
