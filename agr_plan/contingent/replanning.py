"""The online observer: replan from the belief it is in, at every step.

Every recent active goal recognition system and every robot runs this way:
plan for a fixed time from the current belief, act, observe, update the
belief, repeat.  :class:`ReplanningExecutor` does it with the anytime
search (:mod:`~agr_plan.contingent.anytime`): one search object lives for
the whole episode (and across episodes, :meth:`reset`), so what earlier
steps learned -- the alpha vectors below, the sawtooth points above, the
nodes and their branches -- stays; the bounds are time-indexed value
functions of the whole horizon and stay valid at every later belief.

At each step :meth:`action` runs trials rooted at the current node for
``step_time`` seconds of wall-clock time (measured with
:func:`time.perf_counter` around the trials only: compiling the model and
the first bounds happen once, when the executor is made, within
``setup_time``; a trial cannot stop in the middle of its backups, so
each step halts its trials early by the time the last steps' trials ran
past their halt, halving the error every step, and a step takes
``step_time`` on average), stopping early
when the node's certified relative gap is at most ``gap`` or its bounds
meet, and takes the action of the lower-bound (alpha-vector) policy there.
Acting on that policy is what makes the reported lower bound honest: from
a node of lower bound L, following the vector that attains L earns at least
L in expectation, and replanning later only raises the vectors it follows.
A step whose node is already solved to the gap, or whose belief has
collapsed onto one goal, answers at once.  The belief is updated exactly:
it is the search's node of the observation taken, the posterior of the
compiled model's step.  The episode's
``budget`` (its memory limit above all) bounds all steps of an episode
together (:meth:`reset` restarts its clock and node count); once it is
spent, steps answer from the bounds they have.  Once the memory limit is
reached the search builds nothing more (no transition row, node, vector
or point): the observer follows the plan (alpha vector) its last action
came from, updating its belief exactly with numpy vectors over (goal,
hidden part) (:class:`~agr_plan.contingent.tracking.BeliefTracker`, whose
compact rows are all that grows then: tens of bytes per target state the
belief moves into, not the model's per-state tables), and reports crude
bounds -- what it earns is still at least every lower bound it reported
before.

Precomputations keep to the clock too: the first bounds must fit in
``setup_time`` (default :func:`default_setup_time`), and whatever a step's
trials start (the corners of hypotheses met for the first time, the
values of vectors there) in the step's time; work estimated to pass
:attr:`Budget.SOFT_SHARE <agr_plan.contingent.budget.Budget.SOFT_SHARE>` of
it falls back to crude bounds, which stay certified
(:meth:`Budget.within <agr_plan.contingent.budget.Budget.within>`).  A large
model thus has finite bounds from its first step, at any step time.

The executor has the interface the simulator and
:class:`~agr_plan.contingent.online.Policy` drive: ``reset()``, ``time``,
``belief``, ``action()``, ``update(action, observation)``; ``bounds`` is
the certified (lower, upper) value from the current belief over the
remaining horizon (discounted to the current step).
"""

from __future__ import annotations

import time
from typing import Callable

import numpy as np

from agr_plan.compile.model import AgrModel, Belief, Observation
from agr_plan.contingent.anytime import AnytimeSearch, Node, relative_gap
from agr_plan.contingent.bounds.lower import AlphaVector, crude_lower, goal_rewards_lower
from agr_plan.contingent.bounds.upper import CrudeBound
from agr_plan.contingent.budget import Budget
from agr_plan.contingent.solver import recursion_headroom
from agr_plan.contingent.sparse import Grow
from agr_plan.contingent.tracking import BeliefTracker, Vectors
from agr_plan.errors import ExecutionError

#: the first bounds may take at least this long (seconds) ...
SETUP_SECONDS = 10.0
#: ... or this many steps' time, whichever is longer
SETUP_STEPS = 20


def default_setup_time(step_time: float) -> float:
    """The seconds the first bounds may take: :data:`SETUP_SECONDS` or
    :data:`SETUP_STEPS` steps, whichever is longer."""
    return max(SETUP_SECONDS, SETUP_STEPS * step_time)


