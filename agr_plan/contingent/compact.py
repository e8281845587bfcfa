"""Policy graphs: the plan as a finite-state controller, for reading.

A plan (:class:`~agr_plan.contingent.plantree.PlanNode`) is a function from
observation histories to actions.  Two plan nodes have the same *future*
when they choose the same action and, for every observation of that action,
children with the same future; a node's future is everything the observer
will ever do from there.  :func:`compact_policy` merges nodes with equal
futures -- the minimal finite-state controller of the plan, the
Myhill-Nerode quotient of its observation-history automaton (Hopcroft &
Ullman 1979, §3.4; for trees, the DAG minimisation of Downey, Sethi &
Tarjan 1980).  It is computed bottom-up in one pass: a node's class is its
signature ``(t, action, status, sorted (observation, child class))``,
hash-consed, children before parents.  Leaves are the horizon (one class)
and, after a budgeted search, frontier nodes (one class each: their
open-loop continuation depends on their belief).  Every class lies at one
time step (the horizon fixes the depth of every future), so ``t`` is part
of the signature at no cost.

Then runs are collapsed: a class whose only observation edge leads to a
class with the same action and no other parent is one step of a run, and a
run of k steps is one state ("work x22").  Its single observations are
deterministic (probability 1), so they are not drawn.

A merged state stands for several plan nodes ("occurrences") whose values
and beliefs differ (after ``open-door m1`` and ``open-door m2`` the same
work tail is worth the same, but the goal is ``m1`` in one and ``m2`` in
the other).  The state keeps them all, sorted by id: ``first`` (the lowest
id, the first reached breadth first) is what a picture shows, with the
value range and the number of occurrences next to it; edge probabilities
are ranges over the occurrences.

:func:`full_policy` wraps the plan itself in the same structure (one state
per plan node, nothing merged), so renderers draw either.
:class:`PolicyRunner` executes a policy graph on observations; the tests
check that it chooses the plan's actions on every observation history.
:func:`policy_to_networkx` gives the graph as a ``networkx.MultiDiGraph``.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

from agr_plan.compile.model import Observation
from agr_plan.contingent.plantree import PlanNode

if TYPE_CHECKING:
    import networkx as nx

STYLES = ("compact", "full")


@dataclass(frozen=True, slots=True)
class PolicyEdge:
    """An observation branch of a state's last step."""

    observation: Observation
    label: str
    p_min: float
    p_max: float
    child: int  # state id

    @property
    def deterministic(self) -> bool:
        return self.p_min >= 1.0 - 1e-12


@dataclass(frozen=True, slots=True)
class PolicyState:
    """A node of a policy graph: ``steps`` consecutive steps of ``action``
    from time ``t`` (``steps == 1`` unless a run was collapsed).  ``nodes``
    are the merged plan nodes of the first step, sorted by id; ``run`` the
    deterministic observations between the steps; ``edges`` the branches
    after the last step."""

    id: int
    t: int
    steps: int
    action: str | None
    action_index: int | None
    status: str
    nodes: tuple[PlanNode, ...]
    run: tuple[Observation, ...]
    edges: tuple[PolicyEdge, ...]

    @property
    def first(self) -> PlanNode:
        return self.nodes[0]

    @property
    def t_last(self) -> int:
        return self.t + self.steps - 1

    @property
    def value_range(self) -> tuple[float, float]:
        vs = [n.value for n in self.nodes]
        return min(vs), max(vs)

    @property
    def is_leaf(self) -> bool:
        return not self.edges


@dataclass(frozen=True, slots=True)
class PolicyGraph:
    """States by id (``states[0]`` is the root; ids in breadth-first order,
    branches in the plan's order); ``plan_nodes`` counts the plan's nodes."""

    style: str
    states: tuple[PolicyState, ...]
    plan_nodes: int

    @property
    def root(self) -> PolicyState:
        return self.states[0]

    def parents(self) -> dict[int, list[int]]:
        out: dict[int, list[int]] = {s.id: [] for s in self.states}
        for s in self.states:
            for e in s.edges:
                out[e.child].append(s.id)
        return out

    def to_networkx(self) -> "nx.MultiDiGraph":
        """The policy graph as a ``networkx.MultiDiGraph`` (see :func:`policy_to_networkx`)."""
        return policy_to_networkx(self)


def policy_to_networkx(graph: PolicyGraph, goal_names: tuple[str, ...] | None = None) -> "nx.MultiDiGraph":
    """A policy graph as a ``MultiDiGraph`` (two observations of one state
    may lead to one merged state): node attributes ``t``, ``t_last``,
    ``steps``, ``action``, ``status``, ``value`` / ``entropy`` / ``goals`` of
    the first occurrence, ``value_min``, ``value_max``, ``plan_nodes`` (the
    merged plan node ids); edge attributes ``observation``, ``p_min``,
    ``p_max``.  :func:`~agr_plan.contingent.graph.graphml_bytes` writes it
    as GraphML."""
    import networkx as nx  # the graph library only when a graph is asked for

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


