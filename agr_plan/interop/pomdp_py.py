"""P_AGR for pomdp-py (``pip install agr-plan[pomdp-py]``), and the online
observer as a pomdp-py planner.

:func:`agent_and_environment` builds a pomdp-py
:class:`~pomdp_py.Agent` and :class:`~pomdp_py.Environment` from the
compiled model, so that pomdp-py's planners (POUCT, POMCP) run on it
unchanged:

* a state is a hypothesis ``(goal, state bits, t)``
  (:class:`AgrState`); ``t`` makes the horizon part of the state: at
  ``t = H`` every action self-loops with reward 0;
* the actions are the observer's ground actions (:class:`AgrAction`, by
  index and name); :class:`AgrPolicyModel` offers the applicable ones and
  rolls out uniformly among them, :class:`TaskRollout` rolls out with the
  observer's own task action (the most rewarding own-task action);
* the transition, observation and reward models are the model's own step
  (:meth:`AgrModel.transitions`, :meth:`AgrModel.observe`): the
  observation is a function of the action and the next state;
* the initial belief is a :class:`~pomdp_py.Histogram` over the initial
  hypotheses.

:class:`OnlinePlanner` is a :class:`~pomdp_py.Planner` whose ``plan(agent)``
asks our online observer (:mod:`agr_plan.contingent.replanning`) and whose
``update(agent, action, observation)`` follows the observation with the
exact belief update.
"""

from __future__ import annotations

import random
from typing import Any

import pomdp_py

from agr_plan.compile.model import AgrModel, Observation
from agr_plan.contingent.budget import Budget
from agr_plan.contingent.replanning import ReplanningExecutor
from agr_plan.task.task import SPREAD


class AgrState(pomdp_py.State):
    """A hypothesis at a step: the target's goal, the joint state's bits, ``t``."""

    def __init__(self, goal: int, bits: int, t: int) -> None:
        self.goal, self.bits, self.t = goal, bits, t

    def __hash__(self) -> int:
        # state_key's spread: an int hashes as its value mod 2^61 - 1, and
        # the states of a grid world collide by the thousand without it
        return hash((self.goal, self.bits % SPREAD, self.bits, self.t))

    def __eq__(self, other: object) -> bool:
        return isinstance(other, AgrState) and (self.goal, self.bits, self.t) == (other.goal, other.bits, other.t)

    def __repr__(self) -> str:
        return f"AgrState(goal={self.goal}, bits={self.bits}, t={self.t})"


class AgrAction(pomdp_py.Action):
    """An observer action: its index in the model and its name."""

    def __init__(self, index: int, name: str) -> None:
        self.index, self.name = index, name

    def __hash__(self) -> int:
        return hash(self.index)

    def __eq__(self, other: object) -> bool:
        return isinstance(other, AgrAction) and self.index == other.index

    def __repr__(self) -> str:
        return self.name


class AgrObservation(pomdp_py.Observation):
    """What one step shows the observer (the model's :class:`Observation`;
    None before the first step and past the horizon)."""

    def __init__(self, observation: Observation | None) -> None:
        self.observation = observation

    def __hash__(self) -> int:
        return hash(self.observation)

    def __eq__(self, other: object) -> bool:
        return isinstance(other, AgrObservation) and self.observation == other.observation

    def __repr__(self) -> str:
        return f"AgrObservation({self.observation})"


class _Step:
    """The model's step, shared by the transition and reward models."""

    def __init__(self, model: AgrModel) -> None:
        self.model = model

    def outcomes(self, state: AgrState, action: AgrAction):
        return self.model.transitions(state.bits, state.goal, self.model.actions[action.index])


class AgrTransitionModel(pomdp_py.TransitionModel):
    def __init__(self, step: _Step) -> None:
        self.step = step

    def probability(self, next_state, state, action) -> float:
        if state.t >= self.step.model.horizon:
            return 1.0 if next_state == state else 0.0
        if next_state.goal != state.goal or next_state.t != state.t + 1:
            return 0.0
        return sum(t.probability for t in self.step.outcomes(state, action) if t.state == next_state.bits)

    def sample(self, state, action):
        if state.t >= self.step.model.horizon:
            return state
        moves = self.step.outcomes(state, action)
        move = moves[0] if len(moves) == 1 else random.choices(moves, weights=[t.probability for t in moves])[0]
        return AgrState(state.goal, move.state, state.t + 1)


class AgrObservationModel(pomdp_py.ObservationModel):
    def __init__(self, model: AgrModel) -> None:
        self.model = model

    def _observe(self, next_state, action) -> AgrObservation:
        if next_state.t == 0 or next_state.t > self.model.horizon:
            return AgrObservation(None)
        return AgrObservation(self.model.observe(self.model.actions[action.index], next_state.bits))

    def probability(self, observation, next_state, action) -> float:
        return 1.0 if observation == self._observe(next_state, action) else 0.0

    def sample(self, next_state, action):
        return self._observe(next_state, action)


