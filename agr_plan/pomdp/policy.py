"""Alpha-vector policies: SARSOP's policy files, read back.

``pomdpsol`` writes its lower bound as a set of alpha vectors (the XML
format of SARSOP's ``AlphaPlanePoolSet::writeToFile``)::

    <Policy version="0.1" type="value" model="..." ...>
    <AlphaVector vectorLength="N" numObsValue="K" numVectors="M">
    <Vector action="a" obsValue="x">v_0 v_1 ... v_{N-1} </Vector>
    <SparseVector action="a" obsValue="x"><Entry>i v_i</Entry>...</SparseVector>
    </AlphaVector> </Policy>

``obsValue`` is the value of SARSOP's fully observable state part (always 0
for a ``.pomdp`` file or our flat ``.pomdpx``, whose one state variable is
hidden); each vector is over the ``N`` other states.  The policy maps a
belief ``b`` to the action of the vector with the largest ``alpha . b`` (the
first such vector, as SARSOP does); that inner product is a lower bound on
the belief's value.

:class:`AlphaVectorPolicy` works on flat beliefs (state index ->
probability); :class:`ModelPolicy` applies it to :class:`Belief` objects of
the AGR model through the export's :class:`IndexMaps`, for simulators.
"""

from __future__ import annotations

import io
import xml.etree.ElementTree as ET
from dataclasses import dataclass
from pathlib import Path
from typing import IO, Mapping, Sequence

import numpy as np

from agr_plan.compile.model import Belief
from agr_plan.errors import ExportError
from agr_plan.pomdp.flat import IndexMaps


@dataclass(frozen=True, slots=True)
class AlphaVector:
    """One plane: the action index, SARSOP's observed-state value, and the
    coefficients over the (hidden) states."""

    action: int
    obs_value: int
    values: tuple[float, ...]


#: a flat belief: a mapping state -> probability, a sequence of
#: (state, probability) pairs, or a dense sequence of probabilities
FlatBelief = Mapping[int, float] | Sequence[tuple[int, float]] | Sequence[float]


def _arrays(belief: FlatBelief, n: int) -> tuple[np.ndarray, np.ndarray]:
    """(state indices, probabilities) of a flat belief in any accepted form."""
    states = getattr(belief, "states", None)
    if isinstance(states, np.ndarray):  # evaluate.SparseBelief
        idx, probs = states, belief.probs  # type: ignore[union-attr]
    elif isinstance(belief, Mapping):
        idx = np.fromiter(belief.keys(), dtype=np.int64, count=len(belief))
        probs = np.fromiter(belief.values(), dtype=float, count=len(belief))
    else:
        items = list(belief)
        if items and isinstance(items[0], (tuple, list)):
            idx = np.array([int(s) for s, _ in items], dtype=np.int64)
            probs = np.array([float(p) for _, p in items], dtype=float)
        else:
            if len(items) != n:
                raise ExportError(f"a dense belief needs {n} probabilities, got {len(items)}")
            dense = np.asarray(items, dtype=float)
            idx = np.flatnonzero(dense)
            probs = dense[idx]
    if len(idx) and (idx.min() < 0 or idx.max() >= n):
        bad = int(idx[(idx < 0) | (idx >= n)][0])
        raise ExportError(f"belief state {bad} outside the policy's {n} states")
    return idx, probs


