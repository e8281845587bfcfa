"""Imports go one way (issue #23): no cycle among the package's modules --
counting imports inside functions, which hide a cycle rather than remove it
-- and the contingent layer imports nothing of its sibling, the POMDP layer.
Imports under ``if TYPE_CHECKING:`` are for annotations only and run
never, so they do not count."""

from __future__ import annotations

import ast
from pathlib import Path

PACKAGE = Path(__file__).resolve().parents[2] / "agr_plan"


def _module_name(path: Path) -> str:
    parts = path.relative_to(PACKAGE.parent).with_suffix("").parts
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


MODULES = {_module_name(p): p for p in sorted(PACKAGE.rglob("*.py"))}


def _type_checking_nodes(tree: ast.AST) -> set[int]:
    skip: set[int] = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.If) and "TYPE_CHECKING" in ast.unparse(node.test):
            for stmt in node.body:
                skip.update(id(n) for n in ast.walk(stmt))
    return skip


def imports_of(name: str) -> set[str]:
    """The package's modules that module ``name`` imports, anywhere in it
    (a ``from X import y`` counts ``X`` and, when it is a module, ``X.y``)."""
    path = MODULES[name]
    tree = ast.parse(path.read_text(encoding="utf-8"))
    skip = _type_checking_nodes(tree)
    package = name if path.name == "__init__.py" else name.rpartition(".")[0]
    found: set[str] = set()
    for node in ast.walk(tree):
        if id(node) in skip:
            continue
        if isinstance(node, ast.Import):
            found.update(a.name for a in node.names)
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:
                parts = package.split(".")[:len(package.split(".")) - node.level + 1]
                base = ".".join(parts + ([base] if base else []))
            found.add(base)
            found.update(f"{base}.{a.name}" for a in node.names)
    return {m for m in found if m in MODULES and m != name}


def cycles(graph: dict[str, set[str]]) -> list[list[str]]:
    """The strongly connected components of more than one module (Tarjan)."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on_stack: set[str] = set()
    found: list[list[str]] = []

    def visit(v: str) -> None:
        index[v] = low[v] = len(index)
        stack.append(v)
        on_stack.add(v)
        for w in sorted(graph[v]):
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on_stack:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            component = []
            while True:
                w = stack.pop()
                on_stack.discard(w)
                component.append(w)
                if w == v:
                    break
            if len(component) > 1:
                found.append(sorted(component))

    for v in sorted(graph):
        if v not in index:
            visit(v)
    return found


def test_the_cycle_finder_sees_a_cycle():
    assert cycles({"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": {"a"}}) == [["a", "b", "c"]]
    assert cycles({"a": {"b"}, "b": set()}) == []


def test_function_level_imports_count():
    assert "agr_plan.contingent.graph" not in imports_of("agr_plan.contingent.plantree")
    assert "agr_plan.contingent.graph" not in imports_of("agr_plan.contingent.compact")
    assert "agr_plan.contingent.plantree" in imports_of("agr_plan.viz.render")  # imported inside write_tree


def test_no_import_cycle_in_the_package():
    graph = {name: imports_of(name) for name in MODULES}
    assert cycles(graph) == []


def test_plan_trees_policy_graphs_and_graphml_import_one_way():
    assert imports_of("agr_plan.contingent.graph") == set()
    assert "agr_plan.contingent.plantree" in imports_of("agr_plan.contingent.compact")
    assert not {"agr_plan.contingent.compact", "agr_plan.contingent.graph"} & imports_of("agr_plan.contingent.plantree")


def test_the_contingent_layer_imports_nothing_of_the_pomdp_layer():
    offenders = {name: sorted(m for m in imports_of(name) if m.startswith("agr_plan.pomdp"))
                 for name in MODULES if name.startswith("agr_plan.contingent")}
    assert {k: v for k, v in offenders.items() if v} == {}
