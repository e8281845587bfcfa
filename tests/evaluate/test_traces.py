"""evaluate's traces and returns figure (issue #28, item 5): one line per
episode in episodes.jsonl whose discounted rewards add up to its return,
whose beliefs are distributions over the goals, byte-identical across runs;
--no-traces writes none; the returns figure in png, svg or pdf."""

from __future__ import annotations

import json
import math
from pathlib import Path

import pytest

import agr_plan
from agr_plan.application import EvalOptions, SolveOptions, evaluate, write_outputs
from agr_plan.commands import main

ROOT = Path(__file__).resolve().parents[2]
KITCHEN = ROOT / "domains" / "kitchen"
HORIZON, DISCOUNT = 8, 0.9


@pytest.fixture(scope="module")
def problem():
    return agr_plan.load(KITCHEN / "domain.pddl", KITCHEN / "observer.pddl", KITCHEN / "goals.txt")


def run(problem, **kw):
    options = EvalOptions(solve=SolveOptions(horizon=HORIZON, discount=DISCOUNT, target_model="boltzmann"),
                          variants=("agr", "lb-t"), episodes=5, workers=1, **kw)
    return evaluate(problem, options)


def test_the_traces_add_up(problem, tmp_path):
    result = run(problem)
    write_outputs(result, tmp_path)
    lines = [json.loads(x) for x in (tmp_path / "episodes.jsonl").read_text().splitlines()]
    assert [(d["variant"], d["episode"]) for d in lines] == [(v, i) for v in ("agr", "lb-t") for i in range(5)]
    goals = set(result.goal_names)
    for d, e in zip(lines, result.episodes["agr"] + result.episodes["lb-t"]):
        assert d["goal"] == result.goal_names[e.goal] and d["return"] == pytest.approx(e.discounted_return)
        steps = d["steps"]
        assert [s["t"] for s in steps] == list(range(HORIZON))
        # the return is the discounted sum of the step rewards, computed here from the trace alone
        assert sum(s["reward"] * DISCOUNT ** s["t"] for s in steps) == pytest.approx(d["return"], abs=1e-9)
        for s in steps:
            assert s["action"] in result.action_names[d["variant"]]
            assert set(s["goals"]) == goals and sum(s["goals"].values()) == pytest.approx(1.0)
            assert set(s["observation"]) == {"own", "sensed"}
            assert all(a in result.atom_names for a in [*s["observation"]["own"], *s["observation"]["sensed"]])
        # the belief after the last step is the one whose entropy the episode recorded
        last = [p for p in steps[-1]["goals"].values() if p > 0]
        h = -sum(p * math.log(p) for p in last) / math.log(len(goals))
        assert h == pytest.approx(e.entropy[-1], abs=1e-9)


def test_the_outputs_are_byte_identical(problem, tmp_path):
    a, b = tmp_path / "a", tmp_path / "b"
    write_outputs(run(problem), a)
    write_outputs(run(problem), b)
    for name in ("episodes.jsonl", "returns.png"):
        assert (a / name).read_bytes() == (b / name).read_bytes(), name


def test_no_traces(problem, tmp_path):
    result = run(problem, no_traces=True)
    assert all(not e.marginals for eps in result.episodes.values() for e in eps)
    paths = write_outputs(result, tmp_path)
    assert not (tmp_path / "episodes.jsonl").exists() and tmp_path / "returns.png" in paths


@pytest.mark.parametrize("fmt,magic", [("svg", b"<?xml"), ("pdf", b"%PDF")])
def test_the_returns_figure_in_another_format(tmp_path, fmt, magic, capsys):
    out = tmp_path / "ev"
    code = main(["evaluate", str(KITCHEN / "domain.pddl"), str(KITCHEN / "observer.pddl"), "--goals",
                 str(KITCHEN / "goals.txt"), "--horizon", "6", "--episodes", "3", "--variants", "agr",
                 "--workers", "1", "--scheduler", "processes", "--format", fmt, "--no-traces", "--out", str(out)])
    assert code == 0
    assert (out / f"returns.{fmt}").read_bytes().startswith(magic)
    assert not (out / "episodes.jsonl").exists()
    assert f"returns.{fmt}" in capsys.readouterr().out


def _check_trace(d: dict, discount: float, horizon: int) -> None:
    steps = d["steps"]
    assert [s["t"] for s in steps] == list(range(horizon))
    assert sum(s["reward"] * discount ** s["t"] for s in steps) == pytest.approx(d["return"], abs=1e-9)
    for s in steps:
        assert sum(s["goals"].values()) == pytest.approx(1.0)


def test_online_episodes_keep_their_traces(tmp_path, capsys):
    out = tmp_path / "ev"
    code = main(["evaluate", str(KITCHEN / "domain.pddl"), str(KITCHEN / "observer.pddl"), "--goals",
                 str(KITCHEN / "goals.txt"), "--horizon", "6", "--discount", "0.9", "--episodes", "3",
                 "--variants", "agr", "--workers", "1", "--scheduler", "processes", "--policy", "online",
                 "--step-time", "0.01", "--out", str(out)])
    capsys.readouterr()
    assert code == 0
    lines = [json.loads(x) for x in (out / "episodes.jsonl").read_text().splitlines()]
    assert [d["episode"] for d in lines] == [0, 1, 2]
    for d in lines:
        _check_trace(d, 0.9, 6)
    returns = json.loads((out / "returns.json").read_text())
    row = returns[0] if isinstance(returns, list) else returns["rows"][0]
    assert row["mean"] == pytest.approx(sum(d["return"] for d in lines) / 3, abs=1e-6)


def test_sweep_cells_keep_their_traces(tmp_path, capsys):
    from tests.evaluate.test_sweep_resume import sweep, write_config

    cfg = write_config(tmp_path / "s.toml", horizons=(6,), episodes=4)
    out = tmp_path / "o"
    assert sweep(str(cfg), "--out", str(out)) == 0
    capsys.readouterr()
    with open(out / "sweep.csv") as f:
        import csv
        rows = list(csv.DictReader(f))
    files = sorted((out / "traces").iterdir())
    assert [p.name for p in files] == [f"cell-{i}.jsonl" for i in range(1, len(rows) + 1)]
    for n, (row, path) in enumerate(zip(rows, files), start=1):
        lines = [json.loads(x) for x in path.read_text().splitlines()]
        assert [(d["cell"], d["variant"], d["episode"]) for d in lines] == [(n, row["variant"], i) for i in range(4)]
        for d in lines:
            _check_trace(d, float(row["discount"]), int(row["horizon"]))
        # the cell's mean return in sweep.csv is the mean of its traced returns
        assert float(row["mean"]) == pytest.approx(sum(d["return"] for d in lines) / 4, abs=1e-4)
    before = {p.name: p.read_bytes() for p in files}
    assert sweep(str(cfg), "--out", str(out), "--resume") == 0  # nothing left to run: the traces stay
    assert {p.name: p.read_bytes() for p in sorted((out / "traces").iterdir())} == before
    assert sweep(str(cfg), "--out", str(out), "--no-traces") == 0  # a new sweep: the old traces go
    capsys.readouterr()
    assert not list((out / "traces").iterdir())
