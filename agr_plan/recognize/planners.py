"""Optimal planners for c(G, O) and c(G, ¬O).

A planner takes the :class:`~agr_plan.recognize.embed.EmbeddedTask` and the
goal conditions and returns, per goal, the costs of G+O and G+¬O (``inf``
when no plan exists).  The registry :data:`PLANNERS` is shown as the
``--planner`` choices:

* ``builtin`` -- A* on the compact task.  G+O uses the heuristic (LM-cut by
  default, h^max on request) on the compiled task itself, so the observations
  still to be explained are costed; G+¬O uses it on the original task (the
  chain only restricts plans, so that is admissible), except in states that
  have matched o_1..o_{n-1}: those can never apply o_n's operator again, so
  the heuristic there is the original task's without it (which recognises
  the states from which G needs o_n as dead ends).  Cached per state.
* ``fast-downward`` -- the Fast Downward binary shipped by the PyPI package
  ``up-fast-downward``, run as a subprocess (``astar(lmcut())``, or
  ``astar(hmax())`` when the task has conditional effects) on PDDL written by
  :mod:`agr_plan.recognize.pddl_writer`.  Every plan it returns is replayed in
  the compact task and its cost checked.  With ``search="lama-first"`` it runs
  LAMA's first iteration instead (satisficing: the costs are upper bounds, so
  R&G becomes approximate).  Every call runs in its own process group and is
  killed with it on a timeout, an error or a signal (:mod:`agr_plan.procs`).

Both run the same staged calls (:func:`plan_costs`), which use that every
plan embeds O or does not, so c(G) = min(c(G, O), c(G, ¬O)):

1. c(G) on the task without the chain (the easiest of the three searches);
2. c(G, O), unless the optimal plan step 1 found, or a reordering of it,
   embeds O: then c(G, O) = c(G) (:mod:`~agr_plan.recognize.reorder`);
3. c(G, ¬O) only when c(G, O) = c(G): when c(G, O) > c(G), the optimal
   plans do not embed O and c(G, ¬O) = c(G) without a search.  The costly
   search of c(G, ¬O) (the compiled task forbids O as a subsequence) is
   then made only for the goals whose optimal plans can embed O, usually
   the true goal alone -- and not even for those when one of the optimal
   plans found in steps 1 and 2, or a reordering of it, does not embed O
   (then c(G, ¬O) = c(G)), nor where the delete relaxation proves that
   every plan of G embeds O (then c(G, ¬O) = inf;
   :mod:`~agr_plan.recognize.forced`).

``need`` says what the costs are for (:data:`NEEDS`).  ``exact``: both
costs optimal (rg2010's likelihood reads their difference).
``compatibility``: only whether c(G, O) = c(G) (rg2009).  Then step 2 is
skipped when the admissible heuristic of G+O at the initial state already
exceeds c(G) (c(G, O) is reported as that lower bound), the builtin A*
stops as soon as every plan of G+O is known to cost more than c(G) (its
proven lower bound is reported), and so does Fast Downward's: its own
``bound`` prunes on g, not f, so instead its A* is killed at the first
progress line ``f = F`` with F > c(G) -- A* reports F when it first expands
a node of that f, the smallest on its open list, so F is a proven lower
bound on the optimal cost --, and step
3 is skipped (c(G, ¬O) >= c(G) is reported as the lower bound c(G)).
:class:`GoalCosts` says which values are lower bounds; the rg2009
posterior is the same as on optimal costs.

A call of G+O or G+¬O stopped by its budget (time or node limit, Fast
Downward's memory) answers with the proven lower bound its A* had reached
-- the smallest f on the builtin A*'s open list, the last f-layer Fast
Downward reported -- instead of failing (:func:`bounded_answer`); the
posterior then ranks with likelihood bounds, its top set every goal that
may be the most probable (:mod:`~agr_plan.recognize.posterior`).  A c(G)
call stopped so still fails: the staging reads c(G) as exact.

Shortcuts (the same for both): a goal that is false in every reachable state
costs ``inf`` both ways; an empty O is embedded in every plan, so c(G, O) =
c(G) and c(G, ¬O) = inf; an observation that is no ground operator of the
task cannot be embedded, so c(G, O) = inf and c(G, ¬O) = c(G).
"""

from __future__ import annotations

import importlib.util
import math
import os
import re
import sys
import tempfile
import time
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable, Sequence

