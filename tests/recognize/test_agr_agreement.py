"""The AGR target model (``--target-model boltzmann``) and rg2010 share the
cost-difference likelihood.

Under the Boltzmann target of ``agr_plan.compile``, a fully observed action
prefix a_1..a_m from the start s_0 (s_t = the state after a_t) has the
likelihood

    L_AGR(g) = Π_t π(a_t | s_{t-1}, g)
             = Π_t exp(−β (c(a_t) + h*(s_t, g) − h*(s_{t-1}, g))) / Z_t(g)
             = exp(−β (c(a_1..a_m) + h*(s_m, g) − h*(s_0, g))) / Π_t Z_t(g),

the exponent telescopes.  c(a_1..a_m) + h*(s_m, g) is the cheapest plan for g
that starts with the prefix, which in pure navigation (a state is a position:
inserting actions anywhere only adds a loop) is c(G, O); h*(s_0, g) = c(G)
= min(c(G, O), c(G, ¬O)).  So

    log L_AGR(g) + Σ_t log Z_t(g) = −β max(0, c(G, O) − c(G, ¬O)),

while rg2010 has log P(O | G) = −log(1 + exp(β (c(G, O) − c(G, ¬O)))).  Both
are decreasing functions of the same difference Δ = c(G, O) − c(G, ¬O); they
differ in two ways:

* the normalisers Z_t(g) = Σ_a exp(−β Δ_t(a)) (≥ 1; 1/Z_t is the
  probability of an optimal action) count the target's near-optimal
  alternatives per goal, which rg2010 ignores;
* AGR's cost part is flat (0) for every goal the prefix is optimal for
  (Δ ≤ 0), where rg2010 still prefers the goals for which avoiding O is
  dearer.  (And an AGR target stops once its goal holds, so a prefix that
  passes through a goal has likelihood 0 there; R&G's plans may pass
  through.)

Hence: where the normalisers agree across goals -- a corridor, where every
state visited has one step towards and one away from every goal -- both
models rank goals identically (equal weak orders, ties included), for every
β and every fully observed optimal prefix.  On a grid with walls they need
not; there we check the identity above goal by goal, that the goals the prefix
is optimal for are the same in both models (and rg2009's accepted set), and
that goals outside that set are ordered alike.
"""

from __future__ import annotations

import math
from pathlib import Path

import pytest

from agr_plan.compile import compile_agr
from agr_plan.pddl.loader import load_agr_problem
from agr_plan.recognize.loader import load_recognition_problem
from agr_plan.recognize.planners import make_planner
from agr_plan.recognize.recognizer import recognize
from tests.recognize.builders import GRID_GOALS, cell, dijkstra_plan, grid_instance

OBSERVER = """; a bystander: passive recognition needs no observer task
(define (domain bystander)
  (:requirements :strips)
  (:predicates (waited))
  (:action wait :parameters () :effect (waited)))
(define (problem bystander-task) (:domain bystander) (:init))
"""

CORRIDOR = ["m3", "m2", "m1", "p0", "p1", "p2", "p3", "p4"]


def corridor_files(directory: Path, goals: list[str]) -> tuple[Path, Path, Path]:
    adj = " ".join(f"(adj {a} {b}) (adj {b} {a})" for a, b in zip(CORRIDOR, CORRIDOR[1:]))
    domain = f"""(define (domain corridor)
  (:requirements :strips :typing)
  (:types pos)
  (:predicates (at ?p - pos) (adj ?a ?b - pos))
  (:action move :parameters (?a ?b - pos) :precondition (and (at ?a) (adj ?a ?b))
    :effect (and (not (at ?a)) (at ?b))))
(define (problem corridor-start) (:domain corridor)
  (:objects {' '.join(CORRIDOR)} - pos)
  (:init (at p0) {adj}))
"""
    directory.mkdir(parents=True, exist_ok=True)
    (directory / "domain.pddl").write_text(domain)
    (directory / "hyps.dat").write_text("".join(f"(at {g})\n" for g in goals))
    (directory / "observer.pddl").write_text(OBSERVER)
    return directory / "domain.pddl", directory / "hyps.dat", directory / "observer.pddl"


def agr_log_likelihoods(model, prefix: list[str]) -> tuple[list[float], list[float]]:
    """Per goal: log Π_t π(a_t | s_{t-1}, g) (-inf if some π is 0) and Σ_t log Z_t(g)
    (Z_t = 1 / the probability of the most probable action)."""
    task = model.task
    by_name = {op.name: i for i, op in enumerate(task.target_operators)}
    out, norm = [], []
    for g in range(model.n_goals):
        s, total, z = task.init, 0.0, 0.0
        for name in prefix:
            dist = dict((i, p) for p, i in model.target.action_distribution(s, g))
            p = dist.get(by_name[name], 0.0)
            if p == 0.0:
                total = -math.inf
                break
            total += math.log(p)
            z += -math.log(max(dist.values()))
            s = task.target_operators[by_name[name]].apply(s)
        out.append(total)
        norm.append(z)
    return out, norm


