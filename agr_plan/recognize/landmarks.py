"""Fact landmarks of the delete relaxation, with their natural orderings.

A *fact landmark* of a fact p is a fact that is true at some point of every
plan that makes p true (Hoffmann, Porteous & Sebastia 2004).  We extract
them by label propagation over the relaxed planning graph (Zhu & Givan
2003; Keyder, Richter & Helmert 2010 show that this finds every causal fact
landmark of the delete relaxation):

* the relaxation: an operator's positive precondition atoms and add effects;
  negative preconditions and deletes are dropped.  A precondition in DNF gives
  one relaxed operator per clause; a conditional effect gives one relaxed
  operator per clause of (precondition ∧ effect condition), adding its atoms;
* labels: L(p) = {p} for p in the initial state s0; for a relaxed operator
  e, L(e) = ∪ L(q) over its precondition atoms q; for any other p,
  L(p) = {p} ∪ ∩ L(e) over the relaxed operators e that add p and whose
  preconditions are reachable.  Unreached facts start at "every fact" and
  labels only shrink, so iterating the equations over the graph (a worklist
  over changed facts) reaches their greatest fixpoint.  Facts no relaxed
  plan reaches have no label: they are unreachable in the real task too.

Semantics (why the labels are landmarks of the real task, with orderings):
take any real plan and the first state in which p is true, p ∉ s0.  The
step into it applies an operator whose precondition clause (and effect
condition) holds really, so every atom q of it was really true; that step is
one of the relaxed operators e adding p, and L(p) ⊆ {p} ∪ L(e).  By
induction on the time at which each q first became true, every fact of
L(q) was true at some point no later than that.  Hence for every q in L(p)
other than p: **q is true in some state strictly before the first state in
which p is true** -- the *natural ordering* q <_n p -- in every plan, and q
is a fact landmark of p.  Orderings are transitive: L(q) ⊆ L(p) for q in L(p).

The landmarks of a goal G (a conjunction of atoms) are L(G) = ∪ L(g) over
g ∈ G.  Labels depend only on the initial state, so they are computed once
per task and shared by every candidate goal.  Landmarks that only delete
effects create (the relaxation cannot see them) and disjunctive landmarks
are not found: the set is sound, and complete for the relaxation.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Sequence

from agr_plan.task.task import Operator, bits


@dataclass(frozen=True, slots=True)
class RelaxedOperator:
    """Precondition atoms and add effects as masks."""

    pre: int
    add: int


def relax(operators: Sequence[Operator]) -> tuple[RelaxedOperator, ...]:
    """The relaxed operators of ``operators`` (module docstring); those
    that add nothing are dropped."""
    out: list[RelaxedOperator] = []
    for op in operators:
        plain = 0
        for e in op.effects:
            if e.condition.is_true:
                plain |= e.add
        for pos, _ in op.precondition.clauses:
            if plain:
                out.append(RelaxedOperator(pos, plain))
            for e in op.effects:
                if not e.condition.is_true and e.add:
                    for cpos, _ in e.condition.clauses:
                        out.append(RelaxedOperator(pos | cpos, e.add))
    return tuple(out)


@dataclass(frozen=True, slots=True)
class LandmarkLabels:
    """``labels[p]``: the mask of the fact landmarks of atom p (p itself
    included), ``None`` when p is unreachable."""

    labels: tuple[int | None, ...]
    init: int

    def reachable(self, atom: int) -> bool:
        return self.labels[atom] is not None

    def of(self, atom: int) -> int:
        """L(atom); raises ValueError for an unreachable atom."""
        lab = self.labels[atom]
        if lab is None:
            raise ValueError(f"atom {atom} is unreachable")
        return lab

    def of_goal(self, atoms: Sequence[int]) -> int | None:
        """L(G) for the conjunction of ``atoms``; None if one is unreachable."""
        m = 0
        for a in atoms:
            lab = self.labels[a]
            if lab is None:
                return None
            m |= lab
        return m

    def orderings(self, landmarks: int) -> tuple[tuple[int, int], ...]:
        """The natural orderings (q, p), q <_n p, among the atoms of mask
        ``landmarks``, sorted."""
        out = []
        for p in bits(landmarks):
            lab = self.labels[p]
            if lab is not None:
                out.extend((q, p) for q in bits(lab & landmarks & ~(1 << p)))
        return tuple(sorted(out))


def landmark_labels(n_atoms: int, operators: Sequence[Operator], init: int) -> LandmarkLabels:
    """The label fixpoint of the module docstring."""
    relaxed = relax(operators)
    pre_bits = [tuple(bits(r.pre)) for r in relaxed]
    add_bits = [tuple(bits(r.add & ~init)) for r in relaxed]  # facts of s0 keep their label {p}
    watchers: list[list[int]] = [[] for _ in range(n_atoms)]
    for i, pb in enumerate(pre_bits):
        for q in pb:
            watchers[q].append(i)
    labels: list[int | None] = [None] * n_atoms
    for p in bits(init):
        labels[p] = 1 << p
    queue = [i for i, pb in enumerate(pre_bits) if all(labels[q] is not None for q in pb)]
    queued = [False] * len(relaxed)
    for i in queue:
        queued[i] = True
    while queue:
        i = queue.pop()
        queued[i] = False
        lab = 0
        for q in pre_bits[i]:
            lq = labels[q]
            if lq is None:
                break
            lab |= lq
        else:
            for p in add_bits[i]:
                offer = lab | (1 << p)
                old = labels[p]
                new = offer if old is None else old & offer
                if new != old:
                    labels[p] = new
                    for j in watchers[p]:
                        if not queued[j]:
                            queued[j] = True
                            queue.append(j)
    return LandmarkLabels(tuple(labels), init)
