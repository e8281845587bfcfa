"""A laid-out picture of a policy graph, before any drawing backend.

:func:`build_scene` turns a :class:`~agr_plan.contingent.compact.PolicyGraph`
into boxes with their text (:mod:`agr_plan.viz.labels`), measured with
matplotlib's metrics of DejaVu Sans (the font every backend asks for),
groups the observations that lead from one state to the same child into one
edge, and lays it out (:mod:`agr_plan.viz.layout`).  matplotlib (PNG, SVG,
PDF) and the HTML explorer draw the same scene.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache

from agr_plan.contingent.compact import PolicyGraph, PolicyState
from agr_plan.viz.labels import NodeLabel, PlanMeta, edge_label, short_goal_names, state_label, title_text
from agr_plan.viz.layout import Layout, LayoutEdge, layered_layout

FONT = "DejaVu Sans"
NODE_PT = 9.0       # node text size (points)
EDGE_PT = 8.0       # edge label size
LINE = 1.3          # line height in font sizes
PAD_X, PAD_Y = 0.09, 0.06  # inches inside a box
MAX_LABEL_LINES = 4


@dataclass(frozen=True, slots=True)
class SceneNode:
    state: PolicyState
    label: NodeLabel
    size: tuple[float, float]  # inches


@dataclass(frozen=True, slots=True)
class SceneEdge:
    source: int
    target: int
    lines: tuple[str, ...]  # empty: a deterministic branch, drawn without a label
    observations: tuple[str, ...]


@dataclass(frozen=True, slots=True)
class Scene:
    graph: PolicyGraph
    goal_names: tuple[str, ...]
    nodes: dict[int, SceneNode]
    edges: tuple[SceneEdge, ...]
    layout: Layout
    title: str
    subtitle: str


@lru_cache(maxsize=1)
def _measurer():
    from matplotlib.textpath import TextToPath
    return TextToPath()


@lru_cache(maxsize=4096)
def text_width(text: str, points: float, bold: bool = False) -> float:
    """Width of one line in inches (matplotlib's DejaVu Sans metrics)."""
    from matplotlib.font_manager import FontProperties
    prop = FontProperties(family=FONT, size=points, weight="bold" if bold else "normal")
    w, _, _ = _measurer().get_text_width_height_descent(text, prop, ismath=False)
    return w / 72.0


def box_size(lines: tuple[str, ...], kind: str) -> tuple[float, float]:
    w = max(text_width(s, NODE_PT, bold=(k == 0 and kind in ("action", "run"))) for k, s in enumerate(lines))
    h = len(lines) * LINE * NODE_PT / 72.0
    if kind == "horizon":
        return w + 4 * PAD_X, h + 3 * PAD_Y
    return w + 2 * PAD_X, h + 2 * PAD_Y


def label_size(lines: tuple[str, ...]) -> tuple[float, float]:
    return (max(text_width(s, EDGE_PT) for s in lines) + 0.06,
            len(lines) * LINE * EDGE_PT / 72.0 + 0.03)


def build_scene(graph: PolicyGraph, goal_names: tuple[str, ...], meta: PlanMeta | None = None,
                engine: str = "auto") -> Scene:
    names = short_goal_names(goal_names)
    nodes = {}
    for s in graph.states:
        lab = state_label(s, names)
        nodes[s.id] = SceneNode(s, lab, box_size(lab.lines, lab.kind))
    edges = []
    for s in graph.states:
        groups: dict[int, list] = {}
        for e in s.edges:
            groups.setdefault(e.child, []).append(e)
        for child, es in groups.items():
            texts = [t for t in (edge_label(e) for e in es) if t is not None]
            if len(texts) > MAX_LABEL_LINES:
                texts = texts[:MAX_LABEL_LINES - 1] + [f"+{len(texts) - MAX_LABEL_LINES + 1} more"]
            edges.append(SceneEdge(s.id, child, tuple(texts), tuple(e.label for e in es)))
    layout = layered_layout({n: sn.size for n, sn in nodes.items()},
                            [LayoutEdge(e.source, e.target, label_size(e.lines) if e.lines else None)
                             for e in edges], graph.root.id, engine)
    title, subtitle = title_text(meta or PlanMeta(), graph)
    return Scene(graph, goal_names, nodes, tuple(edges), layout, title, subtitle)
