"""Reward sources and target action costs (docs/design.md §1 "Rewards", §3) on a
tiny hand-made problem whose values are computed by hand."""

from __future__ import annotations

import math

import pytest

from agr_plan.compile import compile_agr
from agr_plan.contingent.exact import AndOrSearch
from agr_plan.errors import CompileError
from tests.helpers import action_by_name, load_files, state_of, true_atoms

TARGET = """(define (domain costly-target)
  (:requirements :strips :typing :action-costs)
  (:types spot)
  (:predicates (at ?s - spot) (road ?s ?t - spot) (ramp ?s ?t - spot))
  (:functions (total-cost))
  (:action walk :parameters (?s ?t - spot)
    :precondition (and (at ?s) (road ?s ?t))
    :effect (and (not (at ?s)) (at ?t) (increase (total-cost) 2)))
  (:action jump :parameters (?s ?t - spot)
    :precondition (and (at ?s) (ramp ?s ?t))
    :effect (and (not (at ?s)) (at ?t) (increase (total-cost) 3))))
(define (problem costly-start)
  (:domain costly-target)
  (:objects a b c - spot)
  (:init (at a) (road a b) (road b a) (road b c) (road c b) (ramp a c)))
"""

OBSERVER = """(define (domain desk-observer)
  (:requirements :strips :action-costs)
  (:predicates (desk) (flag))
  (:functions (reward) (total-cost) (goal-reward) (observer-goal-reward))
  (:action noop :parameters ())
  (:action sit :parameters () :effect (and (desk) (increase (total-cost) 2)))
  (:action work :parameters () :precondition (desk) :effect (increase (reward) 4))
  (:action raise :parameters () :effect (flag)))
(define (problem desk-task)
  (:domain desk-observer)
  (:init (= (goal-reward) 7) (= (observer-goal-reward) 50))
  (:goal (flag))
  (:metric maximize (reward)))
"""

FILES = {"domain.pddl": TARGET, "observer.pddl": OBSERVER, "goals.txt": "(at c)\n(at b)\n"}


@pytest.fixture(scope="module")
def problem(tmp_path_factory):
    return load_files(tmp_path_factory.mktemp("costly"), FILES)


def test_cost_based_h_star(problem):
    m = compile_agr(problem)
    t = m.task
    at = lambda s: state_of(t, [f"(at {s})"])  # noqa: E731
    # to c: walk a-b-c costs 4, the ramp 3; to b: 2 from a or c
    assert m.target.h(at("a"), 0) == 3 and m.target.h(at("b"), 0) == 2 and m.target.h(at("c"), 0) == 0
    assert m.target.h(at("a"), 1) == 2 and m.target.h(at("c"), 1) == 2 and m.target.h(at("b"), 1) == 0
    assert {t.target_operators[k].name: p for p, k in m.target.action_distribution(at("a"), 0)} == {"(jump a c)": 1.0}


@pytest.mark.parametrize("beta", [1.0, 0.3])
def test_boltzmann_uses_action_costs(problem, beta):
    m = compile_agr(problem, target_model="boltzmann", target_parameters={"beta": beta})
    t = m.task
    got = {t.target_operators[k].name: p for p, k in m.target.action_distribution(state_of(t, ["(at a)"]), 0)}
    # walk a b: c = 2, h(b) = 2, h(a) = 3 -> delta 1; jump a c: 3 + 0 - 3 = 0
    z = math.exp(-beta) + 1.0
    assert got.keys() == {"(walk a b)", "(jump a c)"}
    assert got["(walk a b)"] == pytest.approx(math.exp(-beta) / z)
    assert got["(jump a c)"] == pytest.approx(1 / z)


def test_rewards_by_hand(problem):
    m = compile_agr(problem)
    t = m.task
    kinds = {a.name: a.kind for a in m.actions}
    assert kinds == {"(noop)": "P", "(sit)": "P", "(work)": "P", "(raise)": "P"}
    b = m.initial_belief()
    assert {a.name for a in m.applicable(b)} == {"(noop)", "(sit)", "(raise)"}  # work needs the desk
    g_c = 0
    s0 = next(s for g, s, _ in b.entries if g == g_c)
    (tr,) = m.transitions(s0, g_c, action_by_name(m, "(sit)"))
    # total-cost 2 -> reward -2; the target jumps to c: goal reward 7
    assert tr.reward == pytest.approx(-2 + 7)
    assert true_atoms(t, tr.state) == {"(at c)", "(desk)"}
    (tr2,) = m.transitions(tr.state, g_c, action_by_name(m, "(work)"))
    assert tr2.reward == pytest.approx(4)  # no second goal reward
    (tr3,) = m.transitions(tr2.state, g_c, action_by_name(m, "(raise)"))
    assert tr3.reward == pytest.approx(50)  # the observer's goal first holds
    (tr4,) = m.transitions(tr3.state, g_c, action_by_name(m, "(raise)"))
    assert tr4.reward == pytest.approx(0)  # paid once
    assert {a.name for a in m.applicable(m.outcomes(b, action_by_name(m, "(sit)"))[0].belief)} == \
        {"(noop)", "(sit)", "(work)", "(raise)"}


