"""``agr-plan evaluate``: solve each variant, simulate episodes with its
plan, and write the returns table and the goal-entropy figure."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Callable

from agr_plan.compile import compile_agr
from agr_plan.contingent.plantree import build_plan_tree
from agr_plan.contingent.search import AndOrSearch, SearchLimits
from agr_plan.errors import ExportError
from agr_plan.evaluate.plots import plot_entropy
from agr_plan.evaluate.report import ReturnsRow, returns_row, write_entropy_csv, write_returns
from agr_plan.contingent.plantree import PlanExecutor
from agr_plan.evaluate.simulate import Episode, simulate
from agr_plan.pddl.problem import AgrProblem
from agr_plan.task.task import GroundTask


@dataclass(frozen=True, slots=True)
class EvalConfig:
    variants: tuple[str, ...] = ("agr", "ub", "lb-a", "lb-t")
    horizon: int = 30
    discount: float = 0.95
    target_model: str = "optimal"
    beta: float = 1.0
    episodes: int = 1000
    seed: int = 0
    workers: int | None = None
    max_nodes: int | None = None
    time_limit: float | None = None


@dataclass(frozen=True, slots=True)
class EvalResult:
    rows: tuple[ReturnsRow, ...]
    episodes: dict[str, list[Episode]]
    exact: dict[str, bool]


def evaluate(problem: AgrProblem, task: GroundTask, config: EvalConfig,
             progress: Callable[[str], Callable[[int, int], None]] | None = None) -> EvalResult:
    """Solve and simulate every variant of ``config``."""
    rows, per_variant, exact = [], {}, {}
    for v in config.variants:
        model = compile_agr(problem, v, config.horizon, config.discount, config.target_model, config.beta, task=task)
        search = AndOrSearch(model, SearchLimits(config.max_nodes, config.time_limit))
        result = search.solve()
        tree = build_plan_tree(search)
        eps = simulate(model, lambda m=model, r=tree: PlanExecutor(m, r), config.episodes, config.seed,
                       config.workers, progress(v) if progress else None)
        per_variant[v] = eps
        rows.append(returns_row(v, eps, result.value))
        exact[v] = result.exact
    return EvalResult(tuple(rows), per_variant, exact)


def write_outputs(result: EvalResult, out: Path, title: str = "") -> list[Path]:
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as e:
        raise ExportError(f"cannot create {out}: {e.strerror}") from None
    write_returns(list(result.rows), out)
    write_entropy_csv(result.episodes, out)
    plot_entropy(result.episodes, out / "entropy.png", title)
    return [out / n for n in ("returns.md", "returns.csv", "returns.json", "entropy.csv",
                              "entropy_transitions.csv", "entropy.png")]
