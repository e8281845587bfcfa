"""Figure titles come from the PDDL (issue #28, item 6): the target
domain's and the observer problem's names from their ``define`` headers
and the goal atoms, whatever the folder the files sit in."""

from __future__ import annotations

import re
import shutil
from pathlib import Path

import pytest

import agr_plan
from agr_plan.application import EvalOptions, SolveOptions, evaluate
from agr_plan.commands import main
from agr_plan.evaluate.plots import entropy_figure, returns_figure

ROOT = Path(__file__).resolve().parents[1]


def _define(path: Path, kind: str) -> str:
    return re.search(rf"\(define \({kind} ([^)\s]+)\)", path.read_text()).group(1)


@pytest.fixture
def renamed(tmp_path: Path) -> Path:
    """The kitchen in a folder whose name says nothing of it."""
    folder = tmp_path / "untitled-folder"
    shutil.copytree(ROOT / "domains" / "kitchen", folder)
    return folder


def _goal_lines(path: Path) -> list[str]:
    return [ln.split(";")[0].strip() for ln in path.read_text().splitlines() if ln.split(";")[0].strip()]


def test_title_is_the_pddl_names(renamed):
    problem = agr_plan.load(renamed / "domain.pddl", renamed / "observer.pddl", renamed / "goals.txt")
    expected = f"{_define(renamed / 'domain.pddl', 'domain')} / {_define(renamed / 'observer.pddl', 'problem')}"
    assert problem.title == expected
    assert "untitled" not in problem.title


def test_goals_summary_shows_first_and_last_goal_within_its_width():
    corridor = ROOT / "domains" / "corridor"
    problem = agr_plan.load(corridor / "domain.pddl", corridor / "observer.pddl", corridor / "goals.txt")
    lines = _goal_lines(corridor / "goals.txt")
    text = problem.goals_summary()
    assert text.startswith(f"{len(lines)} goals: {lines[0]}, ") and text.endswith(f", {lines[-1]}")
    assert "\u2026" in text and len(text) <= 100
    assert problem.goals_summary(width=10_000) == f"{len(lines)} goals: " + ", ".join(lines)


def test_the_figures_carry_the_title_and_goals(renamed):
    problem = agr_plan.load(renamed / "domain.pddl", renamed / "observer.pddl", renamed / "goals.txt")
    result = evaluate(problem, EvalOptions(solve=SolveOptions(horizon=6, discount=0.9), variants=("agr",),
                                           episodes=2, workers=1))
    assert (result.title, result.goals_summary) == (problem.title, problem.goals_summary())
    heading = entropy_figure(result.episodes, result.title, result.goals_summary)._suptitle.get_text()
    assert heading.startswith(problem.title + ": ") and heading.endswith("\n" + problem.goals_summary())
    fig = returns_figure(list(result.rows), result.title, result.goals_summary)
    assert fig.axes[0].get_title().splitlines() == [f"{problem.title}: returns (2 episodes per variant)",
                                                    problem.goals_summary()]


def test_the_plan_picture_carries_the_title_and_goals(renamed, tmp_path, capsys):
    out = tmp_path / "plan.svg"
    rc = main([str(renamed / "domain.pddl"), str(renamed / "observer.pddl"), "--goals", str(renamed / "goals.txt"),
               "--horizon", "6", "--discount", "0.9", "--tree", str(out)])
    capsys.readouterr()
    assert rc == 0
    svg = out.read_text()
    problem = agr_plan.load(renamed / "domain.pddl", renamed / "observer.pddl", renamed / "goals.txt")
    from html import escape
    assert escape(problem.title) in svg and escape(problem.goals_summary()) in svg
    assert "untitled-folder" not in svg
