"""The bounds the contingent searches work with, as protocols.

Three kinds, each a :class:`typing.Protocol` holding exactly the members the
searches (:mod:`~agr_plan.contingent.exact`, :mod:`~agr_plan.contingent.anytime`
and its helper processes, :mod:`~agr_plan.contingent.parallel`) call:

* :class:`CornerBound` -- an upper bound ``C_t(h)`` per hypothesis known
  for certain (:class:`~agr_plan.contingent.bounds.upper.FullyObservableCorners`,
  :class:`~agr_plan.contingent.bounds.informed.InformedCorners`);
* :class:`UpperBound` -- an upper bound at every belief that tightens with
  backed-up points (:class:`~agr_plan.contingent.bounds.upper.SawtoothUpperBound`,
  over a corner bound);
* :class:`LowerBound` -- alpha vectors: plans whose values at a belief are
  what following them earns (:class:`~agr_plan.contingent.bounds.lower.PointBasedLowerBound`).

Conventions shared by all three: ``t`` is a step ``0 <= t <= H`` (``H`` the
model's horizon; at ``t >= H`` nothing more happens and every value is 0); a
belief is given either by its sorted global hypothesis ids ``ids`` or by
their step-``t`` numbering ``loc`` (:meth:`SparseModel.local
<agr_plan.contingent.sparse.SparseModel.local>`), with probabilities
``probs`` in the same order; several beliefs "laid end to end" are one
concatenation of their ``loc`` and ``probs`` with ``starts[k]`` the first
entry of belief ``k``.  ``V_t(b)`` is the optimal value of belief ``b`` at
step ``t`` (the expected discounted return of the best observer plan over
the remaining steps), ``Q_t(b, a)`` that of taking ``a`` first.

*Admissible* means: an upper bound is never below the optimal value, a lower
bound never above the value the plan it describes earns (hence never above
the optimal value either).  Every value these protocols return is admissible
at every moment; bounds only tighten as points and vectors are added.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Protocol, Sequence, runtime_checkable

import numpy as np

from agr_plan.compile.model import ObserverAction
from agr_plan.contingent.sparse import SparseModel

if TYPE_CHECKING:  # annotations only: the vectors' class lives with their bound
    from agr_plan.contingent.bounds.lower import AlphaVector

__all__ = ["CornerBound", "LowerBound", "UpperBound"]


@runtime_checkable
class CornerBound(Protocol):
    """Upper bounds per hypothesis: ``C_t(h) >= V_t(h)`` for the belief
    certain of ``h``, so that by convexity ``Σ_h b(h) C_t(h) >= V_t(b)`` at
    every belief ``b``.  Values are fixed once computed (a sawtooth point's
    correction is measured against them)."""

    #: how the corners are computed, for reports ("fully observable", "fast informed")
    name: str
    #: the numbering of hypotheses the ids and local ids refer to
    sparse: SparseModel

    def values(self, t: int, loc: np.ndarray) -> np.ndarray:
        """``C_t(h)`` at each step-``t`` local id of ``loc``."""
        ...

    def q_values(self, t: int, actions: Sequence[ObserverAction], ids: np.ndarray,
                 probs: np.ndarray) -> np.ndarray:
        """Per action of ``actions`` (each applicable at the belief): an
        upper bound on ``Q_t(b, a)`` at the belief ``(ids, probs)``."""
        ...

    def action_rows(self, t: int, loc: np.ndarray) -> np.ndarray | None:
        """``Q_t(h, a)`` for every action, one row per local id (-inf where
        not applicable), such that ``max_a Σ_h b(h) Q_t(h, a) >= V_t(b)``;
        None when the bound has no such table."""
        ...

    def action_values(self, t: int, loc: np.ndarray, probs: np.ndarray) -> np.ndarray | None:
        """``Σ_h b(h) Q_t(h, a)`` for every action at the belief (-inf where
        not applicable), whose maximum bounds ``V_t(b)`` from above; None
        when the bound does not give it cheaply."""
        ...


@runtime_checkable
class UpperBound(Protocol):
    """An upper bound at every belief: the corners, lowered by the points
    the search backs up.  Every value returned is ``>= V_t(b)``; a belief's
    bound only falls as points are added, so it can be refreshed against the
    points added since it was last checked (counted per step)."""

    #: the corners every value starts from
    corner_bound: CornerBound

    @property
    def size(self) -> int:
        """Points recorded over all steps."""
        ...

    def points(self, t: int) -> int:
        """Points recorded at step ``t`` (0 at ``t >= H``)."""
        ...

    def belief_bounds(self, t: int, loc: np.ndarray, probs: np.ndarray, starts: np.ndarray
                      ) -> tuple[np.ndarray, np.ndarray | None, np.ndarray]:
        """For beliefs of step ``t < H`` laid end to end: their corner
        values (upper bounds), their corners' action values as rows (None
        where the corners give none; see :meth:`CornerBound.action_values`)
        and their support signatures (a summary :meth:`refine` uses to skip
        points that cannot apply)."""
        ...

    def committed_many(self, q: np.ndarray) -> np.ndarray:
        """Per row of action values ``q``: ``max_a q(a)`` over the
        applicable actions (0 when none is), an upper bound on ``V_t(b)``."""
        ...

    def refine(self, t: int, loc: np.ndarray, probs: np.ndarray, corner: float, current: float,
               seen: int, sig: np.uint64 | None = None, q: np.ndarray | None = None) -> tuple[float, int]:
        """``(min(current, the bound from points seen..), points(t))`` at one
        belief; ``current`` must itself be an upper bound, ``corner`` the
        belief's corner value, ``sig`` and ``q`` its signature and action
        values when known."""
        ...

    def refine_many(self, t: int, loc: np.ndarray, probs: np.ndarray, owner: np.ndarray, corners: np.ndarray,
                    current: np.ndarray, sigs: np.ndarray, q: np.ndarray | None) -> tuple[np.ndarray, int]:
        """:meth:`refine` from the first point for beliefs laid end to end
        (``owner``: the belief of each entry), with the same values as one
        :meth:`refine` each."""
        ...

    def add_point(self, t: int, loc: np.ndarray, probs: np.ndarray, value: float, corner: float,
                  sig: np.uint64 | None = None, q: np.ndarray | None = None,
                  replaces: int | None = None) -> int | None:
        """Record ``value >= V_t(b)`` at the belief (a backed-up bound);
        returns the point's number in step ``t`` (None: not recorded, no
        better than the corners).  ``replaces``: an earlier point of the
        same belief with a higher value, which the new one supersedes at
        every belief and which later looks may skip."""
        ...

    def add_points(self, t: int, lengths: np.ndarray, loc: np.ndarray, probs: np.ndarray,
                   values: np.ndarray) -> int:
        """:meth:`add_point` for beliefs laid end to end (``lengths`` each),
        e.g. another search's points of the same model; returns how many
        were kept (those below their corners)."""
        ...

    def point_arrays(self, t: int, start: int, stop: int
                     ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """Points ``start..stop`` of step ``t`` as (lengths, local ids,
        probabilities, values), the form :meth:`add_points` takes."""
        ...


@runtime_checkable
class LowerBound(Protocol):
    """Alpha vectors per step: each vector ``α`` of step ``t`` is a plan
    from ``t`` on, and ``b·α`` is what following it earns from ``b`` -- a
    lower bound on ``V_t(b)``.  Vectors are numbered by row within their
    step and only added, so a belief's best value only rises and can be
    refreshed against the rows added since it was last checked."""

    #: the numbering of hypotheses the ids and local ids refer to
    sparse: SparseModel
    #: the model's horizon ``H``
    horizon: int

    @property
    def size(self) -> int:
        """Vectors over all steps."""
        ...

    def count(self, t: int) -> int:
        """Vectors of step ``t`` (1 at ``t >= H``: the empty plan)."""
        ...

    def vector(self, t: int, row: int) -> AlphaVector:
        """Vector ``row`` of step ``t``."""
        ...

    def best(self, t: int, loc: np.ndarray, probs: np.ndarray, start: int = 0) -> tuple[float, int]:
        """``(max b·α, its row)`` over the vectors ``start..`` of step ``t``
        at one belief: what that plan earns from it; ``(-inf, -1)`` when
        there are none, ``(0, 0)`` at ``t >= H``."""
        ...

    def best_many(self, t: int, loc: np.ndarray, probs: np.ndarray, starts: np.ndarray
                  ) -> tuple[np.ndarray, np.ndarray]:
        """:meth:`best` over every vector at beliefs of step ``t < H`` laid
        end to end: their values and rows."""
        ...

    def backup(self, t: int, loc: np.ndarray, probs: np.ndarray, action: ObserverAction,
               children: dict[int, int], current: float) -> tuple[float, int] | None:
        """Add the plan "``action``, then vector ``children[o]`` of step
        ``t + 1`` after observation ``o``" if it earns more than ``current``
        at the belief; returns its (value, row) or None (nothing added)."""
        ...

    def add_vectors(self, t: int, plans: list[tuple[ObserverAction, dict[int, AlphaVector], AlphaVector | None]]
                    ) -> list[AlphaVector]:
        """Add the plans (action, children by observation, default child) as
        they are -- e.g. another search's vectors of the same model."""
        ...

    def action_of(self, t: int, row: int, own: int) -> ObserverAction:
        """The first action of vector ``row`` of step ``t`` where the
        observer's own state is ``own``."""
        ...

    def forget_values(self) -> None:
        """Drop the vectors' values at hypotheses (the plans themselves
        stay): for a search that runs no more, whose plans are only
        followed."""
        ...
