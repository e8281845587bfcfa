"""Landmark-based goal recognition (Pereira, Oren & Meneguzzi, AAAI-17;
AIJ 2020): goal completion h_gc and landmark uniqueness h_uniq.

No planner is called: the fact landmarks of every candidate goal come from
one label fixpoint over the relaxed planning graph of the initial state
(:mod:`agr_plan.recognize.landmarks`), and the observations tell which of
them the observed agent has achieved.

* L(g): the landmarks of goal atom g (g included); L(G) = ∪_{g∈G} L(g).
* Achieved landmarks AL(G): those true in the initial state, those among
  the precondition atoms and add effects of an observed action (they were
  true when the action was applied, or right after it), and every landmark
  ordered before one of those (q <_n l and l was true, so q was true
  earlier: with labels, the whole of L(l)).  Partial observations are
  enough: no state needs to be reconstructed.
* h_gc(G) = (1/|G|) Σ_{g∈G} |AL(G) ∩ L(g)| / |L(g)|: the mean completion
  of G's atoms.
* h_uniq(G) = Σ_{l∈AL(G)} U(l) / Σ_{l∈L(G)} U(l), with the uniqueness
  U(l) = 1 / |{G' : l ∈ L(G')}| over the candidate goals.
* The recognised goals: those whose score is at least the best score minus
  the threshold θ (default 0: the goals of maximal score).

Goal atoms that grounding compiled away as always true count as complete
atoms of h_gc (their only landmark is themselves, true initially) and are not
landmarks of h_uniq.  A goal with an unreachable atom scores 0.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Sequence

from agr_plan.errors import OptionError
from agr_plan.pddl.problem import GoalHypothesis
from agr_plan.recognize.landmarks import LandmarkLabels, landmark_labels
from agr_plan.task.ground import atom_name
from agr_plan.task.task import GroundTask, Operator, bits

TOLERANCE = 1e-9


@dataclass(frozen=True, slots=True)
class GoalLandmarks:
    """One candidate goal's landmarks: ``atoms`` its goal atoms present in
    the task (bit indices), ``static`` how many were compiled away as
    always true, ``per_atom[i]`` the mask L(atoms[i]); ``reachable`` False
    when an atom can never hold."""

    atoms: tuple[int, ...]
    static: int
    per_atom: tuple[int, ...]
    reachable: bool

    @property
    def mask(self) -> int:
        """L(G)."""
        m = 0
        for x in self.per_atom:
            m |= x
        return m


def goal_landmarks(task: GroundTask, goals: Sequence[GoalHypothesis], labels: LandmarkLabels) -> list[GoalLandmarks]:
    out = []
    for k, h in enumerate(goals):
        atoms, static = [], 0
        for a in h.atoms:
            i = task.index.get(atom_name(a.predicate, a.args))
            if i is None:
                static += 1
            else:
                atoms.append(i)
        atoms = sorted(set(atoms))
        reachable = not task.goals[k].is_false and all(labels.reachable(i) for i in atoms)
        per_atom = tuple(labels.of(i) for i in atoms) if reachable else ()
        out.append(GoalLandmarks(tuple(atoms), static, per_atom, reachable))
    return out


def observed_facts(op: Operator) -> int:
    """The atoms an observed application of ``op`` shows true: the atoms
    of every clause of its precondition, and its unconditional adds."""
    clauses = op.precondition.clauses
    pre = clauses[0][0] if clauses else 0
    for pos, _ in clauses[1:]:
        pre &= pos
    add = 0
    for e in op.effects:
        if e.condition.is_true:
            add |= e.add
    return pre | add


def achieved(labels: LandmarkLabels, landmarks: int, observed: Sequence[int]) -> int:
    """AL: the landmarks (mask ``landmarks``) of the initial state, of the
    observed facts, and every landmark ordered before one of them."""
    got = labels.init & landmarks
    for facts in observed:
        for l in bits(facts & landmarks & ~got):
            got |= labels.of(l) & landmarks
    return got


def completion(g: GoalLandmarks, got: int) -> float:
    """h_gc of the module docstring."""
    if not g.reachable:
        return 0.0
    n = len(g.atoms) + g.static
    if n == 0:
        return 1.0
    total = float(g.static)
    for lab in g.per_atom:
        total += bin(lab & got).count("1") / bin(lab).count("1")
    return total / n


def uniqueness_weights(goals: Sequence[GoalLandmarks]) -> dict[int, float]:
    """U(l) for every landmark of a reachable goal."""
    count: dict[int, int] = {}
    for g in goals:
        if g.reachable:
            for l in bits(g.mask):
                count[l] = count.get(l, 0) + 1
    return {l: 1.0 / c for l, c in count.items()}


def uniqueness(g: GoalLandmarks, got: int, weights: dict[int, float]) -> float:
    """h_uniq of the module docstring."""
    if not g.reachable:
        return 0.0
    mask = g.mask
    den = sum(weights[l] for l in bits(mask))
    if den == 0:
        return 1.0
    return sum(weights[l] for l in bits(mask & got)) / den


@dataclass(frozen=True, slots=True)
class LandmarkScores:
    """Per goal (file order): its score, the landmarks it has and the ones
    achieved; ``top`` the recognised goals (file order)."""

    scores: tuple[float, ...]
    landmarks: tuple[int, ...]
    achieved: tuple[int, ...]
    reachable: tuple[bool, ...]
    top: tuple[int, ...]


def _goal_completion(gls: Sequence[GoalLandmarks], got: Sequence[int]) -> list[float]:
    return [completion(g, a) for g, a in zip(gls, got)]


def _landmark_uniqueness(gls: Sequence[GoalLandmarks], got: Sequence[int]) -> list[float]:
    weights = uniqueness_weights(gls)
    return [uniqueness(g, a, weights) for g, a in zip(gls, got)]


#: the scores per goal from its landmarks and the achieved ones, by method:
#: h_gc and h_uniq (the module docstring)
LANDMARK_HEURISTICS = {"landmarks-gc": _goal_completion, "landmarks-uniq": _landmark_uniqueness}


def check_threshold(threshold: float) -> None:
    if not (isinstance(threshold, (int, float)) and 0 <= threshold <= 1):
        raise OptionError(f"must be a number in [0, 1], got {threshold}", parameter="threshold")


def landmark_scores(task: GroundTask, goals: Sequence[GoalHypothesis], observed_ops: Sequence[int], method: str,
                    threshold: float = 0.0) -> LandmarkScores:
    """Score every goal given the observed target operators (indices into
    ``task.target_operators``, in the order observed)."""
    heuristic = LANDMARK_HEURISTICS.get(method)
    if heuristic is None:
        raise OptionError(f"must be one of {', '.join(LANDMARK_HEURISTICS)}, got {method!r}", parameter="method")
    check_threshold(threshold)
    labels = landmark_labels(len(task.atoms), task.target_operators, task.init)
    gls = goal_landmarks(task, goals, labels)
    observed = [observed_facts(task.target_operators[j]) for j in observed_ops]
    got = [achieved(labels, g.mask, observed) if g.reachable else 0 for g in gls]
    scores = heuristic(gls, got)
    best = max(scores) if scores else 0.0
    top = tuple(k for k, s in enumerate(scores) if s >= best - threshold - TOLERANCE)
    return LandmarkScores(tuple(scores), tuple(bin(g.mask).count("1") for g in gls),
                          tuple(bin(a).count("1") for a in got), tuple(g.reachable for g in gls), top)
