"""Parallel trials: helper processes that share their bounds with the search.

The anytime search (:mod:`~agr_plan.contingent.anytime`) runs in the main
process; ``workers - 1`` helpers are forked from it once its model, corners
and root exist, and each runs trials of its own from the same root -- with
the observation branch drawn in proportion to its weighted excess gap
(seeded by the helper's number) rather than the largest, and the children
of its own *lane* preferred (``AnytimeSearch.lane``: child ``j`` of a
branch at step ``t`` belongs to process ``(j + t) mod workers``), so the
processes' trials spread over the tree instead of repeating each other's.

Every ``sync_every`` trials each process hands the others what it learned
since the last exchange: its sawtooth points (upper bounds at beliefs) and
its alpha vectors (plans, valued at every belief).  Both are valid for any
search of the same model, so adding them keeps every bound certified: an
imported point is one more point of the sawtooth, an imported vector one
more plan of ``Γ_t``, and the main search's root bounds and plan take them
in at once.  The exchange is a star: helpers talk to the main process,
which passes each helper's items on to the others.

Hypotheses and observations are numbered by each process in the order it
meets them, so a message carries the sender's new hypotheses ``(goal,
state)`` and observations, and the receiver keeps a map from the sender's
numbers to its own.  Vectors name their children by origin -- ``(process,
row)`` -- so a plan built on an imported vector resolves back in every
process.

The exchange happens at fixed trial counts and every process is
deterministic (the helpers' draws are seeded), so a run without a time
limit gives the same result every time (each side takes in the other's
message of the round before, not the one just sent: one round of slack,
so neither waits for the other's slowest trials); a time limit cuts trials wherever
it falls, as in one process.  Each process gets an equal share of the node
limit and of the memory it did not hold when the processes parted.
Processes are forked (POSIX); where ``fork`` is not available the search
runs in one process.

Why the helpers are not tasks of the batch executor (:mod:`agr_plan.engine`,
``Engine.map(fn, shared, tasks)``): that executor runs independent tasks to
completion and hands back one pickled result each, in any order, on any
machine.  A helper is none of that.  It starts from the main search *as it
is at the fork* -- its sparse model, corners, alpha vectors and memo, held
in memory shared copy-on-write, which a pickled task would have to copy
whole (over the network, for Dask); it never finishes on its own, but
runs trials until the main process stops it, however far it got; it talks
to the main process *while it runs*, every ``sync_every`` trials in both
directions, and the main process runs trials of its own in between
instead of waiting for results; and what it computes is useful only to the
search that forked it, on this machine.  A batch interface would have to
grow a message channel, a kill in the middle and a shared-memory start --
this module's whole content -- for its only caller, so the helpers keep
their own small forked-process protocol here.
"""

from __future__ import annotations

import dataclasses
import multiprocessing
import os
import queue
import random
import threading
import time
import traceback

import numpy as np

from agr_plan.contingent.anytime import AnytimeSearch
from agr_plan.contingent.budget import SearchLimits, peak_memory_mb

#: origin of the vectors that existed when the helpers were forked
SHARED = -1
#: what the main process gets when the time limit passes while it waits
_LATE = object()
#: rounds a helper may run ahead of the main process's answers
SLACK = 1


def fork_available() -> bool:
    """Can helper processes be forked on this platform?"""
    return "fork" in multiprocessing.get_all_start_methods()


class _Peer:
    """What one process knows of another: how much it has sent it and how
    to read the other's numbers."""

    def __init__(self, horizon: int) -> None:
        self.sent_hyps = 0
        self.sent_obs = 0
        self.sent_points = [0] * horizon
        self.sent_vectors = [0] * horizon
        self.hyp_map = np.zeros(0, dtype=np.int64)  # their hypothesis id -> ours
        self.obs_map: list[int] = []  # their observation id -> ours


