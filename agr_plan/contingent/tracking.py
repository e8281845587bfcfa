"""Exact belief updates as numpy vectors over (goal, hidden part).

Every hypothesis of a belief shares the observer's own atoms (they are
observed), so a belief is the own part and a vector over pairs
``(goal, hidden)`` (:mod:`~agr_plan.contingent.factored`).  Where the action
taken factors, a step is the target's Boltzmann (or optimal) chain of that
goal -- one sparse row per ``(goal, hidden)``, built once and kept in flat
arrays -- followed by a mask: the successors whose sensed atoms show what
was observed.  So an update is one ragged gather, a product, a mask and a
group-by, whatever the number of hypotheses; Python runs only for rows and
hidden parts met for the first time.  Actions that do not factor take the
model's step per hypothesis, as :meth:`AgrModel.step
<agr_plan.compile.model.AgrModel.step>` gives it.

The posterior is the one :meth:`AgrModel.outcomes
<agr_plan.compile.model.AgrModel.outcomes>` computes, hypothesis for
hypothesis (``tests/contingent/test_tracking.py``).  It is what the online
observer follows past its memory limit
(:mod:`~agr_plan.contingent.replanning`): the rows are kept here in
compact form (16 bytes a successor), not in the model's and the target
model's per-state tables of Python tuples, which would grow with every
state the belief moves into.

Memory per hidden part met: its integer, one dictionary entry and 8 bytes
per goal of row index; per row, 16 bytes and 16 bytes per successor; per
sensed mask in the small cache (:data:`SENSED_CACHE`), 8 bytes per hidden
part.
"""

from __future__ import annotations

from collections import OrderedDict
from typing import Callable

import numpy as np

from agr_plan.compile.model import AgrModel, Belief, Observation, ObserverAction
from agr_plan.contingent.factored import FactoredSteps
from agr_plan.contingent.sparse import Grow, ragged
from agr_plan.task.task import SPREAD, state_key

#: how many sensed masks keep their table of sensed values (one per own
#: position the observer senses from, in practice; the oldest is dropped)
SENSED_CACHE = 8


class Vectors:
    """A belief as vectors: the own part every hypothesis shares, and per
    hypothesis its goal, hidden part (an id of a :class:`BeliefTracker`)
    and probability, sorted by (goal, hidden id).  Immutable by convention
    (an update makes a new one), so executors holding one copy shallowly."""

    __slots__ = ("own", "goals", "hidden", "probs", "_belief")

    def __init__(self, own: int, goals: np.ndarray, hidden: np.ndarray, probs: np.ndarray,
                 belief: Belief | None = None) -> None:
        self.own = own
        self.goals = goals
        self.hidden = hidden
        self.probs = probs
        self._belief = belief  # the model's Belief, once built

    def __len__(self) -> int:
        return len(self.probs)


