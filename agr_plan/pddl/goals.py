"""Goal hypotheses (``goals.txt`` / ``hyps.dat``) and priors.

Format (the goal-recognition benchmark's ``hyps.dat``): one hypothesis per
line, its ground atoms separated by commas, e.g. ``(visited s1), (helped s2)``
or ``(ON A B),(CLEAR C)``.  Blank lines and ``;`` comments are skipped.
Names are case-insensitive.
"""

from __future__ import annotations

import math
import re
from pathlib import Path

from agr_plan.errors import GoalsError, Location, PddlSemanticError
from agr_plan.pddl.ast import Atom
from agr_plan.pddl.parser import Scope, parse_atom
from agr_plan.pddl.problem import GoalHypothesis
from agr_plan.pddl.sexpr import SList, Symbol
from agr_plan.pddl.source import Source, read_source

_WORD = re.compile(r"[^\s,()]+")
_SEPARATORS = " \t\r\f\v,"


def _at(loc: Location, offset: int) -> Location:
    return Location(loc.file, loc.line, loc.column + offset)


def parse_atom_list(text: str, loc: Location, scope: Scope | None) -> tuple[Atom, ...]:
    """``(p a b), (q c)`` → atoms, each checked against ``scope`` (predicate,
    arity, objects and their types) when a scope is given.  ``loc`` is the
    position of ``text[0]``; every error points at the offending character."""
    atoms: list[Atom] = []
    pos, n = 0, len(text)
    while pos < n:
        c = text[pos]
        if c in _SEPARATORS:
            pos += 1
            continue
        if c == ")":
            raise GoalsError("unbalanced ')': no '(' is open here", _at(loc, pos))
        if c != "(":
            end = text.find("(", pos)
            junk = text[pos:end if end >= 0 else n].rstrip(_SEPARATORS)
            where = "between atoms" if end >= 0 and atoms else "(atoms are written '(pred arg ...)')"
            raise GoalsError(f"unexpected text {junk!r} {where}", _at(loc, pos))
        close = text.find(")", pos + 1)
        inner = text.find("(", pos + 1)
        if 0 <= inner < close or (close < 0 and inner >= 0):
            raise GoalsError("nested '(' inside a goal atom: arguments are object names",
                             _at(loc, inner))
        if close < 0:
            raise GoalsError("missing ')': the goal atom opened here is never closed", _at(loc, pos))
        atoms.append(_goal_atom(text, pos, close, loc, scope))
        pos = close + 1
    return tuple(atoms)


def _goal_atom(text: str, start: int, close: int, loc: Location, scope: Scope | None) -> Atom:
    """The atom ``text[start:close + 1]`` (``(`` … ``)``), checked as a ground atom."""
    here = _at(loc, start)
    words = [(m.group().lower(), _at(loc, m.start()))
             for m in _WORD.finditer(text, start + 1, close)]
    if not words:
        raise GoalsError("empty atom '()'", here)
    comma = text.find(",", start, close)
    if comma >= 0:
        raise GoalsError("',' inside a goal atom: write '(pred arg ...)' and separate atoms by ','",
                         _at(loc, comma))
    for w, wl in words[1:]:
        if w.startswith("?"):
            raise GoalsError(f"variable {w} in a goal: goal atoms are ground", wl)
    node = SList(tuple(Symbol(w, wl) for w, wl in words), here, _at(loc, close))
    if scope is None:
        return Atom(words[0][0], tuple(w for w, _ in words[1:]), here)
    try:
        atom = parse_atom(node, scope)
    except PddlSemanticError as e:
        raise GoalsError(e.message, e.location) from None
    sig = scope.domain.predicates[atom.predicate]
    objects = scope.domain.objects or {}
    for (w, wl), want in zip(words[1:], sig):
        have = objects.get(w, "object")
        if not scope.domain.is_subtype(have, want):
            raise GoalsError(f"type mismatch in {atom}: {w!r} is a {have}, expected {want}", wl)
    return atom


def parse_goals(path: str | Path, scope: Scope, merge_duplicates: bool = False) -> tuple[GoalHypothesis, ...]:
    """Read goal hypotheses from a file (see :func:`parse_goals_source`)."""
    return parse_goals_source(read_source(path, GoalsError, "goals file"), scope, merge_duplicates)


def parse_goals_source(src: Source, scope: Scope, merge_duplicates: bool = False) -> tuple[GoalHypothesis, ...]:
    """Goal hypotheses; refuses an empty text and duplicate goals (the
    same set of atoms, in any order, on two lines) -- or, with
    ``merge_duplicates`` (benchmark ``hyps.dat`` files repeat lines), keeps
    the first of each."""
    name = src.name
    goals: list[GoalHypothesis] = []
    seen: dict[frozenset[Atom], int] = {}
    for i, raw in enumerate(src.text.splitlines(), start=1):
        line = raw.split(";", 1)[0]
        if not line.strip():
            continue
        atoms = parse_atom_list(line, Location(name, i, 1), scope)
        if not atoms:
            raise GoalsError("no atom on this line", Location(name, i, 1))
        key = frozenset(atoms)
        if key in seen:
            if merge_duplicates:
                continue
            raise GoalsError(f"duplicate goal: the same atoms as line {seen[key]}", atoms[0].loc)
        seen[key] = i
        goals.append(GoalHypothesis(tuple(atoms), i))
    if not goals:
        raise GoalsError("empty goals file: no goal hypothesis found (only blank lines and comments)",
                         Location(name, 1, 1))
    return tuple(goals)


def parse_prior(path: str | Path, n_goals: int) -> tuple[float, ...]:
    """Read a goal prior from a file (see :func:`parse_prior_source`)."""
    return parse_prior_source(read_source(path, GoalsError, "prior file"), n_goals)


def parse_prior_source(src: Source, n_goals: int) -> tuple[float, ...]:
    """One non-negative weight per line, in the order of the goals file;
    normalised to sum to 1."""
    name = src.name
    weights: list[float] = []
    where: list[Location] = []
    lines = src.text.splitlines()
    for i, raw in enumerate(lines, start=1):
        text = raw.split(";", 1)[0]
        line = text.strip()
        if not line:
            continue
        here = Location(name, i, len(text) - len(text.lstrip()) + 1)
        try:
            w = float(line)
        except ValueError:
            raise GoalsError(f"expected a number (a prior weight), found {line!r}", here) from None
        if not math.isfinite(w) or w < 0:
            raise GoalsError(f"a prior weight must be finite and non-negative, found {line}", here)
        weights.append(w)
        where.append(here)
    if len(weights) != n_goals:
        # too many: point at the first extra weight; too few: at the end of the file
        loc = where[n_goals] if len(weights) > n_goals else Location(name, max(len(lines), 1), 1)
        raise GoalsError(f"the prior has {len(weights)} weight(s) for {n_goals} goal(s)", loc)
    total = sum(weights)
    if total <= 0:
        raise GoalsError("the prior weights sum to 0", where[0] if where else Location(name, 1, 1))
    return tuple(w / total for w in weights)
