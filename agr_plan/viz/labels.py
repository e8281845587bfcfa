"""What a plan picture says: node and edge labels, colours, title, legend.

Shared by every drawing (DOT, matplotlib PNG/SVG/PDF, HTML) so they say the
same.  A state of a policy graph (:mod:`agr_plan.contingent.compact`) is
drawn with

* the time (``t=8-10`` for a run), the action (``work x3`` for a run);
* the value ``V`` of the first occurrence (bounds ``[lo, hi]`` unless exact);
* the goal belief of the first occurrence: the top goals with their
  probabilities, ``uniform over 21 goals``, or one goal with ``1.00``;
* for a merged state (k > 1 occurrences): ``e.g.`` before the belief, and a
  line ``k merged`` with the ranges of V and H_g over the occurrences;
* a fill colour by the first occurrence's normalised goal entropy H_g, from
  green (the goal is known, 0) through yellow to orange (uniform, 1).

Goals are named by the atoms no other goal has (``(helped s1)`` for the
map's ``(visited s2), (visited s3), (visited s4), (helped s1)``), or their
full text when they have none; hovering in the HTML explorer shows the full
text.
"""

from __future__ import annotations

from dataclasses import dataclass

from agr_plan.contingent.compact import PolicyEdge, PolicyGraph, PolicyState
from agr_plan.contingent.plantree import PlanNode

#: entropy colour scale: (H_g, RGB) stops, pastel so black text stays readable
_STOPS = ((0.0, (0.77, 0.91, 0.72)), (0.5, (1.0, 0.95, 0.62)), (1.0, (0.99, 0.73, 0.52)))
HORIZON_FILL = "#e8e8e8"
FRONTIER_FILL = "#ffffff"
EDGE_COLOUR = "#555555"
DETERMINISTIC_COLOUR = "#999999"


@dataclass(frozen=True, slots=True)
class PlanMeta:
    """What the title says about the run: ``title``, its PDDL names
    (:attr:`agr_plan.pddl.problem.AgrProblem.title`), and ``goals``, the
    candidate goals (:meth:`~agr_plan.pddl.problem.AgrProblem.goals_summary`)."""

    title: str = ""
    variant: str = ""
    horizon: int | None = None
    discount: float | None = None
    goals: str = ""


@dataclass(frozen=True, slots=True)
class NodeLabel:
    lines: tuple[str, ...]
    kind: str  # "action", "run", "horizon", "frontier"
    fill: str


def entropy_rgb(h: float) -> tuple[float, float, float]:
    h = min(1.0, max(0.0, h))
    for (h0, c0), (h1, c1) in zip(_STOPS, _STOPS[1:]):
        if h <= h1:
            w = (h - h0) / (h1 - h0)
            return tuple(a + w * (b - a) for a, b in zip(c0, c1))  # type: ignore[return-value]
    return _STOPS[-1][1]


def entropy_colour(h: float) -> str:
    return "#" + "".join(f"{round(255 * c):02x}" for c in entropy_rgb(h))


def short_goal_names(goal_names: tuple[str, ...]) -> tuple[str, ...]:
    """Each goal by the atoms of it that no other goal has (module doc)."""
    atoms = [tuple(a.strip() for a in g.split(", ")) for g in goal_names]
    out = []
    for k, mine in enumerate(atoms):
        others = {a for j, theirs in enumerate(atoms) if j != k for a in theirs}
        unique = [a for a in mine if a not in others]
        out.append(" ".join(unique) if unique and len(unique) < len(mine) else goal_names[k])
    return tuple(out)


def _p(p: float) -> str:
    """A probability in two decimals, without the leading zero (.25, 1.00)."""
    s = f"{p:.2f}"
    return s[1:] if s.startswith("0") else s


def top_goals(node: PlanNode, names: tuple[str, ...], k: int = 2) -> str:
    """The belief in one short line."""
    ranked = sorted((g for g, p in enumerate(node.goal_marginal) if p > 1e-9),
                    key=lambda g: (-node.goal_marginal[g], g))
    if not ranked:
        return ""
    ps = [node.goal_marginal[g] for g in ranked]
    if len(ranked) > 2 and max(ps) - min(ps) < 1e-9:
        return f"uniform over {len(ranked)} goals"
    text = ", ".join(f"{names[g]} {_p(node.goal_marginal[g])}" for g in ranked[:k])
    return text + (f" +{len(ranked) - k}" if len(ranked) > k else "")


