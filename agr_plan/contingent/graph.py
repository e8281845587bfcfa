"""Plans and policy graphs as GraphML, the file form of their ``networkx`` graphs.

The graphs themselves come from the types they show:
:func:`~agr_plan.contingent.plantree.plan_to_networkx` (also
``PlanNode.to_networkx()``) for the plan DAG and
:func:`~agr_plan.contingent.compact.policy_to_networkx` (also
``PolicyGraph.to_networkx()``) for a policy graph, so this module depends on
neither.  :func:`graphml_bytes` writes either with networkx's GraphML
writer, after turning the attributes GraphML has no type for into text
(``goals`` and lists as JSON, ``None`` as "").
"""

from __future__ import annotations

import io
import json

import networkx as nx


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