from agr_plan import procs
from agr_plan.errors import OptionError, SearchError
from agr_plan.recognize.astar import SearchBudgetError, Successors, astar
from agr_plan.recognize.embed import EmbeddedTask
from agr_plan.recognize.forced import every_plan_embeds
from agr_plan.recognize.heuristics import HEURISTICS, make_heuristic
from agr_plan.recognize.pddl_writer import GOAL_ACTION, write_pddl
from agr_plan.recognize.reorder import reordered
from agr_plan.recognize.sas_writer import write_sas
from agr_plan.task.task import Condition, Operator

INF = math.inf
EPS = 1e-6
#: what a planner's costs must settle (module docstring)
NEEDS = ("exact", "compatibility")


def check_need(need: str) -> None:
    if need not in NEEDS:
        raise OptionError(f"must be one of {', '.join(NEEDS)}, got {need!r}", parameter="need")


@dataclass(frozen=True, slots=True)
class GoalCosts:
    """c(G, O) and c(G, ¬O) of one goal; ``with_exact`` / ``without_exact``
    False: that value is a proven lower bound, not the optimum (need
    ``compatibility``, module docstring).  ``expanded``: the builtin A*'s
    expansions over the goal's searches; ``seconds``: their time."""

    cost_with: float
    cost_without: float
    expanded: int = 0
    seconds: float = 0.0
    with_exact: bool = True
    without_exact: bool = True

    @property
    def exact(self) -> bool:
        """Both costs are optimal."""
        return self.with_exact and self.without_exact


#: the searches of :func:`plan_costs`: c(G) on the task without the chain,
#: c(G, O), c(G, ¬O)
KINDS = ("plain", "with", "without")


@dataclass(frozen=True, slots=True)
class Call:
    """One planner call: goal ``goal`` (its index), the search ``kind``
    (:data:`KINDS`); ``bound``: only plans costing at most this matter
    (need ``compatibility``; inf: the optimum is wanted)."""

    goal: int
    kind: str
    bound: float = INF


@dataclass(frozen=True, slots=True)
class Answer:
    """A call's result: the optimal cost, or (not ``exact``) a proven lower
    bound above the call's ``bound``."""

    cost: float
    exact: bool = True
    expanded: int = 0
    seconds: float = 0.0
    #: an optimal plan found (``exact`` answers of a search that returns one),
    #: as target operators (:func:`target_plan`): a certificate
    #: for the other cost (:mod:`~agr_plan.recognize.reorder`)
    plan: tuple[int, ...] | None = None


def check_margin(margin: float) -> None:
    if not (isinstance(margin, (int, float)) and margin >= 0):  # NaN fails the comparison too
        raise OptionError(f"must be a non-negative number of cost units (inf: optimal costs), got {margin}",
                          parameter="margin")


