"""The plan behind a search result (docs/design.md §5): the plan tree built from a
search, run by PlanExecutor, must earn (in expectation, computed exactly)
the value the search reports -- SearchResult.value is documented as "the
value of the plan returned", also after a budgeted search."""

from __future__ import annotations

import pytest

from agr_plan.compile import compile_agr
from agr_plan.contingent import plantree
from agr_plan.contingent.exact import AndOrSearch, SearchLimits
from tests.helpers import compile_corridor, executor_value, load_bundled, load_files


def solve(model, **limits):
    s = AndOrSearch(model, SearchLimits(**limits))
    return s, s.solve()


@pytest.mark.parametrize("n,horizon,target_model", [(1, 8, "optimal"), (2, 8, "optimal"), (2, 5, "boltzmann")])
def test_exact_plan_tree_earns_the_value(tmp_path, n, horizon, target_model):
    m = compile_corridor(tmp_path, n, horizon=horizon, target_model=target_model)
    s, r = solve(m)
    root = plantree.build_plan_tree(s)
    assert r.exact and root.status == "exact"
    assert root.value == pytest.approx(r.value)
    assert executor_value(m, root) == pytest.approx(r.value, abs=1e-6)
    # every expanded node's action is applicable and its children sum to 1
    for node in root.walk():
        if node.children:
            assert sum(e.probability for e in node.children) == pytest.approx(1.0)
            assert node.lower <= node.upper + 1e-9


def test_bundled_corridor_plan_tree_earns_the_value():
    m = compile_agr(load_bundled("corridor"))
    s, r = solve(m)
    assert executor_value(m, plantree.build_plan_tree(s)) == pytest.approx(r.value, abs=1e-6)


@pytest.mark.parametrize("budget", [0, 5, 50])
def test_budgeted_corridor_plan_earns_at_least_the_lower_bound(budget):
    m = compile_agr(load_bundled("corridor"))
    s, r = solve(m, max_nodes=budget)
    got = executor_value(m, plantree.build_plan_tree(s))
    assert got >= r.lower - 1e-6


# --------------------------------------------------------------------------- a counterexample

# The target goes s0 -> a1 -> ga or s0 -> b1 -> gb; the observer sees (at a1)
# for free after every step.  cash: +3 if the target is on a1, else -10;
# big: +20 once the target has arrived, -1 before; each can be used once.
# Horizon 3: the best is idle, idle, big = 20 * 0.95^2 = 18.05 for both goals.
FORK_DOMAIN = """(define (domain fork-target)
  (:requirements :strips :typing)
  (:types cell)
  (:predicates (at ?c - cell) (adj ?c ?d - cell))
  (:action move :parameters (?from ?to - cell)
    :precondition (and (at ?from) (adj ?from ?to))
    :effect (and (not (at ?from)) (at ?to))))
(define (problem fork-start)
  (:domain fork-target)
  (:objects s0 a1 b1 ga gb - cell)
  (:init (at s0) (adj s0 a1) (adj a1 ga) (adj s0 b1) (adj b1 gb)))
"""
FORK_OBSERVER = """(define (domain fork-observer)
  (:requirements :strips :typing :negative-preconditions :conditional-effects)
  (:types cell)
  (:constants a1 ga gb - cell)
  (:predicates (at ?c - cell) (spent))
  (:functions (reward))
  (:action idle :parameters ())
  (:action cash :parameters ()
    :precondition (not (spent))
    :effect (and (spent) (when (at a1) (increase (reward) 3)) (when (not (at a1)) (decrease (reward) 10))))
  (:action big :parameters ()
    :precondition (not (spent))
    :effect (and (spent) (decrease (reward) 1)
                 (when (at ga) (increase (reward) 21)) (when (at gb) (increase (reward) 21))))
  (:sensor see :parameters () :condition (and) :sense (at a1)))
(define (problem fork-task)
  (:domain fork-observer)
  (:init)
  (:metric maximize (reward)))
"""


@pytest.fixture
def fork(tmp_path):
    p = load_files(tmp_path, {"domain.pddl": FORK_DOMAIN, "observer.pddl": FORK_OBSERVER,
                              "goals.txt": "(at ga)\n(at gb)\n"})
    return compile_agr(p, horizon=3)


def test_fork_exact(fork):
    s, r = solve(fork)
    assert r.exact and r.value == pytest.approx(20 * 0.95 ** 2)
    assert executor_value(fork, plantree.build_plan_tree(s)) == pytest.approx(r.value)


def test_fork_budget_zero_plan_earns_the_reported_value(fork):
    """Frontier nodes are valued by the open-loop greedy policy and the
    executor plays exactly that policy there (it once played a closed-loop
    greedy rule and earned 10.45 against the reported 18.05)."""
    s, r = solve(fork, max_nodes=0)
    assert r.value == pytest.approx(20 * 0.95 ** 2)
    root = plantree.build_plan_tree(s)
    assert root.status == "frontier"
    assert executor_value(fork, root) == pytest.approx(r.value)


@pytest.mark.parametrize("budget", [1, 2, 3])
def test_fork_small_budgets_keep_the_greedy_lower_bound(fork, budget):
    """Expanding a node never loses the lower bound its greedy continuation
    already proved, and the plan still earns the reported value."""
    s, r = solve(fork, max_nodes=budget)
    assert r.lower >= 20 * 0.95 ** 2 - 1e-9
    assert executor_value(fork, plantree.build_plan_tree(s)) >= r.value - 1e-9