def full_belief(node: PlanNode, goal_names: tuple[str, ...]) -> list[tuple[str, float]]:
    """Every goal with nonzero probability, most likely first."""
    ranked = sorted((g for g, p in enumerate(node.goal_marginal) if p > 1e-12),
                    key=lambda g: (-node.goal_marginal[g], g))
    return [(goal_names[g], node.goal_marginal[g]) for g in ranked]


def time_text(s: PolicyState) -> str:
    return f"t={s.t}" if s.steps == 1 else f"t={s.t}\u2013{s.t_last}"


def action_text(s: PolicyState) -> str:
    a = (s.action or "").strip("()")
    return a if s.steps == 1 else f"{a} \u00d7{s.steps}"


def value_text(n: PlanNode) -> str:
    if n.status in ("exact", "horizon"):
        return f"V {n.value:.2f}"
    return f"V [{n.lower:.2f}, {n.upper:.2f}]"


def _range(lo: float, hi: float, fmt: str) -> str:
    a, b = format(lo, fmt), format(hi, fmt)
    return a if a == b else f"{a}\u2013{b}"


def state_label(s: PolicyState, names: tuple[str, ...]) -> NodeLabel:
    """The lines of a state's box (module doc)."""
    f = s.first
    k = len(s.nodes)
    if s.status == "horizon":
        return NodeLabel((f"end t={s.t}",) + ((f"{k} merged",) if k > 1 else ()), "horizon", HORIZON_FILL)
    if s.action is None:
        return NodeLabel((f"frontier t={s.t}", value_text(f), top_goals(f, names)), "frontier", FRONTIER_FILL)
    lines = [f"{time_text(s)}  {action_text(s)}", value_text(f),
             ("e.g. " if k > 1 else "") + top_goals(f, names)]
    if k > 1:
        lo, hi = s.value_range
        hs = [n.entropy for n in s.nodes]
        lines.append(f"{k} merged: V {_range(lo, hi, '.1f')}, H {_range(min(hs), max(hs), '.2f')}")
    return NodeLabel(tuple(lines), "run" if s.steps > 1 else "action", entropy_colour(f.entropy))


def edge_label(e: PolicyEdge) -> str | None:
    """The observation and its probability; ``None`` for a deterministic
    single branch (nothing to read there)."""
    if e.deterministic:
        return None
    p = _range(e.p_min, e.p_max, ".3f")
    return f"{e.label}  p={p}"


def title_text(meta: PlanMeta, graph: PolicyGraph) -> tuple[str, str]:
    """(title, subtitle): the run, and what is drawn."""
    root = graph.root.first
    parts = [meta.title or "plan"]
    if meta.variant:
        parts.append(f"variant {meta.variant}")
    if meta.horizon is not None:
        parts.append(f"horizon {meta.horizon}")
    if meta.discount is not None:
        parts.append(f"\u03b3 {meta.discount:g}")
    parts.append(f"V = {root.value:.4f}" if root.status == "exact" else
                 f"V in [{root.lower:.4f}, {root.upper:.4f}]")
    what = ("compact policy graph" if graph.style == "compact" else "full plan tree")
    sub = f"{what}: {len(graph.states)} nodes for {graph.plan_nodes} plan nodes"
    if meta.goals:
        sub += f" \u00b7 {meta.goals}"
    return " \u00b7 ".join(parts), sub


#: legend entries: (kind, text)
LEGEND = (
    ("action", "action at time t: value V from here, goal belief"),
    ("run", "the same action k times in a row (\u00d7k)"),
    ("horizon", "end of the horizon"),
    ("frontier", "frontier: not expanded (budget), bounds"),
    ("edge", "observation  p=probability"),
    ("deterministic", "only one observation possible (p=1)"),
)
