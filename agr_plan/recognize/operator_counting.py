"""Goal recognition by operator counting, solved with HiGHS.

The method of Santos, Meneguzzi, Pereira & Pereira ("An LP-Based Approach
for Goal Recognition as Planning", AAAI-21) and its journal version
(Meneguzzi, Santos, Pereira & Pereira, "Goal Recognition via Linear
Programming", arXiv 2404.07934).  No planner is called: each candidate
goal G gets an operator-counting linear program (Pommerening, Röger,
Helmert & Bonet, ICAPS-14) whose variables ``Y_a >= 0`` count how often a
plan for G applies the ground operator ``a``; its optimum ``h(G)``,
minimising ``Σ cost(a) Y_a``, is an admissible estimate of G's optimal
cost.  The constraint families (``constraints``):

* ``seq``, the state equation (net change constraints; Bonet 2013): for
  every atom p, the plan's net change of p lies between what each
  operator can do to it: ``Σ_a maxnet(a, p) Y_a >= f_min(p) - s0(p)`` and
  ``Σ_a minnet(a, p) Y_a <= f_max(p) - s0(p)``, where ``f_min``/``f_max``
  bound p's value in a goal state (1/1 for a goal atom, 0/0 for a negated
  one, 0/1 otherwise) and ``maxnet``/``minnet`` are the largest and
  smallest change one application of ``a`` can make to p: +1 when ``a``
  may add p while p is false (p not in every precondition clause), -1
  when it must delete p while p is true, and so on (:func:`net_changes`).
  Over STRIPS atoms, without the mutex groups of a SAS+ translation, these
  bounds are weaker than the paper's (an operator "sometimes" produces p
  when nothing says p was false before it).
* ``lmcut``, the disjunctive action landmarks of LM-cut from the initial
  state (Helmert & Domshlak 2009): ``Σ_{a ∈ L} Y_a >= 1`` for every cut L.
  With them the LP is at least LM-cut's own value (the cuts' optimal cost
  partitioning; Bonet & Helmert 2010).

The observations O (ground operators, in order) add *observation
constraints*: ``Y_o >= n_o``, the times ``o`` was observed.  Then ``h_O(G)``
is the LP's optimum with them, ``h(G)`` without, and the score
(``score``) is ``delta = h_O(G) - h(G)``, how much the observations raise
G's estimated cost (the paper's best variant), or ``hobs = h_O(G)``; the
recognised goals are those within ``tolerance`` (cost units) of the
lowest score, ranked by score, then ``h_O``, then file order.  Noisy
observations (the journal version): with a finite ``penalty`` the
observation constraints are soft, ``Y_o + u_o >= n_o`` with ``penalty``
per unit of ``u_o >= 0`` in the objective, so an observation no plan for G
can contain costs at most ``penalty`` instead of making the LP infeasible.
With hard constraints an infeasible LP gives ``h_O = inf``; a goal that
cannot be reached gives ``h = inf``; such goals rank last.

The goal-independent part (the net change matrices, the costs) is built
once per task as sparse arrays and shared by every goal; a goal changes
only the right-hand sides of its goal atoms' rows and its landmark rows.
The goals' LPs are independent, so they are solved side by side, as the
blocks of one block-diagonal LP (:func:`solve_programs`): HiGHS is called
twice per problem (without and with the observations) instead of twice
per goal, and the calls' fixed cost, most of a small LP's, is paid once.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING, Sequence

import numpy as np

from agr_plan.errors import OptionError, SearchError
from agr_plan.recognize.heuristics import RelaxedTask
from agr_plan.task.task import FALSE, Condition, GroundTask, Operator, bits

if TYPE_CHECKING:
    from scipy.sparse import csr_matrix

CONSTRAINT_FAMILIES = ("seq", "lmcut")
SCORES = ("delta", "hobs")
#: LP optima closer than this (relative to max(1, |value|)) are equal
TIE = 1e-6


def parse_constraints(text: str) -> tuple[str, ...]:
    """``seq,lmcut`` -> the families, checked (:class:`OptionError`
    naming ``constraints`` otherwise)."""
    names = tuple(dict.fromkeys(t.strip() for t in str(text).split(",") if t.strip()))
    bad = [n for n in names if n not in CONSTRAINT_FAMILIES]
    if bad or not names:
        raise OptionError(f"must be a comma-separated choice of {', '.join(CONSTRAINT_FAMILIES)}, got {text!r}",
                          parameter="constraints")
    return names


def check_tolerance(value: float) -> None:
    if not (isinstance(value, (int, float)) and math.isfinite(value) and value >= 0):
        raise OptionError(f"must be a finite number >= 0, got {value!r}", parameter="tolerance")


def check_penalty(value: float) -> None:
    if not (isinstance(value, (int, float)) and not math.isnan(value) and value > 0):
        raise OptionError(f"must be a number > 0 (inf: hard observation constraints), got {value!r}",
                          parameter="penalty")


def _common(clauses: Sequence[tuple[int, int]]) -> tuple[int, int]:
    """The atoms every clause requires true, and those every clause requires false."""
    if not clauses:
        return 0, 0
    pos, neg = clauses[0]
    for p, n in clauses[1:]:
        pos &= p
        neg &= n
    return pos, neg


def net_changes(op: Operator) -> tuple[int, int, int, int]:
    """Masks of the atoms ``op`` may produce, must consume, may consume and
    must produce, in one application (PDDL: deletes before adds, so an
    atom both added and deleted ends true):

    * may produce: some effect adds p and p is not required true
      (``maxnet(op, p) = +1``);
    * must consume: p is required true, deleted unconditionally and added
      by no effect (``maxnet = -1``);
    * may consume: some effect deletes p, p is not required false and not
      added unconditionally (``minnet = -1``);
    * must produce: p is required false and added unconditionally
      (``minnet = +1``)."""
    pre_pos, pre_neg = _common(op.precondition.clauses)
    any_add = any_del = plain_add = plain_del = 0
    for e in op.effects:
        any_add |= e.add
        any_del |= e.delete
        if e.condition.is_true:
            plain_add |= e.add
            plain_del |= e.delete
    may_produce = any_add & ~pre_pos
    must_consume = pre_pos & plain_del & ~any_add
    may_consume = any_del & ~pre_neg & ~plain_add
    must_produce = plain_add & pre_neg
    return may_produce, must_consume, may_consume, must_produce


@dataclass(frozen=True, slots=True)
class CountingTask:
    """The goal-independent part of every goal's LP: ``costs`` per
    operator, the net change matrices ``maxnet`` and ``minnet`` (atoms ×
    operators, CSR), the initial state as a 0/1 vector, and which rows
    have a negative ``maxnet`` / positive ``minnet`` entry (the others hold
    trivially unless a goal atom's right-hand side needs them)."""

    costs: np.ndarray
    maxnet: "csr_matrix"
    minnet: "csr_matrix"
    init: np.ndarray
    maxnet_negative: np.ndarray
    minnet_positive: np.ndarray
    relaxed: RelaxedTask
    n_atoms: int

    @staticmethod
    def of(task: GroundTask) -> "CountingTask":
        from scipy.sparse import csr_matrix  # scipy is imported by the first LP, not by every command

        ops = task.target_operators
        n, m = len(task.atoms), len(ops)
        entries: dict[str, tuple[list[int], list[int], list[float]]] = {"mx": ([], [], []), "mn": ([], [], [])}
        for j, op in enumerate(ops):
            may_produce, must_consume, may_consume, must_produce = net_changes(op)
            for key, mask, v in (("mx", may_produce, 1.0), ("mx", must_consume, -1.0),
                                 ("mn", may_consume, -1.0), ("mn", must_produce, 1.0)):
                r, c, d = entries[key]
                for p in bits(mask):
                    r.append(p)
                    c.append(j)
                    d.append(v)
        mats = {k: csr_matrix((d, (r, c)), shape=(n, m)) for k, (r, c, d) in entries.items()}
        init = np.array([(task.init >> i) & 1 for i in range(n)], dtype=float)
        maxnet, minnet = mats["mx"], mats["mn"]
        neg = np.asarray((maxnet < 0).sum(axis=1)).ravel() > 0
        pos = np.asarray((minnet > 0).sum(axis=1)).ravel() > 0
        return CountingTask(np.array([op.cost for op in ops], dtype=float), maxnet, minnet, init, neg, pos,
                            RelaxedTask(n, ops, FALSE), n)


@dataclass(frozen=True, slots=True)
class GoalProgram:
    """One goal's LP without the observations: ``A_ub x <= b_ub`` over the
    operator counts; ``unreachable`` when the goal is false or LM-cut finds
    it unreachable from the initial state (then no LP is solved)."""

    a_ub: "csr_matrix | None"
    b_ub: np.ndarray | None
    landmarks: int
    unreachable: bool = False


def goal_program(ct: CountingTask, task: GroundTask, goal: Condition, families: Sequence[str]) -> GoalProgram:
    """The LP of ``goal`` (module docstring) with the constraint ``families``."""
    from scipy.sparse import csr_matrix, vstack

    if goal.is_false:
        return GoalProgram(None, None, 0, True)
    blocks, rhs = [], []
    n_landmarks = 0
    if "seq" in families:
        pos, neg = _common(goal.clauses)
        fmin = np.zeros(ct.n_atoms)
        fmax = np.ones(ct.n_atoms)
        for p in bits(pos):
            fmin[p] = 1.0
        for p in bits(neg):
            fmax[p] = 0.0
        low = fmin - ct.init  # maxnet Y >= low, i.e. -maxnet Y <= -low
        keep = (low > 0) | ct.maxnet_negative
        blocks.append(-ct.maxnet[keep])
        rhs.append(-low[keep])
        high = fmax - ct.init  # minnet Y <= high
        keep = (high < 0) | ct.minnet_positive
        blocks.append(ct.minnet[keep])
        rhs.append(high[keep])
    if "lmcut" in families:
        value, cuts = ct.relaxed.with_goal(goal).lmcut_landmarks(task.init)
        if value == math.inf:
            return GoalProgram(None, None, 0, True)
        if "lmcut" in families and cuts:
            r = [i for i, cut in enumerate(cuts) for _ in cut]
            c = [a for cut in cuts for a in cut]
            blocks.append(csr_matrix((-np.ones(len(c)), (r, c)), shape=(len(cuts), len(ct.costs))))
            rhs.append(-np.ones(len(cuts)))
            n_landmarks = len(cuts)
    a_ub = vstack(blocks, format="csr") if blocks else csr_matrix((0, len(ct.costs)))
    return GoalProgram(a_ub, np.concatenate(rhs) if rhs else np.zeros(0), n_landmarks)


def _program_arrays(ct: CountingTask, gp: GoalProgram, observed: dict[int, int] | None,
                    penalty: float) -> tuple[np.ndarray, "csr_matrix", np.ndarray, np.ndarray]:
    """The LP of :func:`solve_program` as arrays: (objective, ``A_ub``,
    ``b_ub``, lower bounds); the upper bounds are infinite."""
    from scipy.sparse import csr_matrix, vstack

    m = len(ct.costs)
    observed = observed or {}
    lower = np.zeros(m)
    c, a_ub, b_ub = ct.costs, gp.a_ub, gp.b_ub
    if observed and math.isinf(penalty):
        for j, k in observed.items():
            lower[j] = k
    elif observed:
        ops = sorted(observed)
        u = len(ops)
        # rows -Y_o - u_o <= -n_o over the columns [Y, u]
        obs_rows = csr_matrix((-np.ones(2 * u), (list(range(u)) * 2, ops + [m + i for i in range(u)])),
                              shape=(u, m + u))
        a_ub = vstack([csr_matrix((a_ub.data, a_ub.indices, a_ub.indptr), shape=(a_ub.shape[0], m + u)), obs_rows],
                      format="csr")
        b_ub = np.concatenate([b_ub, -np.array([observed[j] for j in ops], dtype=float)])
        c = np.concatenate([c, np.full(u, float(penalty))])
        lower = np.concatenate([lower, np.zeros(u)])
    return c, a_ub, b_ub, lower


def _linprog(c: np.ndarray, a_ub: "csr_matrix", b_ub: np.ndarray, lower: np.ndarray):
    """HiGHS on ``min c x, A_ub x <= b_ub, x >= lower``: scipy's result
    (status 2: infeasible)."""
    from scipy.optimize import linprog

    res = linprog(c, A_ub=a_ub if a_ub.shape[0] else None, b_ub=b_ub if a_ub.shape[0] else None,
                  bounds=np.column_stack([lower, np.full(len(lower), np.inf)]), method="highs")
    if res.status not in (0, 2):
        raise SearchError(f"the operator-counting LP was not solved: {res.message}")
    return res


def solve_program(ct: CountingTask, gp: GoalProgram, observed: dict[int, int] | None = None,
                  penalty: float = math.inf) -> float:
    """The LP's optimum, with the observation constraints ``observed``
    (operator index -> times observed): hard (lower bounds on the counts)
    with an infinite ``penalty``, else soft.  ``inf`` when the goal is
    unreachable or the hard constraints make the LP infeasible."""
    if gp.unreachable:
        return math.inf
    return _optimum(_program_arrays(ct, gp, observed, penalty))


def _optimum(arrays: tuple[np.ndarray, "csr_matrix", np.ndarray, np.ndarray]) -> float:
    """The optimum of one LP given by :func:`_program_arrays` (inf: infeasible)."""
    res = _linprog(*arrays)
    return math.inf if res.status == 2 else float(res.fun)


#: the most nonzeros of ``A_ub`` one batch of :func:`solve_programs` lays
#: out: beyond it the goals' programs are solved in several batches
BATCH_NONZEROS = 200_000


def solve_programs(ct: CountingTask, gps: Sequence[GoalProgram], observed: dict[int, int] | None = None,
                   penalty: float = math.inf) -> list[float]:
    """:func:`solve_program` of every program, as few linear programs: the
    goals' programs side by side as the blocks of one block-diagonal LP
    (independent blocks: an optimum of the whole is an optimum of each,
    whose value is its block's share ``c_k x_k`` of the objective), so that
    HiGHS is called once per batch rather than once per goal.  A batch
    that is infeasible as a whole (some goal's hard observation constraints
    are) is solved goal by goal, which says which."""
    from scipy.sparse import block_diag

    out = [math.inf] * len(gps)
    todo = [k for k, gp in enumerate(gps) if not gp.unreachable]
    arrays = {k: _program_arrays(ct, gps[k], observed, penalty) for k in todo}
    batches: list[list[int]] = []
    size = 0
    for k in todo:
        nnz = arrays[k][1].nnz
        if not batches or size + nnz > BATCH_NONZEROS:
            batches.append([])
            size = 0
        batches[-1].append(k)
        size += nnz
    for batch in batches:
        if len(batch) == 1:
            out[batch[0]] = _optimum(arrays[batch[0]])
            continue
        parts = [arrays[k] for k in batch]
        res = _linprog(np.concatenate([p[0] for p in parts]), block_diag([p[1] for p in parts], format="csr"),
                       np.concatenate([p[2] for p in parts]), np.concatenate([p[3] for p in parts]))
        if res.status == 2:
            for k in batch:
                out[k] = _optimum(arrays[k])
            continue
        at = 0
        for k, (c, _, _, _) in zip(batch, parts):
            out[k] = float(c @ res.x[at:at + len(c)])
            at += len(c)
    return out


@dataclass(frozen=True, slots=True)
class LPScores:
    """Per goal (file order): ``h`` without the observations, ``h_obs``
    with them, ``scores`` (the score chosen, lower is better),
    ``landmarks`` (LM-cut's cuts in its LP); ``top`` the recognised goals
    (file order) and ``ranking`` every goal, best first."""

    h: tuple[float, ...]
    h_obs: tuple[float, ...]
    scores: tuple[float, ...]
    landmarks: tuple[int, ...]
    top: tuple[int, ...]
    ranking: tuple[int, ...]
    score: str


def lp_scores(task: GroundTask, observed_ops: Sequence[int], *, constraints: Sequence[str] = CONSTRAINT_FAMILIES,
              score: str = "delta", tolerance: float = 0.0, penalty: float = math.inf) -> LPScores:
    """Score every goal of ``task`` given the observed target operators
    (indices into ``task.target_operators``, in the order observed); the
    module docstring gives the semantics."""
    if score not in SCORES:
        raise OptionError(f"must be one of {', '.join(SCORES)}, got {score!r}", parameter="score")
    check_tolerance(tolerance)
    check_penalty(penalty)
    families = tuple(constraints)
    ct = CountingTask.of(task)
    observed: dict[int, int] = {}
    for j in observed_ops:
        observed[j] = observed.get(j, 0) + 1
    gps = [goal_program(ct, task, goal, families) for goal in task.goals]
    hs = solve_programs(ct, gps)
    reached = [k for k, h in enumerate(hs) if h < math.inf]
    hos = [math.inf] * len(gps)
    for k, ho in zip(reached, solve_programs(ct, [gps[k] for k in reached], observed, penalty)):
        hos[k] = ho
    lms = [gp.landmarks for gp in gps]
    scores = [ho - h if score == "delta" and h < math.inf and ho < math.inf else ho for h, ho in zip(hs, hos)]
    finite = [s for s in scores if s < math.inf]
    if finite:
        best = min(finite)
        cut = best + tolerance + TIE * max(1.0, abs(best))
        top = tuple(k for k, s in enumerate(scores) if s <= cut)
    else:
        top = tuple(range(len(scores)))  # nothing explains the observations: every goal ties
    ranking = tuple(sorted(range(len(scores)), key=lambda k: (scores[k], hos[k], k)))
    return LPScores(tuple(hs), tuple(hos), tuple(scores), tuple(lms), top, ranking, score)
