"""P_AGR as sparse numpy transitions over numbered hypotheses.

The anytime solver does its belief arithmetic on vectors: a belief is the
sorted array of its hypotheses' ids and their probabilities.  This module
numbers hypotheses ``(goal, state)`` globally in the order they are met and
materialises, lazily and once per (hypothesis, action), the sparse row of
:meth:`AgrModel.transitions` -- successor ids, probabilities, rewards and
interned observation ids.  The AND branches of ``(belief, action)`` are then
one ragged gather, a product and a group-by (a stable sort + ``reduceat``),
with exactly the semantics of :meth:`AgrModel.outcomes`.

Per-step dense numbering for the bounds (``local``): alpha vectors and
sawtooth points of step ``t`` live over the hypotheses step ``t`` has met.
"""

from __future__ import annotations

import time

import numpy as np

from agr_plan.compile.model import AgrModel, Belief, Observation, ObserverAction
from agr_plan.contingent.budget import peak_memory_mb
from agr_plan.contingent.factored import FactoredSteps
from agr_plan.contingent.idmap import IdMap
from agr_plan.task.task import SPREAD

ROUND = 12  # digits of the canonical belief key, as Belief uses
#: seconds per transition row assumed before :data:`MEASURED_ROWS` were built
#: (a pessimistic figure: an estimate too low lets a precomputation overrun)
ROW_SECONDS = 2e-4
MEASURED_ROWS = 256
#: MiB of peak memory per row assumed before MEASURED_ROWS were built
ROW_MB = 0.004
#: the most memory the dense step-local tables may take (bytes) before the
#: numbering moves to hash maps
DENSE_BYTES = 256 << 20


def ragged(starts: np.ndarray, lengths: np.ndarray) -> np.ndarray:
    """Positions of the concatenated slices ``[starts[i], starts[i] + lengths[i])``."""
    ends = lengths.cumsum()
    if not len(ends):
        return np.empty(0, dtype=np.int64)
    out = (starts - ends + lengths).repeat(lengths)
    out += np.arange(int(ends[-1]))
    return out


def run_starts(keys: np.ndarray) -> np.ndarray:
    """Where each run of equal values of the non-empty ``keys`` starts."""
    change = np.empty(len(keys), dtype=bool)
    change[0] = True
    np.not_equal(keys[1:], keys[:-1], out=change[1:])
    return change.nonzero()[0]


class Grow:
    """A growable 1-D numpy array with a fill value."""

    __slots__ = ("a", "fill")

    def __init__(self, dtype, fill) -> None:
        self.fill = fill
        self.a = np.full(64, fill, dtype=dtype)

    def ensure(self, n: int) -> np.ndarray:
        if n > len(self.a):
            cap = len(self.a)
            while cap < n:
                cap *= 2
            new = np.full(cap, self.fill, dtype=self.a.dtype)
            new[:len(self.a)] = self.a
            self.a = new
        return self.a


class _Rows:
    """Sparse transition rows of one action: row ``i`` is
    ``data[start[i] : start[i] + length[i]]``."""

    __slots__ = ("start", "length", "succ", "prob", "reward", "obs", "n", "changes", "immediate")

    def __init__(self) -> None:
        self.start = Grow(np.int64, -1)
        self.length = Grow(np.int64, 0)
        self.changes = Grow(np.int8, -1)     # does the action change the state? (-1 unknown)
        self.immediate = Grow(np.float64, np.nan)  # immediate reward r(h, a)
        self.succ = Grow(np.int64, 0)
        self.prob = Grow(np.float64, 0.0)
        self.reward = Grow(np.float64, 0.0)
        self.obs = Grow(np.int64, 0)
        self.n = 0


class Outcome:
    """One observation branch: probability, expected reward, observation id,
    the posterior's ids and probabilities, and its canonical key."""

    __slots__ = ("probability", "reward", "obs", "ids", "probs", "key")

    def __init__(self, probability: float, reward: float, obs: int, ids: np.ndarray, probs: np.ndarray,
                 rounded: np.ndarray) -> None:
        self.probability = probability
        self.reward = reward
        self.obs = obs
        self.ids = ids
        self.probs = probs
        #: as :meth:`SparseModel.key` (``rounded``: ``probs`` rounded to ``ROUND`` digits)
        self.key = ids.tobytes() + rounded.tobytes()


