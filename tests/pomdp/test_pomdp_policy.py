"""SARSOP's alpha-vector policy files (hand-written here) and the policies
built from them, on flat beliefs and on beliefs of the AGR model."""

from __future__ import annotations

import pytest

from agr_plan.compile import compile_agr
from agr_plan.errors import ExportError
from agr_plan.pomdp.evaluate import policy_value
from agr_plan.pomdp.flat import flatten
from agr_plan.pomdp.policy import AlphaVector, AlphaVectorPolicy, ModelPolicy
from tests.helpers import action_by_name, corridor_problem

POLICY = """<?xml version="1.0" encoding="ISO-8859-1"?>
<Policy version="0.1" type="value" model="three.pomdp" xmlns:xsi="http://www.w3.org/2001/XMLSchema-instance" xsi:noNamespaceSchemaLocation="policyx.xsd">
<AlphaVector vectorLength="3" numObsValue="1" numVectors="4">
<Vector action="1" obsValue="0">-81.5975 28.4025 0 </Vector>
<Vector action="0" obsValue="0">19.3711 19.3711 19.3711 </Vector>
<Vector action="2" obsValue="0">28.4025 -81.5975 5e-1 </Vector>
<SparseVector action="3" obsValue="0"><Entry>2 30</Entry></SparseVector>
</AlphaVector> </Policy>
"""


def test_reads_dense_and_sparse_vectors():
    p = AlphaVectorPolicy.parse(POLICY, "three.policy")
    assert p.n_states == 3 and p.n_obs_values == 1 and p.model == "three.pomdp"
    assert [v.action for v in p.vectors] == [1, 0, 2, 3]
    assert p.vectors[0].values == (-81.5975, 28.4025, 0.0)
    assert p.vectors[2].values == (28.4025, -81.5975, 0.5)
    assert p.vectors[3] == AlphaVector(3, 0, (0.0, 0.0, 30.0))


def test_best_vector_for_each_belief_form():
    p = AlphaVectorPolicy.parse(POLICY)
    assert p.best({0: 0.5, 1: 0.5}) == (0, pytest.approx(19.3711))  # 19.37 > -26.6
    assert p.action([(1, 1.0)]) == 1
    assert p.action([1.0, 0.0, 0.0]) == 2  # dense
    assert p.action({2: 1.0}) == 3
    assert p.value({0: 0.95, 1: 0.05}) == pytest.approx(0.95 * 28.4025 - 0.05 * 81.5975)
    assert p.value({0: 0.9, 1: 0.1}) == pytest.approx(19.3711)  # the flat vector wins here
    assert p(((1, 1.0),), 7) == 1  # the policy_value signature
    with pytest.raises(ExportError, match="outside"):
        p.action({3: 1.0})


def test_ties_go_to_the_first_vector_as_in_sarsop():
    p = AlphaVectorPolicy([AlphaVector(4, 0, (1.0, 2.0)), AlphaVector(2, 0, (1.0, 2.0))], 2)
    assert p.action({0: 0.3, 1: 0.7}) == 4


def test_observed_state_values_select_their_vectors():
    p = AlphaVectorPolicy([AlphaVector(0, 0, (1.0,)), AlphaVector(1, 1, (0.0,))], 1, n_obs_values=2)
    assert p.action({0: 1.0}, obs_value=1) == 1
    assert p.action({0: 1.0}, obs_value=0) == 0


@pytest.mark.parametrize("text, message", [
    ("<Policy><AlphaVector vectorLength='2' numVectors='1'><Vector action='0' obsValue='0'>1</Vector>"
     "</AlphaVector></Policy>", "has 1 entries, vectorLength is 2"),
    ("<Policy><AlphaVector vectorLength='1' numVectors='2'><Vector action='0' obsValue='0'>1</Vector>"
     "</AlphaVector></Policy>", "numVectors is 2 but the file has 1"),
    ("<Policy><AlphaVector vectorLength='1'><Vector obsValue='0'>1</Vector></AlphaVector></Policy>",
     "malformed <Vector>"),
    ("<Policy><AlphaVector vectorLength='1'><Vector action='0' obsValue='0'>x</Vector></AlphaVector></Policy>",
     "malformed <Vector>"),
    ("<Policy><AlphaVector vectorLength='1'></AlphaVector></Policy>", "at least one vector"),
    ("<Policy></Policy>", "no <AlphaVector>"),
    ("<Plan/>", "expected a <Policy>"),
    ("<Policy><AlphaVector", "XML error"),
])
def test_malformed_files_are_refused(text, message):
    with pytest.raises(ExportError, match=message):
        AlphaVectorPolicy.parse(text, "bad.policy")


