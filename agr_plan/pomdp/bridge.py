"""Solve a compiled model with SARSOP and get back a policy on AGR beliefs.

Used by ``agr-plan evaluate --policy sarsop``: the model is flattened,
written as ``.pomdp`` into a temporary folder, solved by ``pomdpsol``, and
the alpha vectors are wrapped as a :class:`ModelPolicy`.  ``value`` is the
exact H-step expected return of SARSOP's policy on the model (None when its
belief-tree evaluation takes longer than ``eval_seconds``).
"""

from __future__ import annotations

import tempfile
from dataclasses import dataclass
from pathlib import Path

from agr_plan.compile.model import AgrModel
from agr_plan.errors import ExportError
from agr_plan.pomdp.cassandra import write_cassandra
from agr_plan.pomdp.evaluate import policy_value
from agr_plan.pomdp.flat import flatten
from agr_plan.pomdp.policy import ModelPolicy
from agr_plan.pomdp.sarsop import SarsopResult, find_pomdpsol, run_sarsop


@dataclass(frozen=True, slots=True)
class SarsopSolution:
    policy: ModelPolicy
    result: SarsopResult
    value: float | None


def solve_with_sarsop(model: AgrModel, time_indexed: bool = True, pomdpsol: str | None = None,
                      timeout: float | None = 60.0, precision: float | None = None,
                      eval_seconds: float = 30.0) -> SarsopSolution:
    exe = find_pomdpsol(pomdpsol)
    flat = flatten(model, time_indexed)
    with tempfile.TemporaryDirectory(prefix="agr-plan-sarsop-") as tmp:
        path = Path(tmp) / "model.pomdp"
        index = write_cassandra(flat, path)
        res = run_sarsop(path, Path(tmp) / "model.policy", exe, timeout=timeout, precision=precision)
    if res.policy.n_states != len(flat.states):
        raise ExportError(f"SARSOP's policy has {res.policy.n_states} states, the export {len(flat.states)}")
    try:
        value = policy_value(flat, model.horizon, res.policy, time_limit=eval_seconds)
    except ExportError:
        value = None
    return SarsopSolution(ModelPolicy(res.policy, index, time_indexed), res, value)