class AlphaVectorPolicy:
    """A set of alpha vectors over ``n_states`` flat states, held as one
    matrix (a row per vector) with their actions and observed-state values."""

    def __init__(self, vectors: Sequence[AlphaVector], n_states: int, n_obs_values: int = 1,
                 model: str | None = None) -> None:
        for v in vectors:
            if len(v.values) != n_states:
                raise ExportError(f"an alpha vector has {len(v.values)} entries, expected {n_states}")
        matrix = np.array([v.values for v in vectors], dtype=float).reshape(len(vectors), n_states)
        self._init(matrix, np.array([v.action for v in vectors], dtype=np.int64),
                   np.array([v.obs_value for v in vectors], dtype=np.int64), n_obs_values, model)

    @classmethod
    def from_arrays(cls, matrix: np.ndarray, actions: np.ndarray, obs_values: np.ndarray, n_obs_values: int = 1,
                    model: str | None = None) -> "AlphaVectorPolicy":
        """The policy of ``matrix`` (a row per vector), without per-vector objects."""
        self = cls.__new__(cls)
        self._init(np.asarray(matrix, dtype=float), np.asarray(actions, dtype=np.int64),
                   np.asarray(obs_values, dtype=np.int64), n_obs_values, model)
        return self

    def _init(self, matrix: np.ndarray, actions: np.ndarray, obs_values: np.ndarray, n_obs_values: int,
              model: str | None) -> None:
        if not len(matrix):
            raise ExportError("an alpha-vector policy needs at least one vector")
        bad = (obs_values < 0) | (obs_values >= n_obs_values)
        if bad.any():
            raise ExportError(f"obsValue {int(obs_values[bad][0])} outside 0..{n_obs_values - 1}")
        self.matrix = matrix
        self.actions = actions
        self.obs_values = obs_values
        self.n_states = matrix.shape[1]
        self.n_obs_values = n_obs_values
        self.model = model
        self._by_obs = {k: (matrix[obs_values == k], actions[obs_values == k]) for k in range(n_obs_values)}

    def __len__(self) -> int:
        return len(self.matrix)

    @property
    def vectors(self) -> tuple[AlphaVector, ...]:
        """The vectors one by one (built on demand: a large policy is a matrix)."""
        return tuple(AlphaVector(int(a), int(o), tuple(row.tolist()))
                     for a, o, row in zip(self.actions, self.obs_values, self.matrix))

    def __repr__(self) -> str:
        return f"AlphaVectorPolicy({len(self)} vectors over {self.n_states} states)"

    # -- queries ------------------------------------------------------------
    def best(self, belief: FlatBelief, obs_value: int = 0) -> tuple[int, float]:
        """(action index, value lower bound) of the best vector at ``belief``
        (the first of the best, as SARSOP picks)."""
        idx, probs = _arrays(belief, self.n_states)
        matrix, actions = self._by_obs.get(obs_value, (None, None))
        if matrix is None or not len(matrix):
            raise ExportError(f"the policy has no vector for obsValue {obs_value}")
        values = matrix[:, idx] @ probs
        i = int(np.argmax(values))
        return int(actions[i]), float(values[i])

    def action(self, belief: FlatBelief, obs_value: int = 0) -> int:
        return self.best(belief, obs_value)[0]

    def value(self, belief: FlatBelief, obs_value: int = 0) -> float:
        return self.best(belief, obs_value)[1]

    def __call__(self, belief: FlatBelief, steps_to_go: int = 0) -> int:
        """The action at ``belief`` (the signature
        :func:`~agr_plan.pomdp.evaluate.policy_value` expects)."""
        return self.action(belief)

    # -- files ----------------------------------------------------------------
    @classmethod
    def parse(cls, text: str, name: str = "<string>") -> "AlphaVectorPolicy":
        """Parse the text of a SARSOP policy file."""
        return cls._stream(io.BytesIO(text.encode("ISO-8859-1", errors="replace")), name)

    @classmethod
    def read(cls, path: str | Path) -> "AlphaVectorPolicy":
        """Read a SARSOP policy file (``out.policy``), streaming: a policy of
        thousands of dense vectors over tens of thousands of states is a
        file of gigabytes, and only its matrix is kept in memory."""
        try:
            with open(path, "rb") as f:
                return cls._stream(f, str(path))
        except OSError as e:
            raise ExportError(f"cannot read the policy file {path}: {e.strerror}") from None

    @classmethod
    def _stream(cls, source: IO[bytes], name: str) -> "AlphaVectorPolicy":
        n = declared = k = -1
        model = None
        rows: list[np.ndarray] = []
        matrix = None
        actions: list[int] = []
        obs_values: list[int] = []
        depth = 0
        try:
            for event, el in ET.iterparse(source, events=("start", "end")):
                if event == "start":
                    depth += 1
                    if depth == 1:
                        if el.tag != "Policy":
                            raise ExportError(f"{name}: expected a <Policy> element, found <{el.tag}>")
                        model = el.get("model")
                    elif depth == 2 and el.tag == "AlphaVector":
                        try:
                            n = int(el.get("vectorLength", ""))
                            k = int(el.get("numObsValue", "1"))
                            declared = int(el.get("numVectors", "-1"))
                        except ValueError:
                            raise ExportError(f"{name}: <AlphaVector> needs integer "
                                              "vectorLength/numObsValue/numVectors") from None
                        if declared >= 0:
                            matrix = np.empty((declared, n))
                    continue
                depth -= 1
                if depth != 2:
                    continue
                if n < 0:
                    raise ExportError(f"{name}: <{el.tag}> outside <AlphaVector>")
                i = len(actions)
                try:
                    actions.append(int(el.get("action", "")))
                    obs_values.append(int(el.get("obsValue", "")))
                    if el.tag == "Vector":
                        values = np.array((el.text or "").split(), dtype=float)
                    elif el.tag == "SparseVector":
                        values = np.zeros(n)
                        for entry in el.findall("Entry"):
                            j, x = (entry.text or "").split()
                            values[int(j)] = float(x)
                    else:
                        raise ExportError(f"{name}: unexpected <{el.tag}> in <AlphaVector>")
                except (ValueError, IndexError):
                    raise ExportError(f"{name}: malformed <{el.tag}> (vector {i + 1})") from None
                if len(values) != n:
                    raise ExportError(f"{name}: vector {i + 1} has {len(values)} entries, vectorLength is {n}")
                if matrix is not None and i < len(matrix):
                    matrix[i] = values
                else:
                    rows.append(values)
                el.clear()
        except ET.ParseError as e:
            raise ExportError(f"{name}: not a SARSOP policy file (XML error: {e})") from None
        if n < 0:
            raise ExportError(f"{name}: the policy has no <AlphaVector> element")
        if declared >= 0 and declared != len(actions):
            raise ExportError(f"{name}: numVectors is {declared} but the file has {len(actions)} vectors")
        if matrix is None:
            matrix = np.array(rows, dtype=float).reshape(len(rows), n)
        return cls.from_arrays(matrix, np.array(actions, dtype=np.int64), np.array(obs_values, dtype=np.int64),
                               k, model)