def policy_graph(root: PlanNode, style: str = "compact") -> PolicyGraph:
    """``compact_policy`` or ``full_policy`` by name (:data:`STYLES`)."""
    if style == "compact":
        return compact_policy(root)
    if style == "full":
        return full_policy(root)
    raise ValueError(f"unknown policy graph style {style!r}; use one of {', '.join(STYLES)}")


def _edge_ranges(occurrences: list[PlanNode]) -> list[tuple[Observation, str, float, float, PlanNode]]:
    """The branches of a class (the same observations at every occurrence),
    with probability ranges; the child is the first occurrence's."""
    first = occurrences[0]
    out = []
    for k, e in enumerate(first.children):
        ps = [n.children[k].probability for n in occurrences]
        out.append((e.observation, e.label, min(ps), max(ps), e.child))
    return out


def full_policy(root: PlanNode) -> PolicyGraph:
    """The plan itself: one state per plan node (state id = node id)."""
    nodes = sorted(root.walk(), key=lambda n: n.id)
    states = tuple(
        PolicyState(n.id, n.time, 1, n.action, n.action_index, n.status, (n,), (),
                    tuple(PolicyEdge(e.observation, e.label, e.probability, e.probability, e.child.id)
                          for e in n.children))
        for n in nodes)
    return PolicyGraph("full", states, len(nodes))


def future_classes(root: PlanNode) -> dict[int, int]:
    """Plan node id -> class id, equal exactly when the futures are equal."""
    nodes = sorted(root.walk(), key=lambda n: (-n.time, n.id))
    classes: dict[tuple, int] = {}
    cls: dict[int, int] = {}
    for n in nodes:
        if n.status == "frontier" and n.action is None:
            sig: tuple = ("frontier", n.id)
        else:
            sig = (n.time, n.action_index, n.status == "horizon",
                   tuple(sorted((e.observation, cls[e.child.id]) for e in n.children)))
        cls[n.id] = classes.setdefault(sig, len(classes))
    return cls


def compact_policy(root: PlanNode) -> PolicyGraph:
    """Merge equal futures, then collapse runs of one action (module doc)."""
    cls = future_classes(root)
    members: dict[int, list[PlanNode]] = {}
    for n in sorted(root.walk(), key=lambda n: n.id):
        members.setdefault(cls[n.id], []).append(n)
    # the class DAG: successors and the number of parent edges
    succ = {c: [cls[e.child.id] for e in ms[0].children] for c, ms in members.items()}
    indeg = {c: 0 for c in members}
    for c, cs in succ.items():
        for d in cs:
            indeg[d] += 1

    def continues(c: int) -> int | None:
        """The class that continues c's run, if any."""
        if len(succ[c]) != 1:
            return None
        d = succ[c][0]
        a, b = members[c][0], members[d][0]
        if indeg[d] == 1 and a.action is not None and a.action_index == b.action_index:
            return d
        return None

    # breadth first over run heads, numbering states in order of discovery
    head_id: dict[int, int] = {}
    order: list[int] = []
    start = cls[root.id]
    head_id[start] = 0
    order.append(start)
    runs: dict[int, list[int]] = {}
    i = 0
    while i < len(order):
        c = order[i]
        i += 1
        run = [c]
        while (d := continues(run[-1])) is not None:
            run.append(d)
        runs[c] = run
        for d in succ[run[-1]]:
            if d not in head_id:
                head_id[d] = len(order)
                order.append(d)
    states = []
    for c in order:
        run = runs[c]
        first = members[c]
        last = members[run[-1]]
        observations = tuple(members[x][0].children[0].observation for x in run[:-1])
        edges = tuple(PolicyEdge(o, label, lo, hi, head_id[cls[child.id]])
                      for o, label, lo, hi, child in _edge_ranges(last))
        f = first[0]
        states.append(PolicyState(head_id[c], f.time, len(run), f.action, f.action_index, f.status,
                                  tuple(first), observations, edges))
    return PolicyGraph("compact", tuple(states), len(cls))


class PolicyRunner:
    """Executes a policy graph step by step: ``action()`` (``None`` at a
    leaf) and ``update(observation)``; an observation the graph has no
    branch for raises ``KeyError``."""

    def __init__(self, graph: PolicyGraph) -> None:
        self.graph = graph
        self.reset()

    def reset(self) -> None:
        self.state = self.graph.root
        self.step = 0

    def action(self) -> str | None:
        return self.state.action

    def update(self, observation: Observation) -> None:
        s = self.state
        if self.step < s.steps - 1:
            if observation != s.run[self.step]:
                raise KeyError(observation)
            self.step += 1
            return
        for e in s.edges:
            if e.observation == observation:
                self.state = self.graph.states[e.child]
                self.step = 0
                return
        raise KeyError(observation)

