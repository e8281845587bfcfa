"""The merged, lifted AGR input: D_T with its start state, P_O, and G_T.

Built by :func:`agr_plan.pddl.loader.load_agr_problem`.  Ownership follows
docs/design.md §1: actions read from the target's file are the target's, those read
from the observer's file the observer's; fluents over predicates declared
only in the observer's file are the observer's own (always known), every
other fluent is hidden.
"""

from __future__ import annotations

from dataclasses import dataclass, field

from agr_plan.errors import Location
from agr_plan.pddl.ast import Action, Atom, Formula, Sensor, is_subtype


@dataclass(frozen=True, slots=True)
class GoalHypothesis:
    """One candidate target goal: a conjunction of ground atoms."""

    atoms: tuple[Atom, ...]
    line: int

    def __str__(self) -> str:
        return ", ".join(str(a) for a in self.atoms)


@dataclass(frozen=True, slots=True)
class AgrProblem:
    """Everything the grounder needs, with the vocabulary of both files merged."""

    types: dict[str, str]
    objects: dict[str, str]  # objects and constants of both files -> type
    predicates: dict[str, tuple[str, ...]]
    observer_predicates: frozenset[str]  # declared only in observer.pddl
    target_actions: tuple[Action, ...]
    observer_actions: tuple[Action, ...]
    sensors: tuple[Sensor, ...]
    init: tuple[Atom, ...]
    observer_goal: Formula | None
    goals: tuple[GoalHypothesis, ...]
    prior: tuple[float, ...]
    goal_reward: float
    observer_goal_reward: float
    target_uses_costs: bool
    files: dict[str, str]  # role -> path ("target", "observer", "goals", ...)
    #: source positions for checks after loading: "target-domain",
    #: "observer-domain", "target-init" and "observer-init" (the problems'
    #: :init), "predicate NAME" (where it is declared)
    locations: dict[str, Location] = field(default_factory=dict, compare=False)
    #: the PDDL names the run is known by: the target's domain and the
    #: observer's problem (its domain's name when it has no problem file)
    domain_name: str = ""
    problem_name: str = ""

    @property
    def title(self) -> str:
        """The run's name for figure titles: ``"target-domain / observer-problem"``
        from the PDDL ``define`` headers (not the files' folders)."""
        return " / ".join(n for n in (self.domain_name, self.problem_name) if n)

    def goals_summary(self, width: int = 100) -> str:
        """The candidate goals as a figure's second line, in file order, at
        most ``width`` characters where it can: as many goals from the
        first as fit (at least one), an ellipsis and the last, e.g. ``"21 goals: (passed
        m10), (passed m9), (passed m8), ..., (passed p10)"`` (a goal of
        several atoms in braces)."""
        names = [f"{{{g}}}" if len(g.atoms) > 1 else str(g) for g in self.goals]
        head = f"{len(names)} goal{'s' * (len(names) != 1)}: "
        shown = names
        for k in range(len(names) - 1, 1, -1):  # the first and the last goal always show
            if len(head + ", ".join(shown)) <= width:
                break
            shown = names[:k - 1] + ["\u2026", names[-1]]
        return head + ", ".join(shown)

    def objects_of(self, typ: str) -> tuple[str, ...]:
        """All objects of ``typ`` or a subtype, sorted."""
        return tuple(sorted(o for o, t in self.objects.items() if self.is_subtype(t, typ)))

    def is_subtype(self, child: str, parent: str) -> bool:
        return is_subtype(self.types, child, parent)
