"""The flat POMDP of a compiled AGR model (docs/design.md §6).

A flat state is one hypothesis ``(goal, state)`` of :class:`AgrModel` -- the
hidden state, the target's goal and the observer's own atoms together --
optionally with the time step ``t``.  :func:`flatten` enumerates the states
reachable from the support of the initial belief by breadth-first search
under every action applicable in each state, then orders them by their
integer keys (never by hash order), so the same model always gives the same
file.

Two modes:

* **stationary** (``time_indexed=False``): states ``(goal, state)``; the
  model is read as an infinite-horizon discounted POMDP, as the paper ran
  SARSOP.  Its ``H``-step value from the start belief is exactly the value
  of the finite-horizon problem the AND-OR search solves, because the step
  function does not depend on ``t``.
* **time-indexed** (``time_indexed=True``): states ``(t, goal, state)`` for
  ``t < H``, plus one absorbing, zero-reward state ``end`` (with its own
  observation ``end``) entered after step ``H - 1``.  Its infinite-horizon
  value is exactly the ``H``-step value.  Several hypotheses of step
  ``H - 1`` may lead to ``end`` with different rewards; the row then keeps
  their probability-weighted mean reward, which leaves every expected value
  unchanged.

Cassandra's format needs every action defined in every state.  An action
whose precondition (over the observer's own atoms) fails in a state earns
the reward :attr:`FlatPomdp.inapplicable_reward` there -- minus a power of
ten above ``2 * R * L`` (``R`` the largest absolute reward, ``L`` the horizon
for time-indexed models, ``1 / (1 - discount)`` for stationary ones) -- and
leaves the state unchanged (stationary: a self-loop) or ends the episode
(time-indexed: it leads to ``end``, so it adds no states).  No optimal policy
takes it: beliefs never mix own atoms, so applicability is always known and
some applicable action is worth more.  The bundled corridor and map have no
observer preconditions, so their exports contain no such penalties.

Names are readable and valid in both formats: ``g3_at_p0`` is goal 3 with
the single true atom ``(at p0)`` (atoms joined by ``__``; ``goal-met`` /
``observer-goal-met`` for the bookkeeping bits; ``none`` when no atom is
true), time-indexed names carry ``t07_``; actions are sanitised PDDL names
(``open-door_m1``); observations ``o_`` + the observer's own atoms and the
sensed true atoms (``o_none``: nothing sensed, ``o_nothing``: every sensed
atom false).  A name met twice gets ``_2``, ``_3``... in key order.
"""

from __future__ import annotations

import math
import re
from collections import deque
from dataclasses import dataclass, field
from pathlib import Path
from typing import IO, Callable, Hashable, Iterable

from agr_plan.compile.model import AgrModel, Observation
from agr_plan.errors import ExportError
from agr_plan.outfiles import atomic_output
from agr_plan.pomdp.arrays import FlatArrays, check_arrays, flat_arrays
from agr_plan.task.task import bits

#: default bound on the number of flat states :func:`flatten` enumerates
MAX_STATES = 200_000
#: tolerance of the probability checks (rows must sum to 1)
TOLERANCE = 1e-9
#: the key of the absorbing state of time-indexed exports
END = ("end",)

#: one transition row: ((next state, probability, reward), ...), sorted
Row = tuple[tuple[int, float, float], ...]
#: one observation row: ((observation, probability), ...), sorted
Emission = tuple[tuple[int, float], ...]


@dataclass(frozen=True, slots=True)
class IndexMaps:
    """The orderings an export used: key -> flat index.

    For exports of an :class:`AgrModel`, state keys are ``(goal, state)``
    (stationary) or ``(t, goal, state)`` (time-indexed; :data:`END` for the
    absorbing state), action keys are ``ObserverAction.index`` and
    observation keys are :class:`Observation` tuples.  For files read back,
    every key is the name."""

    states: dict[Hashable, int]
    actions: dict[Hashable, int]
    observations: dict[Hashable, int]