def plan_costs(etask: EmbeddedTask, goals: Sequence[Condition], need: str,
               run: Callable[[list[Call]], list[Answer]],
               lower_bound: Callable[[int], float], margin: float = INF) -> list[GoalCosts]:
    """Every goal's :class:`GoalCosts` by the staged calls of the module
    docstring; ``run`` answers a batch of calls (in order), ``lower_bound``
    gives an admissible estimate of c(G, O) from the initial state for
    goal ``k`` (read with need ``compatibility`` only).  ``margin`` (need
    ``exact``): c(G, O) is wanted only up to c(G) + margin and c(G, ¬O) up
    to c(G, O) + margin -- a search that proves every plan dearer stops,
    its proven lower bound the answer (inf: the optimum always)."""
    check_need(need)
    check_margin(margin)
    stats = [[0, 0.0] for _ in goals]

    def batch(calls: list[Call]) -> dict[int, Answer]:
        answers = run(calls) if calls else []
        for c, a in zip(calls, answers):
            stats[c.goal][0] += a.expanded
            stats[c.goal][1] += a.seconds
        return {c.goal: a for c, a in zip(calls, answers)}

    live = [k for k, g in enumerate(goals) if not g.is_false]
    plain_answers = batch([Call(k, "plain") for k in live])
    plain = {k: a.cost for k, a in plain_answers.items()}
    reached = [k for k in live if plain[k] < INF]
    embeddable = etask.n_observations > 0 and not etask.unmatched
    ops, init, observed = etask.task.target_operators, etask.task.init, etask.observed

    def certified(plans: Sequence[tuple[int, ...] | None], embedding: bool) -> bool:
        """Whether one of the optimal plans of G, reordered, embeds O
        (``embedding``) or does not (:mod:`~agr_plan.recognize.reorder`)."""
        return any(p is not None and reordered(ops, init, p, observed, embedding) is not None for p in plans)

    with_: dict[int, Answer] = {}
    if embeddable:
        todo = []
        for k in reached:
            if certified([plain_answers[k].plan], True):
                with_[k] = Answer(plain[k])  # c(G, O) = c(G) without a search
                continue
            if need == "compatibility":
                lb = lower_bound(k)
                if lb > plain[k] + EPS:
                    with_[k] = Answer(lb, exact=False)
                    continue
                todo.append(Call(k, "with", plain[k]))
            else:
                todo.append(Call(k, "with", plain[k] + margin))
        with_.update(batch(todo))
    ties = [k for k in reached if embeddable and with_[k].exact and with_[k].cost <= plain[k] + EPS]
    without: dict[int, Answer] = {}
    if need == "exact" and ties:
        forced = every_plan_embeds(etask)
        for k in ties:
            if certified([plain_answers[k].plan, with_[k].plan], False):
                without[k] = Answer(plain[k])  # c(G, ¬O) = c(G) without a search
            elif forced(goals[k]):
                without[k] = Answer(INF)  # no plan of G avoids O (forced.py)
        without.update(batch([Call(k, "without", with_[k].cost + margin) for k in ties if k not in without]))
    out = []
    for k in range(len(goals)):
        n, secs = int(stats[k][0]), stats[k][1]
        if k not in plain or plain[k] == INF:
            out.append(GoalCosts(INF, INF, n, secs))
        elif etask.n_observations == 0:
            out.append(GoalCosts(plain[k], INF, n, secs))
        elif not embeddable:
            out.append(GoalCosts(INF, plain[k], n, secs))
        elif k not in ties:
            # c(G, O) >= c(G): a lower bound from a stopped search is raised
            # to it; c(G, ¬O) = c(G) unless c(G, O) may equal c(G) (bounded_answer)
            a = with_[k]
            cost = a.cost if a.exact else max(a.cost, plain[k])
            out.append(GoalCosts(cost, plain[k], n, secs, with_exact=a.exact,
                                 without_exact=a.exact or cost > plain[k] + EPS))
        elif k in without:
            b = without[k]
            out.append(GoalCosts(with_[k].cost, b.cost if b.exact else max(b.cost, plain[k]), n, secs,
                                 without_exact=b.exact))
        else:  # need compatibility: c(G, ¬O) >= c(G) is all that is known
            out.append(GoalCosts(with_[k].cost, plain[k], n, secs, without_exact=False))
    return out


def search_task(etask: EmbeddedTask, g: Condition, kind: str) -> tuple[Sequence[str], int, Condition]:
    """The atoms, initial state and goal of the search ``kind`` for goal
    ``g``: the original task for ``plain``, the compiled one otherwise."""
    if kind == "plain":
        return etask.task.atoms, etask.task.init, g
    return etask.atoms, etask.init, etask.goal_with(g) if kind == "with" else g


def search_operators(etask: EmbeddedTask, kind: str) -> list[Operator]:
    """The operators of the search ``kind`` (:func:`search_task`)."""
    if kind == "plain":
        return list(etask.task.target_operators)
    return [etask.operators[i] for i in etask.operator_set(kind == "with")]


def target_plan(etask: EmbeddedTask, kind: str, plan: Sequence[int]) -> tuple[int, ...]:
    """A plan over :func:`search_operators` of ``kind`` as target operators."""
    if kind == "plain":
        return tuple(plan)
    ids = etask.operator_set(kind == "with")
    return tuple(etask.origin[ids[j]] for j in plan)


def _what(etask: EmbeddedTask, goal_name: str, kind: str) -> str:
    if kind == "plain":
        return f"G for goal {goal_name} (no observations embedded)"
    return f"G{'+' if kind == 'with' else '+not-'}O for goal {goal_name} ({etask.n_observations} observations)"