class Ledger:
    """One process's side of the exchange over its :class:`AnytimeSearch`:
    the origin of each point and vector, what each peer has been sent, and
    how to turn a peer's message into points and vectors here.  Made where
    the processes part (at the fork): the points and vectors that exist
    then are the ones every process has."""

    def __init__(self, search: AnytimeSearch, me: int) -> None:
        self.search = search
        self.me = me
        H = search.horizon
        self.horizon = H
        lower = search.lower
        #: per step, the global reference (origin, row there) of each local vector row
        self.refs: list[list[tuple[int, int]]] = [[(SHARED, r) for r in range(lower.count(t))] for t in range(H)]
        self.rows: list[dict[tuple[int, int], int]] = [{ref: r for r, ref in enumerate(refs)} for refs in self.refs]
        #: per step, the process each vector row came from (this one, a peer, or SHARED)
        self.vector_from: list[list[int]] = [[SHARED] * lower.count(t) for t in range(H)]
        #: per step, the process each sawtooth point came from
        self.point_origin: list[list[int]] = [[SHARED] * search.upper.points(t) for t in range(H)]
        self.peers: dict[int, _Peer] = {}

    def peer(self, k: int) -> _Peer:
        p = self.peers.get(k)
        if p is None:
            p = self.peers[k] = _Peer(self.horizon)
        return p

    def _note_own(self) -> None:
        """Record this process's own points and vectors added since the last look."""
        s = self.search
        for t in range(self.horizon):
            origin = self.point_origin[t]
            origin.extend([self.me] * (s.upper.points(t) - len(origin)))
            refs, rows = self.refs[t], self.rows[t]
            for r in range(len(refs), s.lower.count(t)):
                refs.append((self.me, r))
                rows[(self.me, r)] = r
                self.vector_from[t].append(self.me)

    def _forward(self, came_from: int, to: int) -> bool:
        """Does an item that came from ``came_from`` go to peer ``to``?  The
        main process (0) passes on everything but the peer's own; a helper
        sends only its own (the main process has the rest)."""
        if came_from in (to, SHARED):
            return False
        return self.me == 0 or came_from == self.me

    # -- sending -------------------------------------------------------------
    def message(self, to: int) -> dict:
        """Everything new for peer ``to`` since the last message to it
        (nothing that came from it)."""
        self._note_own()
        s = self.search
        sp, upper, lower = s.sparse, s.upper, s.lower
        p = self.peer(to)
        hyps = sp.hypotheses[p.sent_hyps:]
        obs = sp.observations[p.sent_obs:]
        p.sent_hyps, p.sent_obs = sp.size, len(sp.observations)
        points = []
        vectors = []
        for t in range(self.horizon):
            start, stop = p.sent_points[t], upper.points(t)
            if stop > start:
                keep = np.array([self._forward(o, to) for o in self.point_origin[t][start:stop]])
                if keep.any():
                    ln, loc, probs, values = upper.point_arrays(t, start, stop)
                    entry = np.repeat(keep, ln)
                    points.append((t, ln[keep], sp.global_ids(t, loc[entry]), probs[entry], values[keep]))
                p.sent_points[t] = stop
            start, stop = p.sent_vectors[t], lower.count(t)
            nxt = self.refs[t + 1] if t + 1 < self.horizon else None
            plans = []
            for r in range(start, stop):
                if not self._forward(self.vector_from[t][r], to):
                    continue
                ref = self.refs[t][r]
                alpha = lower.vector(t, r)
                children = [(o, nxt[c.row]) for o, c in sorted(alpha.children.items())]
                default = None if alpha.default is None else nxt[alpha.default.row]
                plans.append((ref, alpha.action.index, children, default))
            if plans:
                vectors.append((t, plans))
            p.sent_vectors[t] = stop
        return {"hyps": hyps, "obs": obs, "points": points, "vectors": vectors,
                "trials": s.stats.trials, "expanded": s.stats.expanded}

    # -- receiving -----------------------------------------------------------
    def absorb(self, sender: int, msg: dict) -> None:
        """Add peer ``sender``'s points and vectors to this search."""
        self._note_own()
        s = self.search
        sp, upper, lower = s.sparse, s.upper, s.lower
        p = self.peer(sender)
        if msg["hyps"]:
            new = np.fromiter((sp.id(g, st) for g, st in msg["hyps"]), dtype=np.int64, count=len(msg["hyps"]))
            p.hyp_map = np.concatenate((p.hyp_map, new))
        p.obs_map.extend(sp.observation_id(o) for o in msg["obs"])
        for t, ln, gids, probs, values in msg["points"]:
            # corners and q_b from this process's own tables: the sawtooth
            # terms of a point must come from the bound that reads them
            added = upper.add_points(t, ln, sp.local(t, p.hyp_map[gids]), probs, values)
            self.point_origin[t].extend([sender] * added)
        actions = s.model.actions
        for t, plans in sorted(msg["vectors"], key=lambda x: -x[0]):  # children (t + 1) first
            rows_next = self.rows[t + 1] if t + 1 < self.horizon else None
            specs = []
            plans = [plan for plan in plans if plan[0] not in self.rows[t]]  # known here already
            for ref, action, children, default in plans:
                kids = {p.obs_map[o]: lower.vector(t + 1, rows_next[c]) for o, c in children}
                dflt = None if default is None else lower.vector(t + 1, rows_next[default])
                specs.append((actions[action], kids, dflt))
            for (ref, *_), alpha in zip(plans, lower.add_vectors(t, specs)):
                self.refs[t].append(ref)
                self.rows[t][ref] = alpha.row
                self.vector_from[t].append(sender)


