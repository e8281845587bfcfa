"""The compact grounded task: atoms as bit positions, states as Python ints.

In the spirit of pyperplan's ``task.py``: plain immutable data.  A state is an
``int`` whose bit ``i`` is the truth of atom ``i``; static atoms are compiled
away during grounding.  A :class:`Condition` is a disjunction of conjunctive
clauses ``(pos, neg)`` of masks: a clause holds in ``s`` iff ``s & pos == pos``
and ``s & neg == 0``.  Operators apply PDDL's semantics: all conditions are
evaluated in the state before the action, deletes are applied before adds.
"""

from __future__ import annotations

from dataclasses import dataclass, field


@dataclass(frozen=True, slots=True)
class Condition:
    """A condition in disjunctive normal form over atom masks.

    ``clauses == ()`` is *false*; ``clauses == ((0, 0),)`` is *true*."""

    clauses: tuple[tuple[int, int], ...]

    def holds(self, state: int) -> bool:
        for pos, neg in self.clauses:
            if state & pos == pos and not state & neg:
                return True
        return False

    @property
    def is_true(self) -> bool:
        return any(pos == 0 and neg == 0 for pos, neg in self.clauses)

    @property
    def is_false(self) -> bool:
        return not self.clauses

    @property
    def support(self) -> int:
        """The mask of every atom the condition mentions."""
        m = 0
        for pos, neg in self.clauses:
            m |= pos | neg
        return m


TRUE = Condition(((0, 0),))
FALSE = Condition(())


@dataclass(frozen=True, slots=True)
class Effect:
    """Add and delete masks, applied when ``condition`` holds before the step."""

    condition: Condition
    add: int
    delete: int


@dataclass(frozen=True, slots=True)
class RewardTerm:
    """``amount`` is earned when ``condition`` holds before the step."""

    condition: Condition
    amount: float


@dataclass(frozen=True, slots=True)
class Operator:
    """A ground action of one agent.

    ``cost`` is the target's action cost (``total-cost`` increase, or 1 when
    the target's domain has no action costs); ``rewards`` are the observer's
    reward terms (``reward`` increases minus ``total-cost`` increases);
    ``observes`` is the mask of atoms an explicit ``:observe`` reveals."""

    name: str
    schema: str
    args: tuple[str, ...]
    precondition: Condition
    effects: tuple[Effect, ...]
    rewards: tuple[RewardTerm, ...]
    cost: float
    observes: int
    #: when every effect is unconditional: their (add, delete) masks, merged
    _plain: tuple[int, int] | None = field(init=False, repr=False, compare=False, default=None)
    #: the masks of :attr:`written` and :attr:`read`, computed once
    _masks: tuple[int, int] = field(init=False, repr=False, compare=False, default=(0, 0))
    #: conditional effects and reward terms indexed by an atom their single
    #: clause needs true (``forall``/``when`` groundings: only those whose
    #: anchor holds are tested), and the rest (always tested)
    _effect_index: "Anchored" = field(init=False, repr=False, compare=False, default=None)
    _reward_index: "Anchored" = field(init=False, repr=False, compare=False, default=None)

    def __post_init__(self) -> None:
        written = 0
        for e in self.effects:
            written |= e.add | e.delete
        read = self.precondition.support
        for e in self.effects:
            read |= e.condition.support
        for r in self.rewards:
            read |= r.condition.support
        object.__setattr__(self, "_masks", (written, read))
        if all(e.condition.is_true for e in self.effects):
            add = delete = 0
            for e in self.effects:
                add |= e.add
                delete |= e.delete
            object.__setattr__(self, "_plain", (add, delete))
        else:
            object.__setattr__(self, "_effect_index", Anchored.of(self.effects))
        object.__setattr__(self, "_reward_index", Anchored.of(self.rewards))

    def applicable(self, state: int) -> bool:
        return self.precondition.holds(state)

    def apply(self, state: int) -> int:
        """The successor of ``state`` (conditions read the old state)."""
        add, delete = self.effect_masks(state)
        return (state & ~delete) | add

    def effect_masks(self, state: int) -> tuple[int, int]:
        """(add, delete) masks of the effects whose conditions hold in
        ``state``: the successor is ``(state & ~delete) | add``.  They depend
        only on ``state & read``."""
        plain = self._plain
        if plain is not None:
            return plain
        add = delete = 0
        for e in self._effect_index.candidates(state):
            if e.condition.holds(state):
                add |= e.add
                delete |= e.delete
        return add, delete

    def reward(self, state: int) -> float:
        return sum(r.amount for r in self._reward_index.candidates(state) if r.condition.holds(state))

    @property
    def written(self) -> int:
        """Mask of the atoms this operator may change."""
        return self._masks[0]

    @property
    def read(self) -> int:
        """Mask of the atoms its precondition, effect conditions or reward
        conditions mention."""
        return self._masks[1]


