"""Plan trees: the observer's contingent plan as an immutable DAG.

A :class:`PlanNode` is an OR node: a time step, a summary of the belief (its
goal marginal and entropy), the chosen action and the node's value; its
:class:`PlanEdge` children are the observation branches of that action
(probability, immediate expected reward, next node).  Equal (time, belief)
pairs are one node, so identical subtrees are shared.  ``walk()`` visits each
node once, in a deterministic breadth-first order (the order of ``id``);
``goals()`` gives the goal marginal by goal text and ``to_networkx()`` the
plan as a ``networkx.DiGraph`` (:mod:`agr_plan.contingent.graph`).

Leaves: the horizon (``status == "horizon"``), or, after a budgeted search, a
``"frontier"`` node (not expanded, or one where the greedy continuation was
worth more than the partly searched actions); the executor follows the
open-loop greedy policy from there, whose value the search used as the
node's lower bound.
"""

from __future__ import annotations

from collections import deque
from dataclasses import dataclass, field
from typing import Iterator

from agr_plan.compile.model import AgrModel, Belief, Observation
from agr_plan.contingent.search import AndOrSearch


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

    def to_networkx(self, goal_names: tuple[str, ...] | None = None):
        """The plan from here as a ``networkx.DiGraph`` (see
        :func:`agr_plan.contingent.graph.plan_to_networkx`)."""
        from agr_plan.contingent.graph import plan_to_networkx
        return plan_to_networkx(self, goal_names)

    def child_for(self, observation: Observation) -> "PlanNode":
        for e in self.children:
            if e.observation == observation:
                return e.child
        raise KeyError(observation)


def build_plan_tree(search: AndOrSearch, max_nodes: int | None = None) -> PlanNode:
    """Extract the plan (the best action at every reachable node) from a
    finished search; ids are given in breadth-first order."""
    model = search.model
    ids: dict[tuple[int, Belief], int] = {}
    order: list[tuple[int, Belief]] = []
    root = (0, model.initial_belief())
    ids[root] = 0
    order.append(root)
    edges: dict[tuple[int, Belief], list[tuple[Observation, float, float, tuple[int, Belief]]]] = {}
    actions: dict[tuple[int, Belief], int | None] = {}
    i = 0
    while i < len(order):
        key = order[i]
        i += 1
        t, b = key
        entry = search.memo.get(key)
        if t >= model.horizon or entry is None or entry.action is None or not entry.expanded:
            actions[key] = None
            continue
        actions[key] = entry.action
        outs = search.outcomes(b, model.actions[entry.action])
        lst = []
        for o in outs:
            ck = (t + 1, o.belief)
            if ck not in ids:
                ids[ck] = len(order)
                order.append(ck)
            lst.append((o.observation, o.probability, o.reward, ck))
        edges[key] = lst
    nodes: dict[tuple[int, Belief], PlanNode] = {}
    for key in reversed(order):
        t, b = key
        entry = search.memo.get(key)
        a = actions[key]
        if t >= model.horizon:
            lo = hi = 0.0
            status = "horizon"
        elif a is None:
            lo = entry.lo if entry is not None and entry.lo > -float("inf") else search.lower_bound(t, b)
            hi = entry.hi if entry is not None else search.upper(t, b)
            status = "frontier"
        else:
            lo, hi = entry.lo, entry.hi
            status = "exact" if entry.exact else "bounded"
        children = tuple(
            PlanEdge(obs, model.observation_label(obs), p, r, nodes[ck])
            for obs, p, r, ck in edges.get(key, ()))
        nodes[key] = PlanNode(
            ids[key], t, b.goal_marginal(model.n_goals), b.entropy(model.n_goals), len(b.entries),
            model.actions[a].name if a is not None else None, a, lo, lo, hi, status, children, b,
            model.task.goal_names)
    return nodes[root]


class PlanExecutor:
    """Runs a plan tree online (the simulator's observer policy).

    ``action()`` gives the next action index and ``update(action,
    observation)`` follows the matching branch, keeping the belief of the
    node reached.  At a frontier node (a budgeted search) it switches to the
    policy whose value the search used there: open-loop greedy -- the action
    with the highest expected immediate reward under a mixture that is split
    only by the observer's own atoms -- so it earns exactly the node's lower
    bound.  ``belief`` is always the observer's true posterior."""

    def __init__(self, model: AgrModel, root: PlanNode) -> None:
        self.model = model
        self.root = root
        self.reset()

    def reset(self) -> None:
        self.node: PlanNode | None = self.root
        self._belief = self.root.belief if self.root.belief is not None else self.model.initial_belief()
        self._mixture: Belief | None = None if self.root.action_index is not None else self._belief
        self.time = 0

    @property
    def belief(self) -> Belief:
        return self._belief

    def action(self) -> int:
        n = self.node
        if n is not None and n.action_index is not None:
            return n.action_index
        m = self.model
        b = self._mixture if self._mixture is not None else self._belief
        acts = m.candidate_actions(b)
        return max(acts, key=lambda a: (m.expected_reward(b, a), -a.index)).index

    def update(self, action: int, observation: Observation) -> None:
        n = self.node
        self.time += 1
        m = self.model
        a = m.actions[action]
        outs = {o.observation: o for o in m.outcomes(self._belief, a)}
        if observation not in outs:
            raise KeyError(f"observation impossible under the current belief: {observation}")
        self._belief = outs[observation].belief
        if self._mixture is not None:
            weights: dict[tuple[int, int], float] = {}
            for o in m.outcomes(self._mixture, a):
                if o.observation.own == observation.own:
                    for g, st, p in o.belief.entries:
                        weights[(g, st)] = weights.get((g, st), 0.0) + o.probability * p
            self._mixture = Belief.from_weights(weights)
            return
        if n is not None and n.action_index == action and n.children:
            self.node = n.child_for(observation)
            if self.node.action_index is None and self.node.status == "frontier":
                self._mixture = self._belief
        else:
            self.node = None
            self._mixture = self._belief