class ReplanningExecutor:
    """The online observer on model indices (see the module docstring).

    ``step_time``: seconds of trials per step (0: act on the bounds as they
    are); ``gap``: a step stops thinking once its node's relative gap is at
    most this (None: only when the bounds meet or the time is up);
    ``seed``: the trials' generator; ``clock``: the time source (wall clock
    by default); ``setup_time``: seconds the first bounds may take (None:
    :func:`default_setup_time`)."""

    def __init__(self, model: AgrModel, budget: Budget, *, step_time: float, gap: float | None = None,
                 seed: int = 0, clock: Callable[[], float] = time.perf_counter,
                 setup_time: float | None = None) -> None:
        self.model = model
        self.budget = budget
        self.step_time = step_time
        self.gap = gap
        self.clock = clock
        self.setup_time = default_setup_time(step_time) if setup_time is None else setup_time
        budget.within(self.setup_time)
        self.search = AnytimeSearch(model, budget, seed=seed)
        self._crude_upper = CrudeBound(model)
        #: the crude corners' per-hypothesis terms past the memory limit, by
        #: (term, own atoms they read): one table per goal, by hidden part
        self._crude_tables: dict[tuple[str, int], list[Grow]] = {}
        self._tracker: BeliefTracker | None = None  # its rows stay across episodes
        #: seconds a step's trials run past their halt (the backups of the last
        #: trial): each step halts its trials this much before its time is up,
        #: so that a step takes ``step_time`` on average
        self._tail = 0.0
        self._start = self.search.root
        #: seconds of trials per step taken so far, in order
        self.step_seconds: list[float] = []
        self.reset()

    def reset(self) -> None:
        """A new episode from the initial belief (the learned bounds stay;
        the budget counts afresh)."""
        self.budget.restart()
        self._node: Node = self._start
        self._belief: Belief = self.model.initial_belief()  # the search node's, until the memory limit
        self.time = 0
        self._chosen: int | None = None
        self._vector: AlphaVector | None = None  # the plan the chosen action came from
        #: set once the memory limit is reached: the plan followed from then
        #: on, with no search (see :meth:`_follow`), and the belief's vectors
        self.following: AlphaVector | None = None
        self._vectors: Vectors | None = None  # the belief past the memory limit
        if self.search.released:  # the memory limit was reached in an earlier episode: no search any more
            self._start_following(self.search.lower.vector(self._start.t, self._start.lb_row))

    def _start_following(self, vector: AlphaVector) -> None:
        """Follow ``vector``'s plan from now on, with no search: the search's
        tables are freed (:meth:`AnytimeSearch.release
        <agr_plan.contingent.anytime.AnytimeSearch.release>`) so that the
        belief tracker's rows, which grow with the states the belief moves
        into, take memory the search held instead of raising the peak past
        the limit."""
        self.following = vector
        if self._tracker is None:
            self._tracker = BeliefTracker(self.model, self.search.sparse.factored)
        self._vectors = self._tracker.vectors(self._belief)
        if not self.search.released:
            # the episode's first node and the current one hold their subtrees beside the search's memo
            self._start.choices = self._node.choices = None
            self.search.release()

    @property
    def belief(self) -> Belief:
        """The exact posterior over hypotheses after the steps taken."""
        return self._belief if self._vectors is None else self._tracker.belief(self._vectors)

    def goal_marginal(self) -> tuple[float, ...]:
        """The posterior over the goals (without building :attr:`belief`
        past the memory limit)."""
        if self._vectors is None:
            return self._belief.goal_marginal(self.model.n_goals)
        return self._tracker.goal_marginal(self._vectors)

    @property
    def bounds(self) -> tuple[float, float]:
        """Certified (lower, upper) on the optimal value from the current
        belief over the remaining horizon; the policy earns at least the
        lower one in expectation."""
        if self.time >= self.model.horizon:
            return 0.0, 0.0
        if self.following is not None:
            return self._crude_bounds()
        n = self._node
        self.search.refresh(n)
        return n.lb, n.ub

    def _crude_bounds(self) -> tuple[float, float]:
        """Bounds with no search, for the plan followed past the memory
        limit: below, what any plan earns at the least (the own-task plan's
        programme value where that is what is followed); above, the crude
        corners (:class:`~agr_plan.contingent.bounds.upper.CrudeBound`)."""
        t, lower, m = self.time, self.search.lower, self.model
        tracker, v = self._tracker, self._vectors
        own = v.own
        own_task = lower.own_task
        if self.following.policy is own_task and own_task.own_closed:
            lo = own_task.value(t, own) + goal_rewards_lower(m)
        else:
            lo = float(crude_lower(m)[t])
        crude = self._crude_upper
        # the crude corners read the target's atoms and the goal flags: kept
        # per hidden part, and per own part where those atoms reach into it
        own_key = own & (m.target.mask | m.goal_flag | m.observer_goal_flag)

        def table(name: str) -> list[Grow]:
            tables = self._crude_tables.get((name, own_key))
            if tables is None:
                tables = self._crude_tables[(name, own_key)] = [Grow(np.float64, np.nan) for _ in range(m.n_goals)]
            return tables

        delays = tracker.per_hypothesis(v, table("delay"), lambda g, h: crude.goal_delay(g, own | h))
        if m.observer_goal_reward > 0:
            bonuses = tracker.per_hypothesis(v, table("bonus"), lambda g, h: crude.observer_bonus(own | h))
        else:
            bonuses = np.zeros(len(v))
        hi = crude.expected(t, v.probs, delays.astype(np.int64), bonuses)
        return lo, max(lo, hi)

    def _settled(self, n: Node) -> bool:
        """Whether the node needs no thinking: solved, within the gap, or a
        belief on one goal only."""
        if n.gap <= 1e-9 * max(1.0, abs(n.ub)):
            return True
        if self.gap is not None and relative_gap(n.lb, n.ub) <= self.gap:
            return True
        return len({g for g, _, _ in self._belief.entries}) == 1

    def _think(self) -> None:
        s, n = self.search, self._node
        s.root = n  # the trials start at the current node
        start = self.clock()
        deadline = start + self.step_time
        self.budget.within(self.step_time)
        real = time.perf_counter()
        # within a trial: real time, whatever the clock, less the time the
        # last trials took to back up past their halt (see _tail)
        s.halt_at = real + max(0.0, self.step_time - self._tail)
        timed_out = False
        while True:
            s.refresh(n)
            if self._settled(n) or self.budget.spent():
                break
            if self.clock() >= deadline:
                timed_out = True
                break
            s.step()
        if timed_out and self.clock is time.perf_counter:  # damped: half the overshoot (or the time unused)
            over = time.perf_counter() - real - self.step_time
            self._tail = min(self.step_time, max(0.0, self._tail + 0.5 * over))
        self.step_seconds.append(self.clock() - start)

    def action(self) -> int:
        """The action to take now (the model's action index)."""
        if self._chosen is None:
            if self.time >= self.model.horizon:
                raise ExecutionError(f"the horizon, t = {self.model.horizon}, is reached: no action is left")
            if self.following is None and self._out_of_memory():
                self._start_following(self.search.lower.vector(self._node.t, self._node.lb_row))
            if self.following is not None:
                vector = self.following
                chosen = vector.action_at(self._vectors.own)
            else:
                n = self._node
                with recursion_headroom(self.model.horizon):  # in any process: a worker has the default limit
                    self._think()
                vector = self.search.lower.vector(n.t, n.lb_row)
                chosen = vector.action_at(n.own)
            if chosen is None:
                raise ExecutionError(f"no observer action applies at t = {self.time}")
            self._chosen, self._vector = chosen.index, vector
        return self._chosen

    def _out_of_memory(self) -> bool:
        return self.budget.spent() and self.budget.stopped_by == "max-memory"

    def update(self, action: int, observation: Observation) -> None:
        """Follow the observation of the step taken; a KeyError when the
        current belief rules it out (the state is then unchanged)."""
        m = self.model
        if self.time >= m.horizon:
            raise ExecutionError(f"the horizon, t = {m.horizon}, is reached: no step is left to observe")
        if self.following is None and self._out_of_memory():
            # the plan of the action taken (the node's, if none was asked for)
            self._start_following(self._vector if self._vector is not None and self._chosen == action
                                  else self.search.lower.vector(self._node.t, self._node.lb_row))
        if self.following is not None:
            self._follow(action, observation)
            return
        s = self.search
        with recursion_headroom(m.horizon):
            branch = s._branch_for(self._node, m.actions[action])  # noqa: SLF001 - the search's own AND node
        observations = s.sparse.observations
        # the branch's children are the posteriors of its observations (those of positive probability)
        children = [c for o, c in zip(branch.outcomes, branch.children) if observations[o.obs] == observation]
        if not children:
            raise KeyError(f"observation impossible under the current belief: {observation}")
        self._node = children[0]
        self._belief = s.sparse.belief(self._node.ids, self._node.probs)
        self.time += 1
        self._chosen = self._vector = None

    def _follow(self, action: int, observation: Observation) -> None:
        """A step past the memory limit: the exact posterior by the belief
        tracker, in no search structure, and the plan's next vector -- its
        child for this observation, else its default (the own-task plan).
        Following the plan it acted on, the observer still earns at least the
        lower bounds it reported before; if the action taken is not the
        plan's, the own-task plan continues."""
        m = self.model
        a = m.actions[action]
        vector = self.following
        on_plan = self._chosen == action and vector.action_at(self._vectors.own) is a
        self._vectors = self._tracker.update(self._vectors, a, observation)  # a KeyError changes nothing
        if not on_plan:
            nxt = self.search.lower.base[self.time + 1] if self.time + 1 < m.horizon else vector
        elif vector.policy is not None:
            nxt = vector.default
        else:
            obs = self.search.sparse._obs_ids.get(observation)  # noqa: SLF001 - interned ids, none added
            nxt = vector.children.get(obs, vector.default) if obs is not None else vector.default
        self.following = nxt if nxt is not None else vector
        self.time += 1
        self._chosen = self._vector = None
