"""Compile-time checks of the AGR reading of P_O (docs/design.md §1, "Ownership").

* An observer action may only be conditioned, in its precondition, on what
  the observer knows: its own fluents and static facts.  A precondition over
  a hidden fluent is refused (the action's applicability would be unknown).
* A sensor (or ``:observe``) over an observer-owned fluent is refused: the
  observer always knows its own fluents, so such sensing is a modelling slip.
"""

from __future__ import annotations

from agr_plan.errors import CompileError
from agr_plan.pddl import ast
from agr_plan.pddl.problem import AgrProblem


def check_observer(problem: AgrProblem) -> None:
    """Raise :class:`CompileError` (with the source location) on the first
    observer precondition over a hidden fluent or sensor over an own fluent."""
    fluents = ast.written_predicates(problem.target_actions + problem.observer_actions)
    own = problem.observer_predicates
    for a in problem.observer_actions:
        for atom in ast.formula_atoms(a.precondition):
            if atom.predicate in fluents and atom.predicate not in own:
                raise CompileError(
                    f"observer action {a.name!r} has a precondition over the hidden fluent {atom} "
                    "(the observer cannot know whether it holds; move it into a (when ...) effect)",
                    atom.loc)
        for ob in a.observes:
            if ob.atom.predicate in own:
                raise CompileError(
                    f"observer action {a.name!r} observes its own fluent {ob.atom} "
                    "(own fluents are always known)", ob.atom.loc)
    for s in problem.sensors:
        if s.sense.predicate in own:
            raise CompileError(
                f"sensor {s.name!r} senses the observer-owned fluent {s.sense} "
                "(own fluents are always known; sense a target/world fluent)", s.sense.loc)
