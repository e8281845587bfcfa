"""Plan trees: the observer's contingent plan as an immutable DAG.

A :class:`PlanNode` is an OR node: a time step, a summary of the belief (its
goal marginal and entropy), the chosen action and the node's value; its
:class:`PlanEdge` children are the observation branches of that action
(probability, immediate expected reward, next node).  Equal (time, belief)
pairs are one node, so identical subtrees are shared.  ``walk()`` visits each
node once, in a deterministic breadth-first order (the order of ``id``);
``goals()`` gives the goal marginal by goal text and ``to_networkx()`` the
plan as a ``networkx.DiGraph`` (:func:`plan_to_networkx`).

Leaves: the horizon (``status == "horizon"``), or a ``"frontier"`` node
(after a budgeted or anytime search: not expanded, or one where the
solver's alpha-vector policy was worth more than the partly searched
actions); the executor follows that policy from there, and it earns at
least the node's lower bound.
"""

from __future__ import annotations

import time
from collections import deque
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Hashable, Iterator, Protocol

from agr_plan.compile.model import AgrModel, Belief, Observation
from agr_plan.contingent.factored import FactoredSteps
from agr_plan.contingent.tracking import BeliefTracker, Vectors

if TYPE_CHECKING:
    import networkx as nx


@dataclass(frozen=True, slots=True)
class PlanEdge:
    observation: Observation
    label: str
    probability: float
    reward: float
    child: "PlanNode"


@dataclass(frozen=True, slots=True, eq=False)
class PlanNode:
    id: int
    time: int
    goal_marginal: tuple[float, ...]
    entropy: float
    hypotheses: int
    action: str | None
    action_index: int | None
    value: float
    lower: float
    upper: float
    status: str  # "exact", "bounded", "horizon", "frontier"
    children: tuple[PlanEdge, ...] = field(default=())
    belief: Belief | None = field(default=None, repr=False)
    goal_names: tuple[str, ...] = field(default=(), repr=False)  # the goals' texts, for goal_marginal
    #: on the root: the policy the executor follows from frontier nodes
    frontier: "FrontierPolicy | None" = field(default=None, repr=False)

    def walk(self) -> Iterator["PlanNode"]:
        """Every node reachable from here once, breadth first."""
        seen = {self.id}
        queue = deque([self])
        while queue:
            n = queue.popleft()
            yield n
            for e in n.children:
                if e.child.id not in seen:
                    seen.add(e.child.id)
                    queue.append(e.child)

    def goals(self, goal_names: tuple[str, ...] | None = None) -> dict[str, float]:
        """Goal text -> marginal probability, the nonzero ones in goal order."""
        names = goal_names or self.goal_names
        return {(names[g] if g < len(names) else f"g{g}"): p for g, p in enumerate(self.goal_marginal) if p > 0}

    def to_networkx(self, goal_names: tuple[str, ...] | None = None) -> "nx.DiGraph":
        """The plan from here as a ``networkx.DiGraph`` (see :func:`plan_to_networkx`)."""
        return plan_to_networkx(self, goal_names)

    def first_action(self, model: AgrModel) -> str | None:
        """The action taken here: the node's own, or at a frontier node the
        one the frontier policy takes (needs the root's ``frontier``)."""
        if self.action is not None or self.status == "horizon" or self.frontier is None or self.belief is None:
            return self.action
        return model.actions[self.frontier.action(self.time, self.belief)].name

    def child_for(self, observation: Observation) -> "PlanNode":
        for e in self.children:
            if e.observation == observation:
                return e.child
        raise KeyError(observation)


def plan_to_networkx(root: PlanNode, goal_names: tuple[str, ...] | None = None) -> "nx.DiGraph":
    """The plan DAG reachable from ``root`` as a ``networkx.DiGraph``: one
    node per plan node (key: its id; graph attribute ``root``) with
    attributes ``t``, ``action`` (``None`` at a leaf), ``value``, ``lower``,
    ``upper``, ``entropy`` (normalised goal entropy H_g), ``goals`` (goal
    text -> marginal probability, nonzero ones), ``hypotheses`` and
    ``status``; one edge per observation branch with ``observation`` (its
    text), ``probability`` and ``reward`` (the expected immediate reward of
    the step given that observation).  Different observations of one step
    never reach the same belief (each hypothesis produces one observation),
    so a ``DiGraph`` holds every branch.  :func:`~agr_plan.contingent.graph.graphml_bytes`
    writes it as GraphML."""
    import networkx as nx  # the graph library only when a graph is asked for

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


class FrontierPolicy(Protocol):
    """The policy a plan follows from its frontier nodes on (the solver's
    alpha-vector policy, :class:`~agr_plan.contingent.bounds.lower.VectorPolicy`)."""

    def action(self, t: int, belief: Belief) -> int: ...
    def value(self, t: int, belief: Belief) -> float: ...


@dataclass(frozen=True, slots=True)
class PlanStep:
    """What a solver says about one plan node: its action (None: a frontier
    or horizon node), bounds, status and, for an action, its observation
    branches ``(observation, probability, reward, child key)``."""

    time: int
    belief: Belief
    action: int | None
    lower: float
    upper: float
    status: str
    children: tuple[tuple[Observation, float, float, Hashable], ...] = ()