@dataclass(frozen=True, slots=True)
class FlatPomdp:
    """An explicit POMDP over integer indices.

    ``transitions[a][s]`` is the row of (next state, probability, reward)
    with the reward of the transition ``(s, a, s')`` (its expectation over
    observations, which is all that any value depends on);
    ``emissions[a][s']`` is the observation row of ``s'`` reached by ``a``;
    ``start`` the sparse start belief.  ``*_keys`` map indices back to the
    model (see :class:`IndexMaps`); ``comments`` become ``#`` lines."""

    states: tuple[str, ...]
    actions: tuple[str, ...]
    observations: tuple[str, ...]
    discount: float
    start: tuple[tuple[int, float], ...]
    transitions: tuple[tuple[Row, ...], ...]
    emissions: tuple[tuple[Emission, ...], ...]
    state_keys: tuple[Hashable, ...] = ()
    action_keys: tuple[Hashable, ...] = ()
    observation_keys: tuple[Hashable, ...] = ()
    comments: tuple[str, ...] = ()
    time_indexed: bool = False
    horizon: int | None = None
    inapplicable_reward: float | None = None
    _cache: dict = field(default_factory=dict, init=False, repr=False, compare=False)

    def index_maps(self) -> IndexMaps:
        def build(keys: tuple, names: tuple[str, ...]) -> dict:
            return {k: i for i, k in enumerate(keys or names)}
        return IndexMaps(build(self.state_keys, self.states), build(self.action_keys, self.actions),
                         build(self.observation_keys, self.observations))

    def arrays(self) -> FlatArrays:
        """The model as numpy arrays (:mod:`~agr_plan.pomdp.arrays`), built
        once and cached."""
        cached = self._cache.get("arrays")
        if cached is None:
            cached = self._cache["arrays"] = flat_arrays(self)
        return cached

    def expected_rewards(self) -> tuple[tuple[float, ...], ...]:
        """``r[a][s]``: the expected immediate reward of ``a`` in ``s``."""
        return tuple(tuple(float(x) for x in row) for row in self.arrays().reward)

    def check(self, tolerance: float = TOLERANCE) -> None:
        """Raise :class:`ExportError` unless every transition and observation
        row and the start belief are probability distributions over valid
        indices (sums within ``tolerance`` of 1) and rewards are finite."""
        na = len(self.actions)
        if not 0.0 < self.discount <= 1.0:
            raise ExportError(f"discount {self.discount} outside (0, 1]")
        for kind, names in (("state", self.states), ("action", self.actions), ("observation", self.observations)):
            if not names:
                raise ExportError(f"the model has no {kind}s")
        if len(self.transitions) != na or len(self.emissions) != na:
            raise ExportError(f"{na} actions but {len(self.transitions)} transition and "
                              f"{len(self.emissions)} observation tables")
        check_arrays(self.arrays(), (self.states, self.actions, self.observations), tolerance)


# --------------------------------------------------------------------------- names

_NAME_OK = re.compile(r"[A-Za-z][A-Za-z0-9_-]*\Z")


def sanitize(text: str) -> str:
    """A PDDL atom or action as a name token: ``(at p0)`` -> ``at_p0``."""
    s = re.sub(r"\s+", "_", text.replace("(", " ").replace(")", " ").strip())
    s = re.sub(r"[^A-Za-z0-9_-]", "_", s)
    return s if s and s[0].isalpha() else "x" + s


def valid_name(name: str) -> bool:
    """Whether ``name`` is a mnemonic both formats accept (a letter, then
    letters, digits, ``_`` or ``-``)."""
    return bool(_NAME_OK.match(name))


def unique_names(names: list[str]) -> tuple[str, ...]:
    """Make names unique in order: the second ``x`` becomes ``x_2``, ..."""
    seen: dict[str, int] = {}
    taken = set(names)
    out = []
    for n in names:
        if n not in seen:
            seen[n] = 1
            out.append(n)
            continue
        k = seen[n]
        while True:
            k += 1
            candidate = f"{n}_{k}"
            if candidate not in taken:
                break
        seen[n] = k
        taken.add(candidate)
        out.append(candidate)
    return tuple(out)


def _atoms(model: AgrModel, mask: int) -> list[str]:
    atoms = model.task.atoms
    out = [sanitize(atoms[i]) for i in bits(mask) if i < len(atoms)]
    if mask & model.goal_flag:
        out.append("goal-met")
    if mask & model.observer_goal_flag:
        out.append("observer-goal-met")
    return out


def state_name(model: AgrModel, goal: int, state: int, t: int | None = None, width: int = 1) -> str:
    body = "__".join(_atoms(model, state)) or "none"
    prefix = "" if t is None else f"t{t:0{width}d}_"
    return f"{prefix}g{goal}_{body}"


def observation_name(model: AgrModel, obs: Observation) -> str:
    parts = _atoms(model, obs.own)
    if obs.sensed:
        parts += _atoms(model, obs.values) or ["nothing"]
    return "o_" + ("__".join(parts) or "none")


# --------------------------------------------------------------------------- flattening


def _merge(parts: list[tuple[float, float]]) -> tuple[float, float]:
    """(probability, reward) of outcomes that reach the same state: the
    summed probability and the probability-weighted mean reward (exactly the
    reward when they agree).  The sum is capped at 1: a float sum of
    probabilities that add up to 1 may round to 1.0000000000000002, which
    SARSOP refuses ("Bad probability")."""
    p = math.fsum(q for q, _ in parts)
    rewards = {r for _, r in parts}
    return min(p, 1.0), rewards.pop() if len(rewards) == 1 else math.fsum(q * r for q, r in parts) / p


