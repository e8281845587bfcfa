"""Lifted PDDL structures as read from the files (before grounding).

All structures are frozen dataclasses.  Names are lower-case.  Terms are
strings: variables start with ``?``, everything else names an object or a
constant.  Every node keeps the :class:`~agr_plan.errors.Location` it was read
from, so later stages can still point at the source.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Union

from agr_plan.errors import Location

Term = str


def is_subtype(types: dict[str, str], child: str, parent: str) -> bool:
    """Whether type ``child`` is ``parent`` or below it in ``types``
    (type -> parent, ``object`` at the root; cycles end the walk)."""
    seen: set[str] = set()
    while child not in seen:
        if child == parent:
            return True
        seen.add(child)
        child = types.get(child, "object")
    return parent == "object"
Params = tuple[tuple[str, str], ...]  # ((?var, type), ...)


@dataclass(frozen=True, slots=True)
class Atom:
    predicate: str
    args: tuple[Term, ...]
    loc: Location = field(compare=False, hash=False, repr=False)

    def __str__(self) -> str:
        return f"({' '.join((self.predicate, *self.args))})"


@dataclass(frozen=True, slots=True)
class Not:
    arg: "Formula"


@dataclass(frozen=True, slots=True)
class And:
    args: tuple["Formula", ...]


@dataclass(frozen=True, slots=True)
class Or:
    args: tuple["Formula", ...]


@dataclass(frozen=True, slots=True)
class Equals:
    left: Term
    right: Term


@dataclass(frozen=True, slots=True)
class Quantified:
    """``forall`` (universal=True) or ``exists`` over typed variables."""

    universal: bool
    params: Params
    body: "Formula"


Formula = Union[Atom, Not, And, Or, Equals, Quantified]
TRUE = And(())


@dataclass(frozen=True, slots=True)
class Literal:
    """An add (positive) or delete (negative) effect."""

    atom: Atom
    positive: bool


@dataclass(frozen=True, slots=True)
class Reward:
    """A numeric effect on the objective, as a signed reward.

    ``(increase (reward) k)`` gives ``+k``, ``(decrease (reward) k)`` and
    ``(increase (total-cost) k)`` give ``-k``; ``cost`` keeps the
    ``total-cost`` part separately, for the target's action costs.
    """

    amount: float
    cost: float
    loc: Location = field(compare=False, hash=False, repr=False)


@dataclass(frozen=True, slots=True)
class When:
    condition: Formula
    effects: tuple["Effect", ...]


@dataclass(frozen=True, slots=True)
class ForallEffect:
    params: Params
    effects: tuple["Effect", ...]


Effect = Union[Literal, Reward, When, ForallEffect]


@dataclass(frozen=True, slots=True)
class Observe:
    """One ``:observe`` item: an atom, under ``forall`` parameters if any."""

    params: Params
    atom: Atom


@dataclass(frozen=True, slots=True)
class Action:
    name: str
    params: Params
    precondition: Formula
    effects: tuple[Effect, ...]
    observes: tuple[Observe, ...]
    loc: Location = field(compare=False, hash=False, repr=False)


@dataclass(frozen=True, slots=True)
class Sensor:
    """``(:sensor NAME :parameters (...) :condition C :sense ATOM)``: after
    every step, for each grounding whose condition holds, the atom is sensed."""

    name: str
    params: Params
    condition: Formula
    sense: Atom
    loc: Location = field(compare=False, hash=False, repr=False)


@dataclass(frozen=True, slots=True)
class Domain:
    name: str
    requirements: tuple[str, ...]
    types: dict[str, str]  # type -> parent ("object" at the root)
    constants: dict[str, str]  # name -> type
    predicates: dict[str, tuple[str, ...]]  # name -> argument types
    predicate_locs: dict[str, Location]
    functions: tuple[str, ...]
    actions: tuple[Action, ...]
    sensors: tuple[Sensor, ...]
    loc: Location = field(compare=False, hash=False, repr=False)
    type_locs: dict[str, Location] = field(default_factory=dict, compare=False, repr=False)
    constant_locs: dict[str, Location] = field(default_factory=dict, compare=False, repr=False)


@dataclass(frozen=True, slots=True)
class Problem:
    name: str
    domain_name: str
    objects: dict[str, str]
    init: tuple[Atom, ...]
    numeric_init: dict[str, float]
    goal_node: object  # raw S-expression (sexpr.Node) or None; read after merging
    metric: tuple[str, str] | None  # ("maximize"|"minimize", function)
    loc: Location = field(compare=False, hash=False, repr=False)
    object_locs: dict[str, Location] = field(default_factory=dict, compare=False, repr=False)
    numeric_locs: dict[str, Location] = field(default_factory=dict, compare=False, repr=False)