@dataclass
class BuiltinPlanner:
    """A* with an admissible heuristic (module docstring)."""

    heuristic: str = "lmcut"
    max_nodes: int = 200_000
    time_limit: float | None = None
    need: str = "exact"
    margin: float = INF  # plan_costs' margin
    used_heuristics: set[str] = field(default_factory=set)
    name: str = "builtin"

    def __post_init__(self) -> None:
        check_need(self.need)
        check_margin(self.margin)
        if self.heuristic not in HEURISTICS:
            raise OptionError(f"must be one of {', '.join(HEURISTICS)}, got {self.heuristic!r}",
                              parameter="heuristic")

    @property
    def exact(self) -> bool:
        """The costs are optimal (lower bounds where need ``compatibility``
        says so)."""
        return True

    def costs(self, etask: EmbeddedTask, goals: Sequence[Condition], names: Sequence[str]) -> list[GoalCosts]:
        op_sets = {kind: search_operators(etask, kind) for kind in KINDS}
        succ = {kind: Successors(ops) for kind, ops in op_sets.items()}
        made: dict[tuple[str, int], tuple] = {}  # (kind, goal) -> (heuristic, name): lower_bound's is reused

        def heuristic(kind: str, k: int):
            if (kind, k) not in made:
                if kind == "without":
                    made[(kind, k)] = self._without_heuristic(etask, goals[k])
                else:
                    atoms, _, goal = search_task(etask, goals[k], kind)
                    made[(kind, k)] = make_heuristic(self.heuristic, len(atoms), op_sets[kind], goal)
            return made[(kind, k)]

        def run(calls: list[Call]) -> list[Answer]:
            out = []
            for c in calls:
                h, used = heuristic(c.kind, c.goal)
                self.used_heuristics.add(used)
                _, init, goal = search_task(etask, goals[c.goal], c.kind)
                try:
                    r = astar(init, op_sets[c.kind], goal, h, self.max_nodes, _what(etask, names[c.goal], c.kind),
                              succ[c.kind], self.time_limit, c.bound)
                except SearchBudgetError as e:
                    out.append(bounded_answer(c, e))
                    continue
                plan = None if r.plan is None else target_plan(etask, c.kind, r.plan)
                out.append(Answer(r.cost, r.exact, r.expanded, r.seconds, plan))
            return out

        def lower_bound(k: int) -> float:
            h, used = heuristic("with", k)
            self.used_heuristics.add(used)
            return h(etask.init)

        return plan_costs(etask, goals, self.need, run, lower_bound, self.margin)

    def _without_heuristic(self, etask: EmbeddedTask, g: Condition):
        """The heuristic of G+¬O, on original states: the original task's for
        states that have matched fewer than n-1 observations; for states
        that have matched n-1, the original task *without the operator of
        o_n* (which such a plan can never apply again), so that states from
        which G needs o_n are recognised as dead ends.  Cached per state."""
        task = etask.task
        n = etask.n_observations
        plain, used = make_heuristic(self.heuristic, len(task.atoms), task.target_operators, g)
        last = etask.last_operator
        if last is None:
            last_h = plain
        else:
            ops = [op for j, op in enumerate(task.target_operators) if j != last]
            last_h, used2 = make_heuristic(self.heuristic, len(task.atoms), ops, g)
            used = used if used == used2 else "hmax"
        base = etask.base_mask
        flag = 1 << etask.chain[n - 1] if n else 0
        cache: dict[int, float] = {}
        cache_last: dict[int, float] = {}

        def h(s: int) -> float:
            x = s & base
            if s & flag:
                v = cache_last.get(x)
                if v is None:
                    v = cache_last[x] = last_h(x)
            else:
                v = cache.get(x)
                if v is None:
                    v = cache[x] = plain(x)
            return v
        return h, used


# --------------------------------------------------------------------- Fast Downward

FD_PACKAGE = "up-fast-downward"
_COST = re.compile(r";\s*cost\s*=\s*([0-9.eE+-]+)")
#: A*'s progress line as the search prints it, e.g. ``[t=0.03s, 10812 KB] f = 15, 1 evaluated, 0 expanded``
_F_LAYER = re.compile(r"^(?:\[[^\]]*\]\s*)?f = (\d+)\b")
_UNSOLVABLE = (10, 11, 12)  # translator or search proved the task unsolvable / no plan with a complete search
_OUT_OF_BUDGET = (21, 22, 23, 24, 20,
                  256 - 24,  # the driver's code for a translator killed by SIGXCPU (its share of the time limit)
                  -24, -9)  # the search binary run alone, killed at its CPU limit (SIGXCPU, then SIGKILL)