def _share(limits: SearchLimits, workers: int, main: bool, forked_mb: float) -> SearchLimits:
    """One process's share of the node limit (the main process takes the
    remainder) and of the memory limit: what every process held when they
    parted (``forked_mb``, counted in each one's resident memory) plus an
    equal share of the rest."""
    nodes = limits.max_nodes
    if nodes is not None:
        nodes = nodes // workers + (nodes % workers if main else 0)
    memory = limits.max_memory_mb
    if memory is not None and memory > forked_mb:
        memory = forked_mb + (memory - forked_mb) / workers
    return dataclasses.replace(limits, max_nodes=nodes, max_memory_mb=memory)


def _helper(search: AnytimeSearch, me: int, lanes: int, inbox, outbox, sync_every: int) -> None:
    """A helper process (number ``me`` of ``lanes`` processes): trials, and
    an exchange with the main process every ``sync_every`` of them, until
    the main process kills it."""
    threading.Thread(target=_watch, args=(os.getppid(),), daemon=True).start()
    try:
        search.rng = random.Random(me)
        search.lane = (me, lanes)
        search.progress = None
        ledger = Ledger(search, me)
        owed = 0  # messages the main process has not answered yet
        while True:
            for _ in range(sync_every):
                search.refresh(search.root)
                if search.root.gap <= 0.0 or search.budget.spent():
                    break
                search.step()
            outbox.put(ledger.message(0))
            owed += 1
            if owed > SLACK:  # take the answer to the message before the last
                ledger.absorb(0, inbox.get())
                owed -= 1
    except BaseException:  # reported to the main process, which goes on alone
        outbox.put({"error": traceback.format_exc()})
        outbox.close()
        outbox.join_thread()  # the report is written before the process ends
        raise SystemExit(1)


def _watch(parent: int) -> None:
    """End this helper as soon as its parent is gone (killed outright):
    whatever the helper is doing, even blocked reading a message the
    parent died writing, it never outlives the search."""
    while True:
        time.sleep(0.25)
        if os.getppid() != parent:
            os._exit(0)


