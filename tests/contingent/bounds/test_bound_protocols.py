"""The bound protocols (agr_plan.contingent.bounds): the concrete bounds
satisfy them -- every member, with the protocol's parameters -- the
searches hold bounds of those kinds, and the values are admissible: upper
bounds at least the optimal value (brute force), lower bounds at most what
their plan earns."""

from __future__ import annotations

import inspect
import re

import pytest

from agr_plan.contingent.anytime import AnytimeSearch
from agr_plan.contingent.bounds import CornerBound, LowerBound, UpperBound
from agr_plan.contingent.bounds.informed import InformedCorners
from agr_plan.contingent.bounds.lower import PointBasedLowerBound
from agr_plan.contingent.bounds.upper import FullyObservableCorners, SawtoothUpperBound
from agr_plan.contingent.budget import Budget, SearchLimits
from agr_plan.contingent.exact import AndOrSearch
from agr_plan.contingent.sparse import SparseModel
from tests.helpers import brute_force, compile_corridor

TOL = 1e-6

PAIRS = [(CornerBound, FullyObservableCorners), (CornerBound, InformedCorners),
         (UpperBound, SawtoothUpperBound), (LowerBound, PointBasedLowerBound)]


def _members(protocol) -> dict[str, object]:
    """The protocol's own members: methods and properties by their objects,
    data attributes by their annotations."""
    out = {k: v for k, v in vars(protocol).items()
           if not k.startswith("_") and (callable(v) or isinstance(v, property))}
    out.update({k: None for k in protocol.__annotations__})
    return out


@pytest.mark.parametrize("protocol,concrete", PAIRS, ids=lambda x: x.__name__)
def test_each_concrete_bound_has_every_member_with_the_protocols_parameters(protocol, concrete):
    for name, member in _members(protocol).items():
        if member is None:  # a data attribute: set in __init__ or on the class
            if name in vars(concrete):
                continue
            assert re.search(rf"self\.{name}\s*[:=]", inspect.getsource(concrete)), (concrete.__name__, name)
            continue
        have = inspect.getattr_static(concrete, name)
        if isinstance(member, property):
            assert isinstance(have, property), (concrete.__name__, name)
            continue
        want = inspect.signature(member).parameters
        got = inspect.signature(getattr(concrete, name)).parameters
        if isinstance(have, staticmethod):
            want = {k: v for k, v in want.items() if k != "self"}
        assert list(want) == list(got)[:len(want)], (concrete.__name__, name, list(want), list(got))
        for extra in list(got)[len(want):]:
            assert got[extra].default is not inspect.Parameter.empty, (concrete.__name__, name, extra)


def _boltzmann(tmp_path):
    return compile_corridor(tmp_path, 2, horizon=5, target_model="boltzmann", target_parameters={"beta": 1.0})


def test_the_searches_hold_bounds_of_the_protocols(tmp_path):
    model = _boltzmann(tmp_path)
    search = AnytimeSearch(model, Budget(SearchLimits(max_nodes=20)))
    search.solve()
    assert isinstance(search.upper, UpperBound) and isinstance(search.lower, LowerBound)
    assert isinstance(search.upper.corner_bound, CornerBound)
    assert isinstance(search.upper.corner_bound, InformedCorners)  # a stochastic target: the fast informed bound
    exact = AndOrSearch(model, SearchLimits(max_nodes=5))
    exact.solve()
    assert isinstance(exact.corners, CornerBound) and isinstance(exact.frontier.lower, LowerBound)
    sp = SparseModel(model)
    assert isinstance(FullyObservableCorners(sp, Budget()), CornerBound)
    assert isinstance(PointBasedLowerBound(sp), LowerBound)
    assert not isinstance(sp, CornerBound) and not isinstance(sp, LowerBound)


def test_the_bounds_are_admissible_at_the_beliefs_a_search_meets(tmp_path):
    """At every node of a budgeted anytime search: lower <= optimal value <=
    upper, the corners' value and every action bound at least the optimum;
    the lower bound is what its vector's plan earns (its row's value)."""
    model = _boltzmann(tmp_path)
    search = AnytimeSearch(model, Budget(SearchLimits(max_nodes=30)))
    search.solve()
    upper, lower, corners = search.upper, search.lower, search.upper.corner_bound
    nodes = [n for n in search.memo.values() if n.t < model.horizon]
    assert len(nodes) > 10
    for n in nodes:
        v = brute_force(model, n.t, search.sparse.belief(n.ids, n.probs))
        assert n.lb <= v + TOL <= n.ub + 2 * TOL
        assert float(corners.values(n.t, n.loc) @ n.probs) >= v - TOL
        assert upper.refine(n.t, n.loc, n.probs, n.corner, n.corner, 0, n.sig, n.q)[0] >= v - TOL
        best, row = lower.best(n.t, n.loc, n.probs)
        assert best <= v + TOL and best >= n.lb - TOL
        assert lower.vector(n.t, row).t == n.t
        acts = search.sparse.candidate_actions(n.ids, n.probs)
        q = corners.q_values(n.t, acts, n.ids, n.probs)
        assert max(q) >= v - TOL  # the best action's bound covers the optimum
