"""A user's plugin module (loaded by tests/compile/test_user_target_models.py
with ``agr_plan.compile.target_models.load_plugin``): importing it registers
the target model ``plugin-uniform``, the uniform random walk over the moves
that can still reach the goal."""

from __future__ import annotations

import math

import agr_plan


def uniform(q, h, params):
    live = [i for i, v in q if v < math.inf]
    return tuple((1.0 / len(live), i) for i in live)


agr_plan.register_target_model("plugin-uniform", uniform, spreads=True,
                               description="uniform over the moves that can still reach the goal")
