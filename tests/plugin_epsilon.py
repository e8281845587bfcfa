"""A user's plugin module for the command line's ``--plugin`` (loaded by
tests/test_plugins.py): importing it registers ``plugin-epsilon``, the
ε-optimal target of docs/api.md, with its parameter ``epsilon``."""

from __future__ import annotations

import math

import agr_plan


def epsilon_optimal(q, h, params):
    eps = params["epsilon"]
    best = [i for i, v in q if v <= h + 1e-9]
    live = [i for i, v in q if v < math.inf]
    p = {i: 0.0 for i in live}
    for i in best:
        p[i] += (1 - eps) / len(best)
    for i in live:
        p[i] += eps / len(live)
    return tuple((pr, i) for i, pr in p.items() if pr > 0)


agr_plan.register_target_model("plugin-epsilon", epsilon_optimal, parameters={"epsilon": 0.1}, spreads=True,
                               description="1 - epsilon over the optimal moves, epsilon over the live ones")
