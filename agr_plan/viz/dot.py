"""Graphviz DOT of a policy graph, for users who render it themselves.

The same content as the other pictures (:mod:`agr_plan.viz.labels`): boxes
filled by goal entropy with time, action, value and belief; runs with a
double border; the horizon as a grey ellipse; frontier nodes dashed;
observation edges labelled with their probability, deterministic ones grey
and unlabelled; the title as the graph label and a legend cluster.
``dot -Tsvg plan.dot`` draws it.
"""

from __future__ import annotations

from html import escape

from agr_plan.contingent.compact import PolicyGraph
from agr_plan.viz.labels import (
    DETERMINISTIC_COLOUR,
    EDGE_COLOUR,
    LEGEND,
    PlanMeta,
    edge_label,
    entropy_colour,
    short_goal_names,
    state_label,
    title_text,
)

_SHAPES = {
    "action": 'shape=box, style="rounded,filled"',
    "run": 'shape=box, style="rounded,filled", peripheries=2',
    "horizon": 'shape=ellipse, style=filled',
    "frontier": 'shape=box, style="rounded,dashed,filled"',
}


def _html_lines(lines: tuple[str, ...], bold_first: bool) -> str:
    parts = [escape(s) for s in lines]
    if bold_first and parts:
        parts[0] = f"<B>{parts[0]}</B>"
    return "<" + "<BR/>".join(parts) + ">"


def render_policy_dot(graph: PolicyGraph, goal_names: tuple[str, ...], meta: PlanMeta | None = None) -> str:
    names = short_goal_names(goal_names)
    title, subtitle = title_text(meta or PlanMeta(), graph)
    out = ["digraph policy {",
           "  rankdir=LR; ordering=out; nodesep=0.14; ranksep=0.45;",
           '  fontname="DejaVu Sans"; labelloc=t; labeljust=l;',
           f"  label=<<B>{escape(title)}</B><BR/>{escape(subtitle)}>;",
           '  node [fontname="DejaVu Sans", fontsize=9, color="#333333"];',
           '  edge [fontname="DejaVu Sans", fontsize=8, arrowsize=0.6];']
    for s in graph.states:
        lab = state_label(s, names)
        out.append(f'  s{s.id} [{_SHAPES[lab.kind]}, fillcolor="{lab.fill}", '
                   f'label={_html_lines(lab.lines, lab.kind in ("action", "run"))}];')
    for s in graph.states:
        for e in s.edges:
            text = edge_label(e)
            if text is None:
                out.append(f'  s{s.id} -> s{e.child} [color="{DETERMINISTIC_COLOUR}"];')
            else:
                out.append(f'  s{s.id} -> s{e.child} [color="{EDGE_COLOUR}", label="{_quote(text)}"];')
    out.append('  subgraph cluster_legend { label="legend"; fontsize=9; color="#bbbbbb";')
    prev = None
    for k, (kind, text) in enumerate(LEGEND):
        if kind in _SHAPES:
            fill = entropy_colour(0.5) if kind in ("action", "run") else "#e8e8e8" if kind == "horizon" else "#ffffff"
            out.append(f'    legend{k} [{_SHAPES[kind]}, fillcolor="{fill}", label="{_quote(text)}"];')
        else:
            colour = EDGE_COLOUR if kind == "edge" else DETERMINISTIC_COLOUR
            out.append(f'    legend{k} [shape=plaintext, label="{_quote(text)}", fontcolor="{colour}"];')
        if prev is not None:
            out.append(f"    {prev} -> legend{k} [style=invis];")
        prev = f"legend{k}"
    out.append('    legend_h [shape=plaintext, label="fill: goal entropy H_g, green 0 (known) '
               f'.. yellow .. orange 1 (uniform)"];\n    {prev} -> legend_h [style=invis];')
    out.append("  }")
    out.append("}")
    return "\n".join(out) + "\n"


def _quote(s: str) -> str:
    return s.replace("\\", "\\\\").replace('"', '\\"')
