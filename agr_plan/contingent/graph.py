"""Plans as ``networkx`` graphs, the graph type handed to users.

:func:`plan_to_networkx` (also ``PlanNode.to_networkx()``) gives the plan
DAG: one node per plan node (key: its id; graph attribute ``root``) with
attributes ``t``, ``action`` (``None`` at a leaf), ``value``, ``lower``,
``upper``, ``entropy`` (normalised goal entropy H_g), ``goals`` (goal text ->
marginal probability, nonzero ones), ``hypotheses`` and ``status``; one edge
per observation branch with ``observation`` (its text), ``probability`` and
``reward`` (the expected immediate reward of the step given that
observation).  Different observations of one step never reach the same
belief (each hypothesis produces one observation), so a ``DiGraph`` holds
every branch.

:func:`policy_to_networkx` does the same for a policy graph
(:mod:`agr_plan.contingent.compact`), and :func:`graphml_bytes` writes
either with networkx's GraphML writer, after turning the attributes GraphML
has no type for into text (``goals`` and lists as JSON, ``None`` as "").
"""

from __future__ import annotations

import io
import json

import networkx as nx

from agr_plan.contingent.compact import PolicyGraph
from agr_plan.contingent.plantree import PlanNode


def plan_to_networkx(root: PlanNode, goal_names: tuple[str, ...] | None = None) -> nx.DiGraph:
    """The plan DAG reachable from ``root`` (module doc for the attributes)."""
    g = nx.DiGraph(root=root.id)
    nodes = sorted(root.walk(), key=lambda n: n.id)
    for n in nodes:
        g.add_node(n.id, t=n.time, action=n.action, value=n.value, lower=n.lower, upper=n.upper,
                   entropy=n.entropy, goals=n.goals(goal_names), hypotheses=n.hypotheses,
                   status=n.status)
    for n in nodes:
        for e in n.children:
            g.add_edge(n.id, e.child.id, observation=e.label, probability=e.probability, reward=e.reward)
    return g


def policy_to_networkx(graph: PolicyGraph, goal_names: tuple[str, ...] | None = None) -> nx.DiGraph:
    """A policy graph as a ``MultiDiGraph`` (two observations of one state
    may lead to one merged state): node attributes ``t``, ``t_last``,
    ``steps``, ``action``, ``status``, ``value`` / ``entropy`` / ``goals`` of
    the first occurrence, ``value_min``, ``value_max``, ``plan_nodes`` (the
    merged plan node ids); edge attributes ``observation``, ``p_min``,
    ``p_max``."""
    g = nx.MultiDiGraph(root=graph.root.id, style=graph.style)
    for s in graph.states:
        lo, hi = s.value_range
        g.add_node(s.id, t=s.t, t_last=s.t_last, steps=s.steps, action=s.action, status=s.status,
                   value=s.first.value, entropy=s.first.entropy, goals=s.first.goals(goal_names),
                   value_min=lo, value_max=hi, plan_nodes=[n.id for n in s.nodes])
    for s in graph.states:
        for e in s.edges:
            g.add_edge(s.id, e.child, observation=e.label, p_min=e.p_min, p_max=e.p_max)  # keys 0, 1, ...
    return g


def _graphml_value(v):
    if v is None:
        return ""
    if isinstance(v, (dict, list, tuple)):
        return json.dumps(v, sort_keys=True)
    return v


def graphml_bytes(g: nx.DiGraph | nx.MultiDiGraph) -> bytes:
    """``g`` as GraphML (UTF-8), attributes GraphML cannot type as text."""
    h = type(g)()
    h.graph.update({k: _graphml_value(v) for k, v in g.graph.items()})
    for n, data in g.nodes(data=True):
        h.add_node(n, **{k: _graphml_value(v) for k, v in data.items()})
    for u, v, data in g.edges(data=True):
        h.add_edge(u, v, **{k: _graphml_value(x) for k, x in data.items()})
    buf = io.BytesIO()
    nx.write_graphml(h, buf, encoding="utf-8", prettyprint=True)
    return buf.getvalue()
