"""Optimal plans as certificates: settle a second R&G cost without a search.

Every plan of G either embeds O (O is a subsequence of it) or does not, so
c(G) = min(c(G, O), c(G, ¬O)).  An optimal plan of G found for one search
therefore proves more than its own cost:

* if it embeds O, then c(G, O) = c(G) -- no search of G+O is needed;
* if it does not, then c(G, ¬O) = c(G) -- no search of G+¬O.

A plan that falls on the wrong side can often be moved to the other by
reordering it: actions that commute can be exchanged without changing the
state the plan reaches or its cost, and exchanging two of them changes
which subsequences the plan has.  :func:`reordered` tries every
*relocation* of one action of the plan (moved later or earlier, the actions
between it and its new place keeping their order) and keeps those that
reach the same state at the same step as before, so that the rest of the
plan stays applicable and the plan still ends in a goal state at the same
cost; the first one whose embedding of O is the one wanted is a
certificate.  This is sound (a certificate is a plan of G of cost c(G)) and
incomplete (a plan of the other kind may need more than one relocation, or
none may exist): where no certificate is found the search is made as
before.  The relocations are tried in a fixed order (the one to move by
position, then the distance), so the result is deterministic; their number
is quadratic in the plan's length, each checked in time linear in the
distance moved, within :data:`MAX_STEPS` operator applications in all.
"""

from __future__ import annotations

from collections import Counter
from typing import Iterator, Sequence

from agr_plan.task.task import Operator

#: the most operator applications :func:`reordered` spends on one plan
MAX_STEPS = 200_000


def embeds(plan: Sequence[int], observed: Sequence[int]) -> bool:
    """Whether ``observed`` (operator indices) is a subsequence of ``plan``
    -- the greedy (earliest) matching finds an embedding iff one exists."""
    k, n = 0, len(observed)
    for op in plan:
        if k < n and op == observed[k]:
            k += 1
    return k == n


def _states(operators: Sequence[Operator], init: int, plan: Sequence[int]) -> list[int]:
    """The states the plan passes through, ``init`` first (it must be
    applicable: a planner's plan, checked)."""
    states = [init]
    for i in plan:
        op = operators[i]
        if not op.precondition.holds(states[-1]):
            raise ValueError(f"{op.name} is not applicable at step {len(states) - 1} of the plan")
        states.append(op.apply(states[-1]))
    return states


def _moves(operators: Sequence[Operator], plan: tuple[int, ...], states: list[int]) -> Iterator[tuple[int, ...]]:
    """Every relocation of one action of ``plan`` after which the plan is in
    the state it was in before, at the step after the moved action's new
    place (module docstring), within :data:`MAX_STEPS` applications."""
    n = len(plan)
    budget = MAX_STEPS
    for i in range(n):
        moved = operators[plan[i]]
        # later: plan[i] after plan[i+1..j]
        u = states[i]
        for j in range(i + 1, n):
            op = operators[plan[j]]
            budget -= 1
            if budget < 0:
                return
            if not op.precondition.holds(u):
                break  # every later place needs plan[j] applied here too
            u = op.apply(u)
            if plan[j] != plan[i] and moved.precondition.holds(u) and moved.apply(u) == states[j + 1]:
                yield plan[:i] + plan[i + 1:j + 1] + (plan[i],) + plan[j + 1:]
        # earlier: plan[i] before plan[j..i-1]
        for j in range(i - 1, -1, -1):
            u = states[j]
            if plan[j] == plan[i] or not moved.precondition.holds(u):
                continue
            u = moved.apply(u)
            for t in range(j, i):
                op = operators[plan[t]]
                budget -= 1
                if not op.precondition.holds(u):
                    break
                u = op.apply(u)
            else:
                if u == states[i + 1]:
                    yield plan[:j] + (plan[i],) + plan[j:i] + plan[i + 1:]
            if budget < 0:
                return


def reordered(operators: Sequence[Operator], init: int, plan: Sequence[int], observed: Sequence[int],
              embedding: bool) -> tuple[int, ...] | None:
    """A plan of the same actions as ``plan`` (operator indices into
    ``operators``, applicable from ``init``) reaching the same final state,
    that embeds ``observed`` if ``embedding`` and does not otherwise:
    ``plan`` itself if it already does, else one relocation of it (module
    docstring); None if none was found."""
    plan = tuple(plan)
    if embeds(plan, observed) == embedding:
        return plan
    if embedding and Counter(observed) - Counter(plan):
        return None  # a reordering keeps the actions: the missing ones stay missing
    for p in _moves(operators, plan, _states(operators, init, plan)):
        if embeds(p, observed) == embedding:
            return p
    return None
