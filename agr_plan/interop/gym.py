"""P_AGR as a Gymnasium environment (``pip install agr-plan[gym]``).

:class:`AgrEnv` is a :class:`gymnasium.Env` over the compiled model of a
problem: one episode is one horizon.  ``reset(seed=...)`` draws the true
goal from the prior (and the start state of that goal); ``step(action)``
applies the observer's action, moves the target by its policy (a draw
under a stochastic model) and returns the P_AGR reward of the step.

* actions: ``Discrete(n)`` over the observer's ground actions, in the
  model's order; their names are :attr:`AgrEnv.action_names`;
* observations: ``MultiBinary(k)`` over the k atoms the observer can ever
  observe (its own and every sensable atom, named by
  :attr:`AgrEnv.observation_atoms`): 1 where the step showed the atom true
  (an own atom, or a sensed one); ``info["sensed"]`` names the atoms the
  step sensed (so a 0 there means "seen false"), ``info["action_mask"]``
  marks the actions applicable next;
* an action whose precondition fails leaves the state as it is (as the
  flat POMDP's stationary export does) and earns the variants' "very strong
  penalty", ``-10^6`` (the export computes its own power of ten);
* ``truncated`` at the horizon; episodes never terminate earlier.
"""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np

from agr_plan.application import SolveOptions, build_model
from agr_plan.compile.variants import PENALTY
from agr_plan.contingent.solver import recursion_headroom
from agr_plan.pddl.problem import AgrProblem
from agr_plan.task.task import bits


class AgrEnv(gym.Env):
    """The environment of ``problem`` compiled with the solve options
    (``options``, or by keyword; the horizon, discount, variant and target
    model are what matter here)."""

    metadata = {"render_modes": []}

    def __init__(self, problem: AgrProblem, options: SolveOptions | None = None, **settings: Any) -> None:
        if options is not None and settings:
            raise TypeError("give either `options` or settings by keyword, not both")
        options = options if options is not None else SolveOptions(**settings)
        options.check()
        with recursion_headroom(options.horizon):
            self.model, self.task = build_model(problem, options)
        m = self.model
        self.action_names = tuple(a.name for a in m.actions)
        n_atoms = len(self.task.atoms)
        observable = [i for i in bits(m.own_mask | m.sensable) if i < n_atoms]
        self._observable = np.array(observable, dtype=np.int64)
        self.observation_atoms = tuple(self.task.atoms[i] for i in observable)
        self.action_space = gym.spaces.Discrete(len(m.actions))
        self.observation_space = gym.spaces.MultiBinary(len(observable))
        self._goals = [g for g, p in enumerate(m.prior) if p > 0]
        self._state = 0
        self._goal = 0
        self._t = 0

    def _observation(self, own: int, sensed: int, values: int) -> tuple[np.ndarray, dict]:
        true = own | (values & sensed)
        obs = np.array([(true >> int(i)) & 1 for i in self._observable], dtype=np.int8)
        names = self.task.atoms
        info = {"sensed": [names[i] for i in bits(sensed) if i < len(names)], "action_mask": self._mask(),
                "t": self._t}
        return obs, info

    def _mask(self) -> np.ndarray:
        own = self._state & self.model.own_mask
        return np.array([a.operator.precondition.holds(own) for a in self.model.actions], dtype=np.int8)

    def reset(self, *, seed: int | None = None, options: dict | None = None) -> tuple[np.ndarray, dict]:
        super().reset(seed=seed)
        m = self.model
        weights = np.array([m.prior[g] for g in self._goals], dtype=float)
        self._goal = int(self._goals[self.np_random.choice(len(self._goals), p=weights / weights.sum())])
        starts = [(s, p) for g, s, p in m.initial_belief().entries if g == self._goal]
        probs = np.array([p for _, p in starts], dtype=float)
        self._state = int(starts[self.np_random.choice(len(starts), p=probs / probs.sum())][0])
        self._t = 0
        return self._observation(self._state & m.own_mask, 0, 0)

    def step(self, action: int) -> tuple[np.ndarray, float, bool, bool, dict]:
        m = self.model
        if not self.action_space.contains(action):
            raise ValueError(f"action must be an integer in [0, {len(m.actions)}), got {action!r}")
        act = m.actions[int(action)]
        if not act.operator.precondition.holds(self._state & m.own_mask):
            reward, sensed, values = -PENALTY, 0, 0
        else:
            moves = m.transitions(self._state, self._goal, act)
            k = 0 if len(moves) == 1 else int(self.np_random.choice(len(moves), p=[t.probability for t in moves]))
            move = moves[k]
            reward, self._state = move.reward, move.state
            sensed, values = move.observation.sensed, move.observation.values
        self._t += 1
        obs, info = self._observation(self._state & m.own_mask, sensed, values)
        return obs, float(reward), False, self._t >= m.horizon, info
