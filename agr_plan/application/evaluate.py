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

import functools
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Callable

from agr_plan.application.options import EvalOptions
from agr_plan.application.pipeline import build_model, check_call, solve
from agr_plan.compile.model import AgrModel
from agr_plan.contingent.budget import Budget, SearchLimits
from agr_plan.contingent.replanning import ReplanningExecutor
from agr_plan.contingent.solver import recursion_headroom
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


def online_executor(model: AgrModel, limits: SearchLimits, step_time: float, gap: float | None,
                    seed: int) -> ReplanningExecutor:
    """A fresh online observer on ``model`` (a worker's; its budget holds per episode)."""
    return ReplanningExecutor(model, Budget(limits), step_time=step_time, gap=gap, seed=seed)


def evaluate(problem: AgrProblem, options: EvalOptions = EvalOptions(), *, task: GroundTask | None = None,
             progress: Callable[[str], Callable[[int, int], None]] | None = None,
             engine: Engine | None = None) -> EvalResult:
    """Solve and simulate every variant of ``options`` (``task``: a grounding
    of ``problem`` to reuse, or None); the episodes run on ``engine``
    (default: ``options.workers`` local processes, :mod:`agr_plan.engine`).
    With ``options.step_time`` each variant's episodes run the online
    observer instead (compiled once, one observer per chunk of episodes,
    its bounds learned across the chunk's episodes, its budgets per
    episode, its trials seeded by ``options.seed``); its value is not known
    exactly (NaN), its rows carry the planning seconds per step and the
    bounds after the first step.  Its decisions depend on the clock, so
    its episodes depend on the machine and on the chunking."""
    if not isinstance(options, EvalOptions):
        raise TypeError(f"options must be an EvalOptions, got {type(options).__name__}")
    check_call(problem, options.solve, progress=progress)
    options.check()
    task = task if task is not None else ground(problem)
    rows, per_variant, exact, solved = [], {}, {}, {}
    warnings: dict[str, None] = {}
    for v in options.variants:
        solve_options = options.solve_options(v)
        if options.step_time is not None:
            with recursion_headroom(solve_options.horizon):
                model, _ = build_model(problem, solve_options, task)
            make = functools.partial(online_executor, model, solve_options.limits, options.step_time,
                                     solve_options.gap, options.seed)
            value, exact[v], solved[v] = math.nan, False, True
        else:
            solution = solve(problem, solve_options, task=task)
            model, make = solution.model, solution.executor_factory()
            value, exact[v], solved[v] = solution.value, solution.exact, solution.solved
        warnings.update(dict.fromkeys(model.warnings))
        with recursion_headroom(model.horizon):
            eps = simulate(model, make, options.episodes, options.seed, options.workers,
                           progress(v) if progress else None, engine)
        per_variant[v] = eps
        rows.append(returns_row(v, eps, value))
    return EvalResult(tuple(rows), per_variant, exact, solved, tuple(warnings))


def write_outputs(result: EvalResult, out: Path, domain: str = "") -> list[Path]:
    """The returns table, entropy data and figure (``domain`` in its title) in ``out``."""
    make_dir(out, "`out`")
    write_returns(list(result.rows), out)
    write_entropy_csv(result.episodes, out)
    plot_entropy(result.episodes, out / "entropy.png", domain)
    return [out / n for n in RETURNS_FILES]