class ModelPolicy:
    """An :class:`AlphaVectorPolicy` of an export, applied to beliefs of the
    AGR model it was exported from: ``action(belief, t)`` is the
    ``ObserverAction.index`` to take at step ``t``.

    ``index`` are the maps the writer returned; for a time-indexed export
    the state keys are ``(t, goal, state)``, else ``(goal, state)``."""

    def __init__(self, policy: AlphaVectorPolicy, index: IndexMaps, time_indexed: bool) -> None:
        if policy.n_states != len(index.states):
            raise ExportError(f"the policy has {policy.n_states} states, the export {len(index.states)}")
        self.policy = policy
        self.index = index
        self.time_indexed = time_indexed
        self._action_of = {i: key for key, i in index.actions.items()}

    def flat_belief(self, belief: Belief, t: int = 0) -> list[tuple[int, float]]:
        states = self.index.states
        out = []
        for g, s, p in belief.entries:
            key = (t, g, s) if self.time_indexed else (g, s)
            i = states.get(key)
            if i is None:
                raise ExportError(f"hypothesis {key} is not a state of the export"
                                  + (" (past its horizon?)" if self.time_indexed else ""))
            out.append((i, p))
        return out

    def action(self, belief: Belief, t: int = 0) -> int:
        return self._action_of[self.policy.action(self.flat_belief(belief, t))]

    def value(self, belief: Belief, t: int = 0) -> float:
        """SARSOP's lower bound at ``belief`` (infinite-horizon for a
        stationary export, the remaining ``H - t`` steps for a time-indexed one)."""
        return self.policy.value(self.flat_belief(belief, t))