class BeliefTracker:
    """Exact posteriors of ``model`` as :class:`Vectors` (module docstring):
    the rows and hidden parts met, shared by every belief it makes (they are
    only ever appended to).  :meth:`update` raises :class:`KeyError` when the
    observation is impossible under the belief."""

    def __init__(self, model: AgrModel, factored: FactoredSteps) -> None:
        self.model = model
        self.factored = factored
        self._own_mask = model.own_mask
        #: hidden parts met, numbered
        self.hiddens: list[int] = []
        self._hidden_ids: dict[tuple[int, int], int] = {}  # (hidden % SPREAD, hidden) -> id
        self._row_of = [Grow(np.int64, -1) for _ in range(model.n_goals)]  # per goal, by hidden id
        self._start = Grow(np.int64, 0)
        self._length = Grow(np.int64, 0)
        self._succ = Grow(np.int64, 0)
        self._prob = Grow(np.float64, 0.0)
        self._n_rows = 0
        self._filled = 0
        self._sensed: OrderedDict[int, tuple[Grow, dict[int, int]]] = OrderedDict()

    # -- beliefs -----------------------------------------------------------
    def _intern(self, hidden: int) -> int:
        key = (hidden % SPREAD, hidden)  # as task.state_key: grid states hash badly alone
        k = self._hidden_ids.get(key)
        if k is None:
            k = self._hidden_ids[key] = len(self.hiddens)
            self.hiddens.append(hidden)
        return k

    def vectors(self, belief: Belief) -> Vectors:
        """``belief`` as vectors."""
        entries = belief.entries
        own = entries[0][1] & self._own_mask
        n = len(entries)
        goals = np.fromiter((g for g, _, _ in entries), dtype=np.int64, count=n)
        hidden = np.fromiter((self._intern(s ^ own) for _, s, _ in entries), dtype=np.int64, count=n)
        probs = np.fromiter((p for _, _, p in entries), dtype=np.float64, count=n)
        order = np.lexsort((hidden, goals))
        return Vectors(own, goals[order], hidden[order], probs[order], belief)

    def some_state(self, v: Vectors) -> int:
        """A state of the belief (its own part is every hypothesis')."""
        return v.own | self.hiddens[int(v.hidden[0])]

    def goal_marginal(self, v: Vectors) -> tuple[float, ...]:
        """P(goal) for every goal, in the model's order."""
        return tuple(np.bincount(v.goals, weights=v.probs, minlength=self.model.n_goals).tolist())

    def belief(self, v: Vectors) -> Belief:
        """The belief as the model's :class:`~agr_plan.compile.model.Belief`
        (entries sorted by (goal, state)); built on demand, then kept with
        the vectors."""
        if v._belief is None:  # noqa: SLF001 - the vectors' own cache
            # each (goal, hidden id) once: no dictionary
            v._belief = Belief.from_items(((g, s), p) for g, s, p in self.entries(v))  # noqa: SLF001
        return v._belief  # noqa: SLF001

    def entries(self, v: Vectors):
        """``(goal, state, probability)`` of each hypothesis of ``v``, in the
        vectors' order (not the :class:`Belief`'s), without building one."""
        own, hiddens = v.own, self.hiddens
        return ((g, own | hiddens[h], p) for g, h, p in zip(v.goals.tolist(), v.hidden.tolist(), v.probs.tolist()))

    def per_hypothesis(self, v: Vectors, table: list[Grow], value: Callable[[int, int], float]) -> np.ndarray:
        """``value(goal, hidden)`` at each hypothesis of ``v``, kept in
        ``table`` (one :class:`Grow` per goal, by hidden id, ``nan`` where
        not computed yet) -- for values of the hidden part alone, such as a
        crude bound's goal delay."""
        hiddens = self.hiddens

        def fill(g: int, k: int) -> None:
            table[g].a[k] = value(g, hiddens[k])

        return self._per_goal(v, table, np.isnan, fill)

    def _per_goal(self, v: Vectors, tables: list[Grow], missing: Callable[[np.ndarray], np.ndarray],
                  fill: Callable[[int, int], None]) -> np.ndarray:
        """``tables[goal][hidden id]`` at each hypothesis of ``v``, after
        ``fill(goal, hidden id)`` wherever ``missing`` marks the entry (once
        per distinct entry; ``fill`` may intern new hidden parts)."""
        out = np.empty(len(v.probs), dtype=tables[0].a.dtype)
        n_hidden = len(self.hiddens)
        for g in np.unique(v.goals).tolist():
            sel = v.goals == g
            ids = v.hidden[sel]
            vals = tables[g].ensure(n_hidden)[ids]
            gaps = missing(vals)
            if gaps.any():
                for k in np.unique(ids[gaps]).tolist():
                    fill(g, k)
                vals = tables[g].a[ids]
            out[sel] = vals
        return out

    # -- updates -----------------------------------------------------------
    def update(self, v: Vectors, action: ObserverAction, observation: Observation) -> Vectors:
        """The posterior of ``v`` after ``action`` and ``observation``."""
        if self.factored.factors[action.index]:
            return self._update_factored(v, action, observation)
        return self._update_by_steps(v, action, observation)

    def _rows_of(self, v: Vectors) -> np.ndarray:
        """The row of every hypothesis of ``v``, built where missing."""
        return self._per_goal(v, self._row_of, lambda r: r < 0, self._build_row)

    def _build_row(self, goal: int, hidden_id: int) -> None:
        moves = self.factored.moves(goal, self.hiddens[hidden_id], store=False)
        r, a = self._n_rows, self._filled
        succ = self._succ.ensure(a + len(moves))
        prob = self._prob.ensure(a + len(moves))
        for j, (q, h2, _) in enumerate(moves):
            succ[a + j] = self._intern(h2)
            prob[a + j] = q
        self._start.ensure(r + 1)[r] = a
        self._length.ensure(r + 1)[r] = len(moves)
        self._row_of[goal].ensure(len(self.hiddens))[hidden_id] = r
        self._n_rows, self._filled = r + 1, a + len(moves)

    def _sensed_values(self, sensed: int, ids: np.ndarray) -> tuple[np.ndarray, dict[int, int]]:
        """The interned value of ``hidden & sensed`` at each hidden id of ``ids``."""
        hit = self._sensed.get(sensed)
        if hit is None:
            hit = self._sensed[sensed] = (Grow(np.int64, -1), {})
            if len(self._sensed) > SENSED_CACHE:
                self._sensed.popitem(last=False)
        else:
            self._sensed.move_to_end(sensed)
        table, values = hit
        a = table.ensure(len(self.hiddens))
        vals = a[ids]
        missing = np.flatnonzero(vals < 0)
        if len(missing):
            hiddens = self.hiddens
            for k in np.unique(ids[missing]).tolist():
                x = hiddens[k] & sensed
                i = values.get(x)
                if i is None:
                    i = values[x] = len(values)
                a[k] = i
            vals = a[ids]
        return vals, values

    def _update_factored(self, v: Vectors, action: ObserverAction, observation: Observation) -> Vectors:
        f, om = self.factored, self._own_mask
        own2, _ = f.own_step(action, v.own)
        sensed = f.sensed(action, own2)
        if observation.own != own2 or observation.sensed != sensed or observation.values & om != own2 & sensed:
            raise KeyError(f"observation impossible under the current belief: {observation}")
        rows = self._rows_of(v)
        lengths = self._length.a[rows]
        pos = ragged(self._start.a[rows], lengths)
        succ = self._succ.a[pos]
        weight = np.repeat(v.probs, lengths) * self._prob.a[pos]
        goals = np.repeat(v.goals, lengths)
        vals, values = self._sensed_values(sensed, succ)
        want = values.get(observation.values & ~om)
        keep = (vals == want) & (weight > 0.0) if want is not None else np.zeros(len(succ), dtype=bool)
        if not keep.any():
            raise KeyError(f"observation impossible under the current belief: {observation}")
        n = len(self.hiddens)
        uniq, inverse = np.unique(goals[keep] * n + succ[keep], return_inverse=True)
        probs = np.bincount(inverse, weights=weight[keep], minlength=len(uniq))
        return Vectors(own2, uniq // n, uniq % n, probs / probs.sum())

    def _update_by_steps(self, v: Vectors, action: ObserverAction, observation: Observation) -> Vectors:
        m, own, hiddens = self.model, v.own, self.hiddens
        weights: dict[tuple[int, int, int], float] = {}  # state_key -> weight
        for g, h, p in zip(v.goals.tolist(), v.hidden.tolist(), v.probs.tolist()):
            for tr in m.step(own | hiddens[h], g, action, record=False):
                if tr.observation == observation and p * tr.probability > 0.0:
                    k = state_key(g, tr.state)
                    weights[k] = weights.get(k, 0.0) + p * tr.probability
        if not weights:
            raise KeyError(f"observation impossible under the current belief: {observation}")
        return self.vectors(Belief.from_items(((g, s), w) for (g, _, s), w in weights.items()))
