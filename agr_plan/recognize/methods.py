"""The recognition methods behind ``method``, as one registry of
:class:`MethodSpec`.

* ``rg2010``, ``rg2009`` -- Ramírez & Geffner with an optimal planner
  (``planner`` builtin or fast-downward, :mod:`recognizer`);
* ``rg2010-lama`` -- rg2010 on the costs of Fast Downward's LAMA
  (first plan, satisficing): approximate, upper bounds on both costs;
* ``landmarks-gc``, ``landmarks-uniq`` -- Pereira et al.'s goal completion
  and landmark uniqueness (:mod:`landmark_recognizer`): no planner at all;
* ``lp`` -- Santos et al.'s operator counting, one linear program per goal
  solved with HiGHS (:mod:`operator_counting`): no planner either; its
  variants (``constraints``, ``score``, ``tolerance``, ``penalty``) are
  settings of the one entry.

Each entry declares the settings it reads (``beta``, ``threshold``,
``planner``, ...: :class:`~agr_plan.options.Declaration`), whether it needs a
planner, and the callable that scores the goals; the command's choices and
its "applies to ... only" checks read them from here, and
:func:`register_recognition_method` adds a method from a user's code.

A :class:`MethodConfig` is a plain, picklable recipe (it travels to worker
processes and Dask workers); :func:`run_methods` runs several on one problem,
grounding once and planning once per planner setting: rg2009 reuses the
costs c(G, O), c(G, ¬O) rg2010 planned, and alone plans only what decides
c(G, O) = c(G) (:mod:`~agr_plan.recognize.planners`).
Each outcome's ``seconds`` is what the method alone would have taken on
this problem: loading and grounding, plus its own stages, plus planning
even when the costs were shared.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field, replace
from types import MappingProxyType
from typing import Callable, Mapping, Sequence

from agr_plan.errors import OptionError
from agr_plan.options import Declaration
from agr_plan.recognize.landmark_recognizer import LandmarkScores, check_threshold, landmark_scores
from agr_plan.recognize.loader import RecognitionProblem
from agr_plan.recognize.noise import check_noise, match_observations
from agr_plan.recognize.observations import ObservedAction
from agr_plan.recognize.operator_counting import (
    SCORES,
    LPScores,
    check_penalty,
    check_tolerance,
    lp_scores,
    parse_constraints,
)
from agr_plan.recognize.planners import PLANNERS, check_margin, make_planner
from agr_plan.recognize.posterior import COST_NEEDS, check_beta
from agr_plan.recognize.recognizer import Recognition, recognize
from agr_plan.registry import Registry
from agr_plan.task.ground import ground
from agr_plan.task.task import GroundTask

#: the settings a method may read, as :class:`MethodConfig` carries them
#: (the field of the same name), in the order the option checks name them
PARAMETERS: Mapping[str, Declaration] = MappingProxyType({
    "planner": Declaration(name="planner", kind=str, default="builtin", choices=lambda: tuple(PLANNERS),
                           help="the optimal planner of c(G, O) and c(G, not O): builtin A* or fast-downward"),
    "threshold": Declaration(name="threshold", kind=float, default=0.0, check=lambda _, v: check_threshold(v),
                             help="the landmark methods' tolerance: the goals scoring at least the best minus it "
                                  "are recognised (in [0, 1])"),
    "beta": Declaration(name="beta", kind=float, default=1.0, check=lambda _, v: check_beta(v),
                        help="the rationality of P(O | G) = 1 / (1 + exp(beta (c(G, O) - c(G, not O)))) (>= 0)"),
    "margin": Declaration(name="margin", kind=float, default=math.inf, check=lambda _, v: check_margin(v),
                          help="rg2010: a search of c(G, O) stops once every plan is known to cost more than "
                               "c(G) + margin, one of c(G, not O) more than c(G, O) + margin (cost units, >= 0): "
                               "the likelihood is then within exp(-beta margin) of 0 or 1, and the posterior is "
                               "given with its bounds; inf: optimal costs"),
    "constraints": Declaration(name="constraints", kind=str, default="seq,lmcut",
                               check=lambda _, v: parse_constraints(v) and None,
                               help="lp's constraint families, comma-separated: seq (the state equation), "
                                    "lmcut (LM-cut's action landmarks)"),
    "score": Declaration(name="score", kind=str, default="delta", choices=lambda: SCORES,
                         help="lp's score: delta (h with the observations minus h without) or hobs (h with them)"),
    "tolerance": Declaration(name="tolerance", kind=float, default=0.0, check=lambda _, v: check_tolerance(v),
                             help="lp: recognise the goals scoring at most the best plus this (cost units, >= 0)"),
    "penalty": Declaration(name="penalty", kind=float, default=math.inf, check=lambda _, v: check_penalty(v),
                           help="lp: the cost of an unmet observation (soft observation constraints, for noisy "
                                "observations); inf: hard constraints"),
})

#: ``score(rp, config, task, shared) -> (outcome, planned)``: the method's
#: answer on ``rp`` (``seconds`` and ``own_seconds``: its own stages, reading
#: and grounding excluded) and the seconds of planning it reused from
#: ``shared`` (the answers of earlier methods with the same planner key)
Score = Callable[["RecognitionProblem", "MethodConfig", GroundTask, dict], tuple["Outcome", float]]


@dataclass(frozen=True, slots=True, kw_only=True)
class MethodSpec:
    """One recognition method: its name (the ``method`` value), a
    description with its source, the callable that scores the goals
    (:data:`Score`), the settings it reads (names of :data:`PARAMETERS`),
    and whether it ``needs_planner``.  ``fixed_planner``: the planner
    settings a method always uses (then ``planner`` does not apply to it;
    ``planner_note`` says why, in the option check's message);
    ``costs``: what its planner's costs are (``optimal``, or upper bounds);
    ``need``: what they must settle (:data:`~agr_plan.recognize.planners.NEEDS`:
    both costs, or only whether c(G, O) = c(G))."""

    name: str
    description: str
    score: Score
    parameters: tuple[str, ...] = ()
    needs_planner: bool = False
    fixed_planner: Mapping[str, object] | None = None
    costs: str = "optimal"
    need: str = "exact"
    planner_note: str = ""

    def takes(self, parameter: str) -> bool:
        """Whether the method reads the setting ``parameter``."""
        return parameter in self.parameters

    @property
    def declarations(self) -> dict[str, Declaration]:
        """The declarations of the settings it reads."""
        return {p: PARAMETERS[p] for p in self.parameters}


def _ranking(scores: Sequence[float]) -> tuple[int, ...]:
    return tuple(sorted(range(len(scores)), key=lambda k: (-scores[k], k)))


def _score_landmarks(rp: RecognitionProblem, config: "MethodConfig", task: GroundTask,
                     shared: dict) -> tuple["Outcome", float]:
    t0 = time.perf_counter()
    matched = match_observations(task, rp.observations, config.noise)
    sc = landmark_scores(task, rp.problem.goals, matched.operators, config.method, config.threshold)
    dt = time.perf_counter() - t0
    return Outcome(config.method, sc.scores, sc.top, _ranking(sc.scores), len(matched.kept), matched.skipped, dt,
                   dt, {"landmarks": dt}, sc), 0.0


def _score_lp(rp: RecognitionProblem, config: "MethodConfig", task: GroundTask,
              shared: dict) -> tuple["Outcome", float]:
    t0 = time.perf_counter()
    matched = match_observations(task, rp.observations, config.noise)
    sc = lp_scores(task, matched.operators, constraints=parse_constraints(config.constraints), score=config.score,
                   tolerance=config.tolerance, penalty=config.penalty)
    dt = time.perf_counter() - t0
    return Outcome(config.method, sc.scores, sc.top, sc.ranking, len(matched.kept), matched.skipped, dt, dt,
                   {"lp": dt}, sc), 0.0


def ramirez_geffner(likelihood: str) -> Score:
    """The score of Ramírez & Geffner's posterior with the likelihood
    ``likelihood`` (``rg2010`` or ``rg2009``,
    :data:`~agr_plan.recognize.posterior.LIKELIHOODS`) on the costs of the
    config's planner; methods with the same planner key share the costs,
    and a method needing only compatibility (rg2009) also reuses exact
    costs planned for another (when none is a stopped search's bound)."""
    def score(rp: RecognitionProblem, config: "MethodConfig", task: GroundTask,
              shared: dict) -> tuple["Outcome", float]:
        t1 = time.perf_counter()
        # another need's costs only when all are optimal: some of rg2010's
        # may be lower bounds of stopped searches, which rg2009's own
        # planning, stopping at c(G), might settle
        prev = next((shared[k] for k in config.cost_keys if k in shared
                     and (k == config.planner_key or all(c.exact for c in shared[k][0].costs))), None)
        rec = recognize(rp, config.make_planner(), likelihood, config.beta, task, config.noise,
                        costs=prev[0].costs if prev else None)
        own = time.perf_counter() - t1
        if prev is None:
            shared[config.planner_key] = (rec, own)
        probs = tuple(g.probability for g in rec.goals)
        return Outcome(config.method, probs, rec.top, rec.posterior.ranking, rec.embedded.n_observations,
                       rec.skipped, own, own, dict(rec.timings), rec), prev[1] if prev else 0.0
    return score


_LAMA = MappingProxyType({"planner": "fast-downward", "search": "lama-first"})
_BUILTIN = (
    MethodSpec(name="rg2010", score=ramirez_geffner("rg2010"), parameters=("planner", "beta", "margin"),
               needs_planner=True,
               description="Ramírez & Geffner (2010): P(O | G) from the cost difference c(G, O) - c(G, ¬O), "
                           "optimal costs"),
    MethodSpec(name="rg2009", score=ramirez_geffner("rg2009"), parameters=("planner",), needs_planner=True,
               need=COST_NEEDS["rg2009"],
               description="Ramírez & Geffner (2009): the goals with an optimal plan compatible with O, "
                           "optimal costs"),
    MethodSpec(name="landmarks-gc", score=_score_landmarks, parameters=("threshold",),
               planner_note="the landmark methods run no planner",
               description="Pereira, Oren & Meneguzzi's goal completion over fact landmarks of the relaxed "
                           "planning graph (no planner)"),
    MethodSpec(name="landmarks-uniq", score=_score_landmarks, parameters=("threshold",),
               planner_note="the landmark methods run no planner",
               description="Pereira, Oren & Meneguzzi's landmark uniqueness over fact landmarks of the relaxed "
                           "planning graph (no planner)"),
    MethodSpec(name="lp", score=_score_lp, parameters=("constraints", "score", "tolerance", "penalty"),
               planner_note="lp solves linear programs, no planner",
               description="Santos, Meneguzzi, Pereira & Pereira (2021): operator counting, an LP per goal "
                           "(state equation, LM-cut landmarks, observation constraints) solved with HiGHS; "
                           "the goals whose cost the observations raise least (no planner)"),
    MethodSpec(name="rg2010-lama", score=ramirez_geffner("rg2010"), parameters=("beta",), needs_planner=True,
               fixed_planner=_LAMA, costs="LAMA's first plans: upper bounds",
               planner_note="rg2010-lama always runs Fast Downward",
               description="rg2010 on the costs of Fast Downward's LAMA (first plan: upper bounds, approximate)"),
)
#: the registered methods by name, in registration order (the built-ins
#: first); extend it with :func:`register_recognition_method`
RECOGNITION_METHODS: Registry[MethodSpec] = Registry("method", "method", _BUILTIN)
#: the built-in methods' names (:func:`method_names` also lists the registered ones)
METHODS = tuple(RECOGNITION_METHODS)

def method_names() -> tuple[str, ...]:
    """The registered methods' names, in registry order."""
    return RECOGNITION_METHODS.names()


def method_spec(name: str) -> MethodSpec:
    """The registered method ``name``; an unknown one raises
    :class:`OptionError` (parameter ``method``) listing the known ones."""
    return RECOGNITION_METHODS.spec(name)


def methods_taking(parameter: str) -> tuple[str, ...]:
    """The registered methods that read the setting ``parameter``."""
    return tuple(m.name for m in RECOGNITION_METHODS.values() if m.takes(parameter))


def register_recognition_method(name: str, score: Score, *, parameters: Sequence[str] = (),
                                needs_planner: bool = False, description: str = "",
                                replace: bool = False) -> MethodSpec:
    """Register the method ``name`` scored by ``score`` (see :data:`Score`;
    :func:`ramirez_geffner` builds the planning methods' scores) and return
    its spec.  ``parameters``: the settings it reads, among
    :data:`PARAMETERS`; ``needs_planner``: it calls ``config.make_planner()``.
    A name that exists is refused unless ``replace`` (never a built-in)."""
    RECOGNITION_METHODS.check_name(name, replace=replace)
    if not callable(score):
        raise OptionError(f"of method {name!r} must be callable, got {score!r}", parameter="score")
    unknown = [p for p in parameters if p not in PARAMETERS]
    if unknown:
        raise OptionError(f"of method {name!r}: unknown setting(s) {', '.join(map(repr, unknown))} "
                          f"(the settings: {', '.join(PARAMETERS)})", parameter="parameters")
    spec = MethodSpec(name=name, description=str(description) or "(user method)", score=score,
                      parameters=tuple(dict.fromkeys(parameters)), needs_planner=bool(needs_planner),
                      planner_note="" if "planner" in parameters else f"{name} runs no configurable planner")
    return RECOGNITION_METHODS.add(spec, replace=replace)


def unregister_recognition_method(name: str) -> None:
    """Remove the user method ``name`` (for tests); a built-in is refused."""
    RECOGNITION_METHODS.remove(name)


@dataclass(frozen=True, slots=True, kw_only=True)
class MethodConfig:
    """One method with its settings.  The settings of :data:`PARAMETERS`
    (``beta``, rg2010's ``margin``, ``threshold``, ``planner``, lp's
    ``constraints``, ``score``, ``tolerance`` and ``penalty``) apply to the
    methods that declare them (rg2010-lama always runs Fast Downward's
    LAMA, the landmark methods and lp no planner)."""

    method: str = "rg2010"
    beta: float = 1.0
    margin: float = math.inf
    threshold: float = 0.0
    planner: str = "builtin"
    constraints: str = "seq,lmcut"
    score: str = "delta"
    tolerance: float = 0.0
    penalty: float = math.inf
    heuristic: str = "lmcut"
    max_nodes: int = 200_000
    time_limit: float | None = None
    jobs: int = 1
    noise: str = "fail"

    @property
    def spec(self) -> MethodSpec:
        return method_spec(self.method)

    def check(self) -> None:
        spec = self.spec
        for d in PARAMETERS.values():
            d.validate(getattr(self, d.name))
        check_noise(self.noise)
        if spec.needs_planner:
            self.make_planner()  # checks the planner's settings, and that Fast Downward is installed

    @property
    def uses_planner(self) -> bool:
        return self.spec.needs_planner

    @property
    def planner_key(self) -> tuple:
        """What determines the planner's costs (methods with the same key
        share them); its last entry is the spec's ``need``."""
        fixed = self.spec.fixed_planner
        if fixed is not None:
            return (fixed["planner"], fixed.get("search"), self.time_limit, self.noise, self.spec.need)
        return (self.planner, self.heuristic, self.max_nodes, self.time_limit, self.noise, self.planner_margin,
                self.spec.need)

    @property
    def planner_margin(self) -> float:
        """The margin its planner's costs are planned to (inf for a method
        that does not read ``margin``)."""
        return self.margin if self.spec.takes("margin") else math.inf

    @property
    def cost_keys(self) -> tuple[tuple, ...]:
        """The planner keys whose costs this method can use: its own, and
        the exact costs of the same planner when it needs less."""
        own = self.planner_key
        return (own,) if self.spec.need == "exact" else (own, own[:-1] + ("exact",))

    def make_planner(self):
        fixed = self.spec.fixed_planner
        if fixed is not None:
            return make_planner(str(fixed["planner"]), time_limit=self.time_limit, jobs=self.jobs,
                                need=self.spec.need, **{k: v for k, v in fixed.items() if k != "planner"})
        return make_planner(self.planner, heuristic=self.heuristic, max_nodes=self.max_nodes,
                            time_limit=self.time_limit, jobs=self.jobs, need=self.spec.need,
                            margin=self.planner_margin)

    @property
    def label(self) -> str:
        """The method with what matters about its settings, for tables: the
        planner of a planning method (and rg2010's margin, when finite),
        lp's settings that are not the defaults."""
        if self.spec.takes("planner"):
            margin = f", margin {self.planner_margin:g}" if self.planner_margin != math.inf else ""
            return f"{self.method} ({self.planner}{margin})"
        if self.method == "lp":
            changed = [f"{p} {getattr(self, p):g}" if isinstance(getattr(self, p), float) else
                       f"{p} {getattr(self, p)}" for p in self.spec.parameters
                       if getattr(self, p) != PARAMETERS[p].default]
            return f"lp ({', '.join(changed)})" if changed else "lp"
        return self.method


def parse_methods(text: str) -> tuple[str, ...]:
    """``rg2010,landmarks-gc`` -> the names, checked; ``all`` -> every method."""
    known = method_names()
    if text.strip() == "all":
        return known
    names = tuple(dict.fromkeys(m.strip() for m in text.split(",") if m.strip()))
    bad = [m for m in names if m not in known]
    if bad or not names:
        raise OptionError(f"unknown method(s) {', '.join(bad) or '(none given)'}; "
                          f"choose from {', '.join(known)} (comma-separated) or all", parameter="method")
    return names


def check_applicable(methods: Sequence[str], given: Sequence[str]) -> None:
    """Raise :class:`OptionError` for the first setting in ``given`` (names
    of :data:`PARAMETERS`) that none of ``methods`` reads, naming the
    methods that do (and, for ``planner``, why the others do not)."""
    specs = [method_spec(m) for m in methods]
    for name in PARAMETERS:
        if name not in given or any(s.takes(name) for s in specs):
            continue
        notes = ""
        if name == "planner":
            why = tuple(dict.fromkeys(s.planner_note for s in specs if s.planner_note))
            notes = f" ({'; '.join(why)})" if why else ""
        raise OptionError(f"applies to {' and '.join(methods_taking(name))} only{notes}", parameter=name)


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
    detail: Recognition | LandmarkScores | LPScores | None = None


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
        o, reused = cfg.spec.score(rp, cfg, task, shared)
        out.append(replace(o, seconds=base + o.own_seconds + reused, own_seconds=o.own_seconds + reused))
    return out
