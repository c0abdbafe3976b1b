"""The shape of the code: no import circle, no private name taken from a public module, modules of a readable size.

Measured from the source (every ``from`` import, function-level ones too; a
type-only import under ``if TYPE_CHECKING:`` never runs and is no edge).
"""

import ast
import pathlib

import pytest

ROOT = pathlib.Path(__file__).resolve().parents[1]
PACKAGES = ("sampledata", "traffic")
#: Lines a module may have: one sitting's reading.
MAX_LINES = 700


def modules(package: str) -> dict[str, pathlib.Path]:
    out = {}
    for path in (ROOT / package).rglob("*.py"):
        parts = path.relative_to(ROOT).with_suffix("").parts
        name = ".".join(parts[:-1] if parts[-1] == "__init__" else parts)
        out[name] = path
    return out


def imports(name: str, path: pathlib.Path, known: dict[str, pathlib.Path]):
    """``(target module, imported name)`` of every ``from`` import that runs."""
    tree = ast.parse(path.read_text())
    for node in ast.walk(tree):
        if isinstance(node, ast.If) and getattr(node.test, "id", None) == "TYPE_CHECKING":
            node.body = []
    package = name.split(".") if path.name == "__init__.py" else name.split(".")[:-1]
    for node in ast.walk(tree):
        if not isinstance(node, ast.ImportFrom):
            continue
        if node.level:
            base = package[:len(package) - node.level + 1]
            target = ".".join(base + ([node.module] if node.module else []))
        else:
            target = node.module or ""
        for alias in node.names:
            yield target, alias.name


def graph(package: str):
    known = modules(package)
    edges: dict[str, set[str]] = {m: set() for m in known}
    private = []
    for name, path in known.items():
        for target, imported in imports(name, path, known):
            if not target.startswith(package):
                continue
            full = f"{target}.{imported}"
            dst = full if full in known else target
            if dst in known and dst != name:
                edges[name].add(dst)
            if imported.startswith("_") and full not in known and not target.split(".")[-1].startswith("_"):
                private.append((name, target, imported))
    return edges, private


def cycles(edges: dict[str, set[str]]) -> list[list[str]]:
    """Strongly connected components of more than one module (Tarjan)."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on: set[str] = set()
    out: list[list[str]] = []

    def visit(v: str) -> None:
        index[v] = low[v] = len(index)
        stack.append(v)
        on.add(v)
        for w in edges[v]:
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            comp = []
            while True:
                w = stack.pop()
                on.discard(w)
                comp.append(w)
                if w == v:
                    break
            if len(comp) > 1:
                out.append(sorted(comp))

    for v in edges:
        if v not in index:
            visit(v)
    return out


@pytest.mark.parametrize("package", PACKAGES)
def test_no_import_circle(package):
    edges, _ = graph(package)
    assert cycles(edges) == []


def test_a_circle_is_found_when_there_is_one():
    assert cycles({"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": {"a"}}) == [["a", "b", "c"]]


@pytest.mark.parametrize("package", PACKAGES)
def test_no_private_name_from_a_public_module(package):
    _, private = graph(package)
    assert private == []


def test_sampledata_never_imports_traffic():
    for name, path in modules("sampledata").items():
        targets = {t for t, _ in imports(name, path, {})}
        assert not any(t.startswith("traffic") for t in targets), name
        assert "import traffic" not in path.read_text(), name


@pytest.mark.parametrize("package", PACKAGES)
def test_every_module_is_read_in_one_sitting(package):
    long = {name: n for name, path in modules(package).items() if (n := len(path.read_text().splitlines())) > MAX_LINES}
    assert long == {}


def test_nothing_but_the_solver_boundary_calls_cvxpy():
    """cvxpy is imported by the LMI part alone, and only the solver boundary calls a problem's ``solve``."""
    calls, users = [], []
    for name, path in modules("sampledata").items():
        tree = ast.parse(path.read_text())
        if any(isinstance(n, ast.Call) and isinstance(n.func, ast.Attribute) and n.func.attr == "solve"
               and isinstance(n.func.value, ast.Name) and n.func.value.id in ("problem", "prob")
               for n in ast.walk(tree)):
            calls.append(name)
        if any(isinstance(n, (ast.Import, ast.ImportFrom)) and "cvxpy" in ast.dump(n) for n in ast.walk(tree)):
            users.append(name)
    assert calls == ["sampledata.lmi.solve"]
    assert all(u.startswith("sampledata.lmi.") for u in users), users
