"""The package's layering, read from its imports (lazy ones included, type-checking
ones not):
no cycles between modules; the PPO library stands alone; the studio does not reach
into the command line."""

import ast
from pathlib import Path

import pytest

PACKAGE = Path(__file__).parent.parent / "anima"


def _module(path: Path) -> str:
    parts = path.relative_to(PACKAGE.parent).with_suffix("").parts
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def _imports(path: Path, known: set[str]) -> set[str]:
    """The anima modules ``path`` imports (``from anima import x`` counts as anima.x
    when that is a module)."""
    out = set()
    for node in _runtime_nodes(ast.parse(path.read_text())):
        if isinstance(node, ast.Import):
            out |= {a.name for a in node.names if a.name.startswith("anima")}
        elif isinstance(node, ast.ImportFrom) and node.module and node.module.startswith("anima"):
            subs = {f"{node.module}.{a.name}" for a in node.names} & known
            out |= subs or {node.module}
    return {m for m in out if m in known}


def _runtime_nodes(tree: ast.AST):
    """Every node but those under ``if TYPE_CHECKING:`` (never imported at run time)."""
    todo = [tree]
    while todo:
        node = todo.pop()
        yield node
        for child in ast.iter_child_nodes(node):
            if not (isinstance(child, ast.If) and isinstance(child.test, ast.Name)
                    and child.test.id == "TYPE_CHECKING"):
                todo.append(child)


def _graph() -> dict[str, set[str]]:
    paths = {_module(p): p for p in PACKAGE.rglob("*.py")}
    known = set(paths)
    return {m: _imports(p, known) - {m} for m, p in paths.items()}




def _cycles(graph: dict[str, set[str]]) -> list[list[str]]:
    """Strongly connected components of more than one module (Tarjan)."""
    index, low, stack, on, out = {}, {}, [], set(), []

    def visit(v):
        index[v] = low[v] = len(index)
        stack.append(v)
        on.add(v)
        for w in graph[v]:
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

    for v in graph:
        if v not in index:
            visit(v)
    return out


def test_no_import_cycles_between_modules():
    graph = _graph()
    for m in graph:  # a package's __init__ re-exporting its own modules is its facade
        if _is_package(m):
            graph[m] = {w for w in graph[m] if not w.startswith(m + ".")}
    assert _cycles(graph) == []


def _is_package(module: str) -> bool:
    return (PACKAGE.parent / Path(*module.split(".")) / "__init__.py").exists()


@pytest.mark.parametrize("library, allowed", [
    ("anima.ppo", {"anima.ppo", "anima.errors"}),
])
def test_a_library_imports_only_itself(library, allowed):
    graph = _graph()
    for m, deps in graph.items():
        if m == library or m.startswith(library + "."):
            outside = {d for d in deps if not any(d == a or d.startswith(a + ".") for a in allowed)}
            assert not outside, f"{m} imports {sorted(outside)}"


def test_the_studio_does_not_import_the_command_line():
    graph = _graph()
    for m, deps in graph.items():
        if m.startswith("anima.studio"):
            assert "anima.cli" not in deps, m
