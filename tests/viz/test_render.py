"""Plan files: text prints shared subtrees once, JSON lists every node;
pictures (PNG/SVG/PDF/HTML) with and without Graphviz, SVG as XML, layouts
without overlapping boxes, DOT that Graphviz reads, byte-identical output."""

from __future__ import annotations

import json
import re
import shutil
import subprocess
import xml.etree.ElementTree as ET
from collections import Counter
from pathlib import Path

import pytest

from agr_plan.compile import compile_agr
from agr_plan.contingent.compact import compact_policy, full_policy
from agr_plan.contingent.plantree import build_plan_tree
from agr_plan.contingent.exact import AndOrSearch
from agr_plan.errors import ExportError
from agr_plan.pddl.loader import load_agr_problem
from agr_plan.viz import FORMATS, PlanMeta, render_json, render_text, write_tree
from agr_plan.viz.dot import render_policy_dot
from agr_plan.viz.labels import entropy_colour, short_goal_names, top_goals
from agr_plan.viz.scene import build_scene, label_size
from tests.helpers import load_bundled, solve_plan

ROOT = Path(__file__).resolve().parents[2]


@pytest.fixture(scope="module")
def solved():
    model, _, root = solve_plan(load_bundled("corridor"))
    return model, root


@pytest.fixture(scope="module")
def solved_map():
    model, _, root = solve_plan(load_bundled("map"))
    return model, root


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


def test_json_lists_every_node(solved):
    model, root = solved
    data = json.loads(render_json(root, model.task.goal_names))
    assert len(data["nodes"]) == len(list(root.walk()))
    assert data["nodes"][0]["goal_marginal"]["(passed p0)"] == pytest.approx(1 / 21)


META = PlanMeta("corridor", "agr", 30, 0.95)
PNG = b"\x89PNG\r\n\x1a\n"


def test_unknown_suffix_is_refused(solved, tmp_path):
    model, root = solved
    with pytest.raises(ExportError, match=".svg"):
        write_tree(root, model.task.goal_names, tmp_path / "plan.bmp")
    assert not (tmp_path / "plan.bmp").exists()


@pytest.fixture
def no_dot(monkeypatch, tmp_path):
    """PATH without Graphviz (an empty directory)."""
    empty = tmp_path / "empty-bin"
    empty.mkdir()
    monkeypatch.setenv("PATH", str(empty))
    assert shutil.which("dot") is None


def test_pictures_without_graphviz(solved, tmp_path, no_dot):
    model, root = solved
    for ext in ("png", "svg", "pdf", "html"):
        write_tree(root, model.task.goal_names, tmp_path / f"plan.{ext}", meta=META)
    png = (tmp_path / "plan.png").read_bytes()
    assert png[:8] == PNG and len(png) > 10_000
    assert (tmp_path / "plan.pdf").read_bytes()[:5] == b"%PDF-"
    svg = ET.parse(tmp_path / "plan.svg").getroot()
    assert svg.tag.endswith("svg")
    texts = ["".join(t.itertext()) for t in svg.iter() if t.tag.endswith("text")]
    g = compact_policy(root)
    scene = build_scene(g, model.task.goal_names, META, "python")
    heads = Counter(scene.nodes[s.id].label.lines[0] for s in g.states)
    assert heads == Counter(t for t in texts if t in heads)  # every state's head line, once per state
    assert any(t.startswith("corridor") and "V = 204.8055" in t for t in texts)  # the title


def test_full_style_draws_every_plan_node(solved_map, tmp_path, no_dot):
    """The map's plan ends working at t=29 in each of its 4 goal branches:
    four boxes in the full tree, one merged run in the compact graph."""
    model, root = solved_map
    write_tree(root, model.task.goal_names, tmp_path / "full.svg", style="full")
    write_tree(root, model.task.goal_names, tmp_path / "compact.svg")
    full = "".join(ET.parse(tmp_path / "full.svg").getroot().itertext())
    compact = "".join(ET.parse(tmp_path / "compact.svg").getroot().itertext())
    at_29 = sum(n.time == 29 for n in root.walk())
    assert at_29 == 4 and full.count("t=29  work") == at_29 and "t=29  work" not in compact
    assert full.count("end t=30") == sum(n.status == "horizon" for n in root.walk()) == 4
    assert compact.count("end t=30") == 1


def _boxes_overlap(a, b):
    (xa, ya), (wa, ha) = a
    (xb, yb), (wb, hb) = b
    return abs(xa - xb) * 2 < wa + wb - 1e-9 and abs(ya - yb) * 2 < ha + hb - 1e-9