def _penalty(max_abs_reward: float, length: float) -> float:
    bound = 2.0 * max(1.0, max_abs_reward) * max(1.0, length) + 1.0
    return -(10.0 ** math.ceil(math.log10(bound)))


def flatten(model: AgrModel, time_indexed: bool = False, max_states: int = MAX_STATES,
            check: Callable[[str], None] | None = None) -> FlatPomdp:
    """The reachable flat POMDP of ``model`` (see the module docstring).

    Raises :class:`ExportError` when more than ``max_states`` flat states are
    reachable, or when the model breaks what the flat formats assume (an
    observation that is not a function of the action and the next state).
    ``check``: a stage limit (:class:`agr_plan.limits.StageLimit`), called
    with ``"export"`` for every hypothesis expanded."""
    if max_states < 1:
        raise ExportError(f"the state limit must be positive, got {max_states}")
    actions = model.actions
    own_mask = model.own_mask
    rows: dict[tuple[int, int, int], tuple[tuple[int, float, float], ...]] = {}  # (g, s, a) -> merged row
    obs_of: dict[tuple[int, int, int], Observation] = {}  # (a, g, s') -> observation

    def too_many(count: int) -> ExportError:
        mode = "time-indexed" if time_indexed else "stationary"
        return ExportError(f"the {mode} POMDP export reached the state limit of {max_states} flat states "
                           f"({count} enumerated so far); use a smaller instance or horizon")

    def expand(g: int, s: int) -> list[tuple[int, int]]:
        """Fill the rows of hypothesis (g, s); return its successors."""
        if check is not None:
            check("export")
        own = s & own_mask
        succ = []
        for a in actions:
            if not a.operator.precondition.holds(own):
                continue
            merged: dict[int, list[tuple[float, float]]] = {}
            for tr in model.transitions(s, g, a):
                if tr.probability <= 0.0:
                    continue
                key = (a.index, g, tr.state)
                old = obs_of.get(key)
                if old is None:
                    obs_of[key] = tr.observation
                elif old != tr.observation:
                    raise ExportError(f"observation of {a.name} in {model.state_label(tr.state)!r} depends on "
                                      "more than the action and the next state; it cannot be exported")
                merged.setdefault(tr.state, []).append((tr.probability, tr.reward))
            rows[(g, s, a.index)] = tuple((s2,) + _merge(parts) for s2, parts in sorted(merged.items()))
            succ.extend((g, s2) for s2 in merged)
        return succ

    start_entries = model.initial_belief().entries
    support = [(g, s) for g, s, p in start_entries if p > 0.0]
    # breadth-first over hypotheses; time-indexed: layer by layer
    if time_indexed:
        horizon = model.horizon
        layers: list[list[tuple[int, int]]] = []
        layer = sorted(set(support)) if horizon > 0 else []
        done: set[tuple[int, int]] = set()
        count = 1
        for t in range(horizon):
            count += len(layer)
            if count > max_states:
                raise too_many(count)
            layers.append(layer)
            nxt: set[tuple[int, int]] = set()
            for g, s in layer:
                if (g, s) not in done:
                    done.add((g, s))
                    expand(g, s)
                for a in actions:
                    row = rows.get((g, s, a.index))
                    if row is not None:  # (inapplicable actions lead to end)
                        nxt.update((g, s2) for s2, _, _ in row)
            layer = sorted(nxt)
        keys: list[Hashable] = [(t, g, s) for t, lay in enumerate(layers) for g, s in lay] + [END]
    else:
        seen = set(support)
        todo = deque(sorted(seen))
        while todo:
            g, s = todo.popleft()
            for h in expand(g, s):
                if h not in seen:
                    seen.add(h)
                    if len(seen) > max_states:
                        raise too_many(len(seen))
                    todo.append(h)
        keys = sorted(seen)
    index = {k: i for i, k in enumerate(keys)}

    # the observation alphabet: what the exported states emit, sorted
    def observe(a_index: int, g: int, s2: int) -> Observation:
        o = obs_of.get((a_index, g, s2))
        if o is None:  # s2 is never reached by this action: any consistent value
            o = obs_of[(a_index, g, s2)] = model.observe(actions[a_index], s2)
        return o

    hyps = sorted({k[-2:] for k in keys if k != END})
    emitted = {observe(a.index, g, s) for a in actions for g, s in hyps}
    obs_keys: list[Hashable] = sorted(emitted)
    if time_indexed:
        obs_keys.append(END)
    obs_index = {o: i for i, o in enumerate(obs_keys)}

    max_abs = max((abs(r) for row in rows.values() for _, _, r in row), default=0.0)
    length = (model.horizon if time_indexed
              else (1.0 / (1.0 - model.discount) if model.discount < 1.0 else model.horizon))
    penalty = _penalty(max_abs, length)
    used_penalty = False
    transitions = []
    emissions = []
    end = index.get(END)
    for a in actions:
        trow: list[Row] = []
        erow: list[Emission] = []
        for k in keys:
            if k == END:
                trow.append(((end, 1.0, 0.0),))
                erow.append(((obs_index[END], 1.0),))
                continue
            if time_indexed:
                t, g, s = k
                erow.append(((obs_index[observe(a.index, g, s)], 1.0),))
                row = rows.get((g, s, a.index))
                if row is None:
                    used_penalty = True
                    trow.append(((end, 1.0, penalty),))
                elif t + 1 >= model.horizon:
                    # the whole row ends the episode: probability 1 exactly
                    trow.append(((end, 1.0, _merge([(q, r) for _, q, r in row])[1]),))
                else:
                    trow.append(tuple(sorted((index[(t + 1, g, s2)], q, r) for s2, q, r in row)))
            else:
                g, s = k
                erow.append(((obs_index[observe(a.index, g, s)], 1.0),))
                row = rows.get((g, s, a.index))
                if row is None:
                    used_penalty = True
                    row = ((s, 1.0, penalty),)
                trow.append(tuple(sorted((index[(g, s2)], q, r) for s2, q, r in row)))
        transitions.append(tuple(trow))
        emissions.append(tuple(erow))

    if time_indexed and model.horizon == 0:
        start: tuple[tuple[int, float], ...] = ((end, 1.0),)
    else:
        start = tuple(sorted((index[(0, g, s) if time_indexed else (g, s)], p)
                             for g, s, p in start_entries if p > 0.0))
    width = len(str(max(model.horizon - 1, 0)))
    state_names = unique_names([
        "end" if k == END else (state_name(model, k[1], k[2], k[0], width) if time_indexed
                                else state_name(model, k[0], k[1])) for k in keys])
    obs_names = unique_names(["end" if o == END else observation_name(model, o) for o in obs_keys])
    action_names = unique_names([sanitize(a.name) for a in actions])
    comments = [
        "agr-plan export of the compiled AGR model (docs/design.md, section 6)",
        f"variant {model.variant}, discount {model.discount}, horizon {model.horizon}, "
        + ("time-indexed: state t<H, absorbing zero-reward 'end' after step H-1" if time_indexed
           else "stationary: infinite-horizon discounted (the H-step value is the AGR value)"),
        f"{len(keys)} states, {len(actions)} actions, {len(obs_keys)} observations",
        "state names: g<goal index>_<true atoms>; goals: "
        + ", ".join(f"g{i} = {name}" for i, name in enumerate(model.task.goal_names)),
    ]
    if used_penalty:
        comments.append(f"an action whose precondition fails earns {penalty!r} and "
                        + ("ends the episode" if time_indexed else "leaves the state unchanged"))
    return FlatPomdp(
        states=state_names, actions=action_names, observations=obs_names, discount=float(model.discount),
        start=start, transitions=tuple(transitions), emissions=tuple(emissions),
        state_keys=tuple(keys), action_keys=tuple(a.index for a in actions), observation_keys=tuple(obs_keys),
        comments=tuple(comments), time_indexed=time_indexed, horizon=model.horizon,
        inapplicable_reward=penalty if used_penalty else None)


def write_lines(lines: Iterable[str], out: str | Path | IO[str], encoding: str = "utf-8",
                check: Callable[[str], None] | None = None) -> None:
    """Write ``lines`` (no newlines) to a path or a text stream, in chunks;
    :class:`ExportError` when the file cannot be written or encoded.  A path
    is written atomically (:func:`agr_plan.outfiles.atomic_output`): a
    failure, a signal or a stage limit (``check``, called with ``"export"``
    for every chunk) mid-export leaves the old file as it was."""
    def emit(f: IO[str]) -> None:
        chunk: list[str] = []
        for line in lines:
            chunk.append(line)
            if len(chunk) >= 4096:
                if check is not None:
                    check("export")
                f.write("\n".join(chunk) + "\n")
                chunk.clear()
        if chunk:
            f.write("\n".join(chunk) + "\n")

    if not isinstance(out, (str, Path)):
        emit(out)
        return
    try:
        with atomic_output(out, "w", encoding=encoding, newline="\n") as f:
            emit(f)
    except UnicodeEncodeError:
        raise ExportError(f"cannot write {out}: the text is not {encoding}") from None
