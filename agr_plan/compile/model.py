"""The compiled AGR model P_AGR (docs/design.md §2–§4; Amato & Baisero, "POMDP
Representation").

A *hypothesis* is a joint state ``s`` (observer's own atoms, hidden atoms and
two bookkeeping bits) together with the target's true goal ``g``.  One step
from ``(s, g)`` under observer action ``a``:

1. ``a``'s effects apply (conditions read ``s``); its reward terms are paid
   (also read ``s``), plus the variant's penalty;
2. unless ``g`` already holds, the target moves by π_T(· | s₁, g) in the
   state ``s₁`` left by ``a`` (waiting when blocked by a provided fluent);
3. the goal reward is paid once, in the step in which ``g`` first holds
   (likewise the observer-goal reward);
4. the observer receives its own atoms and the sensed atoms of the new state:
   ``a``'s ``:observe`` atoms and the atoms of every sensor whose condition
   holds (under ``ub``: every sensable atom, after every step).

Everything but the target's choice is deterministic, so a *belief* is a
finite distribution over hypotheses, kept exact and canonical (sorted).

State abstraction: for goal ``g`` an atom that no observer action, sensor,
observer goal, goal ``g`` or target action usable for ``g`` ever reads is
dropped from the hypothesis (e.g. a door the target will never use).  This
is exact -- nothing that is read depends on it -- and is what keeps the
corridor at 21 x 22 hypotheses; it is switched off when the observer can
write the target's planning state.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Iterable, NamedTuple

from agr_plan.compile.target import TargetModel
from agr_plan.compile.variants import variant_spec
from agr_plan.task.task import Anchored, GroundTask, Operator, bits, state_key

KIND_NAMES = {"P": "A_P (own task)", "O": "A_O (observation)", "D": "A_D (decision)"}


@dataclass(frozen=True, slots=True)
class ObserverAction:
    """An observer action of P_AGR: ``kind`` is "P", "O" or "D" (docs/design.md §4)."""

    index: int
    name: str
    kind: str
    operator: Operator
    penalty: float


class Observation(NamedTuple):
    """What the observer receives after a step: its own atoms, and which
    hidden atoms were sensed (``sensed``) with their values (``values``).
    A tuple, so hashing and ordering are fast and deterministic."""

    own: int
    sensed: int
    values: int


def goal_entropy(marginal: tuple[float, ...]) -> float:
    """Normalised entropy H_g of a goal marginal (the paper's Figure 3):
    ``-Σ_g P(g) log P(g) / log |G|``, 0 for fewer than two goals."""
    n = len(marginal)
    if n < 2:
        return 0.0
    h = -sum(p * math.log(p) for p in marginal if p > 0)
    return max(0.0, h / math.log(n))


class Belief:
    """A distribution over hypotheses: ``entries`` = ((goal, state, p), ...)
    sorted by (goal, state).  Equality and hashing use ``key`` (probabilities
    rounded to 12 digits), so beliefs reached along different paths meet; the
    hash is computed once.  Immutable by convention (slots, no setters)."""

    __slots__ = ("entries", "key", "_hash")

    def __init__(self, entries: tuple[tuple[int, int, float], ...], key: tuple) -> None:
        self.entries = entries
        self.key = key
        self._hash = hash(key)

    def __hash__(self) -> int:
        return self._hash

    def __eq__(self, other: object) -> bool:
        return self is other or (isinstance(other, Belief) and self._hash == other._hash
                                 and self.key == other.key)

    def __repr__(self) -> str:
        return f"Belief({len(self.entries)} hypotheses)"

    @staticmethod
    def from_weights(weights: dict[tuple[int, int], float]) -> "Belief":
        return Belief._normalised(sorted(weights.items()), sum(weights.values()))

    @staticmethod
    def from_items(items: Iterable[tuple[tuple[int, int], float]]) -> "Belief":
        """The normalised belief of ``((goal, state), weight)`` pairs, each
        hypothesis once (no dictionary: states of a grid world hash badly)."""
        items = sorted(items)
        return Belief._normalised(items, sum(w for _, w in items))

    @staticmethod
    def _normalised(items: list[tuple[tuple[int, int], float]], total: float) -> "Belief":
        entries = tuple((g, s, w / total) for (g, s), w in items)
        return Belief(entries, tuple((g, s, round(p, 12)) for g, s, p in entries))

    def goal_marginal(self, n_goals: int) -> tuple[float, ...]:
        m = [0.0] * n_goals
        for g, _, p in self.entries:
            m[g] += p
        return tuple(m)

    def entropy(self, n_goals: int) -> float:
        """Normalised goal-belief entropy H_g (the paper's Figure 3)."""
        return goal_entropy(self.goal_marginal(n_goals))

    @property
    def some_state(self) -> int:
        """The state of the first hypothesis.  All hypotheses of a belief
        share the observer's own atoms (they are observed), so this state's
        own part is the belief's."""
        return self.entries[0][1]


@dataclass(frozen=True, slots=True)
class Outcome:
    """One observation branch of (belief, action): its probability, the
    observation, the next belief, and the expected immediate reward given
    this branch."""

    probability: float
    observation: Observation
    belief: Belief
    reward: float


@dataclass(frozen=True, slots=True)
class Transition:
    """One outcome of a single hypothesis: (probability, next state,
    reward, observation)."""

    probability: float
    state: int
    reward: float
    observation: Observation


class AgrModel:
    """P_AGR: the narrow interface every solver works against.

    ``initial_belief()``, ``applicable(belief)``, ``outcomes(belief, action)``
    (the AND branches), and the per-hypothesis ``transitions(state, goal,
    action)`` used by simulators, brute-force checkers and the POMDP export."""

    def __init__(self, task: GroundTask, target: TargetModel, variant: str, horizon: int,
                 discount: float, goal_reward: float, observer_goal_reward: float,
                 prior: tuple[float, ...], observe_schemas: frozenset[str]) -> None:
        self.task = task
        self.target = target
        self.variant = variant
        self.variant_spec = spec = variant_spec(variant)
        self.horizon = horizon
        self.discount = discount
        self.goal_reward = goal_reward
        self.observer_goal_reward = observer_goal_reward
        self.prior = prior
        #: what the model checks found worth saying but not refusing
        #: (``compile.sanity``): one line each, ``file:line:col: message``
        self.warnings: tuple[str, ...] = ()
        self.n_goals = len(task.goals)
        n = len(task.atoms)
        self.goal_flag = 1 << n
        self.observer_goal_flag = 1 << (n + 1)
        self.own_mask = task.observer_mask
        target_pre = goal_atoms = 0
        for op in task.target_operators:
            target_pre |= op.precondition.support
        for g in task.goals:
            goal_atoms |= g.support
        actions = []
        for i, op in enumerate(task.observer_operators):
            if op.observes or op.schema in observe_schemas:
                kind = "O"
            elif op.written & (target_pre | goal_atoms):
                kind = "D"
            else:
                kind = "P"
            actions.append(ObserverAction(i, op.name, kind, op, spec.penalty_of(kind, op)))
        self.actions = tuple(actions)
        sensable = 0
        for op in task.observer_operators:
            sensable |= op.observes
        for s in task.sensors:
            sensable |= 1 << s.atom
        self.sensable = sensable
        support = 0
        for sensor in task.sensors:
            support |= sensor.condition.support
        self._sensor_support = support
        self._sensor_index = Anchored.of(task.sensors)
        self._sensed_cache: dict[int, int] = {}
        #: (action index, state & op.read) -> (add, delete, reward with penalty)
        self._own_steps: dict[tuple[int, int], tuple[int, int, float]] = {}
        self._keep = self._relevance()
        self._trans: dict[tuple[int, int, int, int], tuple[Transition, ...]] = {}  # (state_key, action)
        # what the step function has produced so far (for explored(); kept as
        # it goes: a scan of the transition cache takes seconds at 10^6)
        self._met_states: set[tuple[int, int, int]] = set()  # state_key of each
        self._met_observations: set[Observation] = set()
        self._applicable: dict[int, tuple[ObserverAction, ...]] = {}
        self._index_triggers()

    # -- abstraction ---------------------------------------------------------
    def _relevance(self) -> tuple[int, ...]:
        task, tm = self.task, self.target
        full = (1 << (len(task.atoms) + 2)) - 1
        base = self.own_mask | self.goal_flag | self.observer_goal_flag | self.sensable
        for op in task.observer_operators:
            base |= op.read
        for s in task.sensors:
            base |= s.condition.support
        if task.observer_goal is not None:
            base |= task.observer_goal.support
        if tm.observer_writes_state:
            return tuple(full for _ in task.goals)
        # Read by every target operator whatever the goal: negative
        # preconditions (dropping an atom could enable an operator) and effect
        # conditions (an enabled operator would fire differently).  Positive
        # preconditions of operators that never lead to g may be dropped: that
        # only disables operators the target never uses for g.
        always = 0
        for op in task.target_operators:
            for _, neg in op.precondition.clauses:
                always |= neg
            for e in op.effects:
                always |= e.condition.support
        tm.h(task.init, 0)  # explore the target's space from its start
        keep = []
        for g, goal in enumerate(task.goals):
            m = base | goal.support | always
            for i in tm.chosen_operators(g):
                m |= tm.relaxed[i].op.read
            keep.append(m)
        return tuple(keep)

    # -- dominance: actions that change nothing --------------------------------
    def _index_triggers(self) -> None:
        """Index actions by an atom that must hold for any of their effects to
        fire, so that the actions that can change a state are found from its
        true atoms; the rest are *inert* there."""
        by_atom: dict[int, list[int]] = {}
        always: list[int] = []
        for a in self.actions:
            effects = a.operator.effects
            if not effects:
                continue
            anchors = set()
            for e in effects:
                cl = e.condition.clauses
                if len(cl) == 1 and cl[0][0]:
                    pos = cl[0][0]
                    anchors.add((pos & -pos).bit_length() - 1)
                else:
                    anchors = None
                    break
            if anchors is None:
                always.append(a.index)
            else:
                for b in anchors:
                    by_atom.setdefault(b, []).append(a.index)
        self._trigger_by_atom = {b: tuple(v) for b, v in by_atom.items()}
        self._trigger_always = tuple(always)
        masks: list[int | None] = [0] * len(self.actions)
        for b, acts in by_atom.items():
            for i in acts:
                masks[i] |= 1 << b
        for i in always:
            masks[i] = None
        self._trigger_masks = tuple(masks)
        self._constant_reward = tuple(
            (sum(r.amount for r in a.operator.rewards) + a.penalty)
            if all(r.condition.is_true for r in a.operator.rewards) else None
            for a in self.actions)

    def expected_reward(self, belief: "Belief", action: ObserverAction) -> float:
        c = self._constant_reward[action.index]
        if c is not None:
            return c
        op = action.operator
        return sum(p * op.reward(s) for _, s, p in belief.entries) + action.penalty

    @property
    def constant_rewards(self) -> tuple[float | None, ...]:
        """Per action: its reward (with the variant's penalty) when it does
        not depend on the state, else None."""
        return self._constant_reward

    def may_change(self, atoms: int) -> set[int]:
        """Indices of the actions that can change a state whose true atoms
        lie within ``atoms``; every other action is inert there."""
        maybe = set(self._trigger_always)
        get = self._trigger_by_atom.get
        for b in bits(atoms):
            maybe.update(get(b, ()))
        return maybe

    def trigger_mask(self, action: ObserverAction) -> int | None:
        """The atoms of which one must hold for ``action`` to change a
        state (None: no such atoms; 0: it never changes one)."""
        return self._trigger_masks[action.index]

    def split_actions(self, belief: "Belief") -> tuple[tuple[ObserverAction, ...], tuple[ObserverAction, ...]]:
        """(active, inert) applicable actions: an action is *inert* in a
        belief when it changes no hypothesis' state."""
        applicable = self.applicable(belief)
        union = 0
        for _, s, _ in belief.entries:
            union |= s
        maybe = self.may_change(union)
        active: list[ObserverAction] = []
        inert: list[ObserverAction] = []
        entries = belief.entries
        for a in applicable:
            if a.index in maybe:
                apply = a.operator.apply
                if any(apply(s) != s for _, s, _ in entries):
                    active.append(a)
                    continue
            inert.append(a)
        return tuple(active), tuple(inert)

    def candidate_actions(self, belief: "Belief") -> tuple[ObserverAction, ...]:
        """The applicable actions minus dominated ones, in index order.

        All inert actions with the same explicit ``:observe`` mask lead to the
        same outcomes (the target moves from the same states, the same atoms
        are sensed), so only the one with the highest expected reward (the
        first on ties) is kept.  Exact: the pruned ones cannot be better."""
        active, inert = self.split_actions(belief)
        best_inert: dict[int, tuple[float, ObserverAction]] = {}
        for a in inert:
            key = 0 if self.variant_spec.full_sensing else a.operator.observes
            r = self.expected_reward(belief, a)
            old = best_inert.get(key)
            if old is None or r > old[0]:
                best_inert[key] = (r, a)
        return tuple(sorted(list(active) + [a for _, a in best_inert.values()], key=lambda a: a.index))

    def reward_of(self, state: int, action: ObserverAction) -> float:
        """The immediate action reward (with the variant's penalty) in ``state``."""
        c = self._constant_reward[action.index]
        return c if c is not None else action.operator.reward(state) + action.penalty

    # -- the model -----------------------------------------------------------
    def initial_belief(self) -> Belief:
        weights: dict[tuple[int, int], float] = {}
        for g, p in enumerate(self.prior):
            if p <= 0:
                continue
            s = self.task.init
            if self.task.goals[g].holds(s):
                s |= self.goal_flag
            og = self.task.observer_goal
            if og is not None and og.holds(s):
                s |= self.observer_goal_flag
            weights[(g, s & self._keep[g])] = p
        self._met_states.update(state_key(g, s) for g, s in weights)
        return Belief.from_weights(weights)

    def applicable(self, belief: Belief) -> tuple[ObserverAction, ...]:
        """Observer actions whose precondition (over its own atoms) holds."""
        own = belief.some_state & self.own_mask
        acts = self._applicable.get(own)
        if acts is None:
            acts = self._applicable[own] = tuple(a for a in self.actions if a.operator.precondition.holds(own))
        return acts

    def sensed_by_sensors(self, state: int) -> int:
        """Mask of the atoms the implicit sensors sense in ``state``; cached
        on the atoms their conditions read (usually the observer's own)."""
        key = state & self._sensor_support
        m = self._sensed_cache.get(key)
        if m is None:
            m = 0
            for s in self._sensor_index.candidates(state):
                if s.condition.holds(state):
                    m |= 1 << s.atom
            self._sensed_cache[key] = m
        return m

    def observe(self, action: ObserverAction, state: int) -> Observation:
        if self.variant_spec.full_sensing:
            sensed = self.sensable
        else:
            sensed = action.operator.observes | self.sensed_by_sensors(state)
        return Observation(state & self.own_mask, sensed, state & sensed)

    def transitions(self, state: int, goal: int, action: ObserverAction) -> tuple[Transition, ...]:
        """Every outcome of one step from hypothesis (state, goal), cached."""
        key = (*state_key(goal, state), action.index)
        cached = self._trans.get(key)
        if cached is None:
            cached = self._trans[key] = self.step(state, goal, action)
        return cached

    def step(self, state: int, goal: int, action: ObserverAction, record: bool = True) -> tuple[Transition, ...]:
        """As :meth:`transitions`, computed afresh, for callers that keep
        the rows themselves (:class:`~agr_plan.contingent.sparse.SparseModel`).
        ``record=False`` leaves the successors and observations out of
        :meth:`explored`; such a caller reports them with :meth:`note_met`."""
        op = action.operator
        k = (action.index, state & op.read)
        own = self._own_steps.get(k)
        if own is None:  # effects and reward terms read only op.read
            own = self._own_steps[k] = (*op.effect_masks(state), op.reward(state) + action.penalty)
        add, delete, reward = own
        s1 = (state & ~delete) | add
        g = self.task.goals[goal]
        moves = [(1.0, s1)] if g.holds(s1) else self.target.policy(s1, goal)
        og = self.task.observer_goal
        out = []
        keep = self._keep[goal]
        for q, s2 in moves:
            r = reward
            if not s2 & self.goal_flag and g.holds(s2):
                s2 |= self.goal_flag
                r += self.goal_reward
            if og is not None and not s2 & self.observer_goal_flag and og.holds(s2):
                s2 |= self.observer_goal_flag
                r += self.observer_goal_reward
            s2 &= keep
            obs = self.observe(action, s2)
            out.append(Transition(q, s2, r, obs))
            if record:
                self._met_states.add(state_key(goal, s2))
                self._met_observations.add(obs)
        return tuple(out)

    def note_met(self, goal: int | None = None, state: int = 0, observation: Observation | None = None) -> None:
        """Count hypothesis ``(goal, state)`` and/or ``observation`` as met
        (:meth:`explored`) by a caller of ``step(..., record=False)``."""
        if goal is not None:
            self._met_states.add(state_key(goal, state))
        if observation is not None:
            self._met_observations.add(observation)

    def outcomes(self, belief: Belief, action: ObserverAction) -> tuple[Outcome, ...]:
        """The AND branches of (belief, action), one per observation class,
        sorted by observation."""
        groups: dict[Observation, dict[tuple[int, int], float]] = {}
        rewards: dict[Observation, float] = {}
        for g, s, p in belief.entries:
            for t in self.transitions(s, g, action):
                w = p * t.probability
                if w <= 0.0:
                    continue
                bucket = groups.get(t.observation)
                if bucket is None:
                    bucket = groups[t.observation] = {}
                    rewards[t.observation] = 0.0
                k = (g, t.state)
                bucket[k] = bucket.get(k, 0.0) + w
                rewards[t.observation] += w * t.reward
        out = []
        for obs in sorted(groups):
            bucket = groups[obs]
            prob = sum(bucket.values())
            out.append(Outcome(prob, obs, Belief.from_weights(bucket), rewards[obs] / prob))
        return tuple(out)

    # -- names ---------------------------------------------------------------
    def observation_label(self, obs: Observation) -> str:
        """A readable label: sensed true atoms, or ``none`` when nothing is
        sensed, ``nothing`` when every sensed atom is false."""
        if not obs.sensed:
            return "none"
        true = [self.task.atoms[i] for i in bits(obs.values)]
        n = bin(obs.sensed).count("1")
        return " ".join(true) if true else f"nothing ({n} atom{'s' * (n != 1)} false)"

    def state_label(self, state: int) -> str:
        return " ".join(self.task.atoms[i] for i in bits(state) if i < len(self.task.atoms))

    def explored(self) -> tuple[int, int]:
        """(hypotheses, observation classes) met so far -- the initial
        belief's and every outcome of the step function: the part of the
        joint space a solver actually touched."""
        return len(self._met_states), len(self._met_observations)

    def counts(self) -> dict[str, int]:
        kinds = {"P": 0, "O": 0, "D": 0}
        for a in self.actions:
            kinds[a.kind] += 1
        return kinds
