"""Goal hypotheses (``goals.txt`` / ``hyps.dat``) and priors.

Format (the goal-recognition benchmark's ``hyps.dat``): one hypothesis per
line, its ground atoms separated by commas, e.g. ``(visited s1), (helped s2)``
or ``(ON A B),(CLEAR C)``.  Blank lines and ``;`` comments are skipped.
Names are case-insensitive.
"""

from __future__ import annotations

import re
from pathlib import Path

from agr_plan.errors import GoalsError, Location, PddlSemanticError
from agr_plan.pddl.ast import Atom
from agr_plan.pddl.parser import Scope, parse_atom
from agr_plan.pddl.problem import GoalHypothesis
from agr_plan.pddl.sexpr import SList, Symbol

_ATOM = re.compile(r"\(([^()]*)\)")


def _read_lines(path: Path, what: str) -> list[str]:
    try:
        return path.read_text(encoding="utf-8", errors="replace").splitlines()
    except OSError as e:
        raise GoalsError(f"cannot read {what}: {e.strerror}", Location(str(path))) from None


def parse_atom_list(text: str, loc: Location, scope: Scope | None) -> tuple[Atom, ...]:
    """``(p a b), (q c)`` → atoms, each checked against ``scope`` (predicate,
    arity, objects) when a scope is given."""
    atoms: list[Atom] = []
    pos = 0
    for m in _ATOM.finditer(text):
        gap = text[pos:m.start()]
        if gap.strip(" \t,"):
            raise GoalsError(f"unexpected text {gap.strip()!r} between atoms",
                             Location(loc.file, loc.line, loc.column + pos))
        pos = m.end()
        col = loc.column + m.start()
        here = Location(loc.file, loc.line, col)
        words = m.group(1).lower().split()
        if not words:
            raise GoalsError("empty atom '()'", here)
        node = SList((Symbol(words[0], here),) + tuple(
            Symbol(w, Location(loc.file, loc.line, col + 1)) for w in words[1:]), here, here)
        if scope is None:
            atoms.append(Atom(words[0], tuple(words[1:]), here))
            continue
        try:
            atoms.append(parse_atom(node, scope))
        except PddlSemanticError as e:
            raise GoalsError(e.message, e.location) from None
    rest = text[pos:]
    if "(" in rest or ")" in rest:
        raise GoalsError("unbalanced parentheses",
                         Location(loc.file, loc.line, loc.column + pos + max(rest.find("("), rest.find(")"))))
    if rest.strip(" \t,"):
        raise GoalsError(f"unexpected text {rest.strip()!r} (atoms are written '(pred arg ...)')",
                         Location(loc.file, loc.line, loc.column + pos))
    return tuple(atoms)


def parse_goals(path: str | Path, scope: Scope) -> tuple[GoalHypothesis, ...]:
    """Read goal hypotheses; refuses an empty file and duplicate goals."""
    path = Path(path)
    goals: list[GoalHypothesis] = []
    seen: dict[frozenset[Atom], int] = {}
    for i, raw in enumerate(_read_lines(path, "goals file"), start=1):
        line = raw.split(";", 1)[0]
        if not line.strip():
            continue
        atoms = parse_atom_list(line, Location(str(path), i, 1), scope)
        if not atoms:
            raise GoalsError("no atom on this line", Location(str(path), i, 1))
        key = frozenset(atoms)
        if key in seen:
            raise GoalsError(f"duplicate goal: the same atoms as line {seen[key]}", Location(str(path), i, 1))
        seen[key] = i
        goals.append(GoalHypothesis(tuple(atoms), i))
    if not goals:
        raise GoalsError("empty goals file: no goal hypothesis found", Location(str(path)))
    return tuple(goals)


def parse_prior(path: str | Path, n_goals: int) -> tuple[float, ...]:
    """One non-negative weight per line, in the order of the goals file;
    normalised to sum to 1."""
    path = Path(path)
    weights: list[float] = []
    for i, raw in enumerate(_read_lines(path, "prior file"), start=1):
        line = raw.split(";", 1)[0].strip()
        if not line:
            continue
        try:
            w = float(line)
        except ValueError:
            raise GoalsError(f"expected a number, found {line!r}", Location(str(path), i, 1)) from None
        if not w >= 0 or w == float("inf"):
            raise GoalsError(f"a prior weight must be finite and non-negative, found {line}",
                             Location(str(path), i, 1))
        weights.append(w)
    if len(weights) != n_goals:
        raise GoalsError(f"the prior has {len(weights)} weight(s) for {n_goals} goal(s)", Location(str(path)))
    total = sum(weights)
    if total <= 0:
        raise GoalsError("the prior weights sum to 0", Location(str(path)))
    return tuple(w / total for w in weights)
