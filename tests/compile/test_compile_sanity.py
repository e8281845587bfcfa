"""Degenerate models are caught before solving (compile.sanity): an error
naming file, line and construct, or a warning on ``model.warnings`` where
the model still means what it says.  Each case changes one thing in the
corridor of size 2 (positions m2..p2); expected lines are computed from the
text the test wrote."""

from __future__ import annotations

import math

import pytest

from agr_plan.compile import compile_agr
from agr_plan.errors import DegenerateModelError, OptionError
from agr_plan.generators.corridor import corridor_files
from agr_plan.pddl.loader import load_agr_problem
from tests.helpers import write_files

BASE = corridor_files(2)


def sub(text: str, old: str, new: str) -> str:
    assert text.count(old) == 1, f"{old!r} occurs {text.count(old)} times"
    return text.replace(old, new)


def line_of(text: str, needle: str) -> int:
    return text[:text.index(needle)].count("\n") + 1


def problem(tmp_path, prior: str | None = None, goal_reward: float | None = None, **texts):
    files = dict(BASE)
    files.update({f"{k}.{'txt' if k == 'goals' else 'pddl'}": v for k, v in texts.items()})
    d, o, g = write_files(tmp_path, files)
    if prior is not None:
        (tmp_path / "prior.txt").write_text(prior)
    return load_agr_problem(d, o, g, prior_path=tmp_path / "prior.txt" if prior else None,
                            goal_reward=goal_reward)


def refused(tmp_path, *words, variant="agr", **kw) -> str:
    with pytest.raises(DegenerateModelError) as info:
        compile_agr(problem(tmp_path, **kw), variant=variant, horizon=6)
    msg = str(info.value)
    assert "\n" not in msg
    for w in words:  # in the message proper: the tmp_path prefix holds the test's name
        assert w in info.value.message, f"{w!r} not in {msg!r}"
    return msg


def test_the_corridor_itself_is_clean(tmp_path):
    assert compile_agr(problem(tmp_path), horizon=6).warnings == ()


def test_goal_at_an_isolated_position(tmp_path):
    # p9 exists but no corridor leads there: (at p9), hence (passed p9), is unreachable
    domain = sub(BASE["domain.pddl"], "p2 - pos)", "p2 p9 - pos)")
    goals = BASE["goals.txt"] + "(passed p9)\n"
    msg = refused(tmp_path, "goal (passed p9) can never hold", "(passed p9)", "unreachable",
                  domain=domain, goals=goals)
    assert msg.startswith(f"{tmp_path / 'goals.txt'}:{line_of(goals, '(passed p9)')}:1: ")


def test_static_false_goal_atom(tmp_path):
    goals = BASE["goals.txt"] + "(passed p1), (adj p0 p2)\n"
    msg = refused(tmp_path, "(adj p0 p2) is a static fact", "false in :init", goals=goals)
    assert msg.startswith(f"{tmp_path / 'goals.txt'}:{line_of(goals, '(passed p1), (adj')}:1: ")


def test_contradictory_goal_atoms(tmp_path):
    # each atom is reachable (relaxed reachability cannot tell), but the target stands in one place
    goals = BASE["goals.txt"] + "(at p1), (at p2)\n"
    msg = refused(tmp_path, "goal (at p1), (at p2) can never hold", "h* = inf", goals=goals)
    assert msg.startswith(f"{tmp_path / 'goals.txt'}:{line_of(goals, '(at p1), (at p2)')}:1: ")


def test_unreachable_goal_with_zero_prior_is_a_warning(tmp_path):
    goals = BASE["goals.txt"] + "(at p1), (at p2)\n"
    n = goals.count("(")
    prior = "1\n" * (n - 2) + "0\n"
    m = compile_agr(problem(tmp_path, prior=prior, goals=goals), horizon=4)
    assert len(m.warnings) == 1 and "can never hold" in m.warnings[0] and "prior weight is 0" in m.warnings[0]
    assert m.warnings[0].startswith(f"{tmp_path / 'goals.txt'}:{line_of(goals, '(at p1), (at p2)')}:1: ")


