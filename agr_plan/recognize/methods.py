"""The recognition methods behind ``--method``, as one registry.

* ``rg2010``, ``rg2009`` -- Ramírez & Geffner with an optimal planner
  (``--planner builtin|fast-downward``, :mod:`recognizer`);
* ``rg2010-lama`` -- rg2010 on the costs of Fast Downward's LAMA
  (first plan, satisficing): approximate, upper bounds on both costs;
* ``landmarks-gc``, ``landmarks-uniq`` -- Pereira et al.'s goal completion
  and landmark uniqueness (:mod:`landmark_recognizer`): no planner at all.

A :class:`MethodConfig` is a plain, picklable recipe (it travels to worker
processes and Dask workers); :func:`run_methods` runs several on one problem,
grounding once and planning once per planner setting: rg2010 and rg2009
need the same costs c(G, O), c(G, ¬O), so asking for both plans once.
Each outcome's ``seconds`` is what the method alone would have taken on
this problem: loading and grounding, plus its own stages, plus planning
even when the costs were shared.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field, replace
from typing import Sequence

from agr_plan.errors import OptionError
from agr_plan.recognize.landmark_recognizer import LANDMARK_METHODS, LandmarkScores, check_threshold, landmark_scores
from agr_plan.recognize.loader import RecognitionProblem
from agr_plan.recognize.noise import check_noise, match_observations
from agr_plan.recognize.observations import ObservedAction
from agr_plan.recognize.planners import PLANNERS, make_planner
from agr_plan.recognize.posterior import check_beta
from agr_plan.recognize.recognizer import Recognition, recognize
from agr_plan.task.ground import ground
from agr_plan.task.task import GroundTask

METHODS = ("rg2010", "rg2009", "landmarks-gc", "landmarks-uniq", "rg2010-lama")
PLANNER_METHODS = ("rg2010", "rg2009")
#: the methods whose likelihood reads ``beta``
BETA_METHODS = ("rg2010", "rg2010-lama")


@dataclass(frozen=True, slots=True)
class MethodConfig:
    """One method with its settings.  ``planner`` applies to rg2010 and
    rg2009 only (rg2010-lama always runs Fast Downward's LAMA, the landmark
    methods no planner); ``threshold`` to the landmark methods only."""

    method: str = "rg2010"
    beta: float = 1.0
    threshold: float = 0.0
    planner: str = "builtin"
    heuristic: str = "lmcut"
    max_nodes: int = 200_000
    time_limit: float | None = None
    jobs: int = 1
    noise: str = "fail"

    def check(self) -> None:
        if self.method not in METHODS:
            raise OptionError(f"must be one of {', '.join(METHODS)}, got {self.method!r}", parameter="method")
        if self.planner not in PLANNERS:
            raise OptionError(f"must be one of {', '.join(PLANNERS)}, got {self.planner!r}", parameter="planner")
        check_beta(self.beta)
        check_threshold(self.threshold)
        check_noise(self.noise)
        if self.uses_planner:
            self.make_planner()  # checks the planner's settings, and that Fast Downward is installed

    @property
    def uses_planner(self) -> bool:
        return self.method not in LANDMARK_METHODS

    @property
    def planner_key(self) -> tuple:
        """What determines the planner's costs (methods with the same key
        share them)."""
        if self.method == "rg2010-lama":
            return ("fast-downward", "lama-first", self.time_limit, self.noise)
        return (self.planner, self.heuristic, self.max_nodes, self.time_limit, self.noise)

    def make_planner(self):
        if self.method == "rg2010-lama":
            return make_planner("fast-downward", time_limit=self.time_limit, jobs=self.jobs, search="lama-first")
        return make_planner(self.planner, heuristic=self.heuristic, max_nodes=self.max_nodes,
                            time_limit=self.time_limit, jobs=self.jobs)

    @property
    def label(self) -> str:
        """The method with what matters about its settings, for tables."""
        if self.method in PLANNER_METHODS:
            return f"{self.method} ({self.planner})"
        return self.method


def parse_methods(text: str) -> tuple[str, ...]:
    """``rg2010,landmarks-gc`` -> the names, checked; ``all`` -> every method."""
    if text.strip() == "all":
        return METHODS
    names = tuple(dict.fromkeys(m.strip() for m in text.split(",") if m.strip()))
    bad = [m for m in names if m not in METHODS]
    if bad or not names:
        raise OptionError(f"unknown method(s) {', '.join(bad) or '(none given)'}; "
                          f"choose from {', '.join(METHODS)} (comma-separated) or all", parameter="method")
    return names


@dataclass(frozen=True, slots=True)
class Outcome:
    """One method's answer on one problem.  ``scores`` per goal in file
    order (P(G|O) for R&G, h_gc / h_uniq for the landmark methods);
    ``top`` the top-ranked goals; ``ranking`` every goal, best first (file
    order among equals)."""

    method: str
    scores: tuple[float, ...]
    top: tuple[int, ...]
    ranking: tuple[int, ...]
    n_observations: int  # the observations used (after --noise skip)
    skipped: tuple[ObservedAction, ...]
    seconds: float  # reading and grounding included
    own_seconds: float  # the method alone, after reading and grounding
    timings: dict[str, float] = field(default_factory=dict)
    detail: Recognition | LandmarkScores | None = None


def _ranking(scores: Sequence[float]) -> tuple[int, ...]:
    return tuple(sorted(range(len(scores)), key=lambda k: (-scores[k], k)))


def run_landmarks(rp: RecognitionProblem, config: MethodConfig, task: GroundTask) -> Outcome:
    t0 = time.perf_counter()
    matched = match_observations(task, rp.observations, config.noise)
    sc = landmark_scores(task, rp.problem.goals, matched.operators, config.method, config.threshold)
    dt = time.perf_counter() - t0
    return Outcome(config.method, sc.scores, sc.top, _ranking(sc.scores), len(matched.kept), matched.skipped, dt,
                   dt, {"landmarks": dt}, sc)


def run_methods(rp: RecognitionProblem, configs: Sequence[MethodConfig], task: GroundTask | None = None,
                load_seconds: float = 0.0, shared: dict | None = None) -> list[Outcome]:
    """Every method of ``configs`` on ``rp`` (module docstring).  Errors
    (bad input, a planner budget) are raised as they are.  ``shared``: the
    planners' answers of earlier calls on the same problem and task (it is
    filled in), for running the methods one call at a time."""
    t0 = time.perf_counter()
    task = task if task is not None else ground(rp.problem)
    base = load_seconds + time.perf_counter() - t0
    shared = {} if shared is None else shared
    out = []
    for cfg in configs:
        if not cfg.uses_planner:
            o = run_landmarks(rp, cfg, task)
            out.append(replace(o, seconds=o.own_seconds + base))
            continue
        method = "rg2010" if cfg.method == "rg2010-lama" else cfg.method
        t1 = time.perf_counter()
        prev = shared.get(cfg.planner_key)
        rec = recognize(rp, cfg.make_planner(), method, cfg.beta, task, cfg.noise,
                        costs=prev[0].costs if prev else None)
        own = time.perf_counter() - t1
        if prev is None:
            shared[cfg.planner_key] = (rec, own)
        else:
            own += prev[1]  # the planning it would have done alone
        probs = tuple(g.probability for g in rec.goals)
        out.append(Outcome(cfg.method, probs, rec.top, rec.posterior.ranking, rec.embedded.n_observations,
                           rec.skipped, base + own, own, dict(rec.timings), rec))
    return out
