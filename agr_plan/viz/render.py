"""Render a plan tree (:class:`~agr_plan.contingent.plantree.PlanNode`).

* text: indented, observations as branch labels; a node already printed is
  shown once and then referenced as ``-> see #id`` (the plan is a DAG);
* JSON: ``{"root": id, "nodes": [...]}`` with every node once, edges by id;
* DOT: ``digraph contingent_plan`` in the style of PO-PRP and CPOR: action
  nodes as ellipses, observation nodes as boxes, leaves as double circles;
* PNG: the DOT piped through Graphviz's ``dot`` when it is on PATH.
"""

from __future__ import annotations

import shutil
import subprocess
from pathlib import Path

from agr_plan.contingent.plantree import PlanNode
from agr_plan.errors import ExportError
from agr_plan.jsonout import dumps

FORMATS = (".txt", ".json", ".dot", ".png")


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
            "goal_marginal": {goal_names[g]: p for g, p in enumerate(n.goal_marginal) if p > 0},
            "children": [{"observation": e.label, "probability": e.probability,
                          "reward": e.reward, "node": e.child.id} for e in n.children],
        })
    return {"root": root.id, "nodes": nodes}


def render_json(root: PlanNode, goal_names: tuple[str, ...]) -> str:
    """The tree as strict JSON (non-finite bounds as null, see :mod:`agr_plan.jsonout`)."""
    return dumps(tree_dict(root, goal_names)) + "\n"


def _esc(s: str) -> str:
    return s.replace("\\", "\\\\").replace('"', '\\"')


def render_dot(root: PlanNode, goal_names: tuple[str, ...]) -> str:
    out = ["digraph contingent_plan {", '  rankdir=TB;', '  node [fontname="Helvetica"];']
    for n in sorted(root.walk(), key=lambda n: n.id):
        if n.action is None:
            label = "horizon" if n.status == "horizon" else f"frontier\\n[{n.lower:.1f}, {n.upper:.1f}]"
            out.append(f'  n{n.id} [shape=doublecircle, label="{label}"];')
            continue
        out.append(f'  n{n.id} [shape=ellipse, label="t={n.time}\\n{_esc(n.action)}\\nV={n.value:.2f}"];')
        for k, e in enumerate(n.children):
            if len(n.children) == 1 and e.label == "none":
                out.append(f"  n{n.id} -> n{e.child.id};")
                continue
            o = f"o{n.id}_{k}"
            out.append(f'  {o} [shape=box, label="{_esc(e.label)}\\np={e.probability:.3f}"];')
            out.append(f"  n{n.id} -> {o};")
            out.append(f"  {o} -> n{e.child.id};")
    out.append("}")
    return "\n".join(out) + "\n"


def write_tree(root: PlanNode, goal_names: tuple[str, ...], path: str | Path) -> None:
    """Write the tree in the format given by the suffix (.txt/.json/.dot/.png)."""
    path = Path(path)
    suffix = path.suffix.lower()
    if suffix not in FORMATS:
        raise ExportError(f"unknown plan tree format {suffix!r} for {path}; use one of {', '.join(FORMATS)}")
    try:
        if suffix == ".txt":
            path.write_text(render_text(root, goal_names))
        elif suffix == ".json":
            path.write_text(render_json(root, goal_names))
        elif suffix == ".dot":
            path.write_text(render_dot(root, goal_names))
        else:
            dot = shutil.which("dot")
            if dot is None:
                raise ExportError("writing a .png plan tree needs Graphviz's `dot` on PATH "
                                  "(apt-get install graphviz), or write .dot instead")
            proc = subprocess.run([dot, "-Tpng", "-o", str(path)], input=render_dot(root, goal_names),
                                  text=True, capture_output=True, timeout=300)
            if proc.returncode != 0:
                raise ExportError(f"dot failed: {proc.stderr.strip().splitlines()[-1:] or proc.returncode}")
    except OSError as e:
        raise ExportError(f"cannot write {path}: {e.strerror}") from None