def test_value_by_hand(problem):
    """Horizon 3: raise (+50), sit (-2), work (+4); the target reaches its
    goal in the first step either way (+7 for (at c) by the ramp, +7 for
    (at b) by the road): 57 - 2 * 0.95 + 4 * 0.95^2."""
    m = compile_agr(problem, horizon=3)
    r = AndOrSearch(m).solve()
    assert r.exact
    assert r.value == pytest.approx(57 - 2 * 0.95 + 4 * 0.95 ** 2)


def test_hidden_precondition_is_refused(tmp_path):
    bad = OBSERVER.replace("(:action raise :parameters () :effect (flag))",
                           "(:action raise :parameters () :precondition (at-flag) :effect (flag))")
    bad = bad.replace("(:predicates (desk) (flag))", "(:predicates (desk) (flag) (at-flag))")
    # own fluent in a precondition: fine (at-flag is the observer's own, static)
    load_files(tmp_path / "ok", {**FILES, "observer.pddl": bad})
    worse = OBSERVER.replace("(:predicates (desk) (flag))", "(:types spot) (:predicates (desk) (flag) (at ?s - spot))")
    worse = worse.replace("(:action raise :parameters () :effect (flag))",
                          "(:action raise :parameters (?s - spot) :precondition (at ?s) :effect (flag))")
    worse = worse.replace(":requirements :strips", ":requirements :strips :typing")
    p = load_files(tmp_path / "bad", {**FILES, "observer.pddl": worse})
    with pytest.raises(CompileError):
        compile_agr(p)


RELEVANCE_DOMAIN = """(define (domain t)
  (:requirements :strips :negative-preconditions :conditional-effects)
  (:predicates (at-a) (at-b) (at-c) (blocked))
  (:action move-ab :parameters () :precondition (at-a) :effect (and (not (at-a)) (at-b)))
  (:action move-bc :parameters () :precondition (at-b) :effect (and (not (at-b)) (at-c)))
  (:action jump :parameters () :precondition (at-a)
     :effect (and (not (at-a)) (when (not (blocked)) (at-c))))
  (:action unblock :parameters () :precondition (at-c) :effect (not (blocked))))
(define (problem tp) (:domain t) (:init (at-a) (blocked)))
"""
RELEVANCE_OBSERVER = """(define (domain o)
  (:requirements :strips)
  (:functions (reward) (goal-reward))
  (:action idle :parameters ()))
(define (problem op) (:domain o) (:init (= (goal-reward) 200)) (:metric maximize (reward)))
"""


def test_abstraction_keeps_atoms_read_by_effect_conditions(tmp_path):
    """`jump` is a dead end (blocked), so no plan for the goal uses it, but it
    is applicable: dropping (blocked) from the hypothesis would let it reach
    the goal in one step.  The true value: the goal first holds at step 2,
    paid 200 * 0.95 (found by a reviewer; 200 before the fix)."""
    from agr_plan.compile import compile_agr
    from agr_plan.contingent.exact import AndOrSearch
    from agr_plan.pddl.loader import load_agr_problem
    for name, text in (("domain.pddl", RELEVANCE_DOMAIN), ("observer.pddl", RELEVANCE_OBSERVER),
                       ("goals.txt", "(at-c)\n")):
        (tmp_path / name).write_text(text)
    p = load_agr_problem(tmp_path / "domain.pddl", tmp_path / "observer.pddl", tmp_path / "goals.txt")
    model = compile_agr(p, horizon=3)
    assert AndOrSearch(model).solve().value == pytest.approx(200 * 0.95)


def test_both_accepted_metrics_state_the_same_objective(tmp_path):
    """(:metric minimize (total-cost)) with every observer amount written as a
    cost is the same objective as (:metric maximize (reward)) (the error text
    of a refused metric offers exactly these two forms)."""
    from agr_plan.generators.corridor import corridor_files
    files = corridor_files(2)
    as_costs = dict(files, **{"observer.pddl": files["observer.pddl"]
                    .replace("(decrease (reward) 2)", "(increase (total-cost) 2)")
                    .replace("(decrease (reward) 100)", "(increase (total-cost) 100)")
                    .replace("(increase (reward) 10)", "(increase (total-cost) -10)")
                    .replace("(:functions (reward)", "(:functions (reward) (total-cost)")
                    .replace("(:metric maximize (reward))", "(:metric minimize (total-cost))")})
    assert as_costs["observer.pddl"].count("total-cost") == 5
    v = {name: AndOrSearch(compile_agr(load_files(tmp_path / name, fs), horizon=8)).solve()
         for name, fs in (("reward", files), ("cost", as_costs))}
    assert v["reward"].exact and v["cost"].exact
    # working every step alone earns 10 per step, so the value is positive; equal in both forms
    assert v["reward"].value > 0
    assert v["cost"].value == pytest.approx(v["reward"].value, abs=1e-9)
