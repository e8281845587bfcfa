"""A flat POMDP as numpy arrays: the form its numeric consumers work on.

:class:`FlatPomdp` keeps the rows as tuples, in the order the writers emit
them.  :func:`flat_arrays` turns them once into compressed sparse rows over
the stacked index ``a * n_states + s``:

* ``t_ptr``/``t_next``/``t_prob``/``t_reward``: row ``(a, s)`` holds the
  next states of ``s`` under ``a`` with their probabilities and rewards;
* ``o_ptr``/``o_obs``/``o_prob``: row ``(a, s')`` holds the observation
  distribution of ``s'`` reached by ``a``; ``det_obs[a, s']`` is its
  observation when it is deterministic (one entry), else -1;
* ``reward[a, s]``: the expected immediate reward of ``a`` in ``s``,
  ``sum_s' T(s, a, s') R(s, a, s')`` -- exactly ``R`` itself when every next
  state of positive probability has the same reward ``R`` (the sum would be
  off by rounding, e.g. ``-1.9999999999999998`` for ``-2``).  This is the
  reward the ``.pomdp`` writer exports and the evaluator uses.

:func:`gather` reads many CSR rows at once (the vectorised belief update of
:mod:`~agr_plan.pomdp.evaluate`), and :func:`check_arrays` validates every
row of the model with a handful of array operations.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from agr_plan.errors import ExportError


@dataclass(frozen=True, slots=True, eq=False)
class FlatArrays:
    n_states: int
    n_actions: int
    n_observations: int
    discount: float
    t_ptr: np.ndarray
    t_next: np.ndarray
    t_prob: np.ndarray
    t_reward: np.ndarray
    o_ptr: np.ndarray
    o_obs: np.ndarray
    o_prob: np.ndarray
    det_obs: np.ndarray  # (n_actions, n_states) int64, -1 where not deterministic
    reward: np.ndarray  # (n_actions, n_states)
    start_states: np.ndarray
    start_probs: np.ndarray

    @property
    def deterministic(self) -> bool:
        """Whether every observation row has a single entry."""
        return bool((self.det_obs >= 0).all())


def _csr(rows: list, width: int) -> tuple[np.ndarray, ...]:
    """(ptr, column, value_1, ...) of a list of rows of equal-length tuples."""
    lengths = np.fromiter((len(r) for r in rows), dtype=np.int64, count=len(rows))
    ptr = np.zeros(len(rows) + 1, dtype=np.int64)
    np.cumsum(lengths, out=ptr[1:])
    flat = [x for r in rows for x in r]
    cols = np.array(flat, dtype=np.float64).reshape(-1, width) if flat else np.zeros((0, width))
    return (ptr, cols[:, 0].astype(np.int64)) + tuple(cols[:, k] for k in range(1, width))


def flat_arrays(pomdp) -> FlatArrays:
    """The arrays of a :class:`~agr_plan.pomdp.flat.FlatPomdp` (see the
    module docstring)."""
    ns, na, no = len(pomdp.states), len(pomdp.actions), len(pomdp.observations)
    trows = [row for rows in pomdp.transitions for row in rows]
    orows = [row for rows in pomdp.emissions for row in rows]
    if len(trows) != na * ns or len(orows) != na * ns:
        raise ExportError(f"{na} actions x {ns} states need {na * ns} rows, the model has "
                          f"{len(trows)} transition and {len(orows)} observation rows")
    t_ptr, t_next, t_prob, t_reward = _csr(trows, 3)
    o_ptr, o_obs, o_prob = _csr(orows, 2)
    lengths = np.diff(o_ptr)
    det = np.full(na * ns, -1, dtype=np.int64)
    single = lengths == 1
    det[single] = o_obs[o_ptr[:-1][single]]
    reward = expected_reward(t_ptr, t_prob, t_reward).reshape(na, ns)
    start = sorted(pomdp.start)
    return FlatArrays(ns, na, no, float(pomdp.discount), t_ptr, t_next, t_prob, t_reward, o_ptr, o_obs, o_prob,
                      det.reshape(na, ns), reward,
                      np.array([s for s, _ in start], dtype=np.int64), np.array([p for _, p in start], dtype=float))


def expected_reward(ptr: np.ndarray, prob: np.ndarray, reward: np.ndarray) -> np.ndarray:
    """Per CSR row: ``sum p * r`` over its entries, or exactly ``r`` when
    every entry of positive probability has the reward ``r`` (see the
    module docstring); 0 for a row without such entries."""
    n = len(ptr) - 1
    row_of = np.repeat(np.arange(n), np.diff(ptr))
    mean = np.bincount(row_of, weights=prob * reward, minlength=n)
    live = prob > 0.0
    lo, hi = np.full(n, np.inf), np.full(n, -np.inf)
    np.minimum.at(lo, row_of[live], reward[live])
    np.maximum.at(hi, row_of[live], reward[live])
    return np.where(lo == hi, lo, mean)


def gather(ptr: np.ndarray, rows: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(positions of the entries of ``rows`` in the CSR arrays, the row
    number in ``rows`` of each), in row order."""
    starts = ptr[rows]
    counts = ptr[rows + 1] - starts
    owner = np.repeat(np.arange(len(rows)), counts)
    offsets = np.arange(counts.sum()) - np.repeat(np.cumsum(counts) - counts, counts)
    return starts[owner] + offsets, owner


def check_arrays(f: FlatArrays, names: tuple[tuple[str, ...], tuple[str, ...], tuple[str, ...]],
                 tolerance: float) -> None:
    """Raise :class:`ExportError` naming the first bad row: an index out of
    range, a probability outside [0, 1], a row that does not sum to 1, a
    reward that is not finite, or a bad start belief."""
    states, actions, observations = names
    ns, _, no = f.n_states, f.n_actions, f.n_observations

    def where(kind: str, row: int) -> str:
        a, s = divmod(int(row), ns)
        return f"{kind}({actions[a]}, {states[s]})"

    _check_rows(f.start_states, f.start_probs, np.array([0, len(f.start_states)]), ns, tolerance,
                lambda row: "the start belief")
    _check_rows(f.t_next, f.t_prob, f.t_ptr, ns, tolerance, lambda row: where("T", row))
    bad = ~np.isfinite(f.t_reward)
    if bad.any():
        row = np.searchsorted(f.t_ptr, np.flatnonzero(bad)[0], side="right") - 1
        raise ExportError(f"{where('T', row)}: a reward is not finite")
    _check_rows(f.o_obs, f.o_prob, f.o_ptr, no, tolerance, lambda row: where("O", row))


def _check_rows(cols: np.ndarray, probs: np.ndarray, ptr: np.ndarray, size: int, tolerance: float, where) -> None:
    row_of = np.repeat(np.arange(len(ptr) - 1), np.diff(ptr))
    out = (cols < 0) | (cols >= size)
    if out.any():
        i = np.flatnonzero(out)[0]
        raise ExportError(f"{where(row_of[i])}: index {int(cols[i])} out of range 0..{size - 1}")
    bad = ~np.isfinite(probs) | (probs < -tolerance) | (probs > 1.0 + tolerance)
    if bad.any():
        i = np.flatnonzero(bad)[0]
        raise ExportError(f"{where(row_of[i])}: probability {float(probs[i])} outside [0, 1]")
    sums = np.bincount(row_of, weights=probs, minlength=len(ptr) - 1)
    off = np.abs(sums - 1.0) > tolerance
    if off.any():
        row = np.flatnonzero(off)[0]
        raise ExportError(f"{where(row)}: probabilities sum to {float(sums[row])!r}, not 1")
