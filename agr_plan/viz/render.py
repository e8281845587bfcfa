"""Render a plan (:class:`~agr_plan.contingent.plantree.PlanNode`) to files.

Data (always the whole plan, every node once):

* ``.txt``: indented, observations as branch labels; a node already printed
  is shown once and then referenced as ``-> see #id`` (the plan is a DAG);
* ``.json``: ``{"root": id, "nodes": [...]}`` with every node once, edges by id;
* ``.graphml``: the plan's ``networkx`` graph (``PlanNode.to_networkx()``)
  through networkx's GraphML writer.

Pictures, of the compact policy graph (default) or the full tree
(``style="full"``; :mod:`agr_plan.contingent.compact`):

* ``.png``, ``.svg``, ``.pdf``: drawn with matplotlib (:mod:`agr_plan.viz.draw`)
  from a layered layout -- Graphviz's when ``dot`` is on PATH, else our own;
* ``.dot``: Graphviz source with the same labels (:mod:`agr_plan.viz.dot`);
* ``.html``: the self-contained interactive explorer (:mod:`agr_plan.viz.html`).

:data:`FORMATS` is the one list of suffixes; the CLI checks ``--tree``
against it.  Every file is written atomically (:mod:`agr_plan.outfiles`).
"""

from __future__ import annotations

from pathlib import Path

from agr_plan.contingent.compact import STYLES, policy_graph
from agr_plan.contingent.plantree import PlanNode
from agr_plan.errors import ExportError
from agr_plan.jsonout import dumps
from agr_plan.outfiles import write_bytes, write_text
from agr_plan.viz.labels import PlanMeta

FORMATS = (".txt", ".json", ".graphml", ".dot", ".png", ".svg", ".pdf", ".html")
PICTURES = (".dot", ".png", ".svg", ".pdf", ".html")


def _top_goals(node: PlanNode, goal_names: tuple[str, ...], k: int = 2) -> str:
    ranked = sorted(range(len(node.goal_marginal)), key=lambda g: (-node.goal_marginal[g], g))
    parts = [f"{goal_names[g]}:{node.goal_marginal[g]:.2f}" for g in ranked[:k] if node.goal_marginal[g] > 0]
    return ", ".join(parts)


def render_text(root: PlanNode, goal_names: tuple[str, ...], max_depth: int | None = None) -> str:
    """Indented text; ``max_depth`` limits the printed time steps."""
    lines: list[str] = []
    printed: set[int] = set()

    def node_line(n: PlanNode) -> str:
        if n.status == "horizon":
            return f"#{n.id} t={n.time} [horizon]"
        head = f"#{n.id} t={n.time} {n.action or '[frontier]'}  V={n.value:.3f}"
        if n.status != "exact":
            head += f" in [{n.lower:.3f}, {n.upper:.3f}]"
        return head + f"  H_g={n.entropy:.2f}  ({_top_goals(n, goal_names)})"

    # depth first with an explicit stack (plans are as deep as the horizon):
    # an item is a line to print, or a node and its indentation depth
    stack: list[str | tuple[PlanNode, int]] = [(root, 0)]
    while stack:
        item = stack.pop()
        if isinstance(item, str):
            lines.append(item)
            continue
        n, depth = item
        pad = "  " * depth
        if n.id in printed:
            lines.append(f"{pad}-> see #{n.id}")
            continue
        printed.add(n.id)
        lines.append(pad + node_line(n))
        if max_depth is not None and n.time >= max_depth and n.children:
            lines.append(f"{pad}  ...")
            continue
        todo: list[str | tuple[PlanNode, int]] = []
        for e in n.children:
            if len(n.children) == 1 and e.label == "none":
                todo.append((e.child, depth))
                continue
            todo.append(f"{pad}  [{e.label}] p={e.probability:.3f}")
            todo.append((e.child, depth + 2))
        stack.extend(reversed(todo))
    return "\n".join(lines) + "\n"


def tree_dict(root: PlanNode, goal_names: tuple[str, ...]) -> dict:
    nodes = []
    for n in sorted(root.walk(), key=lambda n: n.id):
        nodes.append({
            "id": n.id, "time": n.time, "action": n.action, "value": n.value,
            "lower": n.lower, "upper": n.upper, "status": n.status, "entropy": n.entropy,
            "hypotheses": n.hypotheses,
            "goal_marginal": n.goals(goal_names),
            "children": [{"observation": e.label, "probability": e.probability,
                          "reward": e.reward, "node": e.child.id} for e in n.children],
        })
    return {"root": root.id, "nodes": nodes}


def render_json(root: PlanNode, goal_names: tuple[str, ...]) -> str:
    """The tree as strict JSON (non-finite bounds as null, see :mod:`agr_plan.jsonout`)."""
    return dumps(tree_dict(root, goal_names)) + "\n"


def write_tree(root: PlanNode, goal_names: tuple[str, ...], path: str | Path, *, style: str = "compact",
               meta: PlanMeta | None = None, engine: str = "auto") -> None:
    """Write the plan in the format of ``path``'s suffix (:data:`FORMATS`);
    pictures show the ``style`` graph (``compact`` or ``full``), laid out by
    ``engine`` (``auto``: Graphviz when present, ``python``, ``graphviz``)."""
    path = Path(path)
    suffix = path.suffix.lower()
    if suffix not in FORMATS:
        raise ExportError(f"unknown plan tree format {suffix!r} for {path}; use one of {', '.join(FORMATS)}")
    if style not in STYLES:
        raise ExportError(f"unknown plan picture style {style!r}; use one of {', '.join(STYLES)}")
    if suffix == ".txt":
        write_text(path, render_text(root, goal_names))
    elif suffix == ".json":
        write_text(path, render_json(root, goal_names))
    elif suffix == ".graphml":
        from agr_plan.contingent.graph import graphml_bytes  # networkx only when needed
        from agr_plan.contingent.plantree import plan_to_networkx
        write_bytes(path, graphml_bytes(plan_to_networkx(root, goal_names)))
    elif suffix == ".dot":
        from agr_plan.viz.dot import render_policy_dot
        write_text(path, render_policy_dot(policy_graph(root, style), goal_names, meta))
    else:
        from agr_plan.viz.scene import build_scene
        scene = build_scene(policy_graph(root, style), goal_names, meta, engine)
        if suffix == ".html":
            from agr_plan.viz.html import render_html
            write_text(path, render_html(scene))
        else:
            from agr_plan.viz.draw import render_figure
            write_bytes(path, render_figure(scene, suffix[1:]))