class PlanSource(Protocol):
    """A finished solve, as the plan builder reads it."""

    model: AgrModel
    frontier: FrontierPolicy

    def plan_root(self) -> Hashable: ...
    def plan_step(self, key: Hashable, expand: bool) -> PlanStep: ...


#: plan nodes extracted by default; the rest of the policy runs from frontier nodes
MAX_PLAN_NODES = 5000


def build_plan_tree(source: PlanSource, max_nodes: int | None = MAX_PLAN_NODES,
                    unroll_depth: int | None = None, deadline: float | None = None) -> PlanNode:
    """Extract the plan a solver returns (the best action at every node it
    reaches) as a DAG; ids are given in breadth-first order.  Past
    ``max_nodes`` nodes, below ``unroll_depth`` steps from the root, and
    after ``deadline`` (a ``time.perf_counter()`` reading: the run's time
    limit, :meth:`~agr_plan.contingent.budget.Budget.stage_deadline`; None:
    no such limit), unexplored nodes become frontier nodes (the executor
    continues with the solver's frontier policy there): the plan is unrolled
    beyond the nodes the solver explored only within all three.  Its
    bounds are the solver's either way."""
    model = source.model
    root_key = source.plan_root()
    ids: dict[Hashable, int] = {root_key: 0}
    order: list[Hashable] = [root_key]
    depth = [0]  # of each node in ``order``: the first (breadth-first: the least) found
    steps: dict[Hashable, PlanStep] = {}
    i = 0
    while i < len(order):
        key = order[i]
        d = depth[i]
        i += 1
        unroll = ((max_nodes is None or len(order) < max_nodes) and (unroll_depth is None or d < unroll_depth)
                  and (deadline is None or time.perf_counter() < deadline))
        step = source.plan_step(key, unroll)
        steps[key] = step
        for _, _, _, ck in step.children:
            if ck not in ids:
                ids[ck] = len(order)
                order.append(ck)
                depth.append(d + 1)
    nodes: dict[Hashable, PlanNode] = {}
    n_goals = model.n_goals
    for key in reversed(order):
        st = steps[key]
        b = st.belief
        children = tuple(PlanEdge(obs, model.observation_label(obs), p, r, nodes[ck])
                         for obs, p, r, ck in st.children)
        nodes[key] = PlanNode(
            ids[key], st.time, b.goal_marginal(n_goals), b.entropy(n_goals), len(b.entries),
            model.actions[st.action].name if st.action is not None else None, st.action,
            st.lower, st.lower, st.upper, st.status, children, b, model.task.goal_names,
            source.frontier if key == root_key else None)
    return nodes[root_key]


class PlanExecutor:
    """Runs a plan tree online (the simulator's observer policy).

    ``action()`` gives the next action index and ``update(action,
    observation)`` follows the matching branch, keeping the exact posterior
    ``belief``.  From a frontier node on (or after leaving the tree) it
    follows the solver's frontier policy (``root.frontier``: the
    alpha-vector policy), so it earns at least the nodes' lower bounds."""

    def __init__(self, model: AgrModel, root: PlanNode, frontier: FrontierPolicy | None = None) -> None:
        self.model = model
        self.root = root
        self.frontier = frontier if frontier is not None else root.frontier
        self._tracker: BeliefTracker | None = None  # made when the tree's beliefs run out
        self.reset()

    def reset(self) -> None:
        self.node: PlanNode | None = self.root
        self._belief: Belief | None = self.root.belief if self.root.belief is not None \
            else self.model.initial_belief()
        self._vectors: Vectors | None = None  # the belief off the tree's stored ones
        self.time = 0

    @property
    def belief(self) -> Belief:
        if self._belief is None:
            self._belief = self._tracker.belief(self._vectors)
        return self._belief

    def action(self) -> int:
        n = self.node
        if n is not None and n.action_index is not None:
            return n.action_index
        if self.frontier is None:
            raise ValueError("this plan has frontier nodes but no frontier policy")
        return self.frontier.action(self.time, self.belief)

    def goal_marginal(self) -> tuple[float, ...]:
        """The posterior over the goals."""
        if self._belief is None:
            return self._tracker.goal_marginal(self._vectors)
        return self._belief.goal_marginal(self.model.n_goals)

    def update(self, action: int, observation: Observation) -> None:
        """Follow the observation: within the tree, the child's posterior;
        off it, the exact posterior by the belief tracker
        (:mod:`~agr_plan.contingent.tracking`).  A KeyError, changing
        nothing, when the current belief rules the observation out."""
        n = self.node
        m = self.model
        child = None
        if n is not None and n.action_index == action and n.children:
            try:
                child = n.child_for(observation)
            except KeyError:
                raise KeyError(f"observation impossible under the current belief: {observation}") from None
        if child is not None and child.belief is not None:
            self._belief, self._vectors = child.belief, None
        else:
            if self._tracker is None:
                self._tracker = BeliefTracker(m, FactoredSteps(m))
            v = self._vectors if self._vectors is not None else self._tracker.vectors(self._belief)
            self._vectors = self._tracker.update(v, m.actions[action], observation)
            self._belief = None
        self.time += 1
        self.node = child
