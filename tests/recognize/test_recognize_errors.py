"""Malformed hyps.dat / obs.dat / real_hyp.dat give one-line errors that start
with file:line:col of the offending token (the frontend's error classes).
Expected positions are computed from the text the test wrote."""

from __future__ import annotations

import pytest

from agr_plan.errors import GoalsError, InputError, OptionError
from agr_plan.recognize.loader import load_recognition_problem
from tests.recognize.builders import BLOCKS_DOMAIN, blocks_template

TYPED_DOMAIN = """(define (domain typed)
  (:requirements :strips :typing)
  (:types room item)
  (:predicates (in ?i - item ?r - room) (at ?r - room) (door ?a ?b - room))
  (:action go :parameters (?a ?b - room) :precondition (and (at ?a) (door ?a ?b))
    :effect (and (not (at ?a)) (at ?b)))
  (:action carry :parameters (?i - item ?a ?b - room) :precondition (and (at ?a) (in ?i ?a) (door ?a ?b))
    :effect (and (not (at ?a)) (at ?b) (not (in ?i ?a)) (in ?i ?b))))
(define (problem typed-1) (:domain typed)
  (:objects r1 r2 - room box - item)
  (:init (at r1) (in box r1) (door r1 r2) (door r2 r1))
  (:goal (and <HYPOTHESIS>)))
"""


def pos(text: str, needle: str) -> tuple[int, int]:
    idx = text.index(needle)
    return text.count("\n", 0, idx) + 1, idx - (text.rfind("\n", 0, idx) + 1) + 1


@pytest.fixture
def blocks_files(tmp_path):
    d = tmp_path
    (d / "domain.pddl").write_text(BLOCKS_DOMAIN)
    (d / "template.pddl").write_text(blocks_template(["a", "b", "c"], [["a", "b"], ["c"]]))
    (d / "hyps.dat").write_text("(ON A C),(CLEAR A)\n(ON C B)\n")
    (d / "obs.dat").write_text("(UNSTACK B A)\n")
    return d


def load(d, **kw):
    return load_recognition_problem(d / "domain.pddl", d / "template.pddl", d / "hyps.dat", d / "obs.dat", **kw)


OBS_CASES = [
    ("(UNSTACK B A)\n(FLY B)\n", "FLY", r"unknown action 'fly'"),
    ("(PICK-UP A B)\n", "B)", r"wrong arity for action 'pick-up': expected 1 argument\(s\), got 2"),
    ("; a comment\n(UNSTACK B Z)\n", "Z", r"unknown object 'z'"),
    ("(UNSTACK B A\n", "(UNSTACK", r"missing '\)'"),
    ("(UNSTACK (B) A)\n", "(B)", r"nested '\('"),
    ("(UNSTACK B A) (PICK-UP B)\n", "(PICK-UP", r"one observed action per line"),
    ("UNSTACK B A\n", "UNSTACK", r"expected '\('"),
    ("\n()\n", "()", r"empty observation"),
    ("(UNSTACK ?x A)\n", "?x", r"variable \?x"),
]


@pytest.mark.parametrize("text,needle,message", OBS_CASES)
def test_malformed_observations(blocks_files, text, needle, message):
    (blocks_files / "obs.dat").write_text(text)
    with pytest.raises(GoalsError, match=message) as info:
        load(blocks_files)
    line, col = pos(text, needle)
    path = blocks_files / "obs.dat"
    assert str(info.value).startswith(f"{path}:{line}:{col}: ")
    assert "\n" not in str(info.value)


def test_wrong_arity_with_too_few_arguments_points_at_the_action(blocks_files):
    (blocks_files / "obs.dat").write_text("(STACK A)\n")
    with pytest.raises(GoalsError, match=r"expected 2 argument\(s\), got 1") as info:
        load(blocks_files)
    assert str(info.value).startswith(f"{blocks_files / 'obs.dat'}:1:1: ")


