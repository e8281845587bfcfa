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

import dataclasses
import functools
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Callable, Iterator

from agr_plan.application.options import EvalOptions
from agr_plan.application.pipeline import build_model, check_call, solve, stage_limit
from agr_plan.compile.model import AgrModel
from agr_plan.contingent.budget import Budget, SearchLimits
from agr_plan.contingent.replanning import ReplanningExecutor
from agr_plan.contingent.solver import recursion_headroom
from agr_plan.engine import Engine
from agr_plan.evaluate.plots import plot_entropy, plot_returns
from agr_plan.evaluate.report import RETURNS_FILES, ReturnsRow, returns_row, write_entropy_csv, write_returns
from agr_plan.evaluate.simulate import Episode, simulate
from agr_plan.jsonout import dumps
from agr_plan.outfiles import atomic_output, make_dir
from agr_plan.pddl.problem import AgrProblem
from agr_plan.task.ground import ground
from agr_plan.task.task import GroundTask, bits


@dataclass(frozen=True, slots=True)
class EvalResult:
    rows: tuple[ReturnsRow, ...]
    episodes: dict[str, list[Episode]]
    exact: dict[str, bool]
    #: per variant: solved exactly or within the requested gap (not stopped by a budget)
    solved: dict[str, bool]
    #: the compiled models' warnings (``AgrModel.warnings``), each once, in order
    warnings: tuple[str, ...] = ()
    #: the names the traces need: the goals (file order), each variant's
    #: observer actions (model order) and the task's atoms (bit order)
    goal_names: tuple[str, ...] = ()
    action_names: dict[str, tuple[str, ...]] = dataclasses.field(default_factory=dict)
    atom_names: tuple[str, ...] = ()
    #: the run's PDDL names and its goals, for the figures' titles
    #: (:attr:`AgrProblem.title`, :meth:`AgrProblem.goals_summary`)
    title: str = ""
    goals_summary: str = ""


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
    task = task if task is not None else ground(problem, stage_limit(options.solve))
    rows, per_variant, exact, solved = [], {}, {}, {}
    warnings: dict[str, None] = {}
    actions: dict[str, tuple[str, ...]] = {}
    for v in options.variants:
        solve_options = options.solve_options(v)
        if options.step_time is not None:
            with recursion_headroom(solve_options.horizon):
                model, _ = build_model(problem, solve_options, task, check=stage_limit(solve_options))
            make = functools.partial(online_executor, model, solve_options.limits, options.step_time,
                                     solve_options.gap, options.seed)
            value, exact[v], solved[v] = math.nan, False, True
        else:
            solution = solve(problem, solve_options, task=task)
            model, make = solution.model, solution.executor_factory()
            value, exact[v], solved[v] = solution.value, solution.exact, solution.solved
        warnings.update(dict.fromkeys(model.warnings))
        actions[v] = tuple(a.name for a in model.actions)
        with recursion_headroom(model.horizon):
            eps = simulate(model, make, options.episodes, options.seed, options.workers,
                           progress(v) if progress else None, engine, traces=not options.no_traces)
        per_variant[v] = eps
        rows.append(returns_row(v, eps, value))
    return EvalResult(tuple(rows), per_variant, exact, solved, tuple(warnings), task.goal_names, actions, task.atoms,
                      problem.title, problem.goals_summary())


def write_outputs(result: EvalResult, out: Path, title: str | None = None, fmt: str = "png") -> list[Path]:
    """The returns table, entropy data and figure, the returns figure
    (``fmt`` png, svg or pdf; titled with ``title``, by default the PDDL
    names of the run, and its goals) and, where the episodes kept them,
    the traces (``episodes.jsonl``) in ``out``."""
    title = result.title if title is None else title
    make_dir(out, "`out`")
    write_returns(list(result.rows), out)
    write_entropy_csv(result.episodes, out)
    plot_entropy(result.episodes, out / "entropy.png", title, result.goals_summary)
    written = [out / n for n in RETURNS_FILES]
    returns_plot = out / f"returns.{fmt}"
    plot_returns(list(result.rows), returns_plot, title, result.goals_summary)
    written.append(returns_plot)
    if any(e.marginals for eps in result.episodes.values() for e in eps):  # unless traces were off
        write_traces(result, out / TRACES)
        written.append(out / TRACES)
    return written


#: the traces' file in an evaluation's folder
TRACES = "episodes.jsonl"


def _observation(obs, atoms: tuple[str, ...]) -> dict:
    """An observation by atom names: the observer's own true atoms, and each
    sensed hidden atom with its value."""
    own = [atoms[i] for i in bits(obs.own)]
    sensed = {atoms[i]: bool(obs.values >> i & 1) for i in bits(obs.sensed)}
    return {"own": own, "sensed": sensed}


def trace_records(result: EvalResult) -> Iterator[dict]:
    """The traces of ``result``'s episodes, variants in the order run,
    episodes in order: ``{"variant", "episode", "goal", "return", "steps":
    [{"t", "action", "observation", "reward", "goals"}]}`` (``goals``: the
    belief's goal marginals after the step, by goal text); none for
    episodes that kept no trace."""
    goals, atoms = result.goal_names, result.atom_names
    for v, eps in result.episodes.items():
        names = result.action_names[v]
        for i, e in enumerate(eps):
            if not e.marginals:
                continue
            steps = [{"t": t, "action": names[a], "observation": _observation(o, atoms), "reward": r,
                      "goals": {goals[g]: p for g, p in enumerate(m)}}
                     for t, (a, o, r, m) in enumerate(zip(e.actions, e.observations, e.rewards, e.marginals))]
            yield {"variant": v, "episode": i, "goal": goals[e.goal], "return": e.discounted_return, "steps": steps}


def trace_line(record: dict) -> str:
    """One trace as its line of ``episodes.jsonl`` (deterministic JSON)."""
    return dumps(record, indent=None) + "\n"


def write_traces(result: EvalResult, path: Path) -> None:
    """``episodes.jsonl``: one line per episode (:func:`trace_records`),
    written atomically."""
    with atomic_output(path, "w") as f:
        for record in trace_records(result):
            f.write(trace_line(record))
