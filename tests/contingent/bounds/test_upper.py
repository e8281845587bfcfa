"""The fully observable corners (agr_plan.contingent.bounds.upper) against a
plain-Python recursion over ``model.transitions``.

``reference_corners(model, informed=False)`` is the finite-horizon value of
the observer who knows the hypothesis,
``V(t, h) = max_a Σ_{h'} T(h, a, h') (r + γ V(t+1, h'))``, by memoised
recursion over dictionaries: no numpy, no sharing of inert actions, no
layers.  The vectorised corners must equal it -- values and per-action
``Q`` -- at every hypothesis reachable from the initial belief.
"""

from __future__ import annotations

import numpy as np
import pytest

from agr_plan.compile import compile_agr
from agr_plan.contingent.bounds.upper import FullyObservableCorners
from agr_plan.contingent.budget import Budget
from agr_plan.contingent.sparse import SparseModel
from tests.helpers import compile_corridor, load_bundled, load_files, map_generator, reference_corners


def models(tmp_path):
    yield compile_corridor(tmp_path, 2, horizon=5, target_model="optimal")
    yield compile_corridor(tmp_path, 2, horizon=4, target_model="boltzmann", target_parameters={"beta": 0.5})
    yield compile_corridor(tmp_path, 1, horizon=5, variant="lb-a", target_model="boltzmann",
                           target_parameters={"beta": 1.0})
    files = map_generator().map_files(3, 3, 2, 0)
    yield compile_agr(load_files(tmp_path, files), horizon=6, target_model="optimal")
    yield compile_agr(load_files(tmp_path, files), horizon=5, target_model="boltzmann", target_parameters={"beta": 1.0})
    yield compile_agr(load_bundled("kitchen"), horizon=4, target_model="boltzmann", target_parameters={"beta": 1.0})


def test_the_corners_equal_the_plain_recursion(tmp_path):
    for model in models(tmp_path):
        sp = SparseModel(model)
        fo = FullyObservableCorners(sp, Budget())
        q, v = reference_corners(model, informed=False)
        ids, probs = sp.vector(model.initial_belief())
        root = fo.values(0, sp.local(0, ids))
        assert float(root @ probs) == pytest.approx(
            sum(p * v(0, g, s) for g, s, p in model.initial_belief().entries), abs=1e-9)
        checked = 0
        for t in range(model.horizon):
            loc = np.arange(sp.local_size(t))
            values = fo.values(t, loc)
            for i, gid in enumerate(sp.global_ids(t, loc).tolist()):
                g, s = sp.hypotheses[gid]
                assert values[i] == pytest.approx(v(t, g, s), abs=1e-9)
                acts = [a for a in model.actions if a.operator.precondition.holds(s & model.task.observer_mask)]
                if acts:
                    got = fo.q_values(t, acts, np.array([gid]), np.array([1.0]))
                    assert got == pytest.approx([q(t, g, s, a) for a in acts], abs=1e-9)
                    checked += len(acts)
        assert checked > 100


def test_explored_counts_each_hypothesis_the_solve_met_once(tmp_path):
    """The sparse rows record their hypotheses in the model as they number
    them: after an exact solve (whose fully observable pass sweeps every
    hypothesis reachable in H - 1 steps) the model's count equals the
    sparse numbering and lies between the hypotheses reachable in H - 1 and
    in H steps, found here by breadth-first search over ``model.transitions``."""
    from agr_plan.contingent.exact import AndOrSearch
    files = map_generator().map_files(3, 3, 2, 0)
    for model in (compile_corridor(tmp_path, 2, horizon=5, target_model="boltzmann", target_parameters={"beta": 1.0}),
                  compile_agr(load_files(tmp_path, files), horizon=6)):
        search = AndOrSearch(model)
        search.solve()
        met = model.explored()[0]  # before the breadth-first search below records its own
        assert met == search.sparse.size
        own = model.task.observer_mask
        layer = {(g, s) for g, s, _ in model.initial_belief().entries}
        reach = [set(layer)]
        for _ in range(model.horizon):
            layer = {(g, tr.state) for g, s in layer for a in model.actions
                     if a.operator.precondition.holds(s & own) for tr in model.transitions(s, g, a)}
            reach.append(reach[-1] | layer)
        assert len(reach[model.horizon - 1]) <= met <= len(reach[model.horizon])
