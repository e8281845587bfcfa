"""Plan-tree rendering: shared subtrees printed once, DOT structure, JSON
round trip, PNG through Graphviz when present."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import pytest

from agr_plan.compile import compile_agr
from agr_plan.contingent.plantree import build_plan_tree
from agr_plan.contingent.search import AndOrSearch
from agr_plan.errors import ExportError
from agr_plan.pddl.loader import load_agr_problem
from agr_plan.viz import render_dot, render_json, render_text, write_tree

ROOT = Path(__file__).resolve().parents[2]


@pytest.fixture(scope="module")
def solved():
    d = ROOT / "domains/corridor"
    p = load_agr_problem(d / "domain.pddl", d / "observer.pddl", d / "goals.txt")
    model = compile_agr(p, "agr")
    search = AndOrSearch(model)
    search.solve()
    return model, build_plan_tree(search)


def test_walk_visits_every_node_once_and_ids_are_breadth_first(solved):
    _, root = solved
    nodes = list(root.walk())
    ids = [n.id for n in nodes]
    assert ids == sorted(ids) == list(range(len(ids)))
    assert all(e.child.time == n.time + 1 for n in nodes for e in n.children)


def test_text_prints_every_node_once(solved):
    model, root = solved
    text = render_text(root, model.task.goal_names)
    printed = [line.split()[0] for line in text.splitlines() if line.strip().startswith("#")]
    assert len(printed) == len(set(printed)) == len(list(root.walk()))


def test_shared_subtrees_are_one_node_and_referenced(tmp_path):
    """On a small generated map (4x4, 3 stations, seed 2), different
    observation histories reach the same (t, belief) (the target's tied
    routes meet again): one node, referenced in text.  (The AGR plan of the
    bundled map has no shared node.)"""
    from agr_plan.generators.map import map_files
    for name, text in map_files(4, 4, 3, seed=2).items():
        (tmp_path / name).write_text(text, encoding="utf-8")
    p = load_agr_problem(tmp_path / "domain.pddl", tmp_path / "observer.pddl", tmp_path / "goals.txt")
    model = compile_agr(p, "agr")
    search = AndOrSearch(model)
    search.solve()
    root = build_plan_tree(search)
    parents: dict[int, int] = {}
    for n in root.walk():
        for e in n.children:
            parents[e.child.id] = parents.get(e.child.id, 0) + 1
    shared = [i for i, k in parents.items() if k > 1]
    assert shared
    text = render_text(root, model.task.goal_names)
    assert "-> see #" in text
    printed = [line.split()[0] for line in text.splitlines() if line.strip().startswith("#")]
    assert len(printed) == len(set(printed)) == len(list(root.walk()))


def test_dot_has_action_and_observation_nodes(solved):
    model, root = solved
    dot = render_dot(root, model.task.goal_names)
    nodes = list(root.walk())
    assert dot.count("shape=ellipse") == sum(n.action is not None for n in nodes)
    branching = sum(len(n.children) for n in nodes if not (len(n.children) == 1 and n.children[0].label == "none"))
    assert dot.count("shape=box") == branching
    assert '"(at p0)' in dot or "(at p0)" in dot


def test_json_lists_every_node(solved):
    model, root = solved
    data = json.loads(render_json(root, model.task.goal_names))
    assert len(data["nodes"]) == len(list(root.walk()))
    assert data["nodes"][0]["goal_marginal"]["(passed p0)"] == pytest.approx(1 / 21)


def test_unknown_suffix_is_refused(solved, tmp_path):
    model, root = solved
    with pytest.raises(ExportError, match=".svg"):
        write_tree(root, model.task.goal_names, tmp_path / "plan.svg")


@pytest.mark.skipif(shutil.which("dot") is None, reason="Graphviz dot not on PATH")
def test_png_through_graphviz(solved, tmp_path):
    model, root = solved
    path = tmp_path / "plan.png"
    write_tree(root, model.task.goal_names, path)
    assert path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and path.stat().st_size > 1000
