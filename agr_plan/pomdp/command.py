"""The ``--export-pomdp`` / ``--sarsop`` options of ``agr-plan`` (DESIGN §6).

``add_arguments(parser)`` adds the options; ``run(args, model,
search_value)`` exports the already compiled model and, with ``--sarsop``,
solves the export with SARSOP's ``pomdpsol`` and reads its policy back.  It
returns a plain dict (JSON-ready; :func:`render_text` formats it) and raises
:class:`OptionError` for bad option values, :class:`ExportError` when the
export or the solver fails.

Which values compare: a *time-indexed* export is exactly the H-step problem,
so SARSOP's bounds bracket the search's value.  A *stationary* export is the
infinite-horizon discounted problem (as the paper ran SARSOP): its bounds
are not H-step values, so the result also gives ``policy_value``, the exact
H-step expected return of SARSOP's policy on the model (belief-tree
evaluation, skipped when it exceeds :data:`POLICY_EVAL_SECONDS`), which is
comparable with the search's value in both modes.
"""

from __future__ import annotations

import argparse
import math
import tempfile
import time
from pathlib import Path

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


def add_arguments(parser: argparse.ArgumentParser) -> None:
    g = parser.add_argument_group("POMDP export and SARSOP")
    g.add_argument("--export-pomdp", metavar="FILE",
                   help="write the flat POMDP of the model; format from the suffix: .pomdp (Cassandra) or .pomdpx")
    g.add_argument("--time-indexed", action="store_true",
                   help="export the finite-horizon problem exactly (the state carries t) instead of the "
                        "stationary infinite-horizon one")
    g.add_argument("--sarsop", action="store_true",
                   help="solve the export with SARSOP's pomdpsol and read its policy back")
    g.add_argument("--pomdpsol", metavar="PATH", help="the pomdpsol binary (default: the one on PATH)")
    g.add_argument("--sarsop-timeout", type=float, metavar="S", default=DEFAULT_TIMEOUT,
                   help=f"SARSOP's time limit in seconds (default {DEFAULT_TIMEOUT:g})")
    g.add_argument("--precision", type=float, metavar="P",
                   help="SARSOP's target gap between its bounds (default: SARSOP's, 1e-3)")


def check_options(args: argparse.Namespace) -> None:
    """Raise :class:`OptionError` for inconsistent or out-of-range options
    (call it before the search, so that a typo fails fast)."""
    path = getattr(args, "export_pomdp", None)
    if path is not None and Path(path).suffix.lower() not in WRITERS:
        raise OptionError(f"--export-pomdp {path}: unknown format {Path(path).suffix!r}; "
                          f"use one of {', '.join(WRITERS)}")
    timeout = getattr(args, "sarsop_timeout", None)
    if timeout is not None and not (math.isfinite(timeout) and timeout > 0):
        raise OptionError(f"--sarsop-timeout must be a positive number of seconds, got {timeout}")
    precision = getattr(args, "precision", None)
    if precision is not None and not (math.isfinite(precision) and precision > 0):
        raise OptionError(f"--precision must be positive, got {precision}")
    if not getattr(args, "sarsop", False):
        if path is None and getattr(args, "time_indexed", False):
            raise OptionError("--time-indexed needs --export-pomdp or --sarsop")
        if getattr(args, "pomdpsol", None) is not None or precision is not None:
            raise OptionError("--pomdpsol and --precision need --sarsop")


def requested(args: argparse.Namespace) -> bool:
    """Whether the options ask for an export or a SARSOP run."""
    return getattr(args, "export_pomdp", None) is not None or getattr(args, "sarsop", False)


def run(args: argparse.Namespace, model: AgrModel, search_value: float | None) -> dict:
    """Export ``model`` / run SARSOP as the options ask; ``{}`` when they ask
    for neither.  ``search_value`` is the AND-OR search's value (or None),
    reported next to SARSOP's bounds."""
    check_options(args)
    if not requested(args):
        return {}
    time_indexed = bool(getattr(args, "time_indexed", False))
    exe = find_pomdpsol(getattr(args, "pomdpsol", None)) if args.sarsop else None  # fail before the export
    with tempfile.TemporaryDirectory(prefix="agr-plan-pomdp-") as tmp:
        path = Path(args.export_pomdp) if args.export_pomdp is not None else Path(tmp) / "model.pomdp"
        t0 = time.perf_counter()
        flat = flatten(model, time_indexed)
        t1 = time.perf_counter()
        index = WRITERS[path.suffix.lower()](flat, path)
        t2 = time.perf_counter()
        out: dict = {"pomdp": {
            "file": str(path) if args.export_pomdp is not None else None,
            "format": path.suffix.lower()[1:], "mode": "time-indexed" if time_indexed else "stationary",
            "states": len(flat.states), "actions": len(flat.actions), "observations": len(flat.observations),
            "inapplicable_reward": flat.inapplicable_reward,
            "seconds": {"flatten": t1 - t0, "write": t2 - t1},
        }}
        if not args.sarsop:
            return out
        policy_path = path.with_suffix(".policy") if args.export_pomdp is not None else Path(tmp) / "model.policy"
        res = run_sarsop(path, policy_path, exe, timeout=args.sarsop_timeout, precision=args.precision)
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
            "wall_seconds": res.wall_seconds, "stopped_by": res.stopped_by, "alphas": len(res.policy.vectors),
            "objective": f"{model.horizon}-step" if time_indexed else "infinite-horizon discounted",
            "policy_file": str(policy_path) if args.export_pomdp is not None else None,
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
