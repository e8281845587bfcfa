"""Transition rows from the parts of a hypothesis, where the model factors.

A hypothesis is ``(goal, state)`` and its state is the observer's own atoms
(``own``, the same for every hypothesis of a belief) joined with the rest
(``hidden``: the target's atoms, what the observer cannot see, the goal
flags).  When an observer action reads and writes only its own atoms, and
the target's move, the goals, and the sensors' conditions keep to their
sides, one step of :meth:`AgrModel.step
<agr_plan.compile.model.AgrModel.step>` splits:

* the action maps ``own`` to ``own'`` with a reward: once per (action, own);
* the target moves ``hidden`` by π_T(· | hidden, goal), paying the goal
  reward where the goal first holds: once per (goal, hidden), shared by
  every own state and every such action -- the target's Boltzmann chain of
  issue #25, computed once per state of the target rather than once per
  joint state;
* the sensed atoms depend on (action, ``own'``), the observation on
  (``own'``, sensed, ``hidden'``).

:class:`FactoredSteps` keeps these three tables over interned parts (small
integers), so that a row costs a few lookups of small tuples instead of the
operations on the whole state.  The rows are those of ``AgrModel.step``
entry for entry, in the same order (``tests/contingent/test_factored.py``
checks it on every bundled domain); actions, or models, that do not factor
are built by ``AgrModel.step`` as before.
"""

from __future__ import annotations

from agr_plan.compile.model import AgrModel, Observation, ObserverAction


class FactoredSteps:
    """The step function of ``model`` over interned (own, hidden) parts,
    for the actions :attr:`factors` marks (module docstring)."""

    def __init__(self, model: AgrModel) -> None:
        self.model = model
        task = model.task
        own = model.own_mask
        self._own_mask = own
        target = model.target
        sensors_own = model.variant_spec.full_sensing or not model._sensor_support & ~own  # noqa: SLF001
        goals_hidden = all(not g.support & own for g in task.goals)
        splits = (task.observer_goal is None and not (target.mask | target.provided) & own
                  and goals_hidden and sensors_own)
        #: per action index: are its rows built from the parts?
        self.factors: tuple[bool, ...] = tuple(
            splits and not (a.operator.read | a.operator.written) & ~own for a in model.actions)
        self._own_step: dict[tuple[int, int], tuple[int, float]] = {}   # (action, own) -> (own', reward)
        self._moves: dict[tuple[int, int], tuple[tuple[float, int, float], ...]] = {}  # (goal, hidden)
        self._sensed: dict[tuple[int, int], int] = {}                    # (action, own') -> sensed mask

    def own_step(self, action: ObserverAction, own: int) -> tuple[int, float]:
        """(own', reward with the variant's penalty) of ``action`` at ``own``."""
        key = (action.index, own)
        hit = self._own_step.get(key)
        if hit is None:
            op = action.operator
            add, delete = op.effect_masks(own)
            hit = self._own_step[key] = ((own & ~delete) | add, op.reward(own) + action.penalty)
        return hit

    def forget_moves(self) -> None:
        """Drop the memoised target moves (computed again, the same, when
        asked for): for callers that read them with ``store=False`` from now
        on."""
        self._moves = {}

    def moves(self, goal: int, hidden: int, *, store: bool = True) -> tuple[tuple[float, int, float], ...]:
        """((probability, hidden', goal reward paid), ...) of the target's
        move from ``hidden`` for ``goal`` (no move once the goal holds), in
        the order of :meth:`AgrModel.step`.  ``store=False`` reads the
        tables (this one's and the target model's) but adds nothing to them:
        for a caller that keeps the rows in its own compact form
        (:mod:`~agr_plan.contingent.tracking`)."""
        key = (goal, hidden)
        hit = self._moves.get(key)
        if hit is None:
            m = self.model
            g = m.task.goals[goal]
            keep = m._keep[goal]  # noqa: SLF001 - the model's own abstraction, applied as its step does
            moves = [(1.0, hidden)] if g.holds(hidden) else m.target.policy(hidden, goal, store=store)
            out = []
            for q, s2 in moves:
                r = 0.0
                if not s2 & m.goal_flag and g.holds(s2):
                    s2 |= m.goal_flag
                    r = m.goal_reward
                out.append((q, s2 & keep, r))
            hit = tuple(out)
            if store:
                self._moves[key] = hit
        return hit

    def sensed(self, action: ObserverAction, own: int) -> int:
        """The atoms sensed after ``action`` in a state of own part ``own``."""
        key = (action.index, own)
        hit = self._sensed.get(key)
        if hit is None:
            m = self.model
            hit = self._sensed[key] = (m.sensable if m.variant_spec.full_sensing
                                       else action.operator.observes | m.sensed_by_sensors(own))
        return hit

    @staticmethod
    def observation(own: int, sensed: int, hidden: int) -> Observation:
        """The observation of the state ``own | hidden`` with ``sensed`` atoms sensed."""
        return Observation(own, sensed, (own | hidden) & sensed)
