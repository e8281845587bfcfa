"""AndOrSearch against an independent brute-force expectimax.

The brute force below is plain recursive expectimax over (t, belief): at
every node it tries every applicable action (``model.applicable``, not the
pruned ``candidate_actions``) and every observation branch
(``model.outcomes``); the only memo is on (t, belief) so that it runs.  No
bounds, no pruning.  A second reference, ``CorridorSpec.value``, solves the
corridor from a hand-written model without the compiled model at all.
"""

from __future__ import annotations

import pytest

from agr_plan.compile import compile_agr
from agr_plan.contingent.exact import AndOrSearch, SearchLimits
from tests.helpers import CorridorSpec, beta_parameters, brute_force, compile_corridor, load_files, map_generator

VARIANTS = ("agr", "ub", "lb-a", "lb-t")


def solve(model):
    r = AndOrSearch(model, SearchLimits(max_nodes=None, time_limit=None)).solve()
    assert r.exact
    assert r.lower == r.value
    assert r.upper == pytest.approx(r.value, abs=1e-6)
    return r.value


# corridor sizes x horizons kept small enough for the brute force; the
# Boltzmann target makes beliefs rarely repeat, hence shorter horizons
CORRIDOR_CASES = (
    [(n, 8, "optimal", 1.0) for n in (1, 2, 3, 4)]
    + [(1, 6, "boltzmann", b) for b in (1.0, 0.5)]
    + [(2, 5, "boltzmann", b) for b in (1.0, 0.5)]
    + [(3, 4, "boltzmann", b) for b in (1.0, 0.5)]
)


@pytest.mark.parametrize("variant", VARIANTS)
@pytest.mark.parametrize("n,horizon,target_model,beta", CORRIDOR_CASES)
def test_corridor_search_equals_brute_force(tmp_path, n, horizon, target_model, beta, variant):
    m = compile_corridor(tmp_path, n, variant=variant, horizon=horizon, target_model=target_model,
                         target_parameters=beta_parameters(target_model, beta))
    assert solve(m) == pytest.approx(brute_force(m), abs=1e-6)


@pytest.mark.parametrize("variant", ["agr", "ub", "lb-t"])
@pytest.mark.parametrize("n,horizon,target_model,beta",
                         [(1, 8, "optimal", 1.0), (3, 8, "optimal", 1.0), (1, 6, "boltzmann", 1.0),
                          (2, 5, "boltzmann", 0.5)])
def test_corridor_search_equals_hand_model(tmp_path, n, horizon, target_model, beta, variant):
    """End to end: the compiled model + search against a corridor solved
    from its description alone."""
    m = compile_corridor(tmp_path, n, variant=variant, horizon=horizon, target_model=target_model,
                         target_parameters=beta_parameters(target_model, beta))
    want = CorridorSpec(n, variant, target_model, beta).value(horizon, 0.95)
    assert solve(m) == pytest.approx(want, abs=1e-6)


def test_short_horizons_by_hand(tmp_path):
    """Horizon 1: work (+10) beats everything; horizon 0: nothing."""
    for n in (1, 3):
        assert solve(compile_corridor(tmp_path, n, horizon=1)) == pytest.approx(10.0)
        assert solve(compile_corridor(tmp_path, n, horizon=0)) == 0.0
    # n = 0: the only door is the target's, at its start: open it at once
    # (+100), then work: 100 + 10 * (0.95 + 0.95^2) -- if n = 0 compiles
    m = compile_corridor(tmp_path, 0, horizon=3)
    assert solve(m) == pytest.approx(100 + 10 * (0.95 + 0.95 ** 2))
    assert brute_force(m) == pytest.approx(100 + 10 * (0.95 + 0.95 ** 2))


# --------------------------------------------------------------------------- map

MAP_CASES = [((3, 3, 2, 0), 8, "optimal"), ((3, 3, 2, 0), 6, "boltzmann"), ((3, 3, 2, 3), 8, "optimal"),
             ((4, 3, 2, 1), 7, "optimal")]


@pytest.mark.parametrize("variant", VARIANTS)
@pytest.mark.parametrize("layout,horizon,target_model", MAP_CASES)
def test_tiny_map_search_equals_brute_force(tmp_path, layout, horizon, target_model, variant):
    mod = map_generator()
    files = mod.map_files(*layout)
    m = compile_agr(load_files(tmp_path, files), variant=variant, horizon=horizon, target_model=target_model)
    v = solve(m)
    assert v == pytest.approx(brute_force(m), abs=1e-6)
    if variant == "lb-a":
        # the observer starts next to the work station: one move (-1), then work (+5)
        assert v == pytest.approx(-1 + 5 * sum(0.95 ** t for t in range(1, horizon)), abs=1e-9)
