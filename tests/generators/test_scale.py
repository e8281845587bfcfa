"""The scaled benchmark family: parameters from the instance's size, and
instances that stay non-trivial (observing and helping pay: the AGR value
beats the value of ignoring the target, LB-A)."""

from __future__ import annotations

import math

import pytest

from agr_plan import load_text
from agr_plan.application import SolveOptions, solve
from agr_plan.commands import main
from agr_plan.generators.map import generate_layout
from agr_plan.generators.scale import SLACK, longest_tour, scaled_corridor, scaled_map
from tests.helpers import bfs_distances


def _solve(inst, variant):
    f = inst.files
    p = load_text(f["domain.pddl"], f["observer.pddl"], f["goals.txt"])
    return solve(p, SolveOptions(variant=variant, horizon=inst.horizon, discount=inst.discount))


@pytest.mark.parametrize("n", [0, 3, 12])
def test_corridor_parameters(n):
    inst = scaled_corridor(n)
    assert inst.tour == n + 1 and inst.walk == 0
    assert inst.horizon == n + 1 + SLACK
    assert inst.discount == pytest.approx(1 - 1 / inst.horizon, abs=1e-6)
    assert inst.goal_reward == 200
    assert f"--horizon {inst.horizon}" in inst.files["README.md"]


def test_map_tour_by_hand():
    """A 1-row map: target at x=0, stations at x=2 and x=5: the longest
    shortest tour is 0 -> 5 -> 2 (goal s1 last): 5 + 3 = 8 moves."""
    from agr_plan.generators.map import MapLayout
    layout = MapLayout(7, 1, frozenset((x, 0) for x in range(7)), ((2, 0), (5, 0)), ((6, 0),), (4, 0), (0, 0))
    assert longest_tour(layout) == 8


@pytest.mark.parametrize("size", [(5, 5, 2, 0), (6, 6, 3, 1)])
def test_map_parameters(size):
    inst = scaled_map(*size)
    layout = generate_layout(*size)
    adj = {c: [d for d in layout.free if abs(c[0] - d[0]) + abs(c[1] - d[1]) == 1] for c in layout.free}
    walk = max(bfs_distances(adj, layout.observer_start)[s] for s in layout.stations)
    assert inst.walk == walk
    assert inst.horizon == inst.tour + walk + SLACK
    assert inst.goal_reward == 200 + 40 * walk
    assert f"(= (goal-reward) {inst.goal_reward:g})" in inst.files["observer.pddl"]


@pytest.mark.parametrize("inst", [scaled_corridor(6), scaled_corridor(15), scaled_map(6, 6, 3, 1),
                                  scaled_map(8, 8, 4, 0)], ids=lambda i: i.name)
def test_scaled_instances_stay_non_trivial(inst):
    agr, lba = _solve(inst, "agr"), _solve(inst, "lb-a")
    assert agr.exact and lba.exact
    assert agr.value > lba.value + 1.0
    assert any(n.action and n.action.startswith(("(open-door", "(help")) for n in agr.plan.walk())


def test_generate_scaled_writes_the_readme(tmp_path, capsys):
    assert main(["generate", "corridor", "--size", "4", "--scaled", "--out", str(tmp_path / "c")]) == 0
    out = capsys.readouterr().out
    inst = scaled_corridor(4)
    assert f"--horizon {inst.horizon} --discount {inst.discount}" in out
    assert (tmp_path / "c" / "README.md").read_text() == inst.readme()
    assert main(["generate", "map", "--width", "5", "--height", "5", "--stations", "2", "--scaled",
                 "--out", str(tmp_path / "m")]) == 0
    assert math.isfinite(scaled_map(5, 5, 2, 0).discount)
    assert (tmp_path / "m" / "README.md").exists()
