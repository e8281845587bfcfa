"""The POMDP export, and the SARSOP run beside a search, that ``agr-plan
solve`` and ``agr-plan export`` offer (docs/design.md §6).

:class:`PomdpOptions` holds the options (the command layer builds it from
its flags); ``run(options, model, search_value, sarsop=...)`` exports the
already compiled model and, with ``sarsop``, solves the export with SARSOP's
``pomdpsol`` (its settings: :class:`SarsopSettings`) and reads its policy
back.  It returns a plain dict (JSON-ready;
:func:`render_text` formats it) and raises :class:`OptionError` (naming the
parameter) for bad option values, :class:`ExportError` when the export or
the solver fails.

Which values compare: a *time-indexed* export is exactly the H-step problem,
so SARSOP's bounds bracket the search's value.  A *stationary* export is the
infinite-horizon discounted problem (as the paper ran SARSOP): its bounds
are not H-step values, so the result also gives ``policy_value``, the exact
H-step expected return of SARSOP's policy on the model (belief-tree
evaluation, skipped when it exceeds :data:`POLICY_EVAL_SECONDS`), which is
comparable with the search's value in both modes.
"""

from __future__ import annotations

import tempfile
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Callable

from agr_plan.compile.model import AgrModel
from agr_plan.errors import ExportError, OptionError
from agr_plan.pomdp.cassandra import write_cassandra
from agr_plan.pomdp.evaluate import policy_value
from agr_plan.pomdp.flat import flatten
from agr_plan.pomdp.pomdpx import write_pomdpx
from agr_plan.pomdp.sarsop import find_pomdpsol, run_sarsop

WRITERS = {".pomdp": write_cassandra, ".pomdpx": write_pomdpx}
DEFAULT_TIMEOUT = 60.0
POLICY_EVAL_SECONDS = 30.0


@dataclass(frozen=True, slots=True, kw_only=True)
class SarsopSettings:
    """How SARSOP runs: the binary ``pomdpsol`` (None: the one on PATH),
    its time limit in seconds and its target gap ``precision`` (None:
    SARSOP's own)."""

    pomdpsol: str | None = None
    sarsop_timeout: float = DEFAULT_TIMEOUT
    precision: float | None = None


@dataclass(frozen=True, slots=True, kw_only=True)
class PomdpOptions:
    """``export_pomdp``: the file to write (format from its suffix, one of
    :data:`WRITERS`), or None; ``time_indexed``: export the H-step problem
    exactly instead of the stationary one; ``sarsop``: solve the export with
    SARSOP (:class:`SarsopSettings`) beside the search."""

    export_pomdp: str | None = None
    time_indexed: bool = False
    sarsop: bool = False

    @property
    def requested(self) -> bool:
        """Whether the options ask for an export or a SARSOP run."""
        return self.export_pomdp is not None or self.sarsop

    def check(self) -> None:
        """Raise :class:`OptionError` for inconsistent or out-of-range
        options (called before the search, so that a typo fails fast)."""
        path = self.export_pomdp
        if path is not None and Path(path).suffix.lower() not in WRITERS:
            raise OptionError(f"{path}: unknown format {Path(path).suffix!r}; use one of {', '.join(WRITERS)}",
                              parameter="export_pomdp")
        if not self.sarsop and path is None and self.time_indexed:
            raise OptionError("needs `export_pomdp` or `sarsop`", parameter="time_indexed")


def run(options: PomdpOptions, model: AgrModel, search_value: float | None,
        sarsop: SarsopSettings = SarsopSettings(), check: Callable[[str], None] | None = None) -> dict:
    """Export ``model`` / run SARSOP as the options ask; ``{}`` when they ask
    for neither.  ``search_value`` is the AND-OR search's value (or None),
    reported next to SARSOP's bounds.  ``check``: the run's stage limit
    (:class:`agr_plan.limits.StageLimit`), checked while flattening and
    writing (stage ``"export"``); past it the export stops with
    :class:`~agr_plan.errors.BudgetError` and leaves no file."""
    options.check()
    if not options.requested:
        return {}
    time_indexed = options.time_indexed
    exe = find_pomdpsol(sarsop.pomdpsol) if options.sarsop else None  # fail before the export
    with tempfile.TemporaryDirectory(prefix="agr-plan-pomdp-") as tmp:
        path = Path(options.export_pomdp) if options.export_pomdp is not None else Path(tmp) / "model.pomdp"
        t0 = time.perf_counter()
        flat = flatten(model, time_indexed, check=check)
        t1 = time.perf_counter()
        index = WRITERS[path.suffix.lower()](flat, path, check)
        t2 = time.perf_counter()
        out: dict = {"pomdp": {
            "file": str(path) if options.export_pomdp is not None else None,
            "format": path.suffix.lower()[1:], "mode": "time-indexed" if time_indexed else "stationary",
            "states": len(flat.states), "actions": len(flat.actions), "observations": len(flat.observations),
            "inapplicable_reward": flat.inapplicable_reward,
            "seconds": {"flatten": t1 - t0, "write": t2 - t1},
        }}
        if not options.sarsop:
            return out
        policy_path = path.with_suffix(".policy") if options.export_pomdp is not None else Path(tmp) / "model.policy"
        res = run_sarsop(path, policy_path, exe, timeout=sarsop.sarsop_timeout, precision=sarsop.precision)
        if res.policy.n_states != len(flat.states):
            raise ExportError(f"SARSOP's policy has {res.policy.n_states} states, the export {len(flat.states)}")
        start = list(flat.start)
        first = res.policy.action(start)
        try:
            pv = policy_value(flat, model.horizon, res.policy, time_limit=POLICY_EVAL_SECONDS)
        except ExportError:
            pv = None
        out["sarsop"] = {
            "lower": res.lower, "upper": res.upper, "seconds": res.seconds, "loading_seconds": res.loading_seconds,
            "wall_seconds": res.wall_seconds, "stopped_by": res.stopped_by, "alphas": len(res.policy),
            "objective": f"{model.horizon}-step" if time_indexed else "infinite-horizon discounted",
            "policy_file": str(policy_path) if options.export_pomdp is not None else None,
            "first_action": model.actions[_model_action(index, first)].name,
            "policy_value": pv, "horizon": model.horizon, "search_value": search_value,
        }
        return out


def _model_action(index, flat_action: int) -> int:
    for key, i in index.actions.items():
        if i == flat_action:
            return key
    raise ExportError(f"SARSOP chose action {flat_action}, which the export does not have")


def render_text(result: dict) -> list[str]:
    """Lines for the text output of ``agr-plan`` (no trailing newlines)."""
    lines = []
    p = result.get("pomdp")
    if p:
        where = p["file"] or "a temporary file"
        lines.append(f"  pomdp    {p['mode']} .{p['format']} ({where}): {p['states']} states, {p['actions']} actions, "
                     f"{p['observations']} observations")
    s = result.get("sarsop")
    if s:
        load = f", loading {s['loading_seconds']:.2f} s" if s["loading_seconds"] is not None else ""
        lines.append(f"  sarsop   [{s['lower']:.4f}, {s['upper']:.4f}] ({s['objective']} value), "
                     f"{s['seconds']:.2f} s{load}, stopped by {s['stopped_by']}, {s['alphas']} alpha vectors")
        pv = "not evaluated (too large)" if s["policy_value"] is None else f"{s['policy_value']:.4f}"
        sv = "n/a" if s["search_value"] is None else f"{s['search_value']:.4f}"
        lines.append(f"           its policy: first action {s['first_action']}, {s['horizon']}-step value {pv} "
                     f"(search: {sv})")
    return lines
