"""The registry of model variants (docs/design.md §4; Amato & Baisero,
"Bounds").

A variant changes P_AGR in two places only, and each entry states both:

* its *penalty rule*: an extra reward added to an observer action, from the
  action's kind (``"P"`` own task, ``"O"`` observation, ``"D"`` decision)
  and its ground operator;
* its *sensing rule*: whether every sensable atom is observed after every
  step, for free (``full_sensing``), or only what the action's ``:observe``
  and the implicit sensors reveal.

``agr`` is the model as written; ``ub`` (full sensing) bounds its value from
above, ``lb-a`` (deciding for the target is forbidden) and ``lb-t``
(working on the own task is forbidden) from below:
V(lb-a), V(lb-t) <= V(agr) <= V(ub).  The paper's "very strong penalty"
is the parameter ``penalty`` (10^6).

Each :class:`Variant` entry states what it changes (its penalty rule, its
sensing rule) and the bound it gives; the compiler, the command line's
choices, ``evaluate`` and ``reproduce`` read them from here, and
:func:`register_variant` adds one from a user's code.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Callable

from agr_plan.errors import OptionError
from agr_plan.registry import Registry
from agr_plan.task.task import Operator

#: the paper's "very strong penalty" of the LB variants
PENALTY = 1e6

PenaltyRule = Callable[[str, Operator, float], float]


def _no_penalty(kind: str, op: Operator, penalty: float) -> float:
    return 0.0


def _penalise_decisions(kind: str, op: Operator, penalty: float) -> float:
    return -penalty if kind == "D" else 0.0


def _penalise_own_task(kind: str, op: Operator, penalty: float) -> float:
    return -penalty if kind == "P" and any(r.amount > 0 for r in op.rewards) else 0.0


@dataclass(frozen=True, slots=True, kw_only=True)
class Variant:
    """One variant: its name (the ``--variant`` value), a one-line
    description, its penalty rule ``rule(kind, operator, penalty) -> extra
    reward``, its sensing rule, and the bound it gives on V(agr)
    (``"upper"``, ``"lower"`` or ``None`` for the model itself)."""

    name: str
    description: str
    rule: PenaltyRule
    full_sensing: bool = False
    bound: str | None = None
    penalty: float = PENALTY

    def penalty_of(self, kind: str, op: Operator) -> float:
        """The extra reward of an observer action of ``kind`` under this variant."""
        return self.rule(kind, op, self.penalty)


_BUILTIN = (
    Variant(name="agr", description="the model as written", rule=_no_penalty),
    Variant(name="ub", description="every sensable atom observed after every step, for free", rule=_no_penalty,
            full_sensing=True, bound="upper"),
    Variant(name="lb-a", description="every A_D action (deciding for the target) costs an extra 10^6",
            rule=_penalise_decisions, bound="lower"),
    Variant(name="lb-t", description="every A_P action with a positive reward (the own task) costs an extra 10^6",
            rule=_penalise_own_task, bound="lower"),
)
#: the registered variants by name, the built-ins first
VARIANTS: Registry[Variant] = Registry("variant", "variant", _BUILTIN)


def variant_names() -> tuple[str, ...]:
    """The registered variants' names, in registry order."""
    return VARIANTS.names()


def variant_spec(name: str) -> Variant:
    """The registered variant ``name``; an unknown one raises
    :class:`OptionError` (parameter ``variant``) listing the known ones."""
    return VARIANTS.spec(name)


def register_variant(variant: Variant, *, replace: bool = False) -> Variant:
    """Register ``variant`` (a name like an identifier, ``-`` allowed); an
    existing name is refused unless ``replace`` (never a built-in)."""
    VARIANTS.check_name(variant.name, replace=replace)
    if variant.bound not in (None, "upper", "lower"):
        raise OptionError(f"of variant {variant.name!r} must be 'upper', 'lower' or None, got {variant.bound!r}",
                          parameter="bound")
    return VARIANTS.add(variant, replace=replace)


def unregister_variant(name: str) -> None:
    """Remove the user variant ``name`` (for tests); a built-in is refused."""
    VARIANTS.remove(name)
