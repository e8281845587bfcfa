"""The registry of target models: how the target chooses its next action
(docs/design.md §3).

Each entry maps the target's options in a state -- for every applicable
action index ``i``, ``q_i = c(a_i) + h*(s_{a_i}, g)``, the cost of acting
and then following an optimal plan -- and the optimal cost ``h = h*(s, g)``
to a distribution ``((probability, i), ...)``:

* ``optimal`` (Ramírez & Geffner 2009): uniform over the actions that start
  an optimal plan, ``q_i = h``;
* ``boltzmann`` (Ramírez & Geffner 2010, cost differences):
  ``π(a_i | s, g) ∝ exp(-β (q_i - h))``, parameter ``beta`` (β >= 0; β = 0
  is the uniform random walk over actions that can still reach g, β → ∞
  the optimal model).

Adding a model means adding one :class:`TargetModelSpec` to
:data:`TARGET_MODELS` (and its tests); the compiler, the command line's
choices, the option checks and the sweep's grid (which cells take a
``beta``: :func:`models_taking`) read them from here.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Callable, Mapping

INF = math.inf
#: tolerance on "q_i = h" (costs are sums of floats)
EPS = 1e-9

Distribution = tuple[tuple[float, int], ...]
Rule = Callable[[list[tuple[int, float]], float, Mapping[str, float]], Distribution]


def _optimal(q: list[tuple[int, float]], h: float, params: Mapping[str, float]) -> Distribution:
    best = [i for i, v in q if v <= h + EPS]
    return tuple((1.0 / len(best), i) for i in best)


def _boltzmann(q: list[tuple[int, float]], h: float, params: Mapping[str, float]) -> Distribution:
    beta = params["beta"]
    w = [(i, math.exp(-beta * (v - h))) for i, v in q if v < INF]
    z = sum(v for _, v in w)
    return tuple((v / z, i) for i, v in w if v > 0)


@dataclass(frozen=True, slots=True)
class TargetModelSpec:
    """One target model: its name (the ``--target-model`` value), a
    description with its source, the rule, its parameters with their
    defaults (e.g. ``{"beta": 1.0}``), and whether it ``spreads``: gives
    moves that start no optimal plan a positive probability, so that beliefs
    spread at every step (the solvers' "stochastic target"; the optimal
    target spreads only over ties between optimal moves)."""

    name: str
    description: str
    rule: Rule
    parameters: Mapping[str, float] = field(default_factory=dict)
    spreads: bool = False

    def takes(self, parameter: str) -> bool:
        """Whether the model has the parameter ``parameter`` (``"beta"``)."""
        return parameter in self.parameters

    def distribution(self, q: list[tuple[int, float]], h: float,
                     params: Mapping[str, float] | None = None) -> Distribution:
        return self.rule(q, h, self.parameters if params is None else params)


TARGET_MODELS: dict[str, TargetModelSpec] = {m.name: m for m in (
    TargetModelSpec("optimal", "uniform over the actions that start an optimal plan (Ramírez & Geffner 2009)",
                    _optimal),
    TargetModelSpec("boltzmann", "pi(a | s, g) ~ exp(-beta (c(a) + h*(s_a, g) - h*(s, g))) "
                    "(Ramírez & Geffner 2010)", _boltzmann, {"beta": 1.0}, spreads=True),
)}


def models_taking(parameter: str) -> tuple[str, ...]:
    """The registered target models that have the parameter ``parameter``
    (``models_taking("beta") == ("boltzmann",)``), in registry order."""
    return tuple(m.name for m in TARGET_MODELS.values() if m.takes(parameter))


def target_model_spec(name: str) -> TargetModelSpec:
    """The registered target model ``name`` (KeyError if unknown)."""
    return TARGET_MODELS[name]
