"""Simulation against exact values, determinism across workers, entropy
behaviour, and the written files (issue: evaluation)."""

from __future__ import annotations

import json
import math
from pathlib import Path

import pytest

import agr_plan
from agr_plan.compile import compile_agr
from agr_plan.contingent.plantree import build_plan_tree
from agr_plan.contingent.exact import AndOrSearch
from agr_plan.application import EvalOptions, SolveOptions, evaluate, write_outputs
from agr_plan.contingent.plantree import PlanExecutor
from agr_plan.evaluate.simulate import simulate
from agr_plan.generators.corridor import corridor_files
from agr_plan.pddl.loader import load_agr_problem
from agr_plan.task.ground import ground

ROOT = Path(__file__).resolve().parents[2]


def load_dir(d: Path):
    return load_agr_problem(d / "domain.pddl", d / "observer.pddl", d / "goals.txt")


@pytest.fixture(scope="module")
def corridor():
    p = load_dir(ROOT / "domains/corridor")
    return p, ground(p)


@pytest.fixture(scope="module")
def corridor_eval(corridor):
    p, task = corridor
    return evaluate(p, EvalOptions(episodes=1000, seed=7, workers=2), task=task)


def test_sample_means_lie_within_four_standard_errors_of_the_exact_values(corridor_eval):
    for row in corridor_eval.rows:
        assert corridor_eval.exact[row.variant]
        if row.std < 1e-6:  # deterministic returns (LB-A): equal up to rounding
            assert row.mean == pytest.approx(row.exact, abs=1e-6)
        else:
            assert abs(row.mean - row.exact) <= 4 * row.std / math.sqrt(row.episodes), row


def test_deterministic_domain_executor_earns_the_tree_value_per_goal(corridor):
    """Optimal target, corridor: each goal's episode is deterministic, so the
    average of the per-goal returns (uniform prior) is the plan's value."""
    p, task = corridor
    for variant in ("agr", "ub", "lb-t"):
        model = compile_agr(p, variant, task=task)
        search = AndOrSearch(model)
        value = search.solve().value
        tree = build_plan_tree(search)
        eps = simulate(model, lambda: PlanExecutor(model, tree), 400, seed=1, workers=1)
        per_goal: dict[int, set[float]] = {}
        for e in eps:
            per_goal.setdefault(e.goal, set()).add(round(e.discounted_return, 9))
        assert len(per_goal) == 21 and all(len(v) == 1 for v in per_goal.values())
        mean = sum(next(iter(v)) for v in per_goal.values()) / 21
        assert mean == pytest.approx(value, abs=1e-6)


def test_bit_identical_with_one_and_two_workers(tmp_path):
    files = corridor_files(3)
    for k, v in files.items():
        (tmp_path / k).write_text(v)
    p = load_dir(tmp_path)
    task = ground(p)
    cfg = dict(variants=("agr",), episodes=300, seed=11,
               solve=SolveOptions(target_model="boltzmann", target_parameters={"beta": 1.0}, horizon=8))
    one = evaluate(p, EvalOptions(workers=1, **cfg), task=task)
    two = evaluate(p, EvalOptions(workers=2, **cfg), task=task)
    assert one.episodes["agr"] == two.episodes["agr"]
    # the Boltzmann target is really stochastic: the same goal gives different returns
    by_goal: dict[int, set[float]] = {}
    for e in one.episodes["agr"]:
        by_goal.setdefault(e.goal, set()).add(e.discounted_return)
    assert any(len(v) > 1 for v in by_goal.values())


def _mean_entropy(episodes):
    n = len(episodes[0].entropy)
    return [sum(e.entropy[t] for e in episodes) / len(episodes) for t in range(n)]


def test_mean_goal_entropy_is_non_increasing_and_converges_where_the_paper_says(corridor_eval):
    for v, eps in corridor_eval.episodes.items():
        h = _mean_entropy(eps)
        assert all(b <= a + 1e-9 for a, b in zip(h, h[1:])), v
        assert h[0] == pytest.approx(1.0)
    assert _mean_entropy(corridor_eval.episodes["ub"])[-1] == pytest.approx(0.0, abs=1e-9)
    assert _mean_entropy(corridor_eval.episodes["lb-t"])[-1] == pytest.approx(0.0, abs=1e-9)
    assert _mean_entropy(corridor_eval.episodes["lb-a"])[-1] > 0.5