class ParallelTrials:
    """The main process's side: forks the helpers, exchanges with them every
    ``sync_every`` trials (the search's :attr:`~AnytimeSearch.trial_hook`),
    and stops them (:meth:`close`)."""

    #: trials between two exchanges
    SYNC_EVERY = 8

    def __init__(self, search: AnytimeSearch, workers: int, sync_every: int | None = None) -> None:
        self.search = search
        self.sync_every = self.SYNC_EVERY if sync_every is None else sync_every
        self.helpers: dict[int, tuple] = {}
        self.ledger = Ledger(search, 0)
        self._since = 0
        self._rounds = 0  # exchanges so far
        self._trials: dict[int, tuple[int, int]] = {}  # per helper: (trials, expanded) at its last message
        budget = search.budget
        self._limits = budget.limits
        if not fork_available():
            workers = 1
        if budget.limits.max_nodes is not None:
            workers = min(workers, max(1, budget.limits.max_nodes))  # no helper with a share of 0 nodes
        if workers <= 1:
            return
        forked = peak_memory_mb()
        helper_limits = _share(self._limits, workers, False, forked)
        budget.limits = helper_limits  # what the forked helpers inherit
        ctx = multiprocessing.get_context("fork")
        try:
            for k in range(1, workers):
                inbox, outbox = ctx.Queue(), ctx.Queue()
                proc = ctx.Process(target=_helper, args=(search, k, workers, inbox, outbox, self.sync_every),
                                   daemon=True)
                proc.start()
                self.helpers[k] = (proc, inbox, outbox)
        except OSError as e:  # e.g. no more processes allowed: go on with those that started
            search.stats.helper_errors.append(f"helper {len(self.helpers) + 1} did not start: {e}")
        budget.limits = _share(self._limits, 1 + len(self.helpers), True, forked) if self.helpers else self._limits
        search.stats.workers = 1 + len(self.helpers)
        if self.helpers:
            # the main process's lane; a helper that did not start leaves
            # its lane to the others' weaker draws (other_lanes)
            search.lane = (0, workers)
            search.trial_hook = self.after_trial

    def after_trial(self, search: AnytimeSearch) -> None:
        self._since += 1
        if self._since >= self.sync_every and self.helpers:
            self._since = 0
            self.exchange()

    def exchange(self) -> None:
        """Take in each helper's message of :data:`SLACK` rounds ago (the
        first rounds have none), pass it on, and send each helper what is
        new for it."""
        self._rounds += 1
        if self._rounds > SLACK and not self._take_in():
            return  # the time is up: the search stops now, with what it has
        for k, (proc, inbox, outbox) in self.helpers.items():
            inbox.put(self.ledger.message(k))

    def _take_in(self) -> bool:
        """Receive and absorb one message from each helper (dropping the
        helpers that died or failed); False if the time limit passed while
        waiting."""
        search = self.search
        received = {}
        for k, (proc, inbox, outbox) in list(self.helpers.items()):
            msg = self._receive(proc, outbox)
            if msg is _LATE:
                return False
            if msg is None or "error" in msg:
                self._drop(k, None if msg is None else msg["error"])
                continue
            received[k] = msg
        for k in sorted(received):
            self.ledger.absorb(k, received[k])
            self._trials[k] = (received[k]["trials"], received[k]["expanded"])
        search.stats.helper_trials = sum(n for n, _ in self._trials.values())
        search.stats.helper_expanded = sum(e for _, e in self._trials.values())
        return True

    def _receive(self, proc, outbox):
        """The helper's next message; None if it died; ``_LATE`` if the
        time limit passed while waiting."""
        budget = self.search.budget
        lim = budget.limits.time_limit
        while True:
            try:
                return outbox.get(timeout=0.2)
            except queue.Empty:
                if not proc.is_alive():
                    return None
                if lim is not None and budget.elapsed() >= lim:
                    return _LATE

    def _drop(self, k: int, error: str | None) -> None:
        """Go on without helper ``k`` (it died, or failed with ``error``)."""
        helper = self.helpers.pop(k)
        why = (error.strip().splitlines() or ["?"])[-1] if error else f"exited with code {helper[0].exitcode}"
        self.search.stats.helper_errors.append(f"helper {k}: {why}")
        _stop(*helper)
        self.search.stats.helpers_lost += 1
        if not self.helpers:  # alone now: no lanes left to share
            self.search.lane = (0, 1)

    def close(self) -> None:
        """Stop the helpers (their last items are not waited for) and give
        the budget its own limits back."""
        for proc, inbox, outbox in self.helpers.values():
            proc.kill()  # all at once, then wait for each
        for helper in self.helpers.values():
            _stop(*helper)
        self.helpers.clear()
        self.search.trial_hook = None
        self.search.budget.limits = self._limits


def _stop(proc, inbox, outbox) -> None:
    """Kill a helper and close its queues.  The queue to it may hold a
    message nobody will read (its feeder thread blocked writing one larger
    than the pipe): read it back so that the thread can end, and never wait
    for it at exit."""
    proc.kill()
    proc.join(1.0)
    try:
        while True:
            inbox.get(timeout=0.05)
    except (queue.Empty, OSError, EOFError, ValueError):
        pass
    inbox.cancel_join_thread()
    inbox.close()
    outbox.close()