class AgrRewardModel(pomdp_py.RewardModel):
    def __init__(self, step: _Step) -> None:
        self.step = step

    def sample(self, state, action, next_state) -> float:
        if state.t >= self.step.model.horizon:
            return 0.0
        moves = [t for t in self.step.outcomes(state, action) if t.state == next_state.bits]
        total = sum(t.probability for t in moves)
        return sum(t.probability * t.reward for t in moves) / total if total > 0 else 0.0


class AgrPolicyModel(pomdp_py.RolloutPolicy):
    """The applicable observer actions; rollouts uniform among them."""

    def __init__(self, model: AgrModel) -> None:
        self.model = model
        self.actions = tuple(AgrAction(a.index, a.name) for a in model.actions)

    def get_all_actions(self, state=None, history=None):
        if state is None:
            return list(self.actions)
        own = state.bits & self.model.own_mask
        return [self.actions[a.index] for a in self.model.actions if a.operator.precondition.holds(own)]

    def sample(self, state):
        return random.choice(self.get_all_actions(state))

    def rollout(self, state, history=None):
        return self.sample(state)


def task_action(model: AgrModel) -> int:
    """The observer's own task action: of the own-task (``P``) actions
    applicable at the start, the one of the highest expected immediate
    reward there (the corridor's and the map's ``work``)."""
    belief = model.initial_belief()

    def reward(a) -> float:
        return sum(p * t.probability * t.reward for g, s, p in belief.entries for t in model.transitions(s, g, a))
    task = [a for a in model.applicable(belief) if a.kind == "P"]
    if not task:
        raise ValueError("the observer has no own-task action applicable at the start")
    return max(task, key=reward).index


class TaskRollout(AgrPolicyModel):
    """Rollouts that always take the observer's own task action
    (:func:`task_action`) where it applies, else a uniform one."""

    def __init__(self, model: AgrModel) -> None:
        super().__init__(model)
        self.task = self.actions[task_action(model)]

    def rollout(self, state, history=None):
        actions = self.get_all_actions(state)
        return self.task if self.task in actions else random.choice(actions)


def initial_belief(model: AgrModel) -> pomdp_py.Histogram:
    """The initial hypotheses as a :class:`~pomdp_py.Histogram`."""
    return pomdp_py.Histogram({AgrState(g, s, 0): p for g, s, p in model.initial_belief().entries})


def agent_and_environment(model: AgrModel, *, goal: int, rollout: str = "random",
                          rng: random.Random | None = None) -> tuple[pomdp_py.Agent, pomdp_py.Environment]:
    """A pomdp-py agent (the observer: its belief, models and rollout
    policy, ``"random"`` or ``"task"``) and an environment whose true state
    starts at the target's start for ``goal``."""
    step = _Step(model)
    policy = {"random": AgrPolicyModel, "task": TaskRollout}[rollout](model)
    belief = initial_belief(model)
    agent = pomdp_py.Agent(belief, policy, AgrTransitionModel(step), AgrObservationModel(model), AgrRewardModel(step))
    starts = [(s, p) for g, s, p in model.initial_belief().entries if g == goal]
    pick = (rng or random.Random(0)).choices(starts, weights=[p for _, p in starts])[0][0]
    env = pomdp_py.Environment(AgrState(goal, pick, 0), AgrTransitionModel(step), AgrRewardModel(step))
    return agent, env


class OnlinePlanner(pomdp_py.Planner):
    """Our online observer as a pomdp-py planner: ``plan(agent)`` replans
    from the current belief for ``step_time`` seconds and returns its
    action, ``update(agent, action, observation)`` follows the observation
    (the agent's own belief is left to the caller, e.g.
    :func:`pomdp_py.update_histogram_belief`)."""

    def __init__(self, model: AgrModel, budget: Budget, *, step_time: float, gap: float | None = None,
                 seed: int = 0) -> None:
        self.executor = ReplanningExecutor(model, budget, step_time=step_time, gap=gap, seed=seed)
        self._actions = tuple(AgrAction(a.index, a.name) for a in model.actions)

    def plan(self, agent: Any) -> AgrAction:
        return self._actions[self.executor.action()]

    def update(self, agent: Any, real_action: AgrAction, real_observation: AgrObservation) -> None:
        self.executor.update(real_action.index, real_observation.observation)


def update_belief(model: AgrModel, belief: pomdp_py.Histogram, action: AgrAction,
                  observation: AgrObservation) -> pomdp_py.Histogram:
    """The exact posterior after ``action`` and ``observation`` (Bayes over
    the model's step; pomdp-py's own histogram update looks for the next
    states among the current ones, and ``t`` moves every state on)."""
    act = model.actions[action.index]
    out: dict[AgrState, float] = {}
    for state in belief:
        p = belief[state]
        if p <= 0.0:
            continue
        if state.t >= model.horizon:
            out[state] = out.get(state, 0.0) + p
            continue
        for t in model.transitions(state.bits, state.goal, act):
            if t.observation == observation.observation:
                nxt = AgrState(state.goal, t.state, state.t + 1)
                out[nxt] = out.get(nxt, 0.0) + p * t.probability
    total = sum(out.values())
    if total <= 0.0:
        raise ValueError(f"observation impossible under the belief: {observation}")
    return pomdp_py.Histogram({s: p / total for s, p in out.items()})
