"""The fast informed bound (agr_plan.contingent.bounds.informed) against an
independent plain-Python FIB, the fully observable corners and brute-force
values; the search falls back to the fully observable corners when the
table does not fit.

References: ``reference_corners(model, informed=True)`` evaluates
Hauskrecht's recursion
``Q_t(h,a) = Σ T r + γ Σ_o max_a' Σ_{h' in o} T Q_{t+1}(h',a')`` with
dictionaries straight from ``model.transitions`` (no numpy, no inert-action
sharing); ``brute_force`` is plain expectimax over beliefs.
"""

from __future__ import annotations

import numpy as np
import pytest

from agr_plan.compile import compile_agr
from agr_plan.compile.model import Belief
from agr_plan.contingent.anytime import AnytimeSearch
from agr_plan.contingent.bounds.informed import InformedCorners
from agr_plan.contingent.bounds.upper import FullyObservableCorners
from agr_plan.contingent.budget import Budget, SearchLimits
from agr_plan.contingent.sparse import SparseModel
from tests.helpers import brute_force, compile_corridor, load_files, map_generator, reference_corners

TOL = 1e-9


def built(model):
    sp = SparseModel(model)
    ids, probs = sp.vector(model.initial_belief())
    return sp, ids, probs, InformedCorners.build(sp, ids, Budget())


def boltzmann_models(tmp_path):
    yield compile_corridor(tmp_path, 1, horizon=5, target_model="boltzmann", target_parameters={"beta": 1.0})
    yield compile_corridor(tmp_path, 2, horizon=4, target_model="boltzmann", target_parameters={"beta": 0.5})
    yield compile_corridor(tmp_path, 2, horizon=4, variant="ub", target_model="boltzmann",
                           target_parameters={"beta": 2.0})
    files = map_generator().map_files(3, 3, 2, 0)
    yield compile_agr(load_files(tmp_path, files), horizon=5, target_model="boltzmann", target_parameters={"beta": 1.0})


def test_the_table_equals_the_plain_recursion(tmp_path):
    for model in boltzmann_models(tmp_path):
        sp, _, _, ic = built(model)
        q, _ = reference_corners(model, informed=True)
        checked = 0
        for t in range(model.horizon):
            loc = sp.local(t, ic._layers[t])
            for i, gid in zip(loc.tolist(), ic._layers[t].tolist()):
                g, s = sp.hypotheses[gid]
                row = ic._q[t][ic._positions(t, np.array([i]))[0]]
                for a in model.actions:
                    if a.operator.precondition.holds(s & model.task.observer_mask):
                        assert row[a.index] == pytest.approx(q(t, g, s, a), abs=1e-9)
                        checked += 1
                    else:
                        assert row[a.index] == -np.inf
        assert checked > 50


def test_corners_lie_between_the_optimum_and_the_fully_observable_value(tmp_path):
    """V(δ_h) <= FIB(h) <= FO(h) at every reachable hypothesis; FIB is
    strictly tighter somewhere for a stochastic target unless every step
    reveals the state anyway (the ub variant: there the two coincide)."""
    for model in boltzmann_models(tmp_path):
        sp, _, _, ic = built(model)
        fo = FullyObservableCorners(sp, Budget())
        tighter = 0.0
        for t in range(model.horizon):
            loc = sp.local(t, ic._layers[t])
            fib, full = ic.values(t, loc), fo.values(t, loc)
            assert (fib <= full + TOL).all()
            tighter = max(tighter, float((full - fib).max()))
            for i, gid in zip(loc.tolist()[::3], ic._layers[t].tolist()[::3]):
                point = Belief.from_weights({sp.hypotheses[gid]: 1.0})
                assert brute_force(model, t, point) <= ic.values(t, np.array([i]))[0] + TOL
        if model.variant == "ub":
            assert tighter < 1e-9
        else:
            assert tighter > 1e-6


def test_a_deterministic_target_gets_the_fully_observable_values(tmp_path):
    model = compile_corridor(tmp_path, 2, horizon=5, target_model="optimal")
    sp, _, _, ic = built(model)
    fo = FullyObservableCorners(sp, Budget())
    for t in range(model.horizon):
        loc = sp.local(t, ic._layers[t])
        assert ic.values(t, loc) == pytest.approx(fo.values(t, loc), abs=TOL)


def test_the_committed_bound_holds_at_the_beliefs_the_search_meets(tmp_path):
    """max_a Σ b Q(h, a) is an upper bound on V_t(b) and at most Σ b V(h)."""
    for model in boltzmann_models(tmp_path):
        search = AnytimeSearch(model, Budget(SearchLimits(max_nodes=40)))
        search.solve()
        ic = search.upper.corner_bound
        assert isinstance(ic, InformedCorners)
        nodes = [n for n in search.memo.values() if n.t < model.horizon]
        assert len(nodes) > 5
        for n in nodes[::2]:
            c = search.upper.committed(ic.action_values(n.t, n.loc, n.probs))
            assert c <= float(ic.values(n.t, n.loc) @ n.probs) + TOL
            assert brute_force(model, n.t, search.sparse.belief(n.ids, n.probs)) <= c + TOL


def test_the_search_falls_back_to_fully_observable_corners_when_the_table_does_not_fit(tmp_path, monkeypatch):
    model = compile_corridor(tmp_path, 2, horizon=5, target_model="boltzmann", target_parameters={"beta": 1.0})
    sp = SparseModel(model)
    ids, _ = sp.vector(model.initial_belief())
    assert InformedCorners.build(sp, ids, Budget(), max_entries=10) is None
    import agr_plan.contingent.bounds.informed as informed
    monkeypatch.setattr(informed, "MAX_ENTRIES", 10)
    search = AnytimeSearch(model, Budget())
    r = search.solve()
    assert r.stats.corners == "fully observable"
    assert r.exact and r.lower == pytest.approx(brute_force(model), abs=1e-6)
    monkeypatch.undo()
    assert AnytimeSearch(model, Budget()).solve().stats.corners == "fast informed"


def test_a_spent_budget_skips_the_table(tmp_path):
    model = compile_corridor(tmp_path, 2, horizon=5, target_model="boltzmann", target_parameters={"beta": 1.0})
    sp = SparseModel(model)
    ids, _ = sp.vector(model.initial_belief())
    assert InformedCorners.build(sp, ids, Budget(SearchLimits(time_limit=0))) is None


@pytest.mark.parametrize("budget", [15, 60])
def test_every_node_bound_holds_after_the_sawtooth_with_committed_remainders(tmp_path, budget):
    """The sawtooth over the informed corners, ``c v_i + max_a (q_b(a) -
    c q_{b_i}(a))``, stays above the true value at every node the search
    made, and the nodes' lower bounds stay below it."""
    for model in boltzmann_models(tmp_path):
        search = AnytimeSearch(model, Budget(SearchLimits(max_nodes=budget)))
        search.solve()
        assert search.upper.size > 0
        for n in list(search.memo.values()):
            if n.t >= model.horizon:
                continue
            search.refresh(n)
            v = brute_force(model, n.t, search.sparse.belief(n.ids, n.probs))
            assert n.lb <= v + 1e-6 <= n.ub + 2e-6
