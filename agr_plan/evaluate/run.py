"""``agr-plan evaluate``: solve each variant, simulate episodes with its
plan (our plan tree, or SARSOP's alpha-vector policy on a time-indexed
export), and write the returns table and the goal-entropy figure.  The
*exact* column is the policy's exact expected return: the search's value,
or SARSOP's policy evaluated on the belief tree."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Callable

from agr_plan import application
from agr_plan.application import SolveOptions, check_finite
from agr_plan.compile.model import AgrModel, Belief, Observation
from agr_plan.compile.variants import VARIANTS
from agr_plan.engine import Engine
from agr_plan.contingent.plantree import PlanExecutor
from agr_plan.errors import OptionError
from agr_plan.evaluate.plots import plot_entropy
from agr_plan.evaluate.report import RETURNS_FILES, ReturnsRow, returns_row, write_entropy_csv, write_returns
from agr_plan.evaluate.simulate import Episode, simulate
from agr_plan.outfiles import make_dir
from agr_plan.pddl.problem import AgrProblem
from agr_plan.pomdp.bridge import solve_with_sarsop
from agr_plan.pomdp.policy import ModelPolicy
from agr_plan.task.ground import ground
from agr_plan.task.task import GroundTask

#: the observer's policies ``evaluate`` can run: our plan tree, or SARSOP's
#: alpha vectors on a time-indexed export
POLICIES = ("tree", "sarsop")


@dataclass(frozen=True, slots=True)
class EvalConfig:
    """The options of an evaluation: the variants to solve and the solve
    options they share (see :class:`~agr_plan.application.SolveOptions`),
    the episodes (count, seed, worker processes), and the policy run."""

    variants: tuple[str, ...] = tuple(VARIANTS)
    horizon: int = 30
    discount: float = 0.95
    target_model: str = "optimal"
    beta: float | None = None
    episodes: int = 1000
    seed: int = 0
    workers: int | None = None
    max_nodes: int | None = None
    time_limit: float | None = None
    policy: str = "tree"  # one of POLICIES
    pomdpsol: str | None = None
    sarsop_timeout: float = 60.0
    goal_reward: float | None = None

    def solve_options(self, variant: str) -> SolveOptions:
        return SolveOptions(variant, self.horizon, self.discount, self.target_model, self.beta,
                            self.goal_reward, self.time_limit, self.max_nodes)

    def check(self) -> None:
        """Raise :class:`OptionError` (naming the parameter) before any work."""
        if not self.variants:
            raise OptionError("must name at least one variant", parameter="variants")
        for v in self.variants:
            if v not in VARIANTS:
                raise OptionError(f"unknown variant {v!r}; choose from {', '.join(VARIANTS)}", parameter="variants")
            self.solve_options(v).check()
        check_finite("episodes", self.episodes, integer=True, minimum=2)
        check_finite("seed", self.seed, integer=True)
        if self.workers is not None:
            check_finite("workers", self.workers, integer=True, positive=True)
        if self.policy not in POLICIES:
            raise OptionError(f"must be one of {', '.join(POLICIES)}, got {self.policy!r}", parameter="policy")
        check_finite("sarsop_timeout", self.sarsop_timeout, positive=True)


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
    #: the compiled models' warnings (``AgrModel.warnings``), each once, in order
    warnings: tuple[str, ...] = ()


def evaluate(problem: AgrProblem, task: GroundTask | None, config: EvalConfig,
             progress: Callable[[str], Callable[[int, int], None]] | None = None,
             engine: Engine | None = None) -> EvalResult:
    """Solve and simulate every variant of ``config`` (``task``: a grounding
    of ``problem`` to reuse, or None); the episodes run on ``engine``
    (default: ``config.workers`` local processes, :mod:`agr_plan.engine`)."""
    config.check()
    task = task if task is not None else ground(problem)
    rows, per_variant, exact = [], {}, {}
    warnings: dict[str, None] = {}
    for v in config.variants:
        options = config.solve_options(v)
        if config.policy == "sarsop":
            model, _ = application.build_model(problem, options, task)
            sol = solve_with_sarsop(model, True, config.pomdpsol, config.sarsop_timeout)
            make = (lambda m=model, pol=sol.policy: AlphaVectorExecutor(m, pol))
            value = sol.value if sol.value is not None else float("nan")
            exact[v] = sol.value is not None
        else:
            solution = application.solve(problem, options, task=task)
            model = solution.model
            make = (lambda m=model, r=solution.plan: PlanExecutor(m, r))
            value = solution.value
            exact[v] = solution.exact
        warnings.update(dict.fromkeys(model.warnings))
        eps = simulate(model, make, config.episodes, config.seed, config.workers, progress(v) if progress else None,
                       engine)
        per_variant[v] = eps
        rows.append(returns_row(v, eps, value))
    return EvalResult(tuple(rows), per_variant, exact, tuple(warnings))


def write_outputs(result: EvalResult, out: Path, domain: str = "") -> list[Path]:
    """The returns table, entropy data and figure (``domain`` in its title) in ``out``."""
    make_dir(out, "`out`")
    write_returns(list(result.rows), out)
    write_entropy_csv(result.episodes, out)
    plot_entropy(result.episodes, out / "entropy.png", domain)
    return [out / n for n in RETURNS_FILES]
