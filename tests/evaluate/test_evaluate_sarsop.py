"""``evaluate --policy sarsop``: SARSOP's alpha-vector policy runs the same
episodes as our plan tree (skipped without ``pomdpsol`` on PATH)."""

from __future__ import annotations

import math
import shutil

import pytest

import dataclasses

from agr_plan.application import EvalOptions, SolveOptions, evaluate
from agr_plan.generators.corridor import corridor_files
from agr_plan.pddl.loader import load_agr_problem
from agr_plan.task.ground import ground

pytestmark = pytest.mark.skipif(shutil.which("pomdpsol") is None, reason="SARSOP's pomdpsol not on PATH")


def test_sarsop_policy_matches_the_exact_plan_on_a_small_corridor(tmp_path):
    for k, v in corridor_files(3).items():
        (tmp_path / k).write_text(v)
    p = load_agr_problem(tmp_path / "domain.pddl", tmp_path / "observer.pddl", tmp_path / "goals.txt")
    task = ground(p)
    cfg = EvalOptions(solve=SolveOptions(horizon=12), variants=("agr", "lb-t"), episodes=200, seed=5, workers=1)
    ours = evaluate(p, cfg, task=task)
    theirs = evaluate(p, dataclasses.replace(cfg, solve=SolveOptions(horizon=12, solver="sarsop")), task=task)
    for a, b in zip(ours.rows, theirs.rows):
        # a time-indexed export solved to SARSOP's precision: the same value
        assert b.exact == pytest.approx(a.exact, abs=2e-3)
        assert abs(b.mean - b.exact) <= 4 * max(b.std, 1e-9) / math.sqrt(b.episodes) + 1e-9