def _on_boundary(p, centre, size, tol=0.06):
    """On the border of the box (or of the ellipse inside it), up to ``tol``."""
    dx, dy = abs(p[0] - centre[0]), abs(p[1] - centre[1])
    w, h = size[0] / 2, size[1] / 2
    inside_outer = dx <= w + tol and dy <= h + tol
    inside_inner = dx < w - tol and dy < h - tol
    return inside_outer and (not inside_inner or ((dx / w) ** 2 + (dy / h) ** 2) >= (1 - tol) ** 2)


ENGINES = ["python", pytest.param("graphviz", marks=pytest.mark.skipif(shutil.which("dot") is None,
                                                                        reason="Graphviz dot not on PATH"))]


@pytest.mark.parametrize("engine", ENGINES)
@pytest.mark.parametrize("style", ["compact", "full"])
def test_layout_boxes_do_not_overlap_and_edges_join_boxes(solved, engine, style):
    model, root = solved
    g = compact_policy(root) if style == "compact" else full_policy(root)
    scene = build_scene(g, model.task.goal_names, META, engine)
    lay = scene.layout
    assert lay.engine == engine and set(lay.centres) == {s.id for s in g.states}
    boxes = [(lay.centres[n], scene.nodes[n].size) for n in sorted(lay.centres)]
    for i in range(len(boxes)):
        for j in range(i + 1, len(boxes)):
            assert not _boxes_overlap(boxes[i], boxes[j]), (i, j)
    for e in scene.edges:
        pts = lay.routes[(e.source, e.target)]
        assert len(pts) % 3 == 1
        assert _on_boundary(pts[0], lay.centres[e.source], scene.nodes[e.source].size)
        assert _on_boundary(pts[-1], lay.centres[e.target], scene.nodes[e.target].size)
        if engine == "python":  # from the parent's right side to the child's left side
            assert pts[0][0] == pytest.approx(lay.centres[e.source][0] + scene.nodes[e.source].size[0] / 2)
            assert pts[-1][0] == pytest.approx(lay.centres[e.target][0] - scene.nodes[e.target].size[0] / 2)
        assert lay.centres[e.target][0] > lay.centres[e.source][0]  # time flows to the right
        if e.lines:
            assert (e.source, e.target) in lay.labels


def _bezier_points(pts, n: int = 60):
    """Points along a piecewise cubic Bezier (control points P0 C C P1 ...)."""
    import numpy as np

    t = np.linspace(0.0, 1.0, n)[:, None]
    parts = []
    for i in range(0, len(pts) - 3, 3):
        p0, p1, p2, p3 = (np.array(p) for p in pts[i:i + 4])
        parts.append((1 - t) ** 3 * p0 + 3 * (1 - t) ** 2 * t * p1 + 3 * (1 - t) * t ** 2 * p2 + t ** 3 * p3)
    return np.vstack(parts)


@pytest.fixture(scope="module")
def solved_kitchen():
    """The kitchen's plan: labelled edges into nodes of unequal widths and
    two parents' labels into one node (where labels used to be crossed)."""
    model, _, root = solve_plan(load_bundled("kitchen"), horizon=10)
    return model, root


@pytest.mark.parametrize("engine", ENGINES)
@pytest.mark.parametrize("style", ["compact", "full"])
@pytest.mark.parametrize("which", ["solved", "solved_map", "solved_kitchen"])
def test_no_label_is_crossed_by_an_edge_or_meets_a_label_or_box(request, which, engine, style):
    """The label boxes of the layout (issue #28, item 7), against every other
    edge's curve sampled here from its control points, every other label
    and every node box."""
    model, root = request.getfixturevalue(which)
    g = compact_policy(root) if style == "compact" else full_policy(root)
    scene = build_scene(g, model.task.goal_names, META, engine)
    lay = scene.layout
    labels = {(e.source, e.target): (lay.labels[(e.source, e.target)], label_size(e.lines))
              for e in scene.edges if e.lines}
    assert labels and set(labels) <= set(lay.labels)
    tol = 0.01
    for k, (c, size) in labels.items():
        for e in scene.edges:
            if (e.source, e.target) != k:
                pts = _bezier_points(lay.routes[(e.source, e.target)])
                hits = (abs(pts[:, 0] - c[0]) < size[0] / 2 - tol) & (abs(pts[:, 1] - c[1]) < size[1] / 2 - tol)
                assert not hits.any(), f"edge {(e.source, e.target)} crosses the label of {k}"
        for k2, (c2, size2) in labels.items():
            if k2 > k:
                assert not _boxes_overlap((c, size), (c2, size2)), (k, k2)
        for n, sn in scene.nodes.items():
            assert not _boxes_overlap((c, size), (lay.centres[n], sn.size)), (k, n)


