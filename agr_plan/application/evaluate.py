"""``evaluate``: solve each variant, simulate seeded episodes with its
policy, and write the returns table and the goal-entropy figure
(docs/design.md §7).

Every variant is solved by the one pipeline, :func:`agr_plan.application.solve`,
with the solver its options name -- our plan tree from the exact or anytime
search, or SARSOP's alpha vectors on a time-indexed export
(``solver="sarsop"``).  The *exact* column is the policy's exact expected
return: the search's value, or SARSOP's policy evaluated on the belief tree.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Callable

from agr_plan.application.options import EvalOptions
from agr_plan.application.pipeline import solve
from agr_plan.engine import Engine
from agr_plan.evaluate.plots import plot_entropy
from agr_plan.evaluate.report import RETURNS_FILES, ReturnsRow, returns_row, write_entropy_csv, write_returns
from agr_plan.evaluate.simulate import Episode, simulate
from agr_plan.outfiles import make_dir
from agr_plan.pddl.problem import AgrProblem
from agr_plan.task.ground import ground
from agr_plan.task.task import GroundTask


@dataclass(frozen=True, slots=True)
class EvalResult:
    rows: tuple[ReturnsRow, ...]
    episodes: dict[str, list[Episode]]
    exact: dict[str, bool]
    #: per variant: solved exactly or within the requested gap (not stopped by a budget)
    solved: dict[str, bool]
    #: the compiled models' warnings (``AgrModel.warnings``), each once, in order
    warnings: tuple[str, ...] = ()


def evaluate(problem: AgrProblem, options: EvalOptions = EvalOptions(), *, task: GroundTask | None = None,
             progress: Callable[[str], Callable[[int, int], None]] | None = None,
             engine: Engine | None = None) -> EvalResult:
    """Solve and simulate every variant of ``options`` (``task``: a grounding
    of ``problem`` to reuse, or None); the episodes run on ``engine``
    (default: ``options.workers`` local processes, :mod:`agr_plan.engine`)."""
    options.check()
    task = task if task is not None else ground(problem)
    rows, per_variant, exact, solved = [], {}, {}, {}
    warnings: dict[str, None] = {}
    for v in options.variants:
        solution = solve(problem, options.solve_options(v), task=task)
        warnings.update(dict.fromkeys(solution.model.warnings))
        eps = simulate(solution.model, solution.executor_factory(), options.episodes, options.seed, options.workers,
                       progress(v) if progress else None, engine)
        per_variant[v] = eps
        exact[v] = solution.exact
        solved[v] = solution.solved
        rows.append(returns_row(v, eps, solution.value))
    return EvalResult(tuple(rows), per_variant, exact, solved, tuple(warnings))


def write_outputs(result: EvalResult, out: Path, domain: str = "") -> list[Path]:
    """The returns table, entropy data and figure (``domain`` in its title) in ``out``."""
    make_dir(out, "`out`")
    write_returns(list(result.rows), out)
    write_entropy_csv(result.episodes, out)
    plot_entropy(result.episodes, out / "entropy.png", domain)
    return [out / n for n in RETURNS_FILES]
