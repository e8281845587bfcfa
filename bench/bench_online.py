"""Benchmark the online observer against pomdp-py's POUCT, the offline plan and always-work.

One table: instance, method, episodes, mean discounted return with its 95 %
confidence interval (1.96 standard errors), the success rate and the step at
which the belief converges (Zhang et al. 2025: at the end the top goal is
the true goal with probability above 0.5; the first step from which that
holds to the end, averaged over the episodes that succeed), the mean
planning seconds per step, the longest step (acting and taking the
observation, the belief update included), in how many episodes the method's certified
bounds were finite at every step (ours only), the process's peak memory
after the row (rows run in order in one process: run a row alone, with
``--methods``, for its own peak), and CPU beside wall seconds per row.

Methods, at each step time S:

* ``online S``: :class:`agr_plan.contingent.replanning.ReplanningExecutor`,
  one for the instance, reset between episodes (what it learned stays, as a
  robot's would);
* ``pouct-random S`` / ``pouct-task S``: pomdp-py's POUCT on the same model
  (:mod:`agr_plan.interop.pomdp_py`, fed the exact belief each step), S
  seconds a step, with a uniform rollout or the observer's own task action;
* ``offline H*S``: the anytime search's plan, solved once with the time the
  episode's steps would have had, then executed;
* ``always-work``: the observer's own task action at every step (of its
  own-task actions applicable at the start, the one paying most there: on a
  map, whose observer starts away from its work station, ``idle``);
* ``own-task plan``: the observer's own task alone, blind to the target
  (the lower bound's own-task programme: on a map, walk to the work
  station and work);
* ``watch-then-help`` (maps only): a scripted map observer, what a
  roboticist would write by hand knowing the map -- walk towards the most
  likely cell of the target (the exact posterior) until one goal has
  probability 0.95, then walk to that goal's station and help once the
  target is seen there.  It is no method of agr-plan (it reads the
  generator's names: cells ``cX_Y``, stations, goals ``(helped sN)``) and
  has no bounds: it shows how much a model's value lies above what the
  searches find.

Episodes are seeded: episode i draws its goal and the target's moves from
its own generator, the same for every method.  Machines are shared and
noisy (wall-clock step times make the online methods' results depend on
the machine's speed): compare within one run.

    python bench/bench_online.py [--quick] [--episodes 200] [--step-times 0.05,0.2,1]
                                 [--instances corridor-boltzmann,...] [--no-pouct]
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import math
import random
import sys
import time
from dataclasses import dataclass
from pathlib import Path

from tables import Results

ROOT = Path(__file__).resolve().parent.parent

import agr_plan  # noqa: E402
from agr_plan.application import SolveOptions, build_model, solve  # noqa: E402
from agr_plan.contingent.budget import Budget, SearchLimits, peak_memory_mb  # noqa: E402
from agr_plan.contingent.factored import FactoredSteps  # noqa: E402
from agr_plan.contingent.plantree import PlanExecutor  # noqa: E402
from agr_plan.contingent.replanning import ReplanningExecutor  # noqa: E402
from agr_plan.contingent.solver import recursion_headroom  # noqa: E402
from agr_plan.contingent.tracking import BeliefTracker  # noqa: E402
from agr_plan.generators import scale  # noqa: E402


@dataclass(frozen=True)
class Instance:
    name: str
    files: tuple[str, str, str]
    options: SolveOptions


def _bundled(name: str) -> tuple[str, str, str]:
    d = ROOT / "domains" / name
    return tuple((d / f).read_text() for f in ("domain.pddl", "observer.pddl", "goals.txt"))  # type: ignore


def _scaled(width: int, height: int, stations: int, target: str) -> Instance:
    inst = scale.scaled_map(width, height, stations, 0)
    f = inst.files
    params = {"beta": 1.0} if target == "boltzmann" else {}
    return Instance(f"map {width}x{height} k{stations} (scaled), {target}",
                    (f["domain.pddl"], f["observer.pddl"], f["goals.txt"]),
                    SolveOptions(horizon=inst.horizon, discount=inst.discount, target_model=target,
                                 target_parameters=params))


INSTANCES = {
    "corridor-optimal": lambda: Instance("corridor, optimal", _bundled("corridor"), SolveOptions()),
    "corridor-boltzmann": lambda: Instance("corridor, boltzmann beta 1", _bundled("corridor"),
                                           SolveOptions(target_model="boltzmann", target_parameters={"beta": 1.0})),
    "map": lambda: Instance("map, boltzmann beta 1", _bundled("map"),
                            SolveOptions(target_model="boltzmann", target_parameters={"beta": 1.0})),
    "map-8x8": lambda: _scaled(8, 8, 4, "boltzmann"),
    "map-20x20": lambda: _scaled(20, 20, 4, "boltzmann"),
    "map-40x40": lambda: _scaled(40, 40, 6, "boltzmann"),
}


class Marginal:
    """Tracks the exact goal posterior of a run (for the metrics), with the
    vectorised tracker the online observer uses past its memory limit (the
    same posterior as ``AgrModel.outcomes``, tests/contingent/test_tracking.py)."""

    def __init__(self, model) -> None:
        self.model = model
        self.tracker = BeliefTracker(model, FactoredSteps(model))
        self.vectors = self.tracker.vectors(model.initial_belief())

    def update(self, action: int, observation) -> None:
        self.vectors = self.tracker.update(self.vectors, self.model.actions[action], observation)

    def entries(self):
        return self.tracker.entries(self.vectors)

    def top(self) -> tuple[int, float]:
        marginal = self.tracker.goal_marginal(self.vectors)
        g = max(range(len(marginal)), key=lambda i: marginal[i])
        return g, marginal[g]


def run_episode(model, controller, rng: random.Random) -> tuple[float, bool, int | None, float, bool | None, float]:
    """(return, success, convergence step, planning seconds, whether the
    controller's certified bounds were finite at every step -- None if it
    has none --, the longest step: acting and taking the observation) of one
    episode."""
    goals = [g for g, p in enumerate(model.prior) if p > 0]
    goal = rng.choices(goals, weights=[model.prior[g] for g in goals])[0]
    starts = [(s, p) for g, s, p in model.initial_belief().entries if g == goal]
    state = rng.choices(starts, weights=[p for _, p in starts])[0][0]
    controller.reset(goal, state)
    tracked = Marginal(model)
    total, disc, planned, converged = 0.0, 1.0, 0.0, None
    finite, longest = None, 0.0
    for t in range(model.horizon):
        t0 = time.perf_counter()
        a = controller.act()
        acted = time.perf_counter() - t0
        planned += acted
        bounds = controller.bounds()
        if bounds is not None:
            finite = (finite is not False) and all(map(math.isfinite, bounds))
        moves = model.transitions(state, goal, model.actions[a])
        move = moves[0] if len(moves) == 1 else rng.choices(moves, weights=[m.probability for m in moves])[0]
        total += disc * move.reward
        disc *= model.discount
        state = move.state
        tracked.update(a, move.observation)
        t1 = time.perf_counter()
        controller.observe(a, move.observation, state, tracked)
        longest = max(longest, acted + time.perf_counter() - t1)
        top, p = tracked.top()
        if top == goal and p > 0.5:
            converged = t + 1 if converged is None else converged
        else:
            converged = None
    top, p = tracked.top()
    return total, top == goal and p > 0.5, converged, planned, finite, longest


class Executing:
    """A controller over an executor of ours (the online observer's or a
    plan's), which tracks its own belief."""

    def __init__(self, executor) -> None:
        self.ex = executor

    def reset(self, goal, state) -> None:
        self.ex.reset()

    def act(self) -> int:
        return self.ex.action()

    def bounds(self) -> tuple[float, float] | None:
        return self.ex.bounds if hasattr(self.ex, "bounds") else None

    def observe(self, a, observation, state, tracked) -> None:
        self.ex.update(a, observation)


class AlwaysWork:
    def __init__(self, model) -> None:
        from agr_plan.interop.pomdp_py import task_action
        self.action = task_action(model)

    def reset(self, goal, state) -> None:
        pass

    def act(self) -> int:
        return self.action

    def bounds(self) -> None:
        return None

    def observe(self, a, observation, state, tracked) -> None:
        pass


class OwnTask:
    """The observer's own task alone, as the lower bound's own-task plan
    gives it (a programme over the step and the observer's own state:
    walk to the work station and work, on a map), blind to the target."""

    def __init__(self, model) -> None:
        from agr_plan.contingent.bounds.lower import OwnTaskPolicy
        from agr_plan.contingent.sparse import SparseModel
        self.model = model
        self.policy = OwnTaskPolicy(SparseModel(model))

    def reset(self, goal, state) -> None:
        self.t, self.own = 0, state & self.model.own_mask

    def act(self) -> int:
        return self.policy.action(self.t, self.own).index

    def bounds(self) -> None:
        return None

    def observe(self, a, observation, state, tracked) -> None:
        self.t, self.own = self.t + 1, observation.own


class WatchThenHelp:
    """The scripted map observer of the module docstring (maps only)."""

    #: the goal probability at which it stops watching and goes to help
    COMMIT = 0.95
    MOVES = {"(move-left)": (-1, 0), "(move-right)": (1, 0), "(move-up)": (0, -1), "(move-down)": (0, 1)}

    def __init__(self, model, files: tuple[str, str, str]) -> None:
        import re
        self.model = model
        atoms = model.task.atoms

        def cell(a: str) -> tuple[int, int]:
            m = re.search(r"c(\d+)_(\d+)\)$", a)
            return int(m.group(1)), int(m.group(2))

        own = {i: cell(a) for i, a in enumerate(atoms) if a.startswith("(obs-at ")}
        target = {i: cell(a) for i, a in enumerate(atoms) if a.startswith("(at ")}
        self.own_cells = own, sum(1 << b for b in own)
        self.target_cells = target, sum(1 << b for b in target)
        self.free = set(own.values())
        stations = {m.group(1): (int(m.group(2)), int(m.group(3)))
                    for m in re.finditer(r"\(station-at (s\d+) c(\d+)_(\d+)\)", files[0] + files[1])}
        lines = [x for x in files[2].splitlines() if x.strip() and not x.lstrip().startswith(";")]
        self.goal_cells = [stations[re.search(r"\(helped (s\d+)\)", x).group(1)] for x in lines]
        self.actions = {a.name: a.index for a in model.actions}
        self._paths: dict[tuple, str | None] = {}

    @staticmethod
    def _cell(state: int, cells: tuple[dict[int, tuple[int, int]], int]) -> tuple[int, int] | None:
        """The cell of the atom of ``cells`` (bit -> cell, and their mask)
        that holds: an agent is on one cell at most (None: on none, as the
        target after its goal)."""
        table, mask = cells
        x = state & mask
        return table[x.bit_length() - 1] if x else None

    def _towards(self, src, dst) -> str | None:
        """The first move of a shortest walk (None: there already)."""
        key = (src, dst)
        if key not in self._paths:
            prev, queue = {src: None}, [src]
            for c in queue:
                if c == dst:
                    break
                for name, (dx, dy) in self.MOVES.items():
                    d = (c[0] + dx, c[1] + dy)
                    if d in self.free and d not in prev:
                        prev[d] = (c, name)
                        queue.append(d)
            first, c = None, dst
            while c != src and c in prev:
                c, first = prev[c]
            self._paths[key] = first
        return self._paths[key]

    def reset(self, goal, state) -> None:
        self.tracked = Marginal(self.model)  # the initial belief; then the run's own (observe)

    def act(self) -> int:
        entries = list(self.tracked.entries())
        me = self._cell(entries[0][1], self.own_cells)
        g, p = self.tracked.top()
        if p >= self.COMMIT:
            station = self.goal_cells[g]
            if me == station:
                seen = all(self._cell(s, self.target_cells) == me for _, s, _ in entries)
                return self.actions["(help)" if seen else "(idle)"]
            return self.actions[self._towards(me, station)]
        where: dict = {}
        for _, s, q in entries:
            c = self._cell(s, self.target_cells)
            if c is not None:
                where[c] = where.get(c, 0.0) + q
        dest = max(sorted(where), key=where.get) if where else me
        return self.actions[self._towards(me, dest) or "(idle)"]

    def bounds(self) -> None:
        return None

    def observe(self, a, observation, state, tracked) -> None:
        self.tracked = tracked  # the run's exact posterior, already updated: no second tracker


class Pouct:
    def __init__(self, model, step_time: float, rollout: str) -> None:
        import pomdp_py
        from agr_plan.interop import pomdp_py as bridge
        self.pomdp_py, self.bridge = pomdp_py, bridge
        self.model, self.step_time, self.rollout = model, step_time, rollout

    def reset(self, goal, state) -> None:
        self.agent, _ = self.bridge.agent_and_environment(self.model, goal=goal, rollout=self.rollout)
        self.planner = self.pomdp_py.POUCT(max_depth=self.model.horizon, discount_factor=self.model.discount,
                                           planning_time=self.step_time, rollout_policy=self.agent.policy_model)
        self.t = 0

    def act(self) -> int:
        return self.planner.plan(self.agent).index

    def bounds(self) -> None:
        return None

    def observe(self, a, observation, state, tracked) -> None:
        action = self.bridge.AgrAction(a, self.model.actions[a].name)
        obs = self.bridge.AgrObservation(observation)
        self.planner.update(self.agent, action, obs)
        # the exact posterior (the run's tracked one: update_belief's own, computed faster)
        self.t += 1
        self.agent.set_belief(self.pomdp_py.Histogram(
            {self.bridge.AgrState(g, s, self.t): p for g, s, p in tracked.entries()}))


class EpisodeLog:
    """Per-episode results as JSON lines (``--log``), so that a long row can
    be run over several sittings: episodes already in the log are read, not
    run again.  A resumed row's controller starts afresh at the resume point
    (an online observer's learning from the episodes before it is not in
    the log)."""

    def __init__(self, path: Path | None) -> None:
        self.path = path
        self.done: dict[tuple, list] = {}
        self.read = 0  # episodes of the rows run that came from the log
        if path is not None and path.exists():
            for line in path.read_text().splitlines():
                if line.strip():
                    d = json.loads(line)
                    self.done[(d["instance"], d["method"], d["seed"], d["episode"])] = d["run"]

    def get(self, key: tuple) -> list | None:
        run = self.done.get(key)
        self.read += run is not None
        return run

    def add(self, key: tuple, run) -> None:
        if self.path is None:
            return
        instance, method, seed, episode = key
        with self.path.open("a") as f:
            f.write(json.dumps({"instance": instance, "method": method, "seed": seed, "episode": episode,
                                "run": list(run)}, sort_keys=True) + "\n")


def evaluate(model, controller, episodes: int, seed: int, log: EpisodeLog | None = None,
             key: tuple = ()) -> list[str]:
    runs = []
    for i in range(episodes):
        done = log.get((*key, seed, i)) if log is not None else None
        if done is None:
            done = run_episode(model, controller(), random.Random(f"bench-online:{seed}:{i}"))
            if log is not None:
                log.add((*key, seed, i), done)
        runs.append(tuple(done))
    xs = [r[0] for r in runs]
    n = len(xs)
    mean = sum(xs) / n
    sd = math.sqrt(sum((x - mean) ** 2 for x in xs) / (n - 1)) if n > 1 else 0.0
    ok = [r for r in runs if r[1]]
    steps = [r[2] for r in ok if r[2] is not None]
    per_step = sum(r[3] for r in runs) / (n * model.horizon)
    finite = [r[4] for r in runs if r[4] is not None]
    return [str(n), f"{mean:.1f} ± {1.96 * sd / math.sqrt(n):.1f}", f"{len(ok) / n:.2f}",
            f"{sum(steps) / len(steps):.1f}" if steps else "-", f"{per_step:.3f}",
            f"{max(r[5] for r in runs):.2f}", (f"{sum(finite)}/{len(finite)}" if finite else "-"),
            f"{peak_memory_mb():.0f}"]


def _lazy(make):
    """``make()`` once, on the first call: a row whose episodes are all in
    the log builds no controller (an offline row would solve first)."""
    made = []

    def get():
        if not made:
            made.append(make())
        return made[0]
    return get


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="the corridor, 10 episodes, 0.05 s a step")
    ap.add_argument("--episodes", type=int, default=200)
    ap.add_argument("--step-times", default="0.05,0.2,1")
    ap.add_argument("--instances", default=",".join(INSTANCES))
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--no-pouct", action="store_true", help="leave pomdp-py's POUCT out")
    ap.add_argument("--name", default="online", help="the results' name in bench/results/ (default online)")
    ap.add_argument("--max-memory", type=float, default=None, metavar="MB",
                    help="the online observer's memory limit (default: SearchLimits' own, half the machine)")
    ap.add_argument("--log", type=Path, default=None, metavar="FILE",
                    help="keep every episode's result in this JSON-lines file and skip the episodes already "
                         "in it (a long row over several sittings)")
    ap.add_argument("--methods", default=None,
                    help="only these methods, by the start of their names (e.g. online,pouct-task,always)")
    args = ap.parse_args()
    if args.quick:
        args.episodes, args.step_times, args.instances = 10, "0.05", "corridor-boltzmann"
    step_times = [float(s) for s in args.step_times.split(",")]
    results = Results(args.name, quick=args.quick)
    results.note(f"{args.episodes} episodes a row (seed {args.seed}); step times {args.step_times} s")
    try:
        import pomdp_py  # noqa: F401
        have_pouct = not args.no_pouct
    except ImportError:
        have_pouct = False
        results.note("pomdp-py is not installed: no POUCT rows")
    header = ["instance", "method", "episodes", "mean ± 95 % CI", "success", "converges at step", "plan s / step",
              "longest step s", "finite bounds", "peak MB"]
    rows = []
    log = EpisodeLog(args.log)
    for key in args.instances.split(","):
        inst = INSTANCES[key]()
        problem = agr_plan.load_text(*inst.files)
        with recursion_headroom(inst.options.horizon):
            results.mark()
            model, _ = build_model(problem, inst.options)
            methods: list[tuple[str, object]] = [("always-work", lambda: AlwaysWork(model)),
                                                 ("own-task plan", lambda: OwnTask(model))]
            if "(station-at " in inst.files[0] + inst.files[1]:
                methods.append(("watch-then-help", lambda: WatchThenHelp(model, inst.files)))
            for s in step_times:
                methods.append((f"online {s:g} s", lambda s=s: Executing(
                    ReplanningExecutor(model, Budget(SearchLimits(max_memory_mb=args.max_memory)), step_time=s))))
                if have_pouct:
                    methods.append((f"pouct-random {s:g} s", lambda s=s: Pouct(model, s, "random")))
                    methods.append((f"pouct-task {s:g} s", lambda s=s: Pouct(model, s, "task")))
                total = s * model.horizon
                offline = dataclasses.replace(inst.options, time_limit=total, solver="anytime")
                methods.append((f"offline {total:g} s", lambda offline=offline: Executing(
                    PlanExecutor(model, solve(problem, offline).plan))))
            if args.methods:
                wanted = tuple(args.methods.split(","))
                methods = [(name, make) for name, make in methods if name.startswith(wanted)]
            for name, make in methods:
                results.mark()
                controller = _lazy(make)
                row = results.timed([inst.name, name, *evaluate(model, controller, args.episodes, args.seed, log,
                                                                (key, name))])
                print(" | ".join(row), file=sys.stderr, flush=True)
                rows.append(row)
                results.write(header, rows)  # after every row: a long run stopped keeps the rows it has
    if args.log is not None:
        results.note(f"episodes kept in {args.log.name}; {log.read} of them from earlier sittings (their time is "
                     f"not in the CPU s and wall s columns, and a resumed online row's observer starts afresh)")
    print(results.write(header, rows))
    return 0


if __name__ == "__main__":
    sys.exit(main())
