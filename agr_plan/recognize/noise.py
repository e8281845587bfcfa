"""Observations that match no ground operator (noisy observations).

An observed action that is no operator of the grounded task -- grounding
keeps every operator applicable in some relaxed-reachable state, so such an
action can be applied in no reachable state -- can be embedded in no plan:
every goal would get c(G, O) = inf and R&G's answer would be the prior
after planner calls that cannot change it.  Noisy benchmark variants have
such observations (spurious actions inserted into the sequence).  The
policy decides before anything is planned:

* ``fail`` (the default): an error naming the observation's file, line
  and action, and the way out (exit code 2);
* ``skip``: drop it, and report what was dropped.

Observations that are ground operators are kept even if noisy: the
recognizers explain them as well as they can.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Sequence

from agr_plan.errors import GoalsError, OptionError
from agr_plan.recognize.observations import ObservedAction
from agr_plan.task.task import GroundTask

NOISE_POLICIES = ("fail", "skip")


@dataclass(frozen=True, slots=True)
class MatchedObservations:
    """The observations kept (in order) with the index of the operator each
    one names in ``task.target_operators``, and those skipped."""

    kept: tuple[ObservedAction, ...]
    operators: tuple[int, ...]
    skipped: tuple[ObservedAction, ...]


def check_noise(policy: str) -> None:
    if policy not in NOISE_POLICIES:
        raise OptionError(f"must be one of {', '.join(NOISE_POLICIES)}, got {policy!r}", parameter="noise")


def match_observations(task: GroundTask, observations: Sequence[ObservedAction], policy: str) -> MatchedObservations:
    """Map each observation to its ground operator; apply ``policy`` to
    those without one (module docstring)."""
    check_noise(policy)
    by_name = {op.name: i for i, op in enumerate(task.target_operators)}
    kept, ops, skipped = [], [], []
    for o in observations:
        j = by_name.get(o.name)
        if j is not None:
            kept.append(o)
            ops.append(j)
        elif policy == "fail":
            raise GoalsError(f"observation {o} matches no ground operator of the task (it is applicable in no "
                             "reachable state): a noisy observation? `noise` skip drops such observations", o.loc)
        else:
            skipped.append(o)
    return MatchedObservations(tuple(kept), tuple(ops), tuple(skipped))
