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


def either_type(members) -> str:
    """The canonical name of the union type ``(either t1 t2 ...)``: its
    members sorted and deduplicated; a single member is just that type."""
    ms = sorted(set(members))
    return ms[0] if len(ms) == 1 else "(either " + " ".join(ms) + ")"


def type_members(typ: str) -> tuple[str, ...]:
    """The member types of ``typ``: those of an ``(either ...)``, else ``typ``."""
    return tuple(typ[len("(either "):-1].split()) if typ.startswith("(either ") else (typ,)


def is_subtype(types: dict[str, str], child: str, parent: str) -> bool:
    """Whether type ``child`` is ``parent`` or below it in ``types``
    (type -> parent, ``object`` at the root; cycles end the walk).

    ``(either ...)`` types follow PDDL 1.2 as Fast Downward and VAL read
    them: a *parameter* of type ``(either a b)`` ranges over the objects of
    ``a`` and of ``b`` (``parent`` is a union: any member will do); an
    object or type *declared* ``- (either a b)`` is an ``a`` and a ``b``
    (``child``'s ancestry includes every member)."""
    wanted = set(type_members(parent))
    if "object" in wanted:
        return True
    stack = list(type_members(child))
    seen: set[str] = set()
    while stack:
        t = stack.pop()
        if t in wanted:
            return True
        if t in seen or t == "object":
            continue
        seen.add(t)
        stack.extend(type_members(types.get(t, "object")))
    return False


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
    #: where each section (":domain", ":init", ":goal", ...) starts
    section_locs: dict[str, Location] = field(default_factory=dict, compare=False, repr=False)


def formula_atoms(f: Formula):
    """Every atom of a formula, in reading order (under any polarity)."""
    if isinstance(f, Atom):
        yield f
    elif isinstance(f, Not):
        yield from formula_atoms(f.arg)
    elif isinstance(f, (And, Or)):
        for x in f.args:
            yield from formula_atoms(x)
    elif isinstance(f, Quantified):
        yield from formula_atoms(f.body)


def written_predicates(actions) -> frozenset[str]:
    """The predicates some effect of ``actions`` adds or deletes (the
    fluents; every other predicate is static)."""
    out: set[str] = set()

    def walk(effects) -> None:
        for e in effects:
            if isinstance(e, Literal):
                out.add(e.atom.predicate)
            elif isinstance(e, (When, ForallEffect)):
                walk(e.effects)
    for a in actions:
        walk(a.effects)
    return frozenset(out)