def test_type_mismatch_in_an_observation(tmp_path):
    (tmp_path / "domain.pddl").write_text(TYPED_DOMAIN)
    (tmp_path / "hyps.dat").write_text("(in box r2)\n(at r2)\n")
    text = "(carry box r1 r2)\n(go box r1)\n"
    (tmp_path / "obs.dat").write_text(text)
    with pytest.raises(GoalsError, match=r"'box' is a item, expected room") as info:
        load_recognition_problem(tmp_path / "domain.pddl", None, tmp_path / "hyps.dat", tmp_path / "obs.dat")
    line, col = pos(text, "box r1)\n")
    assert str(info.value).startswith(f"{tmp_path / 'obs.dat'}:{line}:{col}: ")


HYPS_CASES = [
    ("(ON A C)\n(ONN C B)\n", "(ONN", r"unknown predicate 'onn'"),
    ("(ON A C),(ON C)\n", "(ON C)", r"wrong arity"),
    ("(ON A C)\n(ON C Z)\n", "Z", r"unknown object 'z'"),
]


@pytest.mark.parametrize("text,needle,message", HYPS_CASES)
def test_malformed_hypotheses(blocks_files, text, needle, message):
    (blocks_files / "hyps.dat").write_text(text)
    with pytest.raises(InputError, match=message) as info:
        load(blocks_files)
    line, col = pos(text, needle)
    assert str(info.value).startswith(f"{blocks_files / 'hyps.dat'}:{line}:{col}: ")


def test_true_goal_must_be_a_candidate(blocks_files):
    (blocks_files / "real_hyp.dat").write_text("(CLEAR A),(ON A C)\n")
    assert load(blocks_files, true_goal_path=blocks_files / "real_hyp.dat").true_goal == 0
    (blocks_files / "real_hyp.dat").write_text("(ON B C)\n")
    with pytest.raises(GoalsError, match="not one of the candidate goals") as info:
        load(blocks_files, true_goal_path=blocks_files / "real_hyp.dat")
    assert str(info.value).startswith(f"{blocks_files / 'real_hyp.dat'}:1:1: ")


def test_missing_observation_file(blocks_files):
    with pytest.raises(GoalsError, match="cannot read observations file"):
        load_recognition_problem(blocks_files / "domain.pddl", blocks_files / "template.pddl",
                                 blocks_files / "hyps.dat", blocks_files / "nope.dat")


def test_bad_options(blocks_files):
    from agr_plan.recognize.planners import make_planner
    from agr_plan.recognize.posterior import check_beta
    for bad in (-1.0, float("nan")):
        with pytest.raises(OptionError, match="must be a finite non-negative number") as info:
            check_beta(bad)
        assert info.value.parameter == "beta"
    with pytest.raises(OptionError, match="must be positive") as info:
        make_planner("builtin", max_nodes=0)
    assert info.value.parameter == "max_nodes"


def test_benchmark_hyps_with_repeated_lines_load_with_the_repeats_merged(tmp_path):
    """284 of the public blocks-world archives repeat a hyps.dat line; the
    benchmark must load unchanged (agr-plan solve, by contrast, refuses a
    duplicate goal)."""
    from agr_plan.pddl.goals import parse_goals
    from agr_plan.errors import GoalsError
    from agr_plan.pddl.parser import Scope, Vocabulary
    v = Vocabulary()
    v.predicates = {"on": ("object", "object"), "clear": ("object",)}
    v.objects = {"a": "object", "b": "object"}
    f = tmp_path / "hyps.dat"
    f.write_text("(ON A B),(CLEAR A)\n(CLEAR B)\n(CLEAR A),(ON A B)\n")
    goals = parse_goals(f, Scope(v, {}), merge_duplicates=True)
    assert [g.line for g in goals] == [1, 2]
    with pytest.raises(GoalsError, match="duplicate goal.*line 1"):
        parse_goals(f, Scope(v, {}))
