"""Dictionary keys for states (agr_plan.task.task.state_key)."""

from __future__ import annotations

from agr_plan.task.task import state_key


def test_state_keys_spread_the_states_python_hashes_together():
    """Python hashes an int as its value mod 2^61 - 1, so the states of a
    grid (one position bit for each of two agents among 400 cells) share a
    few thousand hashes; ``state_key`` gives (almost) every one its own."""
    states = [(1 << a) | (1 << (400 + b)) for a in range(400) for b in range(0, 400, 3)]
    plain = len({hash((0, s)) for s in states})
    keyed = len({hash(state_key(0, s)) for s in states})
    assert plain < len(states) // 10
    assert keyed > 0.999 * len(states)
    assert len({state_key(0, s) for s in states}) == len(states)
