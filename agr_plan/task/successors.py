"""Fast applicable-operator lookup for the compact task.

Operators whose precondition is one conjunctive clause with a positive atom
are indexed by one such atom (the lowest bit); the others are always
checked.  ``applicable(state)`` then only tests the operators anchored on a
true atom of the state -- on grid problems a handful out of thousands.
"""

from __future__ import annotations

from collections import defaultdict
from typing import Sequence

from agr_plan.task.task import Condition, Operator


class SuccessorGenerator:
    """Index over ``preconditions`` (one :class:`Condition` per operator)."""

    def __init__(self, preconditions: Sequence[Condition]) -> None:
        self.preconditions = tuple(preconditions)
        by_atom: dict[int, list[int]] = defaultdict(list)
        free: list[int] = []
        for i, pre in enumerate(self.preconditions):
            cl = pre.clauses
            if len(cl) == 1 and cl[0][0]:
                pos = cl[0][0]
                by_atom[(pos & -pos).bit_length() - 1].append(i)
            else:
                free.append(i)
        self._by_atom = {b: tuple(v) for b, v in by_atom.items()}
        #: the single (pos, neg) clause of each anchored operator
        self._anchored = {i: self.preconditions[i].clauses[0] for v in by_atom.values() for i in v}
        self._free = tuple(free)

    @classmethod
    def for_operators(cls, operators: Sequence[Operator]) -> "SuccessorGenerator":
        return cls([op.precondition for op in operators])

    def applicable(self, state: int) -> list[int]:
        """Indices of the operators applicable in ``state``, ascending."""
        pres = self.preconditions
        out = [i for i in self._free if pres[i].holds(state)]
        get = self._by_atom.get
        clauses = self._anchored
        rest = state
        while rest:
            low = rest & -rest
            rest ^= low
            for i in get(low.bit_length() - 1, ()):
                pos, neg = clauses[i]
                if state & pos == pos and not state & neg:
                    out.append(i)
        out.sort()
        return out
