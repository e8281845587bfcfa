"""Optimal planners for c(G, O) and c(G, ¬O).

A planner takes the :class:`~agr_plan.recognize.embed.EmbeddedTask` and the
goal conditions and returns, per goal, the optimal costs of G+O and G+¬O
(``inf`` when no plan exists).  The registry :data:`PLANNERS` is shown as the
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

Shortcuts (the same for both): a goal that is false in every reachable state
costs ``inf`` both ways; an empty O is embedded in every plan, so c(G, ¬O) =
inf; an observation that is no ground operator of the task cannot be
embedded, so c(G, O) = inf.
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
from typing import Sequence

from agr_plan import procs
from agr_plan.errors import OptionError, SearchError
from agr_plan.recognize.astar import SearchBudgetError, Successors, astar
from agr_plan.recognize.embed import EmbeddedTask
from agr_plan.recognize.heuristics import HEURISTICS, make_heuristic
from agr_plan.recognize.pddl_writer import GOAL_ACTION, write_pddl
from agr_plan.task.task import Condition

INF = math.inf
EPS = 1e-6


@dataclass(frozen=True, slots=True)
class GoalCosts:
    cost_with: float
    cost_without: float
    expanded: int = 0  # builtin only
    seconds: float = 0.0


@dataclass(frozen=True, slots=True)
class Call:
    """One planner call: goal ``goal`` (its index), with O embedded or not."""

    goal: int
    embed: bool


def _calls(etask: EmbeddedTask, goals: Sequence[Condition]) -> tuple[list[Call], dict[tuple[int, bool], float]]:
    """The planner calls needed, and the costs known without planning."""
    known: dict[tuple[int, bool], float] = {}
    calls = []
    for k, g in enumerate(goals):
        if g.is_false:
            known[(k, True)] = known[(k, False)] = INF
            continue
        for embed in (True, False):
            if embed and etask.unmatched:
                known[(k, True)] = INF
            elif not embed and etask.n_observations == 0:
                known[(k, False)] = INF
            else:
                calls.append(Call(k, embed))
    return calls, known


def _what(etask: EmbeddedTask, goal_name: str, embed: bool) -> str:
    return f"G{'+' if embed else '+not-'}O for goal {goal_name} ({etask.n_observations} observations)"


@dataclass
class BuiltinPlanner:
    """A* with an admissible heuristic (module docstring)."""

    heuristic: str = "lmcut"
    max_nodes: int = 200_000
    time_limit: float | None = None
    used_heuristics: set[str] = field(default_factory=set)
    name: str = "builtin"

    def __post_init__(self) -> None:
        if self.heuristic not in HEURISTICS:
            raise OptionError(f"must be one of {', '.join(HEURISTICS)}, got {self.heuristic!r}",
                              parameter="heuristic")

    @property
    def exact(self) -> bool:
        """The costs are optimal."""
        return True

    def costs(self, etask: EmbeddedTask, goals: Sequence[Condition], names: Sequence[str]) -> list[GoalCosts]:
        calls, known = _calls(etask, goals)
        op_sets = {e: [etask.operators[i] for i in etask.operator_set(e)] for e in (True, False)}
        succ = {e: Successors(ops) for e, ops in op_sets.items()}
        stats: dict[int, list[float]] = {k: [0, 0.0] for k in range(len(goals))}
        for c in calls:
            g = goals[c.goal]
            if c.embed:
                goal = etask.goal_with(g)
                h, used = make_heuristic(self.heuristic, len(etask.atoms), op_sets[True], goal)
            else:
                goal = g
                h, used = self._without_heuristic(etask, g)
            self.used_heuristics.add(used)
            r = astar(etask.init, op_sets[c.embed], goal, h, self.max_nodes, _what(etask, names[c.goal], c.embed),
                      succ[c.embed], self.time_limit)
            known[(c.goal, c.embed)] = r.cost
            stats[c.goal][0] += r.expanded
            stats[c.goal][1] += r.seconds
        return [GoalCosts(known[(k, True)], known[(k, False)], int(stats[k][0]), stats[k][1])
                for k in range(len(goals))]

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
_UNSOLVABLE = (10, 11, 12)  # translator or search proved the task unsolvable / no plan with a complete search
_OUT_OF_BUDGET = (21, 22, 23, 24, 20,
                  256 - 24)  # the driver's code for a translator killed by SIGXCPU (its share of the time limit)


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
    plus 30; Fast Downward's own ``--overall-time-limit`` counts CPU time)
    or when agr-plan is interrupted or terminated."""

    jobs: int = 1
    time_limit: float | None = None
    search: str = "optimal"
    kill_after: float | None = None
    name: str = "fast-downward"
    calls_made: int = 0
    script: Path = field(default_factory=fast_downward_script)

    def __post_init__(self) -> None:
        if self.search not in FD_SEARCHES:
            raise OptionError(f"fast-downward search must be one of {', '.join(FD_SEARCHES)}, got {self.search!r}")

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
        calls, known = _calls(etask, goals)
        seconds: dict[int, float] = {k: 0.0 for k in range(len(goals))}
        if self.search == "lama-first":
            search = ["--alias", "lama-first"]
        else:
            search = ["--search-options", "--search",
                      "astar(hmax())" if etask.has_conditional_effects else "astar(lmcut())"]
        with tempfile.TemporaryDirectory(prefix="agr-fd-") as tmp:
            def run(i_call: tuple[int, Call]) -> tuple[Call, float, float]:
                i, c = i_call
                t0 = time.perf_counter()
                cost = self._solve(etask, goals[c.goal], c.embed, Path(tmp) / f"call{i}", search,
                                   _what(etask, names[c.goal], c.embed))
                return c, cost, time.perf_counter() - t0

            jobs = max(1, min(self.jobs, len(calls)))
            if jobs == 1:
                results = [run(x) for x in enumerate(calls)]
            else:
                pool = ThreadPoolExecutor(jobs)
                try:
                    results = list(pool.map(run, enumerate(calls)))
                except BaseException:
                    procs.kill_all()  # the other threads' calls: their waits return at once
                    raise
                finally:
                    pool.shutdown(wait=True, cancel_futures=True)
        for c, cost, sec in results:
            known[(c.goal, c.embed)] = cost
            seconds[c.goal] += sec
        self.calls_made += len(calls)
        return [GoalCosts(known[(k, True)], known[(k, False)], 0, seconds[k]) for k in range(len(goals))]

    def _solve(self, etask: EmbeddedTask, g: Condition, embed: bool, workdir: Path, search: list[str],
               what: str) -> float:
        ops_idx = etask.operator_set(embed)
        ops = [etask.operators[i] for i in ops_idx]
        goal = etask.goal_with(g) if embed else g
        if goal.is_false:
            return INF
        written = write_pddl(etask.atoms, etask.init, ops, goal)
        workdir.mkdir(parents=True)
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
        env = {k: v for k, v in os.environ.items() if k != "PYTHONPATH"}
        try:
            proc = procs.run(cmd, cwd=workdir, env=env, timeout=self._wall_limit)
        except OSError as e:
            raise SearchError(f"cannot run fast-downward ({self.script}): {e.strerror}") from None
        if proc.timed_out:
            raise SearchBudgetError(f"fast-downward killed after {self._wall_limit:g} s of wall time on {what}")
        if proc.returncode in _UNSOLVABLE:
            return INF
        if proc.returncode in _OUT_OF_BUDGET:
            raise SearchBudgetError(f"fast-downward stopped by its time or memory limit (exit code "
                                    f"{proc.returncode}) on {what}")
        if proc.returncode != 0:
            tail = " | ".join(line.strip() for line in (proc.stderr or proc.stdout).strip().splitlines()[-3:])
            raise SearchError(f"fast-downward failed with exit code {proc.returncode} on {what}: {tail}")
        try:
            text = (workdir / "plan").read_text()
        except OSError:
            raise SearchError(f"fast-downward reported success but wrote no plan on {what}") from None
        return self._check_plan(etask, ops, goal, written.actions, text, what)

    @staticmethod
    def _check_plan(etask: EmbeddedTask, ops, goal: Condition, actions: dict[str, int], text: str,
                    what: str) -> float:
        state, total, reported = etask.init, 0.0, None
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
        if not goal.holds(state):
            raise SearchError(f"fast-downward's plan for {what} does not reach the goal")
        if reported is not None and abs(reported - total) > EPS:
            raise SearchError(f"fast-downward reports cost {reported:g} for {what} but its plan costs {total:g}")
        return total


def make_planner(name: str, *, heuristic: str = "lmcut", max_nodes: int = 200_000,
                 time_limit: float | None = None, jobs: int = 1, search: str = "optimal"):
    """The planner registered as ``name`` (``search``: Fast Downward's
    search, one of :data:`FD_SEARCHES`)."""
    if name not in PLANNERS:
        raise OptionError(f"must be one of {', '.join(PLANNERS)}, got {name!r}", parameter="planner")
    if max_nodes <= 0:
        raise OptionError(f"must be positive, got {max_nodes}", parameter="max_nodes")
    if time_limit is not None and not (math.isfinite(time_limit) and time_limit > 0):
        raise OptionError(f"must be a positive number of seconds, got {time_limit}", parameter="time_limit")
    if jobs <= 0:
        raise OptionError(f"must be positive, got {jobs}", parameter="jobs")
    if name == "builtin":
        return BuiltinPlanner(heuristic, max_nodes, time_limit)
    return FastDownwardPlanner(jobs, time_limit, search)


PLANNERS = {"builtin": BuiltinPlanner, "fast-downward": FastDownwardPlanner}