def weak_order(values: list[float], tol: float = 1e-9) -> list[set[int]]:
    """Goals grouped into tie classes, best class first (-inf values tie)."""
    order = sorted(range(len(values)), key=lambda k: -values[k])
    classes: list[set[int]] = []
    last = None
    for k in order:
        v = values[k]
        same = last is not None and (v == last or (math.isfinite(v) and math.isfinite(last)
                                                   and abs(v - last) <= tol * max(1.0, abs(v))))
        if same:
            classes[-1].add(k)
        else:
            classes.append({k})
            last = v
    return classes


def rg2010(domain, template, hyps, obs_path, beta):
    rp = load_recognition_problem(domain, template, hyps, obs_path)
    return recognize(rp, make_planner("builtin"), "rg2010", beta)


def write_obs(path: Path, prefix: list[str]) -> Path:
    path.write_text("".join(p.upper() + "\n" for p in prefix))
    return path


@pytest.mark.parametrize("beta", [0.5, 1.0, 3.0])
@pytest.mark.parametrize("target,steps", [("p4", 1), ("p4", 2), ("p4", 4), ("m3", 2), ("m3", 3)])
def test_equal_rankings_in_a_corridor(tmp_path, beta, target, steps):
    goals = ["m3", "m1", "p2", "p4"]
    domain, hyps, observer = corridor_files(tmp_path, goals)
    problem = load_agr_problem(domain, observer, hyps)
    model = compile_agr(problem, variant="ub", target_model="boltzmann", target_parameters={"beta": beta})
    i = CORRIDOR.index("p0")
    j = CORRIDOR.index(target)
    step = 1 if j > i else -1
    path = CORRIDOR[i:j + step:step] if step == 1 else CORRIDOR[j:i + 1][::-1]
    prefix = [f"(move {a} {b})" for a, b in zip(path, path[1:])][:steps]
    assert len(prefix) == steps
    agr, _ = agr_log_likelihoods(model, prefix)
    rec = rg2010(domain, None, hyps, write_obs(tmp_path / "obs.dat", prefix), beta)
    rg = [math.log(g.likelihood) if g.likelihood > 0 else -math.inf for g in rec.goals]
    # goals the prefix walks through before its end: an AGR target would have stopped there
    passed = [k for k, g in enumerate(goals) if g in path[1:steps]]
    for k in passed:
        assert agr[k] == -math.inf and rg[k] > -math.inf
    keep = [k for k in range(len(goals)) if k not in passed]
    assert weak_order([agr[k] for k in keep]) == weak_order([rg[k] for k in keep])
    # the goal walked to is among the most likely in both
    assert goals.index(target) in {keep[k] for k in weak_order([agr[k] for k in keep])[0]}
    assert goals.index(target) in rec.top


@pytest.mark.parametrize("beta", [0.5, 2.0])
@pytest.mark.parametrize("true", range(len(GRID_GOALS)))
def test_shared_cost_difference_on_a_grid(tmp_path, beta, true):
    inst = grid_instance(tmp_path)
    (inst.dir / "observer.pddl").write_text(OBSERVER)
    problem = load_agr_problem(inst.domain, inst.dir / "observer.pddl", inst.hyps, target_problem=inst.template)
    model = compile_agr(problem, variant="ub", target_model="boltzmann", target_parameters={"beta": beta})
    _, plan = dijkstra_plan(inst, inst.goals[true])
    goal_cells = [next(iter(g))[1] for g in inst.goals]
    for m in range(1, len(plan) + 1):
        prefix = [f"({a[0]} {a[1]} {a[2]})" for a in plan[:m]]
        agr, log_z = agr_log_likelihoods(model, prefix)
        rec = rg2010(inst.domain, inst.template, inst.hyps, write_obs(inst.dir / "obs.dat", prefix), beta)
        visited = [cell(c) for c in [(0, 0)]] + [a[2] for a in plan[:m - 1]]
        cost_part = []
        for k, g in enumerate(rec.goals):
            if cell(goal_cells[k]) in visited:  # reached before the prefix ends: AGR's target stops there
                assert agr[k] == -math.inf and g.likelihood > 0
                cost_part.append(None)
                continue
            delta = g.cost_with - g.cost_without
            # the telescoped exponent is rg2010's cost difference, clipped at 0
            assert agr[k] + log_z[k] == pytest.approx(-beta * max(0.0, delta), abs=1e-9)
            cost_part.append(-beta * max(0.0, delta))
            # the prefix is optimal for g in AGR (no cost part) iff rg2010's likelihood is >= 1/2,
            # i.e. iff rg2009 accepts g
            assert (cost_part[-1] == 0.0) == (g.likelihood >= 0.5 - 1e-12)
        # outside that set both models order goals alike (by the same Δ)
        outside = [k for k, c in enumerate(cost_part) if c is not None and c < 0]
        for a in outside:
            for b in outside:
                la, lb = rec.goals[a].likelihood, rec.goals[b].likelihood
                if la > lb * (1 + 1e-9):
                    assert cost_part[a] > cost_part[b]
        # the prefix of the true goal's optimal plan is optimal for it in both models (rg2010 may
        # still prefer another goal whose plans avoid O at a higher cost)
        assert cost_part[true] == 0.0 and rec.goals[true].likelihood >= 0.5
