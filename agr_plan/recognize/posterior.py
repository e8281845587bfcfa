"""Goal posteriors from the two costs (Ramírez & Geffner 2009, 2010).

For every goal G: c(G, O) (O embedded in the plan) and c(G, ¬O) (not
embedded); c(G) = min of the two, since every plan either embeds O or not.

* ``rg2010``: P(O | G) = 1 / (1 + exp(β (c(G, O) − c(G, ¬O)))), with
  c(G, O) = inf → 0 (this includes goals that are unreachable altogether) and
  c(G, ¬O) = inf (every plan for G embeds O) → 1; P(G | O) ∝ P(O | G) P(G).
* ``rg2009``: the goals whose optimal cost equals the optimal cost of a plan
  compatible with O -- c(G, O) = c(G) < inf -- share the posterior in
  proportion to their prior (uniform with the default uniform prior); the
  others get 0.

When no goal explains O (every likelihood is 0) the posterior is the prior
and :attr:`Posterior.explained` is False.

A cost may be a proven lower bound only (a planner call stopped by its
budget at an f-layer, or past rg2010's margin,
:func:`~agr_plan.recognize.planners.bounded_answer`).  Both likelihoods
fall as c(G, O) grows and rise with c(G, ¬O), so with c(G, O) in
[w, w or inf] and c(G, ¬O) in [w', w' or inf] the likelihood lies between
its values at the two far corners (:func:`likelihood_bounds`), and so does
each goal's posterior (the others' likelihoods at the opposite ends).  The
top-ranked goals are then those that are the most probable at *some*
completion of the bounds -- a goal whose greatest likelihood times prior
reaches every other goal's least one --, a set that holds every goal that
is top-ranked at the optimal costs; they are ranked first, by the
posterior at the bounds as given, the others after them.
:attr:`Posterior.settled` says whether each of them is the most probable at
*every* completion (then the set is the optimal costs' top set, as when
every cost is exact).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Sequence

from agr_plan.errors import OptionError

INF = math.inf
EPS = 1e-6
TIE = 1e-9  # relative tolerance for "top-ranked"


def check_beta(beta: float) -> None:
    if not (isinstance(beta, (int, float)) and math.isfinite(beta) and beta >= 0):
        raise OptionError(f"must be a finite non-negative number, got {beta}", parameter="beta")


def likelihood_rg2010(cost_with: float, cost_without: float, beta: float) -> float:
    """P(O | G) of Ramírez & Geffner 2010 (the module docstring)."""
    if cost_with == INF:
        return 0.0
    if cost_without == INF:
        return 1.0
    d = beta * (cost_with - cost_without)
    if d >= 0:
        e = math.exp(-d)
        return e / (1.0 + e)
    return 1.0 / (1.0 + math.exp(d))


def compatible_rg2009(cost_with: float, cost_without: float) -> bool:
    """Whether an optimal plan for G is compatible with O: c(G, O) = c(G)."""
    return cost_with < INF and cost_with <= cost_without + EPS


def likelihood_rg2009(cost_with: float, cost_without: float, beta: float) -> float:
    """P(O | G) of Ramírez & Geffner 2009: 1 if an optimal plan for G is
    compatible with O, else 0 (``beta`` is not read)."""
    return 1.0 if compatible_rg2009(cost_with, cost_without) else 0.0


#: the likelihoods P(O | G) from c(G, O), c(G, ¬O) and β, by method name
LIKELIHOODS = {"rg2010": likelihood_rg2010, "rg2009": likelihood_rg2009}
#: the methods :func:`posterior` computes
METHODS = tuple(LIKELIHOODS)
#: what each likelihood reads of the costs (a planner's ``need``): rg2010
#: their difference, so both optimal; rg2009 only whether c(G, O) = c(G),
#: which lower bounds that settle it answer as well
COST_NEEDS = {"rg2010": "exact", "rg2009": "compatibility"}


def likelihood_bounds(rule, cost_with: float, with_exact: bool, cost_without: float, without_exact: bool,
                      beta: float) -> tuple[float, float]:
    """(least, greatest) P(O | G) of ``rule`` over the costs the bounds
    allow: a cost that is not exact is at least the value given (module
    docstring)."""
    with_hi = cost_with if with_exact else INF
    without_hi = cost_without if without_exact else INF
    return rule(with_hi, cost_without, beta), rule(cost_with, without_hi, beta)


@dataclass(frozen=True, slots=True)
class Posterior:
    likelihood: tuple[float, ...]
    probability: tuple[float, ...]
    ranking: tuple[int, ...]  # goal indices, most probable first (file order among equals)
    top: tuple[int, ...]  # the top-ranked goals (ties within a relative 1e-9)
    explained: bool
    #: per goal, the (least, greatest) P(G | O) the cost bounds allow (equal
    #: to ``probability`` when every cost is exact)
    bounds: tuple[tuple[float, float], ...] = ()
    #: every top-ranked goal is the most probable at every completion of the
    #: bounds (always, when every cost is exact)
    settled: bool = True


def posterior(cost_with: Sequence[float], cost_without: Sequence[float], prior: Sequence[float],
              method: str = "rg2010", beta: float = 1.0, with_exact: Sequence[bool] | None = None,
              without_exact: Sequence[bool] | None = None) -> Posterior:
    """P(G | O) for every goal (see the module docstring); ``with_exact`` /
    ``without_exact``: which costs are optimal (default all), the others
    proven lower bounds."""
    rule = LIKELIHOODS.get(method)
    if rule is None:
        raise OptionError(f"must be one of {', '.join(LIKELIHOODS)}, got {method!r}", parameter="method")
    check_beta(beta)
    n = len(cost_with)
    with_exact = (True,) * n if with_exact is None else tuple(with_exact)
    without_exact = (True,) * n if without_exact is None else tuple(without_exact)
    lik = tuple(rule(w, wo, beta) for w, wo in zip(cost_with, cost_without))
    joint = [li * p for li, p in zip(lik, prior)]
    z = sum(joint)
    explained = z > 0
    probs = tuple(j / z for j in joint) if explained else tuple(prior)
    ranking = tuple(sorted(range(len(probs)), key=lambda k: (-probs[k], k)))
    best = probs[ranking[0]] if ranking else 0.0
    top = tuple(k for k in ranking if probs[k] >= best * (1 - TIE))
    spans = [likelihood_bounds(rule, w, we, wo, woe, beta)
             for w, we, wo, woe in zip(cost_with, with_exact, cost_without, without_exact)]
    if all(lo == hi for lo, hi in spans):
        return Posterior(lik, probs, ranking, top, explained, tuple((p, p) for p in probs), True)
    lo = [a * p for (a, _), p in zip(spans, prior)]
    hi = [b * p for (_, b), p in zip(spans, prior)]
    sum_lo, sum_hi = sum(lo), sum(hi)
    bounds = [(lo[k] / (sum_hi - hi[k] + lo[k]) if lo[k] > 0 else 0.0,
               hi[k] / (sum_lo - lo[k] + hi[k]) if hi[k] > 0 else 0.0) for k in range(n)]
    # the goals that are the most probable at some completion of the bounds
    # (every goal that is, at any completion, has hi >= its value there)
    best_lo = max(lo, default=0.0)
    may = [k for k in range(n) if hi[k] > 0 and hi[k] >= best_lo * (1 - TIE)]
    first = set(may)
    ranking = tuple(sorted(may, key=lambda k: (-probs[k], k))) + tuple(k for k in ranking if k not in first)
    top = tuple(ranking[:len(may)])
    # settled: each of them is the most probable at every completion
    settled = bool(may) and all(lo[k] >= max((hi[j] for j in range(n) if j != k), default=0.0) * (1 - TIE)
                                for k in may)
    return Posterior(lik, probs, ranking, top, explained, tuple(bounds), settled)