class Anchored:
    """Items with a ``condition`` (effects, reward terms, sensors), indexed by one
    positive atom of their condition when it is a single clause, so that
    only the items whose anchor is true in a state need testing."""

    __slots__ = ("by_atom", "mask", "free")

    def __init__(self, by_atom: dict[int, tuple], mask: int, free: tuple) -> None:
        self.by_atom = by_atom
        self.mask = mask
        self.free = free

    @staticmethod
    def of(items) -> "Anchored":
        by_atom: dict[int, list] = {}
        free = []
        for it in items:
            cl = it.condition.clauses
            if len(cl) == 1 and cl[0][0]:
                pos = cl[0][0]
                by_atom.setdefault((pos & -pos).bit_length() - 1, []).append(it)
            else:
                free.append(it)
        mask = 0
        for b in by_atom:
            mask |= 1 << b
        return Anchored({b: tuple(v) for b, v in by_atom.items()}, mask, tuple(free))

    def candidates(self, state: int):
        """The items whose condition may hold in ``state``, in their order
        within each anchor (effects commute: adds and deletes are unions)."""
        yield from self.free
        rest = state & self.mask
        get = self.by_atom.get
        while rest:
            low = rest & -rest
            rest ^= low
            yield from get(low.bit_length() - 1, ())


@dataclass(frozen=True, slots=True)
class Sensor:
    """A ground implicit sensor: ``atom``'s truth is sensed after a step
    whose resulting state satisfies ``condition``."""

    name: str
    condition: Condition
    atom: int  # bit index


@dataclass(frozen=True, slots=True)
class GroundTask:
    """The grounded joint task of target and observer.

    ``atoms[i]`` is the PDDL name of bit ``i`` (e.g. ``"(at p0)"``), sorted;
    ``observer_mask`` holds the observer's own atoms (always known), every
    other atom is hidden.  ``goals[k]`` is the k-th candidate target goal."""

    atoms: tuple[str, ...]
    init: int
    target_operators: tuple[Operator, ...]
    observer_operators: tuple[Operator, ...]
    sensors: tuple[Sensor, ...]
    goals: tuple[Condition, ...]
    goal_names: tuple[str, ...]
    observer_goal: Condition | None
    observer_mask: int
    index: dict[str, int] = field(compare=False, repr=False)

    @property
    def hidden_mask(self) -> int:
        return ((1 << len(self.atoms)) - 1) & ~self.observer_mask

    def state_atoms(self, state: int, mask: int = -1) -> list[str]:
        """Names of the true atoms of ``state`` (within ``mask``), sorted."""
        return [a for i, a in enumerate(self.atoms) if (state & mask) >> i & 1]

    def mask_of(self, names: list[str] | tuple[str, ...]) -> int:
        m = 0
        for n in names:
            m |= 1 << self.index[n]
        return m


#: A prime below 2^30 (one CPython digit): ``state % SPREAD`` is a cheap
#: second hash of a state.  Python hashes an int as its value mod 2^61 - 1,
#: so bit ``p`` hashes like bit ``p mod 61``: the states of a grid world
#: (one position bit per agent) collide by the thousand, and a dictionary
#: keyed by them degrades to long probe chains.  Large dictionaries keyed
#: by states use :func:`state_key`.
SPREAD = 1_000_000_007


def state_key(goal: int, state: int) -> tuple[int, int, int]:
    """A dictionary key for hypothesis ``(goal, state)`` that hashes well."""
    return goal, state % SPREAD, state


def bits(mask: int):
    """Yield the set bit positions of ``mask``, lowest first."""
    while mask:
        low = mask & -mask
        yield low.bit_length() - 1
        mask ^= low
