"""Online execution of a plan against the user's own simulator or robot.

A :class:`Policy` wraps :class:`~agr_plan.contingent.plantree.PlanExecutor`
with the names of the input: ``action()`` returns the ground action as plan
trees print it (``"(open-door p3)"``), ``observe(atoms)`` takes the atoms
that hold after the step as strings (``"(at p3)"``), and ``belief`` gives
the goal marginals by goal text.

Observation semantics (docs/design.md §2, step 4): after the observer's
action ``a`` the observer receives its own atoms and the truth values of the
atoms ``a`` senses (its ``:observe`` atoms and those of every implicit
sensor whose condition holds in the new state).  ``observe`` reads the atoms
it is given as the complete new state -- an atom not listed is false -- and
keeps exactly that part; every other atom (a hidden fluent nobody sensed,
a static fact) is ignored.  The result must be one of the observations the
model predicts from the current belief; otherwise an
:class:`~agr_plan.errors.ExecutionError` names the atoms received and the
observations that were possible.  Following the plan this way earns, in
expectation, exactly the solution's value (the tests enumerate every branch).
"""

from __future__ import annotations

from typing import Iterable, Mapping, Protocol

from agr_plan.compile.model import AgrModel, Belief, Observation
from agr_plan.contingent.plantree import PlanExecutor, PlanNode
from agr_plan.errors import ExecutionError, did_you_mean
from agr_plan.task.task import bits


class Executor(Protocol):
    """What runs the observer on model indices: a plan tree's
    :class:`~agr_plan.contingent.plantree.PlanExecutor`, or the online
    observer's :class:`~agr_plan.contingent.replanning.ReplanningExecutor`."""

    time: int

    @property
    def belief(self) -> Belief: ...
    def goal_marginal(self) -> tuple[float, ...]: ...
    def reset(self) -> None: ...
    def action(self) -> int: ...
    def update(self, action: int, observation: Observation) -> None: ...


def atom_key(text: str) -> str:
    """``"(At  P3)"`` -> ``"(at p3)"``: the spelling of the grounded task
    (lower case, single spaces; the parentheses may be left out)."""
    if not isinstance(text, str):
        raise ExecutionError(f"an atom is a string like '(at p3)', got {text!r}")
    t = text.strip()
    if t.startswith("(") and t.endswith(")"):
        t = t[1:-1]
    words = t.split()
    if not words or any(c in w for w in words for c in "()"):
        raise ExecutionError(f"not an atom: {text!r} (write '(pred arg ...)')")
    return "(" + " ".join(w.lower() for w in words) + ")"


class Policy:
    """The plan of a :class:`~agr_plan.application.Solution` (or any
    :class:`Executor`, e.g. the online observer's), run step by step from
    ``t = 0``: call ``action()``, apply it in the world, then
    ``observe(atoms)`` with the atoms that hold afterwards; ``reset()``
    starts a new episode.

    ``predicates`` (name -> argument types) and ``objects`` (name -> type)
    of the input, when given, let ``observe`` refuse atoms that name nothing
    (a typo) instead of ignoring them as static facts."""

    def __init__(self, model: AgrModel, plan: PlanNode | Executor,
                 predicates: Mapping[str, tuple[str, ...]] | None = None,
                 objects: Mapping[str, str] | None = None) -> None:
        self.model = model
        if isinstance(plan, PlanNode):
            self.plan: PlanNode | None = plan
            self._executor: Executor = PlanExecutor(model, plan)
        else:  # an executor of its own: the online observer's
            self.plan = None
            self._executor = plan
        self._predicates = predicates
        self._objects = objects
        self._index = model.task.index
        self._next: int | None = None

    def reset(self) -> None:
        """Back to ``t = 0`` and the initial belief."""
        self._executor.reset()
        self._next = None

    @property
    def time(self) -> int:
        """The number of steps taken."""
        return self._executor.time

    @property
    def done(self) -> bool:
        """Whether the horizon is reached (no action is left to take)."""
        return self._executor.time >= self.model.horizon

    def _action_index(self) -> int:
        if self.done:
            raise ExecutionError(f"the plan ends at the horizon, t = {self.model.horizon}: no action is left")
        if self._next is None:
            self._next = self._executor.action()
        return self._next

    def action(self) -> str:
        """The ground action to take now, e.g. ``"(open-door p3)"``."""
        return self.model.actions[self._action_index()].name

    @property
    def belief(self) -> dict[str, float]:
        """The observer's posterior over the goals: goal text -> probability,
        in the order of the goals file."""
        m = self.model
        marginal = self._executor.goal_marginal()
        return dict(zip(m.task.goal_names, marginal))

    def observe(self, atoms: Iterable[str]) -> None:
        """Take the step's observation: ``atoms`` are the atoms that hold
        after the step (every atom not listed is false); what the observer
        owns or senses is kept, the rest ignored."""
        if isinstance(atoms, (str, bytes)) or not isinstance(atoms, Iterable):
            raise TypeError(f"atoms must be an iterable of atom strings such as ['(at p1)'], "
                            f"got {type(atoms).__name__} {atoms!r:.60}")
        atoms = list(atoms)
        for text in atoms:
            if not isinstance(text, str):
                raise TypeError(f"each atom must be a string such as '(at p1)', got {type(text).__name__}")
        a = self._action_index()
        action = self.model.actions[a]
        state = 0
        for text in atoms:
            key = atom_key(text)
            i = self._index.get(key)
            if i is None:
                self._check_known(key)  # a static or unreachable atom: nothing to keep
                continue
            state |= 1 << i
        obs = self.model.observe(action, state)
        try:
            self._executor.update(a, obs)  # raises KeyError, changing nothing, if the belief rules it out
        except KeyError:
            outcomes = self.model.outcomes(self._executor.belief, action)
            possible = "; ".join(self._describe(o.observation) for o in outcomes[:4])
            more = f" (and {len(outcomes) - 4} more)" if len(outcomes) > 4 else ""
            raise ExecutionError(
                f"impossible observation at t = {self.time} after {action.name}: received "
                f"{self._describe(obs)}; the belief allows {possible}{more}") from None
        self._next = None

    def _describe(self, obs: Observation) -> str:
        names = self.model.task.atoms
        own = [names[i] for i in bits(obs.own)]
        true = [names[i] for i in bits(obs.values)]
        false = [names[i] for i in bits(obs.sensed & ~obs.values)]
        parts = []
        if own:
            parts.append("own " + " ".join(own))
        if obs.sensed:
            parts.append("sensed true " + (" ".join(true) if true else "none"))
            if false and len(false) <= 3:
                parts.append("sensed false " + " ".join(false))
            elif false:
                parts.append(f"{len(false)} sensed atoms false")
        return "[" + ", ".join(parts) + "]" if parts else "[nothing]"

    def _check_known(self, key: str) -> None:
        if self._predicates is None:
            return
        words = key[1:-1].split()
        pred, args = words[0], words[1:]
        sig = self._predicates.get(pred)
        if sig is None:
            raise ExecutionError(f"unknown atom {key}: no predicate {pred!r}" + did_you_mean(pred, self._predicates))
        if len(sig) != len(args):
            raise ExecutionError(f"unknown atom {key}: {pred!r} takes {len(sig)} argument(s)")
        if self._objects is not None:
            bad = [x for x in args if x not in self._objects]
            if bad:
                raise ExecutionError(f"unknown atom {key}: no object {bad[0]!r}" + did_you_mean(bad[0], self._objects))
