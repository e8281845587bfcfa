"""Plans as networkx graphs: every plan node and branch with its
attributes, Bellman backups readable from the graph alone, GraphML round
trip; the policy graph as a networkx graph."""

from __future__ import annotations

import io
import json

import networkx as nx
import pytest

from agr_plan.contingent.compact import compact_policy
from agr_plan.contingent.graph import graphml_bytes
from tests.helpers import load_bundled, solve_plan


@pytest.fixture(scope="module")
def solved():
    return solve_plan(load_bundled("map"))


def test_graph_has_every_node_and_branch_with_attributes(solved):
    model, result, root = solved
    g = root.to_networkx()
    nodes = list(root.walk())
    assert isinstance(g, nx.DiGraph) and nx.is_directed_acyclic_graph(g)
    assert g.number_of_nodes() == len(nodes)
    assert g.number_of_edges() == sum(len(n.children) for n in nodes)
    assert g.graph["root"] == 0 and g.nodes[0]["value"] == pytest.approx(result.value)
    for n in nodes:
        a = g.nodes[n.id]
        assert (a["t"], a["action"], a["status"], a["lower"], a["upper"]) == (n.time, n.action, n.status,
                                                                             n.lower, n.upper)
        assert set(a["goals"]) <= set(model.task.goal_names)
        assert sum(a["goals"].values()) == pytest.approx(1.0)
        assert 0.0 <= a["entropy"] <= 1.0
    # the value of each node is the expectation over its out-edges (Bellman backup)
    gamma = model.discount
    for u in g.nodes:
        out = list(g.out_edges(u, data=True))
        if out:
            assert sum(d["probability"] for _, _, d in out) == pytest.approx(1.0)
            backup = sum(d["probability"] * (d["reward"] + gamma * g.nodes[v]["value"]) for _, v, d in out)
            assert g.nodes[u]["value"] == pytest.approx(backup, abs=1e-6)
            assert all(isinstance(d["observation"], str) and d["observation"] for _, _, d in out)


def test_graphml_round_trip(solved):
    _, _, root = solved
    g = root.to_networkx()
    h = nx.read_graphml(io.BytesIO(graphml_bytes(g)))
    assert h.number_of_nodes() == g.number_of_nodes() and h.number_of_edges() == g.number_of_edges()
    for n, a in g.nodes(data=True):
        b = h.nodes[str(n)]
        assert b["t"] == a["t"] and b["value"] == pytest.approx(a["value"])
        assert json.loads(b["goals"]) == pytest.approx(a["goals"])
        assert b["action"] == (a["action"] or "")
    for u, v, a in g.edges(data=True):
        assert h.edges[str(u), str(v)]["probability"] == pytest.approx(a["probability"])


def test_graphml_is_identical_across_calls(solved):
    _, _, root = solved
    assert graphml_bytes(root.to_networkx()) == graphml_bytes(root.to_networkx())


def test_policy_graph_as_networkx(solved):
    _, _, root = solved
    pg = compact_policy(root)
    g = pg.to_networkx()
    assert g.number_of_nodes() == len(pg.states)
    assert g.number_of_edges() == sum(len(s.edges) for s in pg.states)
    merged = sorted(i for _, d in g.nodes(data=True) for i in d["plan_nodes"])
    assert merged == sorted({n.id for s in pg.states for n in s.nodes})
    h = nx.read_graphml(io.BytesIO(graphml_bytes(g)))
    assert h.number_of_nodes() == g.number_of_nodes()