def fast_downward_script() -> Path:
    """The driver script ``fast-downward.py`` inside the installed
    ``up-fast-downward`` package (found without importing it)."""
    try:
        spec = importlib.util.find_spec("up_fast_downward")
    except (ImportError, ValueError):
        spec = None
    locations = list(spec.submodule_search_locations or ()) if spec is not None else []
    for loc in locations:
        script = Path(loc) / "downward" / "fast-downward.py"
        if script.is_file():
            return script
    if spec is None:
        raise OptionError(f"fast-downward needs the Python package {FD_PACKAGE!r}, which is not "
                          f"installed: pip install {FD_PACKAGE} (or use `planner` builtin)", parameter="planner")
    raise OptionError(f"the {FD_PACKAGE} package at {', '.join(locations)} has no downward/fast-downward.py; "
                      f"reinstall it (pip install --force-reinstall {FD_PACKAGE})")


#: Fast Downward searches by name: ``optimal`` is A* with LM-cut (h^max with
#: conditional effects), costs exact; ``lama-first`` is the first plan of
#: LAMA (lazy greedy search with h^FF and the landmark-sum heuristic), costs
#: upper bounds: an approximate R&G (``--method rg2010-lama``)
FD_SEARCHES = ("optimal", "lama-first")


@dataclass
class FastDownwardPlanner:
    """Fast Downward as a subprocess (module docstring); ``jobs`` calls run
    in parallel.  Each call runs in its own process group
    (:func:`agr_plan.procs.run`), killed with everything the driver started
    when it runs ``kill_after`` seconds of wall time (default: ``time_limit``
    plus 30; ``time_limit`` itself counts CPU time: the driver's
    ``--overall-time-limit``, or the CPU-time limit of the search binary
    run alone) or when agr-plan is interrupted or terminated.  A plain
    STRIPS task (every R&G compilation of a STRIPS domain) is written in
    SAS+ (:mod:`~agr_plan.recognize.sas_writer`) and given to the search
    binary directly; any other, and LAMA's runs, go through the driver and
    its translator."""

    jobs: int = 1
    time_limit: float | None = None
    search: str = "optimal"
    need: str = "exact"
    margin: float = INF  # plan_costs' margin
    kill_after: float | None = None
    name: str = "fast-downward"
    calls_made: int = 0
    script: Path = field(default_factory=fast_downward_script)
    #: the search binary the driver runs (None: not found, every call goes
    #: through the driver); the SAS+ tasks of sas_writer are given to it directly
    search_binary: Path | None = None

    def __post_init__(self) -> None:
        check_need(self.need)
        check_margin(self.margin)
        if self.search not in FD_SEARCHES:
            raise OptionError(f"fast-downward search must be one of {', '.join(FD_SEARCHES)}, got {self.search!r}")
        if self.search_binary is None:
            found = self.script.parent / "builds" / "release" / "bin" / "downward"
            self.search_binary = found if found.is_file() else None

    @property
    def exact(self) -> bool:
        """Whether the costs are optimal (else upper bounds)."""
        return self.search == "optimal"

    @property
    def _wall_limit(self) -> float | None:
        if self.kill_after is not None:
            return self.kill_after
        return None if self.time_limit is None else self.time_limit + 30

    def costs(self, etask: EmbeddedTask, goals: Sequence[Condition], names: Sequence[str]) -> list[GoalCosts]:
        if self.search == "lama-first":
            if self.need != "exact":
                raise OptionError("LAMA's costs are upper bounds: they cannot settle compatibility", parameter="need")
            search = ["--alias", "lama-first"]
        else:
            search = ["--search-options", "--search",
                      "astar(hmax())" if etask.has_conditional_effects else "astar(lmcut())"]
        with tempfile.TemporaryDirectory(prefix="agr-fd-") as tmp:
            def one(i_call: tuple[int, Call]) -> Answer:
                i, c = i_call
                t0 = time.perf_counter()
                try:
                    a = self._solve(etask, goals[c.goal], c, Path(tmp) / f"call{self.calls_made + i}", search,
                                    _what(etask, names[c.goal], c.kind))
                except SearchBudgetError as e:
                    a = bounded_answer(c, e)
                return Answer(a.cost, a.exact, 0, time.perf_counter() - t0, a.plan)

            def run(calls: list[Call]) -> list[Answer]:
                jobs = max(1, min(self.jobs, len(calls)))
                if jobs == 1:
                    results = [one(x) for x in enumerate(calls)]
                else:
                    pool = ThreadPoolExecutor(jobs)
                    try:
                        results = list(pool.map(one, enumerate(calls)))
                    except BaseException:
                        procs.kill_all()  # the other threads' calls: their waits return at once
                        raise
                    finally:
                        pool.shutdown(wait=True, cancel_futures=True)
                self.calls_made += len(calls)
                return results

            def lower_bound(k: int) -> float:
                goal = etask.goal_with(goals[k])
                h, _ = make_heuristic("lmcut", len(etask.atoms), etask.operators, goal)
                return h(etask.init)

            return plan_costs(etask, goals, self.need, run, lower_bound, self.margin)

    def _solve(self, etask: EmbeddedTask, g: Condition, call: Call, workdir: Path, search: list[str],
               what: str) -> Answer:
        atoms, init, goal = search_task(etask, g, call.kind)
        ops = search_operators(etask, call.kind)
        if goal.is_false:
            return Answer(INF)
        workdir.mkdir(parents=True)
        env = {k: v for k, v in os.environ.items() if k != "PYTHONPATH"}
        stop = None if call.bound == INF or search[0] == "--alias" else _f_above(call.bound)
        sas = write_sas(atoms, init, ops, goal) if search[0] != "--alias" else None
        if sas is not None and sas.decided is not None:
            return Answer(0.0 if sas.decided else INF)
        if sas is not None and self.search_binary is not None:
            # the ground task as the translator would write it: the search binary alone (sas_writer)
            (workdir / "output.sas").write_text(sas.text)
            actions = sas.actions
            cmd = [str(self.search_binary), "--search", search[-1], "--internal-plan-file", "plan"]
            limit = None if self.time_limit is None else max(1, math.ceil(self.time_limit))
            try:
                proc = procs.run(cmd, cwd=workdir, env=env, timeout=self._wall_limit,
                                 stdin=workdir / "output.sas", cpu_limit=limit, stop_when=stop)
            except OSError as e:
                raise SearchError(f"cannot run fast-downward's search ({self.search_binary}): {e.strerror}") from None
        else:
            written = write_pddl(atoms, init, ops, goal)
            actions = written.actions
            (workdir / "domain.pddl").write_text(written.domain)
            (workdir / "problem.pddl").write_text(written.problem)
            cmd = [sys.executable, str(self.script)]
            if search[0] == "--alias":
                cmd += search
            if self.time_limit is not None:
                cmd += ["--overall-time-limit", f"{max(1, math.ceil(self.time_limit))}s"]
            # the task is written ground, with one 0-ary predicate per atom: the
            # translator's invariant synthesis (mutex groups, which LM-cut does not
            # use) would take seconds on it, so it is switched off
            cmd += ["--plan-file", "plan", "domain.pddl", "problem.pddl",
                    "--translate-options", "--invariant-generation-max-candidates", "0"]
            if search[0] != "--alias":
                cmd += search
            try:
                proc = procs.run(cmd, cwd=workdir, env=env, timeout=self._wall_limit, stop_when=stop)
            except OSError as e:
                raise SearchError(f"cannot run fast-downward ({self.script}): {e.strerror}") from None
        if proc.stopped_at is not None:  # every plan costs more than the call's bound
            return Answer(_f_of(proc.stopped_at), exact=False)
        lower = None if search[0] == "--alias" else _last_f_layer(proc.stdout)  # A* only: LAMA's are no bounds
        if proc.timed_out:
            raise SearchBudgetError(f"fast-downward killed after {self._wall_limit:g} s of wall time on {what}",
                                    lower=lower)
        if proc.returncode in _UNSOLVABLE:
            return Answer(INF)
        if proc.returncode in _OUT_OF_BUDGET:
            raise SearchBudgetError(f"fast-downward stopped by its time or memory limit (exit code "
                                    f"{proc.returncode}) on {what}", lower=lower)
        if proc.returncode != 0:
            tail = " | ".join(line.strip() for line in (proc.stderr or proc.stdout).strip().splitlines()[-3:])
            raise SearchError(f"fast-downward failed with exit code {proc.returncode} on {what}: {tail}")
        try:
            text = (workdir / "plan").read_text()
        except OSError:
            raise SearchError(f"fast-downward reported success but wrote no plan on {what}") from None
        cost, plan = self._check_plan(init, ops, goal, actions, text, what)
        return Answer(cost, plan=target_plan(etask, call.kind, plan))

    @staticmethod
    def _check_plan(init: int, ops, goal: Condition, actions: dict[str, int], text: str,
                    what: str) -> tuple[float, tuple[int, ...]]:
        """The cost of the plan in ``text`` and its operators (indices into
        ``ops``), replayed from ``init``."""
        state, total, reported, plan = init, 0.0, None, []
        for line in text.splitlines():
            line = line.strip()
            m = _COST.match(line)
            if m:
                reported = float(m.group(1))
                continue
            if not line or line.startswith(";"):
                continue
            name = line.strip("()").split()[0].lower()
            if name == GOAL_ACTION:
                continue
            j = actions.get(name)
            if j is None:
                raise SearchError(f"fast-downward's plan for {what} names an unknown action {line!r}")
            op = ops[j]
            if not op.precondition.holds(state):
                raise SearchError(f"fast-downward's plan for {what} applies {op.name} where it is not applicable")
            state = op.apply(state)
            total += op.cost
            plan.append(j)
        if not goal.holds(state):
            raise SearchError(f"fast-downward's plan for {what} does not reach the goal")
        if reported is not None and abs(reported - total) > EPS:
            raise SearchError(f"fast-downward reports cost {reported:g} for {what} but its plan costs {total:g}")
        return total, tuple(plan)


