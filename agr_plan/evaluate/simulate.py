"""Simulated episodes of an observer policy against the target (docs/design.md §7).

An episode draws the true goal from the prior, starts in the initial state,
and for ``t = 0 .. H-1`` lets the observer pick an action from its policy,
samples one outcome of the step (the target's move under its policy; under
the Boltzmann model a real draw), pays the reward and hands the observation
back to the policy.  It records the discounted return and the normalised
goal-belief entropy H_g(t) of the observer's belief for ``t = 0 .. H``.

Randomness: episode ``i`` of seed ``s`` uses its own generator
``random.Random(f"agr-plan:{s}:{i}")`` (string seeds are hashed with SHA-512,
so they do not depend on PYTHONHASHSEED), hence results are identical
whatever the number of worker processes -- for a plan; the online observer
decides on the clock, so its episodes depend on the machine and on how the
episodes are chunked.
"""

from __future__ import annotations

import random
import sys
import time
from dataclasses import dataclass
from typing import Callable, Protocol

from agr_plan.compile.model import AgrModel, Belief, Observation, goal_entropy
from agr_plan.engine import Engine, make_engine
from agr_plan.progress import ProgressLine

__all__ = ["Episode", "PlanExecutor", "Policy", "run_episode", "simulate", "progress_bar"]
from agr_plan.contingent.plantree import PlanExecutor


class Policy(Protocol):
    """An observer policy that tracks its own belief (e.g.
    :class:`~agr_plan.contingent.plantree.PlanExecutor`)."""

    def reset(self) -> None: ...
    def action(self) -> int: ...
    def update(self, action: int, observation: Observation) -> None: ...
    @property
    def belief(self) -> Belief: ...
    def goal_marginal(self) -> tuple[float, ...]: ...


@dataclass(frozen=True, slots=True)
class Episode:
    goal: int
    discounted_return: float
    entropy: tuple[float, ...]  # H_g(t) for t = 0 .. H
    actions: tuple[int, ...]
    #: of a policy that plans as it goes (the online observer): the seconds
    #: it planned in this episode, and its certified bounds after the first step's planning
    plan_seconds: float = 0.0
    first_bounds: tuple[float, float] | None = None
    #: the trace (empty when traces are off): per step the reward paid, the
    #: observation received, and the belief's goal marginals after it
    rewards: tuple[float, ...] = ()
    observations: tuple[Observation, ...] = ()
    marginals: tuple[tuple[float, ...], ...] = ()


def run_episode(model: AgrModel, policy: Policy, rng: random.Random, traces: bool = False) -> Episode:
    """One episode (see the module docstring); ``traces``: keep what the
    observer did, saw and believed at each step."""
    goals = [g for g, p in enumerate(model.prior) if p > 0]
    goal = rng.choices(goals, weights=[model.prior[g] for g in goals])[0]
    init = model.initial_belief()
    state = next(s for g, s, _ in init.entries if g == goal)
    policy.reset()
    entropy = [goal_entropy(policy.goal_marginal())]
    total, scale = 0.0, 1.0
    actions = []
    rewards: list[float] = []
    observations: list[Observation] = []
    marginals: list[tuple[float, ...]] = []
    planned = getattr(policy, "step_seconds", None)  # a policy that plans as it goes keeps its seconds
    before = len(planned) if planned is not None else 0
    first = None
    for t in range(model.horizon):
        a = policy.action()
        if t == 0 and hasattr(policy, "bounds"):
            first = tuple(policy.bounds)
        trans = model.transitions(state, goal, model.actions[a])
        if len(trans) == 1:
            tr = trans[0]
        else:
            tr = rng.choices(trans, weights=[t.probability for t in trans])[0]
        total += scale * tr.reward
        scale *= model.discount
        state = tr.state
        policy.update(a, tr.observation)
        marginal = policy.goal_marginal()
        entropy.append(goal_entropy(marginal))
        actions.append(a)
        if traces:
            rewards.append(tr.reward)
            observations.append(tr.observation)
            marginals.append(marginal)
    seconds = sum(planned[before:]) if planned is not None else 0.0
    return Episode(goal, total, tuple(entropy), tuple(actions), seconds, first, tuple(rewards), tuple(observations),
                   tuple(marginals))


def episode_rng(seed: int, index: int) -> random.Random:
    return random.Random(f"agr-plan:{seed}:{index}")


def _run_chunk(shared: tuple[AgrModel, Callable[[], Policy], bool], chunk: tuple[int, range]) -> list[Episode]:
    """Episodes ``chunk = (seed, indices)`` with a fresh policy (an engine task)."""
    model, make_policy, traces = shared
    seed, indices = chunk
    policy = make_policy()
    return [run_episode(model, policy, episode_rng(seed, i), traces) for i in indices]


def simulate(model: AgrModel, make_policy: Callable[[], Policy], episodes: int, seed: int = 0,
             workers: int | None = None,
             progress: Callable[[int, int], None] | None = None, engine: Engine | None = None,
             traces: bool = False) -> list[Episode]:
    """Run ``episodes`` episodes in chunks on ``engine`` (default: a pool
    of ``workers`` local processes, default the cores, at most 8, see
    :mod:`agr_plan.engine`); results are in episode order and independent
    of the engine and its workers.  ``traces``: each episode keeps its
    trace (:class:`Episode`)."""
    own = engine is None
    if engine is None:
        engine = make_engine("processes", workers)
    chunk = max(1, min(100, episodes // max(1, engine.workers * 4)))
    chunks = [(seed, range(i, min(episodes, i + chunk))) for i in range(0, episodes, chunk)]
    parts: dict[int, list[Episode]] = {}
    done = 0
    try:
        for i, part in engine.map(_run_chunk, (model, make_policy, traces), chunks):
            parts[i] = part
            done += len(part)
            if progress is not None and done < episodes:
                progress(done, episodes)
    finally:
        if own:
            engine.close()
    if progress is not None:
        progress(episodes, episodes)
    return [e for i in range(len(chunks)) for e in parts[i]]


def progress_bar(label: str, clock: Callable[[], float] = time.monotonic) -> Callable[[int, int], None]:
    """A one-line progress bar on stderr: done/total, and once items finish
    in this run their rate and the time left at that rate (items counted
    as done at the first call, e.g. a resumed sweep's, are not in the rate)."""
    line = ProgressLine(sys.stderr)
    start: list[float | int] = []  # (time, done) at the first call

    def show(done: int, total: int) -> None:
        now = clock()
        if not start:
            start.extend((now, done))
        width = 30
        filled = width * done // max(1, total)
        text = f"  {label} [{'#' * filled}{'.' * (width - filled)}] {done}/{total}"
        ran, seconds = done - start[1], now - start[0]
        if ran > 0 and seconds > 0 and done < total:
            rate = ran / seconds
            text += f"  {rate:.3g}/s, about {format_seconds((total - done) / rate)} left"
        line.show(text)
        if done >= total:
            line.close()
    return show


def format_seconds(seconds: float) -> str:
    """``seconds`` for a person: 42 s, 3 min 20 s, 2 h 05 min."""
    s = int(round(seconds))
    if s < 60:
        return f"{s} s"
    if s < 3600:
        return f"{s // 60} min {s % 60:02d} s"
    return f"{s // 3600} h {s % 3600 // 60:02d} min"