def test_map_entropy_is_non_increasing():
    p = load_dir(ROOT / "domains/map")
    res = evaluate(p, EvalOptions(variants=("agr", "ub"), episodes=200, seed=3, workers=1), task=ground(p))
    for v, eps in res.episodes.items():
        h = _mean_entropy(eps)
        assert all(b <= a + 1e-9 for a, b in zip(h, h[1:])), v


def test_output_files(corridor_eval, tmp_path):
    paths = write_outputs(corridor_eval, tmp_path, "corridor")
    assert all(p.exists() for p in paths)
    rows = json.loads((tmp_path / "returns.json").read_text())
    assert [r["variant"] for r in rows] == ["agr", "ub", "lb-a", "lb-t"]
    assert set(rows[0]) == {"variant", "episodes", "mean", "std", "min", "max", "exact"}
    csv_lines = (tmp_path / "entropy.csv").read_text().splitlines()
    assert csv_lines[0] == "variant,t,mean,min,max" and len(csv_lines) == 1 + 4 * 31
    import matplotlib.image as mpimg
    img = mpimg.imread(tmp_path / "entropy.png")
    assert img.shape[0] > 200 and img.shape[1] > 300
    # not a blank canvas: many distinct colours
    flat = img.reshape(-1, img.shape[-1])
    assert len({tuple(px) for px in flat[:: max(1, len(flat) // 20000)]}) > 20


def test_entropy_figure_panels_legend_and_title(corridor_eval):
    """Panels AGR, UB, LB-A, LB-T whatever order the variants ran in; the
    domain in the title; a legend naming the three marks."""
    from agr_plan.evaluate.plots import entropy_figure
    shuffled = {v: corridor_eval.episodes[v] for v in ("lb-t", "ub", "lb-a", "agr")}
    fig = entropy_figure(shuffled, "corridor")
    titles = [ax.get_title() for ax in fig.axes if ax.get_title()]
    assert titles == ["AGR", "UB", "LB-A", "LB-T"]
    assert fig._suptitle.get_text().startswith("corridor: ")
    (legend,) = fig.legends
    labels = [t.get_text() for t in legend.get_texts()]
    assert len(labels) == 3 and any("mean" in s for s in labels) and any("transitions" in s for s in labels)


def test_the_online_observer_runs_the_same_episodes_and_reports_its_bounds(tmp_path):
    files = corridor_files(2)
    for k, v in files.items():
        (tmp_path / k).write_text(v)
    p = load_dir(tmp_path)
    solve_options = SolveOptions(horizon=10, target_model="boltzmann")
    exact = agr_plan.solve(p, solve_options).value
    res = evaluate(p, EvalOptions(solve=solve_options, variants=("agr",), episodes=60, seed=3, workers=1,
                                  step_time=30.0))
    [row] = res.rows
    # with time to think the first step closes the gap: its bounds are the optimum, and the sample mean estimates it
    assert row.first_lower == pytest.approx(exact, abs=1e-6) and row.first_upper == pytest.approx(exact, abs=1e-6)
    assert abs(row.mean - exact) <= 3 * row.stderr + 1e-9
    assert math.isnan(row.exact) and row.plan_seconds_per_step >= 0.0
    assert res.solved["agr"] and not res.exact["agr"]
    out = tmp_path / "out"
    write_outputs(res, out, "corridor")
    assert "first-step bounds" in (out / "returns.md").read_text()
    [saved] = json.loads((out / "returns.json").read_text())
    assert saved["first_lower"] == pytest.approx(exact, abs=1e-6)


def test_the_plan_rows_keep_their_columns(corridor_eval, tmp_path):
    write_outputs(corridor_eval, tmp_path, "corridor")
    assert "first-step bounds" not in (tmp_path / "returns.md").read_text()
    assert "first_lower" not in (tmp_path / "returns.json").read_text()