def _f_of(line: str) -> float | None:
    """The f of an A* progress line (:data:`_F_LAYER`), None for other lines."""
    m = _F_LAYER.match(line)
    return None if m is None else float(m.group(1))


def _last_f_layer(stdout: str) -> float | None:
    """The last f-layer A* reported: a proven lower bound on the optimal
    cost when it stopped (module docstring); None if none."""
    layers = [f for f in map(_f_of, stdout.splitlines()) if f is not None]
    return layers[-1] if layers else None


def bounded_answer(call: Call, error: SearchBudgetError) -> Answer:
    """A c(G, O) or c(G, ¬O) call stopped by its budget, as the proven lower
    bound its A* had reached (not ``exact``): the posterior then ranks with
    likelihood bounds (:mod:`~agr_plan.recognize.posterior`).  c(G), which
    the staging reads as exact, and a stop with no bound still raise
    ``error``."""
    if call.kind == "plain" or error.lower is None:
        raise error
    return Answer(error.lower, exact=False)


def _f_above(bound: float) -> Callable[[str], bool]:
    """True of A*'s progress line once its f exceeds ``bound`` (:data:`_F_LAYER`)."""
    cutoff = bound + EPS * max(1.0, abs(bound))

    def above(line: str) -> bool:
        f = _f_of(line)
        return f is not None and f > cutoff

    return above


