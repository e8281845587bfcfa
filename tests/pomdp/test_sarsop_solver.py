"""SARSOP as one more solver (issue #23): ``solve(..., solver="sarsop")``
runs the same pipeline as the searches, and its plan is SARSOP's policy
unrolled -- run with a stand-in ``pomdpsol`` whose policy always takes one
action, so the values are known independently of SARSOP."""

from __future__ import annotations

import pytest

import agr_plan
from agr_plan.contingent.plantree import PlanExecutor
from agr_plan.generators.corridor import corridor_files
from tests.helpers import executor_value
from tests.pomdp.pomdp_cases import fake_pomdpsol


@pytest.fixture(scope="module")
def problem():
    f = corridor_files(1)
    return agr_plan.load_text(f["domain.pddl"], f["observer.pddl"], f["goals.txt"])


@pytest.mark.parametrize("name", ["(work)", "(idle)"])
def test_the_sarsop_plan_runs_its_policy_and_earns_its_evaluated_value(tmp_path, problem, name):
    names = [a.name for a in agr_plan.solve(problem, horizon=1, solver="exact").model.actions]
    if name not in names:
        pytest.skip(f"no {name} in the corridor's actions {names}")
    exe = fake_pomdpsol(tmp_path / "bin", action=names.index(name))
    sol = agr_plan.solve(problem, horizon=6, solver="sarsop", pomdpsol=str(exe))
    assert sol.solver == "sarsop" and (sol.lower, sol.upper) == (204.805, 204.806)  # the stand-in's table
    acting = [n for n in sol.plan.walk() if n.status != "horizon"]
    assert acting and all(n.action == name for n in acting)  # the policy, unrolled to the horizon
    # the belief-tree value of SARSOP's policy on the flat export equals what running the plan earns
    assert executor_value(sol.model, sol.plan) == pytest.approx(sol.value, abs=1e-9)
    if name == "(work)":  # working every step: 10 a step, discounted
        assert sol.value == pytest.approx(sum(10 * 0.95 ** t for t in range(6)), abs=1e-9)
    assert sol.exact and sol.solved


def test_a_shallow_sarsop_plan_leaves_the_rest_to_its_alpha_vectors(tmp_path, problem):
    names = [a.name for a in agr_plan.solve(problem, horizon=1, solver="exact").model.actions]
    exe = fake_pomdpsol(tmp_path / "bin", action=names.index("(work)"))
    sol = agr_plan.solve(problem, horizon=6, solver="sarsop", pomdpsol=str(exe), plan_depth=0)
    assert sol.plan.status == "frontier" and sol.plan.first_action(sol.model) == "(work)"
    ex = PlanExecutor(sol.model, sol.plan)
    assert sol.model.actions[ex.action()].name == "(work)"
    assert executor_value(sol.model, sol.plan) == pytest.approx(sol.value, abs=1e-9)


def test_evaluate_with_the_sarsop_solver_simulates_its_plan(tmp_path, problem):
    names = [a.name for a in agr_plan.solve(problem, horizon=1, solver="exact").model.actions]
    exe = fake_pomdpsol(tmp_path / "bin", action=names.index("(work)"))
    options = agr_plan.application.EvalOptions(
        solve=agr_plan.SolveOptions(horizon=6, solver="sarsop", pomdpsol=str(exe)), variants=("agr",),
        episodes=20, seed=0, workers=1)
    res = agr_plan.application.evaluate(problem, options)
    [row] = res.rows
    want = sum(10 * 0.95 ** t for t in range(6))
    assert row.exact == pytest.approx(want) and row.mean == pytest.approx(want) and row.std == pytest.approx(0.0)


def test_a_relative_pomdpsol_path_is_taken_from_the_working_directory(tmp_path, problem, monkeypatch):
    names = [a.name for a in agr_plan.solve(problem, horizon=1, solver="exact").model.actions]
    fake_pomdpsol(tmp_path / "bin", action=names.index("(work)"))
    monkeypatch.chdir(tmp_path)  # SARSOP then runs in a temporary folder of its own
    sol = agr_plan.solve(problem, horizon=6, solver="sarsop", pomdpsol="./bin/pomdpsol")
    assert sol.value == pytest.approx(sum(10 * 0.95 ** t for t in range(6)), abs=1e-9)


@pytest.mark.parametrize("script,first_line", [
    ("echo 'Loading ...'\nkill -SEGV $$\n", "pomdpsol crashed (SIGSEGV)"),
    ("echo 'ERROR: no such state'\nexit 4\n", "pomdpsol failed (exit code 4)"),
])
def test_a_failing_pomdpsol_on_the_command_line(tmp_path, script, first_line):
    """One error line that says what happened (the tool's output after it),
    exit 4, and no temporary folder left behind."""
    import os
    import subprocess
    import sys

    exe = tmp_path / "pomdpsol"
    exe.write_text("#!/bin/sh\n" + script)
    exe.chmod(0o755)
    scratch = tmp_path / "tmp"
    scratch.mkdir()
    f = corridor_files(1)
    for name, text in f.items():
        (tmp_path / name).write_text(text)
    proc = subprocess.run([sys.executable, "-m", "agr_plan", str(tmp_path / "domain.pddl"),
                           str(tmp_path / "observer.pddl"), "--goals", str(tmp_path / "goals.txt"), "--horizon", "4",
                           "--solver", "sarsop", "--pomdpsol", str(exe)], capture_output=True, text=True,
                          env={**os.environ, "TMPDIR": str(scratch)}, timeout=120)
    assert proc.returncode == 4, proc.stderr  # the exit-code table's "an external program failed"
    first = proc.stderr.splitlines()[0]
    assert first.startswith("agr-plan: error: ") and first_line in first, proc.stderr
    assert "Traceback" not in proc.stderr
    assert list(scratch.iterdir()) == []
