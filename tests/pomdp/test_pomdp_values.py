"""The exported file is the same problem as the structured model: its exact
30-step value, computed from the text of the file by our own reader and the
flat belief-tree evaluator, equals the AND-OR search's value -- for the
corridor at sizes 1-4 and 10 (the bundled one), for every variant, in both
export modes, for a tiny map, and for a model with observer preconditions."""

from __future__ import annotations

import io

import pytest

from agr_plan.compile import VARIANTS, compile_agr
from agr_plan.contingent.exact import AndOrSearch
from agr_plan.pomdp.cassandra import write_cassandra
from agr_plan.pomdp.evaluate import optimal_value
from agr_plan.pomdp.flat import flatten
from agr_plan.pomdp.reader import parse_pomdp
from tests.helpers import corridor_problem, load_bundled, load_files, map_generator
from tests.pomdp.pomdp_cases import GATED

HORIZON = 30


@pytest.fixture(scope="module")
def corridors(tmp_path_factory):
    cache = {}

    def get(n: int):
        if n not in cache:
            cache[n] = load_bundled("corridor") if n == 10 else corridor_problem(tmp_path_factory.mktemp("c"), n)
        return cache[n]
    return get


def search_value(model) -> float:
    result = AndOrSearch(model).solve()
    assert result.exact
    return result.value


def file_value(model, time_indexed: bool, horizon: int | None = None) -> float:
    """Export, write the text, read it back, evaluate exactly."""
    buf = io.StringIO()
    write_cassandra(flatten(model, time_indexed), buf)
    pomdp = parse_pomdp(buf.getvalue(), "export.pomdp")
    return optimal_value(pomdp, model.horizon if horizon is None else horizon, time_limit=60)


@pytest.mark.parametrize("variant", VARIANTS)
@pytest.mark.parametrize("n", [1, 2, 3, 4, 10])
def test_stationary_export_has_the_search_value(corridors, n, variant):
    model = compile_agr(corridors(n), variant, horizon=HORIZON)
    assert file_value(model, time_indexed=False) == pytest.approx(search_value(model), rel=1e-9, abs=1e-7)


@pytest.mark.parametrize("variant", VARIANTS)
@pytest.mark.parametrize("n", [1, 2, 3, 4])
def test_time_indexed_export_has_the_search_value(corridors, n, variant):
    model = compile_agr(corridors(n), variant, horizon=HORIZON)
    assert file_value(model, time_indexed=True) == pytest.approx(search_value(model), rel=1e-9, abs=1e-7)


@pytest.mark.parametrize("variant", VARIANTS)
def test_time_indexed_bundled_corridor(corridors, variant):
    model = compile_agr(corridors(10), variant, horizon=HORIZON)
    expected = search_value(model)
    if variant == "agr":  # through the file (5 MB of text)
        assert file_value(model, time_indexed=True) == pytest.approx(expected, rel=1e-9)
    else:  # the same flat model, without writing and reading it
        assert optimal_value(flatten(model, True), HORIZON) == pytest.approx(expected, rel=1e-9, abs=1e-7)


def test_time_indexed_end_is_absorbing(corridors):
    # past the horizon the end state pays nothing: more steps, same value
    small = compile_agr(corridors(2), "agr", horizon=12)
    assert file_value(small, True, horizon=20) == pytest.approx(search_value(small), rel=1e-9)


def test_values_keep_the_papers_order_of_variants(corridors):
    v = {variant: file_value(compile_agr(corridors(3), variant), False) for variant in VARIANTS}
    assert v["lb-a"] <= v["agr"] + 1e-9 and v["lb-t"] <= v["agr"] + 1e-9 and v["agr"] <= v["ub"] + 1e-9


@pytest.mark.parametrize("variant", VARIANTS)
def test_pruning_does_not_change_the_flat_value(corridors, variant):
    model = compile_agr(corridors(2), variant, horizon=12)
    flat = flatten(model)
    assert optimal_value(flat, 12, prune=False) == pytest.approx(optimal_value(flat, 12), rel=1e-12)


@pytest.mark.parametrize("variant", VARIANTS)
def test_tiny_map(tmp_path, variant):
    gen = map_generator()
    problem = load_files(tmp_path / "map", gen.map_files(3, 3, 2, 0))
    model = compile_agr(problem, variant, horizon=8)
    expected = search_value(model)
    assert file_value(model, False) == pytest.approx(expected, rel=1e-9, abs=1e-7)
    assert file_value(model, True) == pytest.approx(expected, rel=1e-9, abs=1e-7)


def test_bundled_map(tmp_path):
    model = compile_agr(load_bundled("map"), "agr", horizon=HORIZON)
    assert file_value(model, False) == pytest.approx(search_value(model), rel=1e-9)


@pytest.mark.parametrize("horizon", [1, 3, 6])
def test_observer_preconditions(tmp_path, horizon):
    model = compile_agr(load_files(tmp_path / "gated", GATED), "agr", horizon=horizon)
    expected = search_value(model)
    assert file_value(model, False) == pytest.approx(expected, rel=1e-9, abs=1e-9)
    assert file_value(model, True) == pytest.approx(expected, rel=1e-9, abs=1e-9)


@pytest.mark.parametrize("horizon", [4, 8])
def test_stochastic_target_with_rewards_that_depend_on_the_next_state(corridors, horizon):
    # a Boltzmann target may or may not pass an open door: the goal reward
    # depends on the next state; the file holds its expectation per (a, s),
    # with no next state named
    model = compile_agr(corridors(1), "agr", horizon=horizon, target_model="boltzmann", target_parameters={"beta": 1.0})
    flat = flatten(model)
    assert any(len({r for _, p, r in row if p > 0}) > 1 for rows in flat.transitions for row in rows)
    buf = io.StringIO()
    write_cassandra(flat, buf)
    assert all(line.split(":")[3].strip() == "*" for line in buf.getvalue().splitlines() if line.startswith("R:"))
    assert file_value(model, False) == pytest.approx(search_value(model), rel=1e-9)
    assert file_value(model, True) == pytest.approx(search_value(model), rel=1e-9)