def test_read_from_a_file(tmp_path):
    path = tmp_path / "out.policy"
    path.write_text(POLICY, encoding="ISO-8859-1")
    assert len(AlphaVectorPolicy.read(path).vectors) == 4
    with pytest.raises(ExportError, match="cannot read"):
        AlphaVectorPolicy.read(tmp_path / "none.policy")


def test_model_policy_acts_on_agr_beliefs(tmp_path):
    model = compile_agr(corridor_problem(tmp_path, 2), "agr", horizon=10)
    work, observe = action_by_name(model, "(work)"), action_by_name(model, "(observe)")
    for time_indexed in (False, True):
        flat = flatten(model, time_indexed)
        index = flat.index_maps()
        n = len(flat.states)
        # "observe" is worth 1 in every state, "work" 2 in the start states only
        start = {s for s, _ in flat.start}
        vectors = [AlphaVector(index.actions[observe.index], 0, (1.0,) * n),
                   AlphaVector(index.actions[work.index], 0, tuple(2.0 if s in start else 0.0 for s in range(n)))]
        policy = ModelPolicy(AlphaVectorPolicy(vectors, n), index, time_indexed)
        b0 = model.initial_belief()
        assert policy.action(b0) == work.index
        assert policy.value(b0) == pytest.approx(2.0)
        (after,) = model.outcomes(b0, model.actions[work.index])
        assert policy.action(after.belief, 1) == observe.index
        if time_indexed:
            with pytest.raises(ExportError, match="past its horizon"):
                policy.action(b0, 10)
        if time_indexed:  # work once, then observe (-2) until the horizon
            value = policy_value(flat, 10, policy.policy)
            assert value == pytest.approx(10 + sum(-2 * 0.95 ** t for t in range(1, 10)))
    with pytest.raises(ExportError, match="states"):
        ModelPolicy(AlphaVectorPolicy(vectors[:1], n), flatten(model).index_maps(), False)


@pytest.mark.parametrize("declare", [True, False])
def test_a_large_policy_is_read_by_streaming_into_one_matrix(tmp_path, declare):
    """A file of dense and sparse vectors written here (random values, a
    fixed seed) reads back as exactly that matrix, with or without
    ``numVectors``; ``parse`` on the text gives the same policy."""
    import numpy as np
    rng = np.random.default_rng(7)
    n, m = 500, 60
    matrix = np.round(rng.normal(size=(m, n)) * 100, 4)
    matrix[1::3, ::2] = 0.0
    actions = rng.integers(0, 5, size=m)
    lines = ['<?xml version="1.0" encoding="ISO-8859-1"?>', '<Policy version="0.1" type="value" model="m.pomdp">',
             f'<AlphaVector vectorLength="{n}" numObsValue="1"' + (f' numVectors="{m}">' if declare else ">")]
    for i in range(m):
        if i % 3 == 1:
            entries = "".join(f"<Entry>{j} {float(matrix[i, j])!r}</Entry>" for j in np.flatnonzero(matrix[i]))
            lines.append(f'<SparseVector action="{actions[i]}" obsValue="0">{entries}</SparseVector>')
        else:
            lines.append(f'<Vector action="{actions[i]}" obsValue="0">'
                         + " ".join(repr(float(x)) for x in matrix[i]) + " </Vector>")
    lines.append("</AlphaVector> </Policy>")
    path = tmp_path / "m.policy"
    path.write_text("\n".join(lines), encoding="ISO-8859-1")
    p = AlphaVectorPolicy.read(path)
    assert len(p) == m and p.n_states == n and p.model == "m.pomdp"
    assert np.array_equal(p.matrix, matrix) and np.array_equal(p.actions, actions)
    q = AlphaVectorPolicy.parse(path.read_text(encoding="ISO-8859-1"))
    assert np.array_equal(q.matrix, p.matrix)
    belief = {3: 0.25, 100: 0.75}
    best = int(np.argmax(matrix[:, [3, 100]] @ np.array([0.25, 0.75])))
    assert p.action(belief) == actions[best]
