"""Compile an observation sequence into the grounded task (Ramírez & Geffner).

R&G add, for an observation sequence O = o_1 … o_n, fluents that record how
much of O a plan has "explained", and copies of the observed actions that
advance them; G+O then requires the whole of O explained, G+¬O forbids it.
If the copies were *optional* (the original action stays usable and the copy
is one choice among two), a plan could embed O while using the originals and
still satisfy "not explained": c(G, ¬O) would be the plain c(G).  We make the
bookkeeping deterministic instead, so that "O not explained" really means
"O is not a subsequence of the plan":

* chain fluents ``(explained-k)``, k = 0..n, exactly one true: the greedy
  (earliest) matching of O against the plan so far has matched o_1..o_k.
  Greedy matching finds an embedding iff one exists, so after a plan π,
  ``(explained-n)`` holds iff O is a subsequence of π;
* for an operator a occurring in O at positions P(a): an *advancing* copy
  a_i for every i ∈ P(a), precondition pre(a) ∧ (explained-(i-1)), effects
  eff(a), (explained-i), ¬(explained-(i-1)); and a *staying* copy, pre(a) ∧
  ¬(explained-(i-1)) for every i ∈ P(a), effects eff(a).  Operators not in
  O are unchanged.  In every state exactly one copy of a is applicable
  (when a is), so plans of the compiled task are the plans of the original,
  with the same costs, each in exactly one way;
* G+O: the goal G ∧ (explained-n); G+¬O: the goal G, without the copies
  a_n (so (explained-n) is unreachable and o_n can never complete an
  embedding).

Plain STRIPS with negative preconditions: no conditional effects are added
and no negative goal is needed, so Fast Downward's LM-cut accepts it.
"""

from __future__ import annotations

from dataclasses import dataclass

from agr_plan.recognize.observations import ObservedAction
from agr_plan.task.task import TRUE, Condition, Effect, GroundTask, Operator


@dataclass(frozen=True, slots=True)
class EmbeddedTask:
    """The grounded task with the observation chain.

    ``atoms`` are the task's atoms followed by the n+1 chain fluents (bit
    ``chain[k]`` = ``(explained-k)``); ``operators`` are the compiled
    operators of G+O, ``without`` the indices of those of G+¬O.
    ``origin[j]`` is the target operator compiled into operator ``j`` and
    ``explains[j]`` the (1-based) observation it advances, 0 for none.
    ``unmatched`` lists (0-based) observations that are no ground operator
    of the task (never applicable from the initial state): then no plan
    embeds O."""

    task: GroundTask
    observations: tuple[ObservedAction, ...]
    atoms: tuple[str, ...]
    init: int
    operators: tuple[Operator, ...]
    without: tuple[int, ...]
    origin: tuple[int, ...]
    explains: tuple[int, ...]
    chain: tuple[int, ...]
    unmatched: tuple[int, ...]

    @property
    def n_observations(self) -> int:
        return len(self.observations)

    @property
    def base_mask(self) -> int:
        """The mask of the original task's atoms."""
        return (1 << len(self.task.atoms)) - 1

    @property
    def has_conditional_effects(self) -> bool:
        return any(not e.condition.is_true for op in self.operators for e in op.effects)

    @property
    def last_operator(self) -> int | None:
        """The target operator observed last (o_n), None if O is empty or
        o_n is no ground operator."""
        if not self.observations or len(self.observations) - 1 in self.unmatched:
            return None
        return next(self.origin[j] for j, e in enumerate(self.explains) if e == len(self.observations))

    @property
    def observed(self) -> tuple[int, ...]:
        """The target operators observed, in order (o_1 … o_n; empty when
        some observation is no ground operator)."""
        if self.unmatched:
            return ()
        by_step = {e: self.origin[j] for j, e in enumerate(self.explains) if e}
        return tuple(by_step[i] for i in range(1, len(self.observations) + 1))

    def goal_with(self, goal: Condition) -> Condition:
        """G ∧ (explained-n)."""
        bit = 1 << self.chain[-1]
        return Condition(tuple((pos | bit, neg) for pos, neg in goal.clauses if not neg & bit))

    def operator_set(self, embed: bool) -> tuple[int, ...]:
        """Indices of the operators of G+O (``embed``) or of G+¬O."""
        return tuple(range(len(self.operators))) if embed else self.without

    def explained(self, state: int) -> int:
        """k such that ``(explained-k)`` holds in ``state``."""
        for k, b in enumerate(self.chain):
            if state >> b & 1:
                return k
        raise AssertionError("no chain fluent holds")


def _with_clause(cond: Condition, pos: int, neg: int) -> Condition:
    return Condition(tuple(sorted({(p | pos, n | neg) for p, n in cond.clauses if not (p | pos) & (n | neg)})))


def embed_observations(task: GroundTask, observations: tuple[ObservedAction, ...]) -> EmbeddedTask:
    """Compile ``observations`` into ``task`` (see the module docstring)."""
    n_base = len(task.atoms)
    n = len(observations)
    chain = tuple(range(n_base, n_base + n + 1))
    by_name = {op.name: i for i, op in enumerate(task.target_operators)}
    positions: dict[int, list[int]] = {}
    unmatched = []
    for i, obs in enumerate(observations, start=1):
        j = by_name.get(obs.name)
        if j is None:
            unmatched.append(i - 1)
        else:
            positions.setdefault(j, []).append(i)
    ops: list[Operator] = []
    origin: list[int] = []
    explains: list[int] = []
    for j, op in enumerate(task.target_operators):
        ps = positions.get(j)
        if not ps:
            ops.append(op)
            origin.append(j)
            explains.append(0)
            continue
        stay_neg = 0
        for i in ps:
            stay_neg |= 1 << chain[i - 1]
        ops.append(Operator(op.name, op.schema, op.args, _with_clause(op.precondition, 0, stay_neg),
                            op.effects, op.rewards, op.cost, op.observes))
        origin.append(j)
        explains.append(0)
        for i in ps:
            step = Effect(TRUE, 1 << chain[i], 1 << chain[i - 1])
            ops.append(Operator(op.name, op.schema, op.args, _with_clause(op.precondition, 1 << chain[i - 1], 0),
                                op.effects + (step,), op.rewards, op.cost, op.observes))
            origin.append(j)
            explains.append(i)
    without = tuple(k for k, e in enumerate(explains) if not (n and e == n))
    atoms = task.atoms + tuple(f"(explained-{k})" for k in range(n + 1))
    return EmbeddedTask(task, observations, atoms, task.init | (1 << chain[0]), tuple(ops), without,
                        tuple(origin), tuple(explains), chain, tuple(unmatched))