def test_goal_true_at_the_start_is_a_warning(tmp_path):
    goals = BASE["goals.txt"] + "(at p0)\n"
    m = compile_agr(problem(tmp_path, goals=goals), horizon=4)
    assert m.warnings == (f"{tmp_path / 'goals.txt'}:{line_of(goals, '(at p0)')}:1: goal (at p0) already holds "
                          "in the initial state: its goal reward is never paid and a target with this goal "
                          "never moves",)


def test_target_without_a_start(tmp_path):
    domain = sub(BASE["domain.pddl"], "(:init (at p0)", "(:init")
    msg = refused(tmp_path, "the target cannot move from its start", ":init", domain=domain)
    assert msg.startswith(f"{tmp_path / 'domain.pddl'}:{line_of(domain, '(:init')}:")


def test_observer_without_actions(tmp_path):
    observer = BASE["observer.pddl"]
    start, end = observer.index("  (:action idle"), observer.index("(define (problem")
    observer = observer[:start].rstrip() + ")\n\n" + observer[end:]
    msg = refused(tmp_path, "the observer has no actions", "(:action idle", observer=observer)
    assert msg.startswith(f"{tmp_path / 'observer.pddl'}:{line_of(observer, '(define (domain')}:")


def test_observer_with_no_applicable_action(tmp_path):
    observer = """(define (domain stuck)
  (:requirements :strips :negative-preconditions)
  (:predicates (busy))
  (:functions (reward))
  (:action work :parameters () :precondition (not (busy)) :effect (and (not (busy)) (increase (reward) 1))))
(define (problem stuck-task) (:domain stuck) (:init (busy)))
"""
    msg = refused(tmp_path, "no observer action is applicable in the initial state", observer=observer)
    assert msg.startswith(f"{tmp_path / 'observer.pddl'}:1:")


def test_unreachable_observer_goal(tmp_path):
    # (done) is a fluent (finish adds it), but finish needs (ready), which nothing adds
    observer = sub(BASE["observer.pddl"], "(:predicates (at ?p - pos) (open ?p - pos))",
                   "(:predicates (at ?p - pos) (open ?p - pos) (done) (ready))\n"
                   "  (:action finish :parameters () :precondition (ready) :effect (done))")
    observer = sub(observer, "(:init (= (goal-reward) 200))",
                   "(:init (= (goal-reward) 200) (= (observer-goal-reward) 5))\n  (:goal (done))")
    msg = refused(tmp_path, "the observer's :goal can never hold", "(done) true", "unreachable", observer=observer)
    assert msg.startswith(f"{tmp_path / 'observer.pddl'}:{line_of(observer, '(:goal (done))')}:")


def test_observer_goal_without_reward_and_already_true(tmp_path):
    observer = sub(BASE["observer.pddl"], "(:init (= (goal-reward) 200))",
                   "(:init (= (goal-reward) 200))\n  (:goal (open p1))")
    m = compile_agr(problem(tmp_path, observer=observer), horizon=4)
    assert len(m.warnings) == 1 and "earns nothing" in m.warnings[0] and "(= (observer-goal-reward) R)" in m.warnings[0]
    observer = sub(observer, "(:init (= (goal-reward) 200))", "(:init (= (goal-reward) 200) (open p1))")
    m = compile_agr(problem(tmp_path, observer=observer), horizon=4)
    assert len(m.warnings) == 1 and "already holds in the initial state" in m.warnings[0]


@pytest.mark.parametrize("variant,warned", [("agr", False), ("lb-t", True), ("lb-a", True)])
def test_rewards_that_reach_the_lb_penalty_are_warned(tmp_path, variant, warned):
    observer = sub(BASE["observer.pddl"], "(increase (reward) 10)", "(increase (reward) 2e6)")
    m = compile_agr(problem(tmp_path, observer=observer), variant=variant, horizon=3)
    assert any("no longer dominates" in w for w in m.warnings) == warned


@pytest.mark.parametrize("bad", [math.nan, math.inf, -1e13])
def test_non_finite_goal_reward_never_reaches_the_solver(tmp_path, bad):
    with pytest.raises(OptionError, match="goal reward must be a finite number"):
        compile_agr(problem(tmp_path, goal_reward=bad), horizon=3)
