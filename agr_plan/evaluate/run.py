"""``agr-plan evaluate``: solve each variant, simulate episodes with its
plan (our plan tree, or SARSOP's alpha-vector policy on a time-indexed
export), and write the returns table and the goal-entropy figure.  The
*exact* column is the policy's exact expected return: the search's value,
or SARSOP's policy evaluated on the belief tree."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Callable

from agr_plan.compile import compile_agr
from agr_plan.compile.model import AgrModel, Belief, Observation
from agr_plan.contingent.plantree import build_plan_tree
from agr_plan.contingent.search import AndOrSearch, SearchLimits
from agr_plan.engine import Engine
from agr_plan.errors import ExportError
from agr_plan.evaluate.plots import plot_entropy
from agr_plan.evaluate.report import ReturnsRow, returns_row, write_entropy_csv, write_returns
from agr_plan.contingent.plantree import PlanExecutor
from agr_plan.evaluate.simulate import Episode, simulate
from agr_plan.pddl.problem import AgrProblem
from agr_plan.pomdp.bridge import solve_with_sarsop
from agr_plan.pomdp.policy import ModelPolicy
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
    policy: str = "tree"  # "tree" (our plan) or "sarsop" (SARSOP's alpha vectors)
    pomdpsol: str | None = None
    sarsop_timeout: float = 60.0


class AlphaVectorExecutor:
    """The simulator's observer following a SARSOP policy: it tracks the
    exact belief through the model and asks the alpha vectors for the
    action at each step (of a time-indexed export: the vectors of step t)."""

    def __init__(self, model: AgrModel, policy: ModelPolicy) -> None:
        self.model = model
        self.policy = policy
        self.reset()

    def reset(self) -> None:
        self._belief = self.model.initial_belief()
        self.time = 0

    @property
    def belief(self) -> Belief:
        return self._belief

    def action(self) -> int:
        return self.policy.action(self._belief, self.time)

    def update(self, action: int, observation: Observation) -> None:
        outs = {o.observation: o for o in self.model.outcomes(self._belief, self.model.actions[action])}
        self._belief = outs[observation].belief
        self.time += 1


@dataclass(frozen=True, slots=True)
class EvalResult:
    rows: tuple[ReturnsRow, ...]
    episodes: dict[str, list[Episode]]
    exact: dict[str, bool]


def evaluate(problem: AgrProblem, task: GroundTask, config: EvalConfig,
             progress: Callable[[str], Callable[[int, int], None]] | None = None,
             engine: Engine | None = None) -> EvalResult:
    """Solve and simulate every variant of ``config``; the episodes run on
    ``engine`` (default: ``config.workers`` local processes)."""
    rows, per_variant, exact = [], {}, {}
    for v in config.variants:
        model = compile_agr(problem, v, config.horizon, config.discount, config.target_model, config.beta, task=task)
        if config.policy == "sarsop":
            sol = solve_with_sarsop(model, True, config.pomdpsol, config.sarsop_timeout)
            make = (lambda m=model, pol=sol.policy: AlphaVectorExecutor(m, pol))
            value = sol.value if sol.value is not None else float("nan")
            exact[v] = sol.value is not None
        else:
            search = AndOrSearch(model, SearchLimits(config.max_nodes, config.time_limit))
            result = search.solve()
            tree = build_plan_tree(search)
            make = (lambda m=model, r=tree: PlanExecutor(m, r))
            value = result.value
            exact[v] = result.exact
        eps = simulate(model, make, config.episodes, config.seed, config.workers, progress(v) if progress else None,
                       engine)
        per_variant[v] = eps
        rows.append(returns_row(v, eps, value))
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