def make_planner(name: str, *, heuristic: str = "lmcut", max_nodes: int = 200_000,
                 time_limit: float | None = None, jobs: int = 1, search: str = "optimal", need: str = "exact",
                 margin: float = INF):
    """The planner registered as ``name`` (``search``: Fast Downward's
    search, one of :data:`FD_SEARCHES`; ``need``: what its costs must
    settle, one of :data:`NEEDS`; ``margin``: :func:`plan_costs`')."""
    if name not in PLANNERS:
        raise OptionError(f"must be one of {', '.join(PLANNERS)}, got {name!r}", parameter="planner")
    if max_nodes <= 0:
        raise OptionError(f"must be positive, got {max_nodes}", parameter="max_nodes")
    if time_limit is not None and not (math.isfinite(time_limit) and time_limit > 0):
        raise OptionError(f"must be a positive number of seconds, got {time_limit}", parameter="time_limit")
    if jobs <= 0:
        raise OptionError(f"must be positive, got {jobs}", parameter="jobs")
    if name == "builtin":
        return BuiltinPlanner(heuristic, max_nodes, time_limit, need, margin=margin)
    return FastDownwardPlanner(jobs, time_limit, search, need, margin=margin)


PLANNERS = {"builtin": BuiltinPlanner, "fast-downward": FastDownwardPlanner}
