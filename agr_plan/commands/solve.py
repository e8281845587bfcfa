"""``agr-plan solve`` (the default subcommand): compile and solve P_AGR,
print the plan, write its pictures, optionally export the POMDP and run
SARSOP beside the search."""

from __future__ import annotations

import argparse
import sys
import time

from agr_plan import application
from agr_plan.application import SolveOptions
from agr_plan.commands.common import (
    add_input,
    add_solve_options,
    input_paths,
    load_problem,
    print_warnings,
    progress_text,
    solve_options,
)
from agr_plan.commands.exits import BUDGET, OK
from agr_plan.commands.flags import FlagNames, add_declared, alias_declarations
from agr_plan.contingent.compact import STYLES
from agr_plan.contingent.solver import solver_named
from agr_plan.errors import BudgetError, OptionError
from agr_plan.jsonout import dumps
from agr_plan.options import declarations
from agr_plan.outfiles import check_output_path
from agr_plan.pomdp import export as pomdp_export
from agr_plan.pomdp.bridge import SarsopSolver
from agr_plan.pomdp.sarsop import find_pomdpsol
from agr_plan.progress import ProgressLine
from agr_plan.viz import FORMATS, PICTURES, PlanMeta, render_text, write_tree

NAME = "solve"
HELP = "compile and solve P_AGR (the default subcommand)"
#: the solve options shown under "POMDP export and SARSOP"
SARSOP_FIELDS = ("pomdpsol", "sarsop_timeout", "precision")


def add_pomdp(p: argparse.ArgumentParser) -> argparse._ArgumentGroup:
    g = p.add_argument_group("POMDP export and SARSOP")
    g.add_argument("--export-pomdp", metavar="FILE",
                   help="write the flat POMDP of the model; format from the suffix: .pomdp (Cassandra) or .pomdpx")
    g.add_argument("--time-indexed", action="store_true",
                   help="export the finite-horizon problem exactly (the state carries t) instead of the "
                        "stationary infinite-horizon one")
    g.add_argument("--sarsop", action="store_true",
                   help="solve the export with SARSOP's pomdpsol beside the search and read its policy back")
    return g


def add_parser(sub) -> None:
    s = sub.add_parser(NAME, help=HELP)
    add_input(s)
    add_solve_options(s, search_workers_flag="--workers", skip=SARSOP_FIELDS)
    s.add_argument("--tree", action="append", default=[], metavar="FILE",
                   help="write the plan; format from the suffix: " + "/".join(FORMATS) + " (repeatable)")
    s.add_argument("--tree-style", default="compact", choices=STYLES,
                   help="pictures (" + "/".join(PICTURES) + "): the compact policy graph (default) or the full tree")
    s.add_argument("--steps", type=int, default=4,
                   help="time steps of the plan shown (default 4); without --tree and --plan-depth the anytime "
                        "search's policy is unrolled past the nodes it explored only this deep")
    s.add_argument("--json", action="store_true", help="print one JSON object instead of text")
    g = add_pomdp(s)
    add_declared(g, SolveOptions, skip=[d.name for d in declarations(SolveOptions) if d.name not in SARSOP_FIELDS])


def _plan_depth(args: argparse.Namespace) -> int | None:
    """How far ``solve`` unrolls the plan past the nodes the search explored:
    as given (``--plan-depth``), else as deep as the text shows
    (``--steps``), only the root for ``--json``, all of it (the default cap)
    for ``--tree``."""
    if args.plan_depth is not None:
        return args.plan_depth
    if args.tree:
        return None
    return 0 if args.json else args.steps