def test_figures_are_byte_identical(solved_map, tmp_path):
    """Two writes give the same bytes (no dates, fixed ids; across hash
    seeds: tests/test_cli.py)."""
    model, root = solved_map
    for k in (1, 2):
        for ext in ("svg", "png"):
            write_tree(root, model.task.goal_names, tmp_path / f"p{k}.{ext}", meta=META)
    for ext in ("svg", "png"):
        assert (tmp_path / f"p1.{ext}").read_bytes() == (tmp_path / f"p2.{ext}").read_bytes(), ext


def test_html_is_self_contained(solved, tmp_path, no_dot):
    model, root = solved
    path = tmp_path / "plan.html"
    write_tree(root, model.task.goal_names, path, meta=META)
    text = path.read_text()
    assert not re.search(r"(?i)(https?:|ftp:|//[a-z0-9.-]+\.[a-z]{2,}/|\bsrc\s*=|<link\b|@import)", text)
    blob = re.search(r'<script type="application/json" id="plan-data">(.*?)</script>', text, re.S).group(1)
    data = json.loads(blob.replace("<\\/", "</"))
    g = compact_policy(root)
    assert len(data["nodes"]) == len(g.states) == text.count('<g class="node ')
    for s, d in zip(g.states, data["nodes"]):
        assert d["children"] == list(dict.fromkeys(e.child for e in s.edges))
        assert sum(p for _, p in d["goals"]) == pytest.approx(1.0)  # the full belief
    assert text.count('<g class="edge"') == sum(len({e.child for e in s.edges}) for s in g.states)


def test_dot_source_has_every_state_and_graphviz_reads_it(solved, tmp_path):
    model, root = solved
    g = compact_policy(root)
    dot = render_policy_dot(g, model.task.goal_names, META)
    assert dot.startswith("digraph policy {") and dot.rstrip().endswith("}")
    assert len(re.findall(r"^  s\d+ \[", dot, re.M)) == len(g.states)
    assert len(re.findall(r"^  s\d+ -> s\d+", dot, re.M)) == sum(len(s.edges) for s in g.states)
    if shutil.which("dot"):
        proc = subprocess.run(["dot", "-Tsvg"], input=dot, text=True, capture_output=True, timeout=60)
        assert proc.returncode == 0, proc.stderr
        ET.fromstring(proc.stdout)


@pytest.mark.skipif(shutil.which("dot") is None, reason="Graphviz dot not on PATH")
def test_png_with_graphviz_layout(solved, tmp_path):
    model, root = solved
    path = tmp_path / "plan.png"
    write_tree(root, model.task.goal_names, path, meta=META, engine="graphviz")
    assert path.read_bytes()[:8] == PNG and path.stat().st_size > 10_000


def test_graphviz_engine_without_dot_is_a_clear_error(solved, tmp_path, no_dot):
    model, root = solved
    with pytest.raises(ExportError, match="dot"):
        write_tree(root, model.task.goal_names, tmp_path / "plan.svg", engine="graphviz")


def test_formats_registry():
    assert FORMATS == (".txt", ".json", ".graphml", ".dot", ".png", ".svg", ".pdf", ".html")


def test_goal_names_shortened_to_their_own_atoms():
    goals = ("(visited s2), (visited s3), (helped s1)", "(visited s1), (visited s3), (helped s2)",
             "(visited s1), (visited s2), (helped s3)")
    assert short_goal_names(goals) == ("(helped s1)", "(helped s2)", "(helped s3)")
    assert short_goal_names(("(passed p0)", "(passed p1)")) == ("(passed p0)", "(passed p1)")
    # a goal inside another keeps its full text
    assert short_goal_names(("(a)", "(a), (b)")) == ("(a)", "(b)")


def test_belief_line_and_colours(solved):
    model, root = solved
    names = model.task.goal_names
    assert top_goals(root, names) == "uniform over 21 goals"
    certain = next(n for n in root.walk() if n.entropy == 0 and n.action)
    assert top_goals(certain, names).endswith(" 1.00")
    assert entropy_colour(0.0) != entropy_colour(1.0)
    assert entropy_colour(-1) == entropy_colour(0.0) and entropy_colour(2) == entropy_colour(1.0)


def test_readme_documents_every_tree_format_and_the_picture():
    readme = (ROOT / "README.md").read_text(encoding="utf-8")
    row = next(line for line in readme.splitlines() if line.startswith("| `--tree FILE`"))
    assert all(f"`{ext}`" in row for ext in FORMATS)
    assert "| `--steps N`" in readme and "| `--tree-style compact" in readme
    first_screen = readme.split("---", 1)[0]
    assert "](docs/corridor-plan.svg)" in first_screen and (ROOT / "docs/corridor-plan.svg").exists()
