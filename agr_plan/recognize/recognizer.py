"""Passive goal recognition as planning: the pipeline as named, timed stages.

ground (compact task) → match (observations to operators, the noise policy
of :mod:`noise`) → embed (the observation chain, :mod:`embed`) → plan
(c(G, O) and c(G, ¬O) per goal, :mod:`planners`) → posterior
(:mod:`posterior`).
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

from agr_plan.recognize.embed import EmbeddedTask, embed_observations
from agr_plan.recognize.loader import RecognitionProblem
from agr_plan.recognize.noise import match_observations
from agr_plan.recognize.observations import ObservedAction
from agr_plan.recognize.planners import GoalCosts
from agr_plan.recognize.posterior import Posterior, posterior
from agr_plan.task.ground import ground
from agr_plan.task.task import GroundTask


@dataclass(frozen=True, slots=True)
class GoalResult:
    index: int  # position in the goals file (0-based)
    goal: str
    prior: float
    cost_with: float
    cost_without: float
    likelihood: float
    probability: float
    expanded: int
    seconds: float
    with_exact: bool = True  # False: cost_with is a proven lower bound (rg2009's planning, or a stopped search)
    without_exact: bool = True  # False: cost_without is a proven lower bound
    #: the (least, greatest) P(G | O) the cost bounds allow (``probability`` twice when all are exact)
    probability_bounds: tuple[float, float] | None = None

    @property
    def cost(self) -> float:
        """c(G): every plan embeds O or does not (exact: a lower bound is
        never the smaller of the two)."""
        return min(self.cost_with, self.cost_without)

    def as_json(self) -> dict:
        def num(x: float):
            return x if x != float("inf") else None

        return {"goal": self.goal, "probability": self.probability, "cost_with": num(self.cost_with),
                "cost_without": num(self.cost_without), "cost": num(self.cost), "likelihood": self.likelihood,
                "prior": self.prior, "index": self.index, "expanded": self.expanded, "seconds": self.seconds,
                "cost_with_exact": self.with_exact, "cost_without_exact": self.without_exact,
                "probability_bounds": list(self.probability_bounds or (self.probability, self.probability))}


@dataclass(frozen=True, slots=True)
class Recognition:
    method: str
    beta: float
    planner: str
    goals: tuple[GoalResult, ...]  # in file order
    posterior: Posterior
    task: GroundTask
    embedded: EmbeddedTask
    timings: dict[str, float] = field(default_factory=dict)
    skipped: tuple[ObservedAction, ...] = ()  # noisy observations dropped (--noise skip)
    costs: tuple[GoalCosts, ...] = ()  # the planner's answers, for reuse by another posterior

    @property
    def ranked(self) -> tuple[GoalResult, ...]:
        return tuple(self.goals[k] for k in self.posterior.ranking)

    @property
    def top(self) -> tuple[int, ...]:
        return self.posterior.top


def recognize(rp: RecognitionProblem, planner, method: str = "rg2010", beta: float = 1.0,
              task: GroundTask | None = None, noise: str = "fail",
              costs: tuple[GoalCosts, ...] | None = None) -> Recognition:
    """Rank the goals of ``rp`` given its observations.  ``costs``: the
    planner's answers for the same problem, observations and noise policy
    (from another posterior's :attr:`Recognition.costs`): no planning."""
    timings: dict[str, float] = {}
    t0 = time.perf_counter()
    task = task if task is not None else ground(rp.problem)
    t1 = time.perf_counter()
    matched = match_observations(task, rp.observations, noise)
    etask = embed_observations(task, matched.kept)
    t2 = time.perf_counter()
    names = [str(g) for g in rp.problem.goals]
    if costs is None:
        costs = tuple(planner.costs(etask, task.goals, names))
    t3 = time.perf_counter()
    post = posterior([c.cost_with for c in costs], [c.cost_without for c in costs], rp.problem.prior, method, beta,
                     [c.with_exact for c in costs], [c.without_exact for c in costs])
    timings.update(ground=t1 - t0, embed=t2 - t1, plan=t3 - t2, posterior=time.perf_counter() - t3)
    goals = tuple(GoalResult(k, names[k], rp.problem.prior[k], c.cost_with, c.cost_without, post.likelihood[k],
                             post.probability[k], c.expanded, c.seconds, c.with_exact, c.without_exact,
                             post.bounds[k])
                  for k, c in enumerate(costs))
    return Recognition(method, beta, planner.name, goals, post, task, etask, timings, matched.skipped, costs)
