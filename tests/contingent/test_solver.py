"""The solvers (agr_plan.contingent.solver): the Solver protocol, its
registry, the built-in solvers against each other and against independent
values, and ``auto``'s choice.

References: ``brute_force`` is plain expectimax over the compiled model (no
bounds, no pruning); ``CorridorSpec`` solves the corridor from its
description alone."""

from __future__ import annotations

import dataclasses

import pytest

import agr_plan.contingent.solver as solver_module
from agr_plan.contingent.budget import Budget, SearchLimits
from agr_plan.contingent.solver import (SOLVERS, AnytimeSolver, AutoSolver, ExactSolver, SearchOptions, Solver,
                                        SolveResult, register_solver, solve_model, solver_named)
from agr_plan.errors import OptionError
from tests.helpers import CorridorSpec, beta_parameters, brute_force, compile_corridor, executor_value

TOL = 1e-6


def test_the_built_in_solvers_are_registered_in_order():
    # the contingent layer's three first; the application adds SARSOP after them
    assert list(SOLVERS)[:3] == ["auto", "exact", "anytime"]
    for name, solver in SOLVERS.items():
        assert isinstance(solver, Solver) and solver.name == name and solver_named(name) is solver
    assert isinstance(SOLVERS["auto"], AutoSolver)
    assert isinstance(SOLVERS["exact"], ExactSolver)
    assert isinstance(SOLVERS["anytime"], AnytimeSolver)


def test_an_unknown_solver_names_the_parameter_and_the_known_ones():
    with pytest.raises(OptionError) as info:
        solver_named("sarsop-but-misspelt")
    assert info.value.parameter == "solver"
    assert str(info.value) == f"solver must be one of {', '.join(SOLVERS)}, got 'sarsop-but-misspelt'"
    assert ", ".join(SOLVERS).startswith("auto, exact, anytime")
    with pytest.raises(OptionError) as info:
        solve_model(None, solver="dfs")  # refused before the model is looked at
    assert info.value.parameter == "solver"


class _Constant:
    """A solver of its own (not a subclass of anything): returns what the
    exact solver returns, under another name."""

    def __init__(self, name: str) -> None:
        self.name = name
        self.calls = 0

    def solve(self, model, options, budget, *, progress=None) -> SolveResult:
        self.calls += 1
        return dataclasses.replace(ExactSolver().solve(model, options, budget, progress=progress), solver=self.name)


def test_register_solver_refuses_a_taken_name_and_adds_a_new_one(monkeypatch, tmp_path):
    monkeypatch.setattr(solver_module, "SOLVERS", SOLVERS.copy())  # this test's registrations go away after it
    for taken in ("auto", "exact", "anytime"):
        with pytest.raises(OptionError) as info:
            register_solver(_Constant(taken))
        assert info.value.parameter == "solver" and repr(taken) in str(info.value)
    mine = _Constant("mine")
    assert isinstance(mine, Solver)
    assert register_solver(mine) is mine
    assert list(solver_module.SOLVERS) == [*SOLVERS, "mine"]
    with pytest.raises(OptionError):
        register_solver(_Constant("mine"))
    m = compile_corridor(tmp_path, 1, horizon=5)
    r = solve_model(m, solver="mine")
    assert mine.calls == 1 and r.solver == "mine" and r.value == pytest.approx(brute_force(m), abs=TOL)
    assert "mine" not in SOLVERS  # the module's registry was not touched


def test_search_options_are_frozen_and_keyword_only():
    o = SearchOptions(workers=2, plan_depth=3)
    assert (o.workers, o.plan_depth) == (2, 3)
    assert SearchOptions() == SearchOptions(workers=1, plan_depth=None)
    with pytest.raises(TypeError):
        SearchOptions(2)  # type: ignore[misc]
    with pytest.raises(dataclasses.FrozenInstanceError):
        o.workers = 3  # type: ignore[misc]


def _run(solver: Solver, model, **limits) -> SolveResult:
    return solver.solve(model, SearchOptions(), Budget(SearchLimits(**limits)))


@pytest.mark.parametrize("n,horizon,target_model,beta", [(1, 7, "optimal", 1.0), (2, 6, "optimal", 1.0),
                                                         (2, 5, "boltzmann", 1.0), (3, 4, "boltzmann", 0.5)])
def test_exact_and_anytime_solvers_agree_on_small_models(tmp_path, n, horizon, target_model, beta):
    m = compile_corridor(tmp_path, n, horizon=horizon, target_model=target_model,
                         target_parameters=beta_parameters(target_model, beta))
    exact, anytime = _run(SOLVERS["exact"], m), _run(SOLVERS["anytime"], m)
    assert exact.exact and anytime.exact
    assert (exact.solver, anytime.solver) == ("exact", "anytime")
    assert exact.value == pytest.approx(anytime.value, abs=TOL)
    assert exact.value == pytest.approx(CorridorSpec(n, "agr", target_model, beta).value(horizon, 0.95), abs=TOL)
    for r in (exact, anytime):
        assert r.lower == r.value and r.upper == pytest.approx(r.value, abs=TOL)
        assert executor_value(m, r.plan) == pytest.approx(r.value, abs=TOL)


@pytest.mark.parametrize("budget", [1, 5, 20, 60])
def test_budgeted_bounds_bracket_the_exact_value_on_a_boltzmann_instance(tmp_path, budget):
    """LB <= exact <= UB for either solver stopped by a node budget, and the
    plan earns its lower bound."""
    m = compile_corridor(tmp_path, 2, horizon=6, target_model="boltzmann", target_parameters={"beta": 1.0})
    exact = _run(SOLVERS["exact"], m)
    assert exact.exact and exact.value == pytest.approx(brute_force(m), abs=TOL)
    for name in ("exact", "anytime"):
        r = _run(SOLVERS[name], m, max_nodes=budget)
        assert r.lower <= exact.value + TOL <= r.upper + 2 * TOL, (name, r.lower, exact.value, r.upper)
        assert executor_value(m, r.plan) >= r.lower - TOL


def test_auto_picks_as_solve_model_always_did(tmp_path):
    """A deterministic target: the exact search; a stochastic one: the
    anytime search; the same results through the registry's ``auto`` and
    through ``solve_model``."""
    det = compile_corridor(tmp_path, 2, horizon=6)
    sto = compile_corridor(tmp_path, 2, horizon=5, target_model="boltzmann")
    auto = SOLVERS["auto"]
    for m, want in ((det, "exact"), (sto, "anytime")):
        r = _run(auto, m)
        assert r.solver == want and r.exact
        again = solve_model(m)
        assert (again.solver, again.value, again.upper, again.nodes) == (r.solver, r.value, r.upper, r.nodes)



def test_the_application_registers_sarsop_as_one_more_solver():
    import agr_plan.application  # noqa: F401 - registers the solvers the application layer adds
    from agr_plan.pomdp.bridge import SarsopSolver
    assert isinstance(SOLVERS["sarsop"], SarsopSolver) and isinstance(SOLVERS["sarsop"], Solver)