def run(args: argparse.Namespace, names: FlagNames) -> int:
    started = time.perf_counter()  # the budgets count from here
    if args.steps < 1:
        raise OptionError(f"--steps must be at least 1, got {args.steps}")
    options = solve_options(args, plan_depth=_plan_depth(args))
    pomdp = pomdp_export.PomdpOptions(export_pomdp=args.export_pomdp, time_indexed=args.time_indexed,
                                      sarsop=args.sarsop)
    pomdp.check()
    reads = set(getattr(solver_named(options.solver), "reads", ()))
    if pomdp.sarsop:  # SARSOP beside the search reads its settings too
        reads |= set(SarsopSolver.reads)
        find_pomdpsol(options.pomdpsol)  # fail before solving anything
    for name, value in (("pomdpsol", options.pomdpsol), ("precision", options.precision)):
        if value is not None and name not in reads:
            raise OptionError("needs `sarsop`", parameter=name)
    inputs = input_paths(args)
    for path in args.tree:
        check_output_path(path, option="--tree", formats=FORMATS, inputs=inputs)
    if args.export_pomdp is not None:
        check_output_path(args.export_pomdp, option="--export-pomdp", formats=pomdp_export.WRITERS,
                          inputs=inputs + args.tree)
    t0 = time.perf_counter()
    try:
        problem = load_problem(args, application.stage_limit(options, started))
        parse_seconds = time.perf_counter() - t0
        line = ProgressLine(sys.stderr)  # redrawn on a terminal, a line every 10 s in a log
        sol = application.solve(problem, options,
                                progress=None if args.json else (lambda p: line.show(progress_text(p))),
                                warn=lambda w: print_warnings([w], args), started=started)
        line.close()
    except BudgetError as e:
        if args.json:  # the same keys a stop in the search gives; bounds only from the grounded task, if any
            print(dumps({"lower": e.lower, "upper": e.upper, "value": None, "exact": False, "gap": None,
                         "stopped_by": e.limit, "stopped_in": e.stage, "seconds": e.seconds}))
        raise
    timings = {"parse": parse_seconds, **sol.timings}
    model, task, tree = sol.model, sol.task, sol.plan
    meta = PlanMeta(problem.title, options.variant, options.horizon, options.discount, problem.goals_summary())
    for path in args.tree:
        write_tree(tree, task.goal_names, path, style=args.tree_style, meta=meta)
    export_stopped: BudgetError | None = None
    if pomdp.requested:
        t0 = time.perf_counter()
        settings = pomdp_export.SarsopSettings(pomdpsol=options.pomdpsol, sarsop_timeout=options.sarsop_timeout,
                                               precision=options.precision)
        try:  # within the run's limits: past them the plan's bounds stand, without the export
            pomdp_out = pomdp_export.run(pomdp, model, sol.value if sol.exact else None, settings,
                                         check=application.stage_limit(options, started))
        except BudgetError as e:
            pomdp_out, export_stopped = {"pomdp": None, "pomdp_stopped_by": e.limit}, e
        timings["pomdp"] = time.perf_counter() - t0
    else:
        pomdp_out = {}
    if args.json:
        print(dumps({**_json(sol, options, timings), **pomdp_out}))
    else:
        _print_text(args, sol, timings, pomdp_out)
    if export_stopped is not None:
        print(f"agr-plan: {export_stopped}; the plan and bounds above stand", file=sys.stderr)
        return BUDGET
    return OK if sol.solved else BUDGET


def stopped_in(stopped_by: str | None, time_limit: float | None, timings: dict[str, float]) -> str | None:
    """The stage during which a budget ran out (None when none did): for the
    time limit, the first stage, in the order run, by whose end the
    stages' seconds add up to more than the limit (the budget counts from
    the start of the run); the other limits are counted by the search."""
    if stopped_by in (None, "gap", "exact"):
        return None
    if stopped_by != "time-limit" or time_limit is None:
        return "search"
    total = 0.0
    for stage, seconds in timings.items():
        total += seconds
        if total > time_limit:
            return stage
    return "search"


def _sizes(sol: application.Solution) -> dict[str, int]:
    model, task = sol.model, sol.task
    n_states, n_observations = model.explored()
    return {"states": n_states, "actions": len(model.actions), "observations": n_observations,
            "goals": model.n_goals, "atoms": len(task.atoms), "target_operators": len(task.target_operators),
            "initial_hypotheses": len(model.initial_belief().entries)}


