"""When every plan of G embeds O: a proof by relaxed reachability.

R&G's c(G, ¬O) is infinite when no plan of G avoids O as a subsequence --
the observations are forced on the way to G.  Proving it by search means
exhausting the compiled task G+¬O, which can take longer than every other
search together.  A sufficient condition, checked in the delete relaxation
(which over-approximates what is reachable, so "unreachable" there is
unreachable for real), for O = o_1 … o_n:

* G is unreachable from the initial state without the operator o_n, so
  every plan of G applies o_n;
* for every i < n, the precondition of o_(i+1) is unreachable from the
  initial state without o_i, so every application of o_(i+1) comes after
  an application of o_i.

Then every plan of G has an o_n, before it an o_(n-1), before that an
o_(n-2), … : it embeds O.  (Where o_i and o_(i+1) are the same operator,
the second condition fails and nothing is claimed.)  The chain conditions
do not depend on G and are checked once; the first once per goal.  The
check is incomplete (the observations may be forced for reasons the
relaxation does not see): where it does not hold, the search is made.
"""

from __future__ import annotations

from typing import Callable

from agr_plan.recognize.embed import EmbeddedTask
from agr_plan.recognize.heuristics import RelaxedTask
from agr_plan.task.task import FALSE, Condition

INF = float("inf")


def _relaxed_without(etask: EmbeddedTask, op: int, goal: Condition) -> RelaxedTask:
    """The delete relaxation of the task without operator ``op``, towards ``goal``."""
    task = etask.task
    return RelaxedTask(len(task.atoms), [o for j, o in enumerate(task.target_operators) if j != op], goal)


def every_plan_embeds(etask: EmbeddedTask) -> Callable[[Condition], bool]:
    """A test of goals G: True proves that every plan of G embeds the
    observations (module docstring), so c(G, ¬O) = inf; False proves
    nothing."""
    observed, task = etask.observed, etask.task
    ops = task.target_operators
    chained = bool(observed) and all(
        a != b and _relaxed_without(etask, a, ops[b].precondition).hmax(task.init) == INF
        for a, b in zip(observed, observed[1:]))
    if not chained:
        return lambda goal: False
    without_last = _relaxed_without(etask, observed[-1], FALSE)

    def test(goal: Condition) -> bool:
        return without_last.with_goal(goal).hmax(task.init) == INF

    return test