class SparseModel:
    """Numbered hypotheses and lazily built sparse transitions of a model."""

    def __init__(self, model: AgrModel) -> None:
        self.model = model
        self.horizon = model.horizon
        self.own_mask = model.task.observer_mask
        self._ids: dict[tuple[int, int, int], int] = {}  # state_key -> id
        self.hypotheses: list[tuple[int, int]] = []
        self._goal = Grow(np.int64, -1)
        #: own states interned: ``owns[own_of[i]]`` is hypothesis i's own state
        self.owns: list[int] = []
        self._own_ids: dict[int, int] = {}
        self._own_of = Grow(np.int64, -1)
        self.observations: list[Observation] = []
        self._obs_ids: dict[Observation, int] = {}
        self._rows = [_Rows() for _ in model.actions]
        self._applicable: dict[int, tuple[ObserverAction, ...]] = {}
        self._applicable_at = [Grow(np.int8, -1) for _ in model.actions]  # per action, by own-state id
        # per-step local numbering for the bounds, global -> local: a table
        # dense over the global ids at every step (one gather a lookup) while
        # they take at most DENSE_BYTES, then a hash map per step
        # (contingent/idmap.py), which costs a hypothesis only the steps it
        # occurs at
        self._g2l_dense: list[Grow] | None = [Grow(np.int32, -1) for _ in range(model.horizon + 1)]
        self._g2l: list[IdMap] = []
        self._l2g = [Grow(np.int64, -1) for _ in range(model.horizon + 1)]
        self._nloc = [0] * (model.horizon + 1)
        # the factored step (contingent/factored.py): hidden parts interned
        # beside the own ones, hypotheses by their parts, and the tables of
        # the step over part ids
        #: the step from the parts of a hypothesis, where the model factors
        self.factored = FactoredSteps(model)
        self.hiddens: list[int] = []
        self._hidden_ids: dict[int, int] = {}
        self._hidden_of = Grow(np.int64, -1)
        self._by_parts: dict[tuple[int, int, int], int] = {}  # (goal, own id, hidden id) -> id
        self._own_step: dict[tuple[int, int], tuple[int, float, int]] = {}  # (action, own id) -> (own' id, r, sensed)
        self._moves: dict[tuple[int, int], tuple[tuple[float, int, float], ...]] = {}  # (goal, hidden id)
        self._obs_by_parts: dict[tuple[int, int, int], int] = {}  # (own' id, sensed, hidden' id) -> obs id
        self._fill_seconds = 0.0  # time spent building rows, the peak memory they added, and how many
        self._fill_mb = 0.0
        self._filled = 0

    def forget_hypotheses(self) -> None:
        """Drop the hypotheses' numbering and every table over it (the
        transition rows, the step-local ids, the hidden parts and their
        moves): what only a search reads.  The own states with their
        applicable actions and steps, the observations and the factored step
        stay -- what an own-state policy and a belief tracker read.  For a
        search that runs no more (the online observer past its memory limit);
        hypotheses numbered afterwards start again from 0."""
        m = self.model
        self._ids = {}
        self.hypotheses = []
        self._goal = Grow(np.int64, -1)
        self._own_of = Grow(np.int64, -1)
        self._rows = [_Rows() for _ in m.actions]
        self._g2l_dense = [Grow(np.int32, -1) for _ in range(m.horizon + 1)]
        self._g2l = []
        self._l2g = [Grow(np.int64, -1) for _ in range(m.horizon + 1)]
        self._nloc = [0] * (m.horizon + 1)
        self.hiddens = []
        self._hidden_ids = {}
        self._hidden_of = Grow(np.int64, -1)
        self._by_parts = {}
        self._moves = {}
        self._obs_by_parts = {}

    # -- numbering ---------------------------------------------------------
    @property
    def size(self) -> int:
        return len(self.hypotheses)

    def id(self, goal: int, state: int) -> int:
        key = (goal, state % SPREAD, state)  # state_key, inlined: the hottest lookup
        i = self._ids.get(key)
        if i is None:
            own = state & self.own_mask
            i = self._new(goal, state, self._own_id(own), self._hidden_id(state ^ own))
        return i

    @staticmethod
    def _intern(index: dict[int, int], values: list[int], value: int) -> int:
        """``value``'s number in ``values`` (appended when new)."""
        k = index.get(value)
        if k is None:
            k = index[value] = len(values)
            values.append(value)
        return k

    def _own_id(self, own: int) -> int:
        return self._intern(self._own_ids, self.owns, own)

    def _hidden_id(self, hidden: int) -> int:
        return self._intern(self._hidden_ids, self.hiddens, hidden)

    def _new(self, goal: int, state: int, own_id: int, hidden_id: int) -> int:
        """Number the hypothesis (goal, state) of these parts: new to both indexes."""
        i = self._ids[(goal, state % SPREAD, state)] = len(self.hypotheses)
        self._by_parts[(goal, own_id, hidden_id)] = i
        self.hypotheses.append((goal, state))
        self.model.note_met(goal, state)
        self._goal.ensure(i + 1)[i] = goal
        self._own_of.ensure(i + 1)[i] = own_id
        self._hidden_of.ensure(i + 1)[i] = hidden_id
        return i

    def _id_of_parts(self, goal: int, own_id: int, hidden_id: int) -> int:
        i = self._by_parts.get((goal, own_id, hidden_id))
        if i is None:
            i = self._new(goal, self.owns[own_id] | self.hiddens[hidden_id], own_id, hidden_id)
        return i

    def observation_id(self, obs: Observation) -> int:
        i = self._obs_ids.get(obs)
        if i is None:
            i = self._obs_ids[obs] = len(self.observations)
            self.observations.append(obs)
            self.model.note_met(observation=obs)
        return i

    def vector(self, belief: Belief) -> tuple[np.ndarray, np.ndarray]:
        """(sorted ids, probabilities) of a belief."""
        pairs = sorted((self.id(g, s), p) for g, s, p in belief.entries)
        return (np.fromiter((i for i, _ in pairs), dtype=np.int64, count=len(pairs)),
                np.fromiter((p for _, p in pairs), dtype=np.float64, count=len(pairs)))

    def belief(self, ids: np.ndarray, probs: np.ndarray) -> Belief:
        """The model's :class:`Belief` of a vector."""
        hyps = self.hypotheses
        return Belief.from_weights({hyps[i]: p for i, p in zip(ids.tolist(), probs.tolist())})

    def key(self, ids: np.ndarray, probs: np.ndarray) -> bytes:
        return ids.tobytes() + probs.round(ROUND).tobytes()

    def goals(self, ids: np.ndarray) -> np.ndarray:
        return self._goal.a[ids]

    def own(self, ids: np.ndarray) -> int:
        """The observer's own state of a belief (shared by its hypotheses)."""
        return self.owns[int(self._own_of.a[ids[0]])]

    def own_ids(self, ids: np.ndarray) -> np.ndarray:
        """Interned own-state ids of hypotheses (``owns[k]`` is the state)."""
        return self._own_of.a[ids]

    def local(self, t: int, ids: np.ndarray) -> np.ndarray:
        """Step ``t``'s dense numbering of ``ids`` (new ids numbered now, in
        increasing order of their global ids)."""
        dense = self._g2l_dense
        if dense is not None and self.size * len(dense) * 4 > DENSE_BYTES:
            self._to_hash_maps()
            dense = None
        if dense is not None:
            table = dense[t].ensure(self.size)
            loc = table[ids].astype(np.int64)
        else:
            loc = self._g2l[t].get(ids)
        new = loc < 0
        if new.any():
            fresh = np.unique(ids[new])
            n = self._nloc[t]
            numbers = np.arange(n, n + len(fresh))
            if dense is not None:
                table[fresh] = numbers
            else:
                self._g2l[t].insert(fresh, numbers)
            self._l2g[t].ensure(n + len(fresh))[n:n + len(fresh)] = fresh
            self._nloc[t] = n + len(fresh)
            loc[new] = table[ids[new]] if dense is not None else self._g2l[t].get(ids[new])
        return loc

    def _to_hash_maps(self) -> None:
        """Move the step-local numbering from the dense tables to hash maps."""
        self._g2l = []
        for t, n in enumerate(self._nloc):
            m = IdMap()
            m.insert(self._l2g[t].a[:n].copy(), np.arange(n, dtype=np.int64))
            self._g2l.append(m)
        self._g2l_dense = None

    def local_size(self, t: int) -> int:
        return self._nloc[t]

    def global_id(self, t: int, local: int) -> int:
        return int(self._l2g[t].a[local])

    def global_ids(self, t: int, loc: np.ndarray) -> np.ndarray:
        return self._l2g[t].a[loc]

    # -- rows ----------------------------------------------------------------
    def _fill(self, action: ObserverAction, ids: np.ndarray) -> _Rows:
        rows = self._rows[action.index]
        start = rows.start.ensure(self.size)
        todo = ids[start[ids] < 0]
        if len(todo):
            began, peak = time.perf_counter(), peak_memory_mb()
            todo = np.unique(todo)
            if self.factored.factors[action.index]:
                lengths, succ, prob, rew, obs = self._factored_rows(action, todo)
            else:
                lengths, succ, prob, rew, obs = self._model_rows(action, todo)
            n, k = rows.n, len(succ)
            rows.succ.ensure(n + k)[n:n + k] = succ
            rows.prob.ensure(n + k)[n:n + k] = prob
            rows.reward.ensure(n + k)[n:n + k] = rew
            rows.obs.ensure(n + k)[n:n + k] = obs
            ln = np.array(lengths, dtype=np.int64)
            rows.start.ensure(self.size)[todo] = n + np.cumsum(ln) - ln
            rows.length.ensure(self.size)[todo] = ln
            rows.n = n + k
            self._fill_seconds += time.perf_counter() - began
            self._fill_mb += max(0.0, peak_memory_mb() - peak)
            self._filled += len(todo)
        return rows

    def _model_rows(self, action: ObserverAction, todo: np.ndarray) -> tuple[list, list, list, list, list]:
        """The rows of ``todo`` by :meth:`AgrModel.step`: (lengths,
        successor ids, probabilities, rewards, observation ids)."""
        step, hyps, ident, oid = self.model.step, self.hypotheses, self.id, self.observation_id
        lengths, succ, prob, rew, obs = [], [], [], [], []
        for i in todo.tolist():
            g, s = hyps[i]
            trs = step(s, g, action, False)  # the rows are the cache; ids count as met
            lengths.append(len(trs))
            for tr in trs:
                succ.append(ident(g, tr.state))
                prob.append(tr.probability)
                rew.append(tr.reward)
                obs.append(oid(tr.observation))
        return lengths, succ, prob, rew, obs

    def _factored_rows(self, action: ObserverAction, todo: np.ndarray) -> tuple[list, list, list, list, list]:
        """As :meth:`_model_rows`, from the parts of each hypothesis
        (:mod:`~agr_plan.contingent.factored`): the same rows, entry for entry."""
        f = self.factored
        a = action.index
        goals = self._goal.a[todo].tolist()
        owns = self._own_of.a[todo].tolist()
        hiddens = self._hidden_of.a[todo].tolist()
        own_step, moves_of, obs_by_parts = self._own_step, self._moves, self._obs_by_parts
        by_parts, id_of_parts = self._by_parts, self._id_of_parts
        lengths, succ, prob, rew, obs = [], [], [], [], []
        for g, o, h in zip(goals, owns, hiddens):
            step = own_step.get((a, o))
            if step is None:
                own2, r = f.own_step(action, self.owns[o])
                step = own_step[(a, o)] = (self._own_id(own2), r, f.sensed(action, own2))
            o2, r, sensed = step
            moves = moves_of.get((g, h))
            if moves is None:
                moves = moves_of[(g, h)] = tuple((q, self._hidden_id(h2), extra)
                                                 for q, h2, extra in f.moves(g, self.hiddens[h]))
            lengths.append(len(moves))
            for q, h2, extra in moves:
                i = by_parts.get((g, o2, h2))
                succ.append(id_of_parts(g, o2, h2) if i is None else i)
                prob.append(q)
                rew.append(r + extra)
                k = obs_by_parts.get((o2, sensed, h2))
                if k is None:
                    k = obs_by_parts[(o2, sensed, h2)] = self.observation_id(
                        f.observation(self.owns[o2], sensed, self.hiddens[h2]))
                obs.append(k)
        return lengths, succ, prob, rew, obs

    @property
    def row_seconds(self) -> float:
        """Mean seconds to build one hypothesis' transition row so far
        (:data:`ROW_SECONDS` until enough rows were built to tell)."""
        return self._fill_seconds / self._filled if self._filled >= MEASURED_ROWS else ROW_SECONDS

    @property
    def row_mb(self) -> float:
        """Mean rise of the peak memory per hypothesis' transition row built
        so far, in MiB (:data:`ROW_MB` until enough rows were built to tell;
        a row built into memory freed before does not raise the peak, so
        this is a mean over the run, not a count of bytes)."""
        return self._fill_mb / self._filled if self._filled >= MEASURED_ROWS else ROW_MB

    def fill_mb(self, seconds: float) -> float:
        """The memory (MiB) that rows estimated to take ``seconds``
        (:meth:`fill_cost`) would add, at the means measured so far."""
        return seconds / self.row_seconds * self.row_mb

    def fill_cost(self, action: ObserverAction, ids: np.ndarray) -> float:
        """Estimated seconds to build the rows of ``ids`` under ``action``
        that do not exist yet: what a precomputation about to gather them
        checks against its budget (:meth:`Budget.soft_spent
        <agr_plan.contingent.budget.Budget.soft_spent>`)."""
        start = self._rows[action.index].start.ensure(self.size)
        return int(np.count_nonzero(start[ids] < 0)) * self.row_seconds

    def _flags(self, action: ObserverAction, ids: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(changes the state?, immediate reward) per hypothesis."""
        rows = self._rows[action.index]
        ch = rows.changes.ensure(self.size)
        imm = rows.immediate.ensure(self.size)
        todo = ids[ch[ids] < 0]
        if len(todo):
            m = self.model
            apply, hyps = action.operator.apply, self.hypotheses
            trigger = m.trigger_mask(action)
            constant = m.constant_rewards[action.index]
            if constant is not None:
                imm[todo] = constant
            for i in todo.tolist():
                s = hyps[i][1]
                ch[i] = 1 if (trigger is None or s & trigger) and apply(s) != s else 0
                if constant is None:
                    imm[i] = m.reward_of(s, action)
        return ch[ids], imm[ids]

    def applicable_at(self, action: ObserverAction, own_ids: np.ndarray) -> np.ndarray:
        """Is ``action`` applicable at each interned own state (ids as
        :meth:`own_ids` gives them)?"""
        tab = self._applicable_at[action.index].ensure(len(self.owns))
        out = tab[own_ids]
        unknown = out < 0
        if unknown.any():
            holds = action.operator.precondition.holds
            for k in np.unique(own_ids[unknown]).tolist():
                tab[k] = 1 if holds(self.owns[k]) else 0
            out = tab[own_ids]
        return out == 1

    def expansion(self, ids: np.ndarray, by_mask: bool = True
                  ) -> list[tuple[ObserverAction, np.ndarray, np.ndarray, np.ndarray]]:
        """Per applicable action, in index order: the positions in ``ids``
        where it is applicable (by their own states), which of them need
        their transition rows, and which are *inert* (the action changes
        nothing).  Inert actions lead a hypothesis to the same successors --
        and, with the same ``:observe`` mask, to the same observations -- so
        of them only the first per hypothesis (per mask when ``by_mask``) is
        expanded; the others differ from it by their immediate reward only."""
        own = self.own_ids(ids)
        covered: dict[int, np.ndarray] = {}  # mask (0 for all) -> is the position's inert one expanded?
        out = []
        for a in self.model.actions:
            pos = np.flatnonzero(self.applicable_at(a, own))
            if not len(pos):
                continue
            inert = ~self.changes(a, ids[pos])
            seen = covered.setdefault(a.operator.observes if by_mask else 0, np.zeros(len(ids), dtype=bool))
            expand = ~inert | ~seen[pos]
            seen[pos[inert]] = True
            out.append((a, pos, expand, inert))
        return out

    def applicable(self, own: int) -> tuple[ObserverAction, ...]:
        acts = self._applicable.get(own)
        if acts is None:
            acts = self._applicable[own] = tuple(
                a for a in self.model.actions if a.operator.precondition.holds(own))
        return acts

    def candidate_actions(self, ids: np.ndarray, probs: np.ndarray) -> tuple[ObserverAction, ...]:
        """As :meth:`AgrModel.candidate_actions`: applicable actions, of the
        inert ones (changing no hypothesis) only the best per ``:observe``
        mask (all of them lead to the same outcomes)."""
        m = self.model
        full = m.variant_spec.full_sensing
        best_inert: dict[int, tuple[float, ObserverAction]] = {}
        active = []
        hyps = self.hypotheses
        union = 0
        for i in ids.tolist():
            union |= hyps[i][1]
        maybe = m.may_change(union)
        constant = m.constant_rewards
        for a in self.applicable(self.own(ids)):
            if a.index in maybe:
                ch, imm = self._flags(a, ids)
                if ch.any():
                    active.append(a)
                    continue
            key = 0 if full else a.operator.observes
            c = constant[a.index]
            r = c if c is not None else float(self._flags(a, ids)[1] @ probs)
            old = best_inert.get(key)
            if old is None or r > old[0]:
                best_inert[key] = (r, a)
        return tuple(sorted(active + [a for _, a in best_inert.values()], key=lambda a: a.index))

    def changes(self, action: ObserverAction, ids: np.ndarray) -> np.ndarray:
        """Does ``action`` change the state of each hypothesis?"""
        return self._flags(action, ids)[0] == 1

    def immediate(self, action: ObserverAction, ids: np.ndarray) -> np.ndarray:
        """The immediate reward ``r(h, a)`` per hypothesis."""
        return self._flags(action, ids)[1]

    def expected_reward(self, action: ObserverAction, ids: np.ndarray, probs: np.ndarray) -> float:
        c = self.model.constant_rewards[action.index]
        return c if c is not None else float(self._flags(action, ids)[1] @ probs)

    def outcomes(self, ids: np.ndarray, probs: np.ndarray, action: ObserverAction) -> list[Outcome]:
        """The AND branches of (belief, action), in the order of their
        observations (as :meth:`AgrModel.outcomes`)."""
        owner, succ, prob, reward, obs = self.gather(action, ids)
        w = probs[owner] * prob
        wr = w * reward
        n = self.size
        keys = obs * n + succ
        if not len(keys):
            return []
        # group by key: a stable sort keeps each group's entries in their
        # order (reduceat sums a long group pairwise: the totals can differ
        # from a sequential sum in the last bits)
        order = keys.argsort(kind="stable")
        grouped = keys[order]
        first = run_starts(grouped)
        uk = grouped[first]
        wk = np.add.reduceat(w[order], first)
        rk = np.add.reduceat(wr[order], first)
        some = wk > 0.0
        if not some.all():
            uk, wk, rk = uk[some], wk[some], rk[some]
            if not len(uk):
                return []
        ok = uk // n
        sk = uk % n
        starts = run_starts(ok)
        ends = np.empty_like(starts)
        ends[:-1] = starts[1:]
        ends[-1] = len(uk)
        lengths = ends - starts
        p = np.add.reduceat(wk, starts)
        r = np.add.reduceat(rk, starts)
        post = wk / p.repeat(lengths)  # the posteriors, laid end to end
        rounded = post.round(ROUND)
        out = [Outcome(pk, rewk / pk, obs, sk[a:b], post[a:b], rounded[a:b])
               for a, b, pk, rewk, obs in zip(starts.tolist(), ends.tolist(), p.tolist(), r.tolist(),
                                              ok[starts].tolist())]
        observations = self.observations
        out.sort(key=lambda o: observations[o.obs])
        return out

    def gather(self, action: ObserverAction, ids: np.ndarray):
        """The transition rows of ``ids`` under ``action``, concatenated:
        (owner -- the position in ``ids`` of each entry --, successor ids,
        probabilities, rewards, observation ids)."""
        rows = self._fill(action, ids)
        st, ln = rows.start.a[ids], rows.length.a[ids]
        at = ragged(st, ln)
        return (np.arange(len(ids)).repeat(ln), rows.succ.a[at], rows.prob.a[at], rows.reward.a[at],
                rows.obs.a[at])