def _json(sol: application.Solution, options: SolveOptions, timings: dict[str, float]) -> dict:
    """The ``--json`` object (the pomdp part is added by the caller).  The
    built-in target models' parameters are keys of their own (None where
    the chosen model lacks one); a model of the user's adds
    ``target_parameters``, all its parameter values."""
    params, stats, model = options.parameters, sol.stats, sol.model
    builtin = alias_declarations()
    mine = {} if set(params) <= set(builtin) else {"target_parameters": params}
    return {
        "value": sol.value, "lower": sol.lower, "upper": sol.upper, "exact": sol.exact,
        "variant": options.variant, "horizon": options.horizon, "discount": options.discount,
        "target_model": options.target_model, **{name: params.get(name) for name in builtin}, **mine,
        "nodes": sol.nodes, "seconds": sum(timings.values()), "solver": sol.solver, "gap": sol.gap,
        "workers": getattr(stats, "workers", 1),
        "exact_seconds": getattr(stats, "exact_seconds", 0.0),
        "stage_seconds": timings, "stopped_by": sol.stopped_by,
        "stopped_in": stopped_in(sol.stopped_by, options.time_limit, timings), "sizes": _sizes(sol),
        "action_kinds": model.counts(), "first_action": sol.plan.first_action(model), "warnings": list(model.warnings),
    }


def _print_text(args: argparse.Namespace, sol: application.Solution, timings: dict[str, float],
                pomdp_out: dict) -> None:
    """The text report: the model, the search, the value and the first
    ``--steps`` steps of the plan."""
    options, model, task, tree, stats = sol.options, sol.model, sol.task, sol.plan, sol.stats
    sizes, kinds = _sizes(sol), model.counts()
    print(f"agr-plan: {args.domain} + {args.observer}, goals {args.goals}")
    print(f"  model    {sizes['goals']} goals, {sizes['atoms']} atoms, {len(task.target_operators)} target "
          f"operators, {len(model.actions)} observer actions ({kinds['P']} A_P / {kinds['O']} A_O / "
          f"{kinds['D']} A_D), {len(task.sensors)} sensor groundings")
    shown_params = "".join(f" ({k} {v})" for k, v in options.parameters.items())
    print(f"  variant  {options.variant}, horizon {options.horizon}, discount {options.discount}, "
          f"target {options.target_model}{shown_params}")
    print("  stages   " + ", ".join(f"{k} {v:.3f} s" for k, v in timings.items()))
    for why in getattr(stats, "helper_errors", ()):
        print(f"agr-plan: warning: the search went on without a helper process ({why})", file=sys.stderr)
    workers = getattr(stats, "workers", 1)
    helpers = (f" (+ {workers - 1} helper process{'es' if workers > 2 else ''}, "
               f"{stats.helper_trials} trials)" if workers > 1 else "")
    exact_first = getattr(stats, "exact_seconds", 0.0)
    after = f" (after {exact_first:.1f} s of exact search)" if exact_first else ""
    print(f"  search   {sol.solver}{after}: {sol.nodes} nodes expanded{helpers}, {sizes['states']} hypothesis "
          f"states, {sizes['observations']} observations seen")
    if sol.exact:
        print(f"  value    {sol.value:.4f} (exact)")
    else:
        why = "within the requested gap" if sol.stopped_by == "gap" else f"stopped by {sol.stopped_by}"
        where = stopped_in(sol.stopped_by, sol.options.time_limit, timings)
        if where not in (None, "search"):
            why += f" (the limit passed during {where})"
        print(f"  value    in [{sol.lower:.4f}, {sol.upper:.4f}] (gap {100 * sol.gap:.2f} %) -- {why}; "
              "the plan below earns at least the lower bound")
    if tree.action is None and tree.status == "frontier":
        print(f"  first    {tree.first_action(model)} (the alpha-vector policy; no node was expanded)")
    for text_line in pomdp_export.render_text(pomdp_out):
        print(text_line)
    print(f"  plan (first {args.steps} steps):")
    text = render_text(tree, task.goal_names, max_depth=args.steps - 1)
    print("\n".join("    " + text_line for text_line in text.splitlines()))
