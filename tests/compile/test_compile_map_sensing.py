"""Implicit line-of-sight sensing on the map (docs/design.md §1, "Implicit (S^o)"):
seeing an empty cell is information too."""

from __future__ import annotations

import pytest

from agr_plan.compile import compile_agr
from tests.helpers import action_by_name, facts, load_files, map_generator, state_of, true_atoms

# By hand, on the drawing of the bundled map (..T.. / 1###2 / .3O4. / ##W##):
# a segment that touches a wall square is blocked.
HAND_VISIBLE = {
    "c2_2": {"c0_2", "c1_2", "c2_2", "c3_2", "c4_2", "c2_3"},  # the bottom row and the niche
    "c2_3": {"c2_3", "c2_2"},  # the occluded work station
    "c0_0": {"c0_0", "c1_0", "c2_0", "c3_0", "c4_0", "c0_1", "c0_2"},  # top row, left column
}


@pytest.fixture(scope="module")
def paper(tmp_path_factory):
    mod = map_generator()
    files = mod.paper_map_files()
    return files, load_files(tmp_path_factory.mktemp("map"), files)


@pytest.fixture(scope="module")
def model(paper):
    return compile_agr(paper[1])


def visible_from(observer_text: str) -> dict[str, set[str]]:
    out: dict[str, set[str]] = {}
    for o, p in facts(observer_text, "visible"):
        out.setdefault(o, set()).add(p)
    return out


def target_cell(task, state):
    at = [a[4:-1] for a in true_atoms(task, state) if a.startswith("(at ")]
    assert len(at) <= 1
    return at[0] if at else None


def test_visibility_facts_match_the_drawing(paper):
    vis = visible_from(paper[0]["observer.pddl"])
    assert len(vis) == 13
    for o, want in HAND_VISIBLE.items():
        assert vis[o] == want, o
    # line of sight is symmetric
    for o, ps in vis.items():
        for p in ps:
            assert o in vis[p]


def test_sensed_atoms_are_the_visible_cells(paper, model):
    vis = visible_from(paper[0]["observer.pddl"])
    t = model.task
    idle = action_by_name(model, "(idle)")
    for o, ps in sorted(vis.items()):
        want = sum(1 << t.index[f"(at {p})"] for p in ps)
        for target in ("c2_0", "c0_2", "c4_1"):
            s = state_of(t, [f"(obs-at {o})", f"(at {target})"])
            for g in range(model.n_goals):
                for tr in model.transitions(s, g, idle):
                    assert tr.observation.sensed == want, (o, target)
                    assert tr.observation.own == state_of(t, [f"(obs-at {o})"])
                    cell = target_cell(t, tr.state)
                    assert tr.observation.values == (want & (1 << t.index[f"(at {cell})"]) if cell else 0)


def test_out_of_sight_is_negative_information(paper, model):
    """Idle at the start (c2_2) for 12 steps, following every branch: in
    a branch where nothing is seen, every hypothesis has the target off the
    visible cells; where the target is seen, it is exactly there; and each
    branch keeps exactly the predicted hypotheses consistent with it."""
    vis = visible_from(paper[0]["observer.pddl"])["c2_2"]
    t = model.task
    mask = sum(1 << t.index[f"(at {p})"] for p in vis)
    idle = action_by_name(model, "(idle)")
    frontier = [model.initial_belief()]
    negative_pruned = positive_seen = 0
    for step in range(12):
        nxt = []
        for b in frontier:
            predicted: dict = {}
            for g, s, p in b.entries:
                for tr in model.transitions(s, g, idle):
                    predicted[(g, tr.state)] = predicted.get((g, tr.state), 0.0) + p * tr.probability
            outs = model.outcomes(b, idle)
            assert sum(o.probability for o in outs) == pytest.approx(1.0)
            for o in outs:
                assert o.observation.sensed == mask
                hyps = {(g, s) for g, s, _ in o.belief.entries}
                if o.observation.values == 0:
                    assert all(target_cell(t, s) not in vis for _, s in hyps)
                    consistent = {k for k in predicted if target_cell(t, k[1]) not in vis}
                    if len(consistent) < len(predicted):
                        negative_pruned += 1
                else:
                    (seen,) = [p for p in vis if o.observation.values >> t.index[f"(at {p})"] & 1]
                    assert all(target_cell(t, s) == seen for _, s in hyps)
                    consistent = {k for k in predicted if target_cell(t, k[1]) == seen}
                    positive_seen += 1
                assert hyps == consistent, step
                w = sum(predicted[k] for k in consistent)
                assert o.probability == pytest.approx(w, abs=1e-12)
                nxt.append(o.belief)
        frontier = nxt
    # the target does cross the bottom row for some goals: both kinds happen
    assert positive_seen > 0
    assert negative_pruned > 0


def test_first_step_nothing_seen_from_the_start(model):
    """The target starts on the top edge, out of sight of c2_2: the first
    observation is 'nothing', with probability 1, and no goal is ruled out."""
    for a in model.actions:
        outs = model.outcomes(model.initial_belief(), a)
        assert len(outs) == 1 and outs[0].observation.values == 0
        assert outs[0].probability == pytest.approx(1.0)
        assert {g for g, _, _ in outs[0].belief.entries} == set(range(model.n_goals))


def test_the_work_station_sees_only_the_niche(paper, model):
    t = model.task
    down = action_by_name(model, "(move-down)")
    (o,) = model.outcomes(model.initial_belief(), down)
    assert o.observation.own == state_of(t, ["(obs-at c2_3)"])
    assert o.observation.sensed == state_of(t, ["(at c2_3)", "(at c2_2)"])
    assert o.reward == pytest.approx(-1)
