"""The ``agr-plan`` command.  ``main(argv) -> int`` is the only place that
maps errors to exit codes (documented in the README):

* 0 -- solved (the value is exact, or within the requested ``--gap``);
* 2 -- bad input or option (one line on stderr: ``file:line:col: message``);
* 3 -- stopped by a budget (``--max-nodes`` / ``--time-limit`` /
  ``--max-memory``): the bounds
  reached so far are printed;
* 1 -- an internal error (a bug: please report it);
* 130 -- interrupted (Ctrl-C), 143 -- terminated (SIGTERM): one line on
  stderr, outputs being written are left as they were, and every child
  process (Fast Downward, worker pools, a local cluster) is ended first;
* 141 -- stdout was closed by its reader (``agr-plan ... | head``): quietly.

Subcommands: ``solve`` (the default: ``agr-plan domain.pddl observer.pddl
--goals goals.txt``), ``evaluate``, ``reproduce``, ``recognize``, ``sweep``
and ``generate``.
"""

from __future__ import annotations

import argparse
import dataclasses
import functools
import io
import os
import re
import select
import signal
import sys
import threading
import time
from pathlib import Path
from typing import Sequence

from agr_plan import application
from agr_plan.api import load
from agr_plan.application import SolveOptions
from agr_plan.compile import TARGET_MODELS, VARIANTS
from agr_plan.contingent.budget import default_memory_limit_mb, peak_memory_mb
from agr_plan.contingent.solver import SOLVERS, Progress
from agr_plan.contingent.compact import STYLES
from agr_plan.engine import check_scheduler, make_engine
from agr_plan.errors import AgrError, OptionError
from agr_plan.evaluate.report import RETURNS_FILES, returns_markdown
from agr_plan.evaluate import sweep_command
from agr_plan.evaluate.run import EvalConfig, evaluate, write_outputs
from agr_plan.evaluate.simulate import progress_bar
from agr_plan.generators.corridor import check_corridor_size, corridor_files
from agr_plan.jsonout import dumps
from agr_plan.outfiles import check_output_dir, check_output_path, make_dir, write_text
from agr_plan.pomdp import command as pomdp_command
from agr_plan.pomdp.sarsop import find_pomdpsol
from agr_plan.procs import Terminated
from agr_plan.progress import ProgressLine
from agr_plan.recognize import command as recognize_command
from agr_plan.recognize.heuristics import HEURISTICS
from agr_plan.recognize.methods import METHODS
from agr_plan.recognize.noise import NOISE_POLICIES
from agr_plan.recognize.planners import PLANNERS
from agr_plan.viz import FORMATS, PICTURES, PlanMeta, render_text, write_tree

SUBCOMMANDS = ("solve", "generate", "evaluate", "reproduce", "recognize", "sweep")
EXIT_OK, EXIT_INTERNAL, EXIT_INPUT, EXIT_BUDGET = 0, 1, 2, 3
#: 128 + the signal's number, as a shell reports a process killed by it
EXIT_INTERRUPTED, EXIT_BROKEN_PIPE, EXIT_TERMINATED = 130, 141, 143


class _Parser(argparse.ArgumentParser):
    """argparse that raises instead of exiting, so errors stay one line."""

    def error(self, message: str) -> None:  # type: ignore[override]
        raise OptionError(f"{self.prog}: {message}")


def _add_input(p: argparse.ArgumentParser) -> None:
    p.add_argument("domain", help="target domain D_T (+ its problem with the start :init)")
    p.add_argument("observer", help="observer problem P_O (domain + problem)")
    p.add_argument("--goals", required=True, help="candidate goals, hyps.dat format")
    p.add_argument("--target-problem", help="the target's problem in its own file (e.g. template.pddl)")
    p.add_argument("--observer-problem", help="the observer's problem in its own file")
    p.add_argument("--prior", help="goal prior: one weight per goal line (default uniform)")
    p.add_argument("--goal-reward", type=float, help="override (= (goal-reward) R) of observer.pddl")


def _add_model(p: argparse.ArgumentParser) -> None:
    p.add_argument("--variant", default="agr", choices=tuple(VARIANTS), help="model variant (default agr)")
    p.add_argument("--horizon", type=int, default=30, help="finite horizon H (default 30)")
    p.add_argument("--discount", type=float, default=0.95, help="discount in (0, 1] (default 0.95)")
    p.add_argument("--target-model", default="optimal", choices=tuple(TARGET_MODELS),
                   help="target policy: " + "; ".join(f"{m.name}: {m.description}" for m in TARGET_MODELS.values()))
    p.add_argument("--beta", type=float, help="Boltzmann rationality (default 1.0; only with --target-model boltzmann)")


def _add_pomdp(p: argparse.ArgumentParser) -> None:
    g = p.add_argument_group("POMDP export and SARSOP")
    g.add_argument("--export-pomdp", metavar="FILE",
                   help="write the flat POMDP of the model; format from the suffix: .pomdp (Cassandra) or .pomdpx")
    g.add_argument("--time-indexed", action="store_true",
                   help="export the finite-horizon problem exactly (the state carries t) instead of the "
                        "stationary infinite-horizon one")
    g.add_argument("--sarsop", action="store_true",
                   help="solve the export with SARSOP's pomdpsol and read its policy back")
    g.add_argument("--pomdpsol", metavar="PATH", help="the pomdpsol binary (default: the one on PATH)")
    g.add_argument("--sarsop-timeout", type=float, metavar="S", default=pomdp_command.DEFAULT_TIMEOUT,
                   help=f"SARSOP's time limit in seconds (default {pomdp_command.DEFAULT_TIMEOUT:g})")
    g.add_argument("--precision", type=float, metavar="P",
                   help="SARSOP's target gap between its bounds (default: SARSOP's, 1e-3)")


def _add_recognize(sub) -> None:
    p = sub.add_parser(
        "recognize", help="passive goal recognition (Ramirez & Geffner; landmarks) on benchmark files",
        description="Rank candidate goals given observed actions: by optimal (or LAMA) planning on the task with "
                    "the observations compiled in (rg2010, rg2009, rg2010-lama), or by landmarks (no planner).")
    p.add_argument("domain", nargs="?", help="the acting agent's domain (domain.pddl)")
    p.add_argument("template", nargs="?",
                   help="its problem with the initial state (template.pddl; its :goal is ignored)")
    p.add_argument("--goals", help="candidate goals, one per line (hyps.dat)")
    p.add_argument("--obs", help="observed actions, one per line (obs.dat)")
    p.add_argument("--prior", help="goal prior: one weight per goal line (default uniform)")
    p.add_argument("--true-goal", help="the true goal (real_hyp.dat), marked in the output")
    p.add_argument("--method", default="rg2010", metavar="|".join(METHODS),
                   help="rg2010: P(O|G) from the cost difference (default); rg2009: goals with an optimal plan "
                        "compatible with O; rg2010-lama: rg2010 on LAMA's costs (approximate); landmarks-gc / "
                        "landmarks-uniq: goal completion / landmark uniqueness.  With --dataset: several, "
                        "comma-separated, or all")
    p.add_argument("--beta", type=float, default=1.0, help="rationality of rg2010's likelihood (default 1.0)")
    p.add_argument("--threshold", type=float, default=0.0,
                   help="landmark methods: recognise the goals scoring at least the best minus this (default 0)")
    p.add_argument("--planner", choices=tuple(PLANNERS),
                   help="rg2010 / rg2009's optimal planner: builtin A* (default) or fast-downward "
                        "(pip install up-fast-downward)")
    p.add_argument("--heuristic", default="lmcut", choices=HEURISTICS,
                   help="builtin A* heuristic (default lmcut; hmax is used when actions have "
                        "conditional effects)")
    p.add_argument("--max-nodes", type=int, default=200_000,
                   help="builtin A*: node expansions per search before giving up (default 200000)")
    p.add_argument("--time-limit", type=float, help="seconds per planner call")
    p.add_argument("--jobs", type=int, default=1, help="fast-downward calls run in parallel (default 1)")
    p.add_argument("--noise", default="fail", choices=NOISE_POLICIES,
                   help="an observation that matches no ground operator: fail (an error, the default) or "
                        "skip (drop it, and say so)")
    p.add_argument("--json", action="store_true", help="print JSON instead of text")
    p.add_argument("--dataset", metavar="DIR",
                   help="run every problem (a directory or .tar.bz2 with the five benchmark files) under DIR")
    p.add_argument("--limit", type=int,
                   help="--dataset: at most N problems per domain and level, evenly spaced in natural order")
    p.add_argument("--levels", help="--dataset: only these levels (folders holding the problems), e.g. 30,100")
    p.add_argument("--domains", help="--dataset: only these domains (folders above the levels), comma-separated")
    p.add_argument("--out", metavar="DIR",
                   help="--dataset: write results.jsonl (one line per problem as it finishes), run.json and "
                        "summary.md/json to DIR; a run into the same DIR resumes, skipping problems done")
    p.add_argument("--report", metavar="FILE.md", help="--dataset: write the Markdown report of the run")
    p.add_argument("--workers", type=int, help="--dataset: problems run in parallel (default: the cores, at most 8)")
    p.add_argument("--scheduler", default="local", metavar="local|processes|tcp://HOST:PORT",
                   help="--dataset: where problems run (see agr-plan evaluate --help; default local)")
    p.add_argument("--no-progress", action="store_true", help="--dataset: no progress bar on stderr")


def _add_sweep(sub) -> None:
    p = sub.add_parser("sweep", help="evaluate a grid of domains, variants, beta, horizon, discount and "
                                     "goal rewards: one tidy table and plots",
                         description="Every cell of the grid in CONFIG.toml is one evaluate run (seeded), "
                                     "run on the engine (--scheduler).")
    p.add_argument("config", help="the sweep configuration (TOML; see the README)")
    p.add_argument("--out", default="agr-sweep", help="output folder (default ./agr-sweep)")
    p.add_argument("--workers", type=int, help="cells run in parallel (default: the cores, at most 8)")
    p.add_argument("--scheduler", default="local", metavar="local|processes|tcp://HOST:PORT",
                   help="where cells run (see agr-plan evaluate --help; default local)")
    p.add_argument("--json", action="store_true", help="print the rows as JSON")


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(prog="agr-plan", description="Active goal recognition as contingent planning.",
                     epilog="Without a subcommand, `agr-plan DOMAIN.pddl OBSERVER.pddl --goals GOALS.txt` "
                            "runs `solve`; `agr-plan solve --help` lists its options.  Exit codes: 0 solved "
                            "exactly, 2 bad input, 3 stopped by a budget, 1 internal error.")
    sub = parser.add_subparsers(dest="command", parser_class=_Parser)
    s = sub.add_parser("solve", help="compile and solve P_AGR (the default subcommand)")
    _add_input(s)
    _add_model(s)
    s.add_argument("--solver", default="auto", choices=SOLVERS,
                   help="exact (branch and bound), anytime (trials with certified bounds), or auto (default: "
                        "exact for a deterministic target, else anytime)")
    s.add_argument("--gap", type=float, metavar="G",
                   help="stop once the certified relative gap (upper-lower)/max(|lower|,|upper|) is at most G "
                        "(0 < G < 1)")
    s.add_argument("--workers", type=int, default=1, metavar="K",
                   help="processes of the anytime search: K - 1 forked helpers run trials of their own and share "
                        "their bounds (default 1; each process gets 1/K of the node limit and of the memory it does not "
                        "share with the others; "
                        "the exact search runs in one)")
    s.add_argument("--max-nodes", type=int, help="stop after expanding this many OR nodes")
    s.add_argument("--time-limit", type=float, help="stop after S seconds, counted from the start of the run")
    s.add_argument("--max-memory", type=float, metavar="MB",
                   help="stop the search when the process's peak memory reaches MB (default: half of the "
                        f"machine's memory, {_default_memory_text()})")
    s.add_argument("--tree", action="append", default=[], metavar="FILE",
                   help="write the plan; format from the suffix: " + "/".join(FORMATS) + " (repeatable)")
    s.add_argument("--tree-style", default="compact", choices=STYLES,
                   help="pictures (" + "/".join(PICTURES) + "): the compact policy graph (default) or the full tree")
    s.add_argument("--steps", type=int, default=4,
                   help="time steps of the plan shown (default 4); without --tree the anytime search's policy "
                        "is unrolled past the nodes it explored only this deep")
    s.add_argument("--json", action="store_true", help="print one JSON object instead of text")
    _add_pomdp(s)
    e = sub.add_parser("evaluate", help="simulate episodes per variant: returns table and entropy plots")
    _add_input(e)
    _add_model(e)
    e.add_argument("--episodes", type=int, default=1000, help="episodes per variant (default 1000)")
    e.add_argument("--seed", type=int, default=0, help="seed of the episodes (default 0)")
    e.add_argument("--variants", default=",".join(VARIANTS), help="comma-separated variants (default: all)")
    e.add_argument("--policy", default="tree", choices=("tree", "sarsop"),
                   help="the observer's policy: our plan tree, or SARSOP's (needs pomdpsol)")
    e.add_argument("--pomdpsol", metavar="PATH", help="with --policy sarsop: the pomdpsol binary (default: PATH)")
    e.add_argument("--sarsop-timeout", type=float, default=60.0, metavar="S", help="SARSOP's time limit (default 60)")
    e.add_argument("--workers", type=int, help="worker processes (default: the cores, at most 8)")
    e.add_argument("--scheduler", default="local", metavar="local|processes|tcp://HOST:PORT",
                   help="where episodes run: local (a Dask LocalCluster, or the process pool without Dask; "
                        "the default), processes, or a Dask scheduler address")
    e.add_argument("--max-nodes", type=int, help="search budget per variant")
    e.add_argument("--time-limit", type=float, help="search time limit per variant (s)")
    e.add_argument("--out", default="agr-eval", help="output folder (default ./agr-eval)")
    e.add_argument("--json", action="store_true", help="print the returns table as JSON")
    r = sub.add_parser("reproduce", help="the paper's Table 1 and Figure 3 on the bundled corridor and map")
    r.add_argument("--episodes", type=int, default=1000)
    r.add_argument("--seed", type=int, default=0)
    r.add_argument("--workers", type=int)
    r.add_argument("--out", default="docs", help="folder for reproduction.md and figures (default docs)")
    _add_recognize(sub)
    _add_sweep(sub)
    g = sub.add_parser("generate", help="write a bundled domain at a chosen size")
    gsub = g.add_subparsers(dest="domain_kind", parser_class=_Parser, required=True)
    c = gsub.add_parser("corridor", help="the corridor domain with positions -N..N")
    c.add_argument("--size", type=int, default=10)
    c.add_argument("--out", required=True)
    m = gsub.add_parser("map", help="a map domain (grid, task stations, work station)")
    m.add_argument("--width", type=int, default=5)
    m.add_argument("--height", type=int, default=5)
    m.add_argument("--stations", type=int, default=4)
    m.add_argument("--seed", type=int, default=0)
    m.add_argument("--out", required=True)
    for p in (c, m):
        p.add_argument("--scaled", action="store_true",
                       help="scale the goal reward to the instance and write a README.md with the horizon "
                            "and discount that keep it non-trivial (observing and helping still pay)")
    return parser


#: library parameter -> the flag that sets it (the only place that knows both)
FLAGS = {"max_memory_mb": "--max-memory"}


def _flag(parameter: str) -> str:
    return FLAGS.get(parameter, "--" + parameter.replace("_", "-"))


def _option_names(parser: argparse.ArgumentParser) -> set[str]:
    """The destinations of every option of ``parser`` and its subcommands."""
    names = set()
    for action in parser._actions:  # noqa: SLF001 - argparse offers no public walk
        if action.option_strings:
            names.add(action.dest)
        if isinstance(action, argparse._SubParsersAction):  # noqa: SLF001
            for sub in action.choices.values():
                names |= _option_names(sub)
    return names


@functools.lru_cache(maxsize=1)
def _parameters() -> frozenset[str]:
    """The library parameters the command sets (its options' destinations)."""
    return frozenset(_option_names(build_parser()) | set(FLAGS))


def name_flags(text: str) -> str:
    """``text`` with every library parameter it quotes in backticks named
    by its flag (`` `time_limit` `` -> ``--time-limit``); other backticked
    words are left as they are."""
    names = _parameters()
    return re.sub(r"`([a-z][a-z0-9_]*)`", lambda m: _flag(m.group(1)) if m.group(1) in names else m.group(0), text)


def error_text(e: AgrError) -> str:
    """The one-line message of ``e``, with library parameters named by
    their flags: an :class:`OptionError`'s ``parameter`` (``horizon`` ->
    ``--horizon``), and any parameter the message quotes in backticks."""
    return name_flags(f"{_flag(e.parameter)} {e.detail}" if isinstance(e, OptionError) and e.parameter else str(e))


def _default_memory_text() -> str:
    mb = default_memory_limit_mb()
    return "unknown on this machine" if mb is None else f"{mb:.0f} MB on this machine"


def _progress_text(p: Progress) -> str:
    bounds = "" if p.lower is None else f", bounds [{p.lower:.3f}, {p.upper:.3f}]"
    return f"  searching ({p.solver}): {p.nodes} nodes expanded{bounds}, {p.seconds:.1f} s, {peak_memory_mb():.0f} MB"


def _print_warnings(warnings: Sequence[str]) -> None:
    """The model checks' warnings (data on the compiled model), one line each."""
    for w in warnings:
        print(f"agr-plan: warning: {w}", file=sys.stderr)


def _inputs(args: argparse.Namespace) -> list[str]:
    return [f for f in (args.domain, args.observer, args.goals, args.target_problem, args.observer_problem,
                        args.prior) if f is not None]


def _solve_options(args: argparse.Namespace) -> SolveOptions:
    options = SolveOptions(args.variant, args.horizon, args.discount, args.target_model, args.beta,
                           args.goal_reward, args.time_limit, args.max_nodes, getattr(args, "max_memory", None),
                           getattr(args, "solver", "auto"), getattr(args, "gap", None),
                           getattr(args, "workers", 1) if args.command == "solve" else 1, _plan_depth(args))
    options.check()
    return options


def _plan_depth(args: argparse.Namespace) -> int | None:
    """How far ``solve`` unrolls the plan past the nodes the search explored:
    as deep as the text shows (``--steps``), only the root for ``--json``,
    all of it (the default cap) for ``--tree``; other commands: all of it."""
    if args.command != "solve" or args.tree:
        return None
    return 0 if args.json else args.steps


def _load(args: argparse.Namespace):
    return load(args.domain, args.observer, args.goals, target_problem=args.target_problem,
                observer_problem=args.observer_problem, prior=args.prior)


def cmd_solve(args: argparse.Namespace) -> int:
    started = time.perf_counter()  # the budgets count from here
    if args.steps < 1:
        raise OptionError(f"--steps must be at least 1, got {args.steps}")
    options = _solve_options(args)
    pomdp = pomdp_command.PomdpOptions(args.export_pomdp, args.time_indexed, args.sarsop, args.pomdpsol,
                                       args.sarsop_timeout, args.precision)
    pomdp.check()
    if pomdp.sarsop:
        find_pomdpsol(pomdp.pomdpsol)  # fail before solving anything
    inputs = _inputs(args)
    for path in args.tree:
        check_output_path(path, option="--tree", formats=FORMATS, inputs=inputs)
    if args.export_pomdp is not None:
        check_output_path(args.export_pomdp, option="--export-pomdp", formats=pomdp_command.WRITERS,
                          inputs=inputs + args.tree)
    t0 = time.perf_counter()
    problem = _load(args)
    parse_seconds = time.perf_counter() - t0
    line = ProgressLine(sys.stderr)  # redrawn on a terminal, a line every 10 s in a log
    sol = application.solve(problem, options, progress=None if args.json else (lambda p: line.show(_progress_text(p))),
                            warn=lambda w: _print_warnings([w]), started=started)
    line.close()
    timings = {"parse": parse_seconds, **sol.timings}
    model, task, tree = sol.model, sol.task, sol.plan
    meta = PlanMeta(Path(args.domain).parent.name, options.variant, options.horizon, options.discount)
    for path in args.tree:
        write_tree(tree, task.goal_names, path, style=args.tree_style, meta=meta)
    if pomdp.requested:
        t0 = time.perf_counter()
        pomdp_out = pomdp_command.run(pomdp, model, sol.value if sol.exact else None)
        timings["pomdp"] = time.perf_counter() - t0
    else:
        pomdp_out = {}
    n_states, n_observations = model.explored()
    sizes = {"states": n_states, "actions": len(model.actions), "observations": n_observations,
             "goals": model.n_goals, "atoms": len(task.atoms), "target_operators": len(task.target_operators),
             "initial_hypotheses": len(model.initial_belief().entries)}
    kinds = model.counts()
    params = options.target_parameters
    if args.json:
        out = {
            "value": sol.value, "lower": sol.lower, "upper": sol.upper, "exact": sol.exact,
            "variant": options.variant, "horizon": options.horizon, "discount": options.discount,
            "target_model": options.target_model, "beta": params.get("beta"),
            "nodes": sol.nodes, "seconds": sum(timings.values()), "solver": sol.solver, "gap": sol.gap,
            "workers": getattr(sol.stats, "workers", 1),
            "exact_seconds": getattr(sol.stats, "exact_seconds", 0.0),
            "stage_seconds": timings, "stopped_by": sol.stopped_by, "sizes": sizes,
            "action_kinds": kinds, "first_action": tree.first_action(model), "warnings": list(model.warnings),
        }
        out.update(pomdp_out)
        print(dumps(out))
    else:
        print(f"agr-plan: {args.domain} + {args.observer}, goals {args.goals}")
        print(f"  model    {sizes['goals']} goals, {sizes['atoms']} atoms, {len(task.target_operators)} target "
              f"operators, {len(model.actions)} observer actions ({kinds['P']} A_P / {kinds['O']} A_O / "
              f"{kinds['D']} A_D), {len(task.sensors)} sensor groundings")
        shown_params = "".join(f" ({k} {v})" for k, v in params.items())
        print(f"  variant  {options.variant}, horizon {options.horizon}, discount {options.discount}, "
              f"target {options.target_model}{shown_params}")
        print("  stages   " + ", ".join(f"{k} {v:.3f} s" for k, v in timings.items()))
        for why in getattr(sol.stats, "helper_errors", ()):
            print(f"agr-plan: warning: the search went on without a helper process ({why})", file=sys.stderr)
        workers = getattr(sol.stats, "workers", 1)
        helpers = (f" (+ {workers - 1} helper process{'es' if workers > 2 else ''}, "
                   f"{sol.stats.helper_trials} trials)" if workers > 1 else "")
        exact_first = getattr(sol.stats, "exact_seconds", 0.0)
        after = f" (after {exact_first:.1f} s of exact search)" if exact_first else ""
        print(f"  search   {sol.solver}{after}: {sol.nodes} nodes expanded{helpers}, {sizes['states']} hypothesis "
              f"states, {sizes['observations']} observations seen")
        if sol.exact:
            print(f"  value    {sol.value:.4f} (exact)")
        else:
            why = "within the requested gap" if sol.stopped_by == "gap" else f"stopped by {sol.stopped_by}"
            print(f"  value    in [{sol.lower:.4f}, {sol.upper:.4f}] (gap {100 * sol.gap:.2f} %) -- {why}; "
                  "the plan below earns at least the lower bound")
        if tree.action is None and tree.status == "frontier":
            print(f"  first    {tree.first_action(model)} (the alpha-vector policy; no node was expanded)")
        for line in pomdp_command.render_text(pomdp_out):
            print(line)
        print(f"  plan (first {args.steps} steps):")
        text = render_text(tree, task.goal_names, max_depth=args.steps - 1)
        print("\n".join("    " + line for line in text.splitlines()))
    return EXIT_OK if sol.exact or sol.stopped_by == "gap" else EXIT_BUDGET


def cmd_generate(args: argparse.Namespace) -> int:
    out = Path(args.out)
    from agr_plan.generators import scale
    if args.domain_kind == "corridor":
        check_corridor_size(args.size)
        check_output_dir(out, option="--out")
        inst = scale.scaled_corridor(args.size) if args.scaled else None
        files = inst.files if inst else corridor_files(args.size)
    else:
        from agr_plan.generators.map import check_map_options, map_files
        check_map_options(args.width, args.height, args.stations)
        check_output_dir(out, option="--out")
        inst = scale.scaled_map(args.width, args.height, args.stations, args.seed) if args.scaled else None
        files = inst.files if inst else map_files(args.width, args.height, args.stations, args.seed)
    make_dir(out, "--out")
    for name, text in sorted(files.items()):
        write_text(out / name, text)
    print(f"wrote {', '.join(sorted(files))} to {out}")
    if inst is not None:
        print(f"solve with --horizon {inst.horizon} --discount {inst.discount} (see README.md)")
    return EXIT_OK


def _variants(text: str) -> tuple[str, ...]:
    names = tuple(v.strip() for v in text.split(",") if v.strip())
    bad = [v for v in names if v not in VARIANTS]
    if bad or not names:
        raise OptionError(f"--variants: unknown variant(s) {', '.join(bad) or '(none given)'}; "
                          f"choose from {', '.join(VARIANTS)}")
    return names


def cmd_evaluate(args: argparse.Namespace) -> int:
    options = _solve_options(args)
    config = EvalConfig(_variants(args.variants), options.horizon, options.discount, options.target_model,
                        options.beta, args.episodes, args.seed, args.workers, options.max_nodes,
                        options.time_limit, args.policy, args.pomdpsol, args.sarsop_timeout,
                        goal_reward=options.goal_reward)
    config.check()
    check_scheduler(args.scheduler)
    check_output_dir(args.out, option="--out", files=RETURNS_FILES, inputs=_inputs(args))
    if args.policy == "sarsop":
        find_pomdpsol(args.pomdpsol)  # fail before solving anything
    problem = _load(args)
    with make_engine(args.scheduler, args.workers) as engine:
        result = evaluate(problem, None, config, progress=lambda v: progress_bar(f"{v:5s}"), engine=engine)
    _print_warnings(result.warnings)
    paths = write_outputs(result, Path(args.out), Path(args.domain).parent.name)
    if args.json:
        print(dumps([dataclasses.asdict(r) for r in result.rows]))
    else:
        print(returns_markdown(list(result.rows)), end="")
        print("wrote " + ", ".join(str(p) for p in paths))
    return EXIT_OK if all(result.exact.values()) else EXIT_BUDGET


def cmd_reproduce(args: argparse.Namespace) -> int:
    from agr_plan.evaluate.reproduce import REPRODUCE_FILES, check_reproduce_options, reproduce
    check_reproduce_options(args.episodes, args.workers)
    check_output_dir(args.out, option="--out", files=REPRODUCE_FILES)
    path = reproduce(Path(args.out), args.episodes, args.seed, args.workers,
                     progress=lambda v: progress_bar(v))
    print(f"wrote {path}")
    return EXIT_OK


def _from_args(cls, args: argparse.Namespace):
    """The options dataclass ``cls`` with each field taken from the parsed
    option of the same name."""
    return cls(**{f.name: getattr(args, f.name) for f in dataclasses.fields(cls)})


def cmd_recognize(args: argparse.Namespace) -> int:
    options = _from_args(recognize_command.RecognizeOptions, args)
    options.check()
    command_line = None
    if options.dataset is not None and options.report is not None:
        command_line = " ".join(["agr-plan recognize"] + [f"{_flag(k)} {v}" for k, v in options.report_settings()])
    return recognize_command.run(options, name_flags=name_flags, command_line=command_line)


def cmd_sweep(args: argparse.Namespace) -> int:
    return sweep_command.run(_from_args(sweep_command.SweepOptions, args))


class _TrackedStream:
    """``sys.stderr`` while :func:`main` runs: remembers whether the text
    written last left a line open (a progress bar's ``\\r...`` without a
    newline), so that a closing message starts on a line of its own."""

    def __init__(self, stream) -> None:
        self.stream = stream
        self.open_line = False

    def write(self, text: str) -> int:
        n = self.stream.write(text)
        if text:
            self.open_line = not text.endswith("\n")
        return n

    def __getattr__(self, name: str):
        return getattr(self.stream, name)


def _say(err: _TrackedStream, message: str) -> None:
    """One closing line on stderr, never glued to a progress line."""
    try:
        err.write(("\n" if err.open_line else "") + message + "\n")
        err.flush()
    except (OSError, ValueError):  # stderr itself is gone
        pass


def _on_sigterm(owner: int):
    def handler(signum, frame) -> None:
        if os.getpid() != owner:  # a forked worker: die by the signal, as its pool expects
            signal.signal(signal.SIGTERM, signal.SIG_DFL)
            os.kill(os.getpid(), signal.SIGTERM)
            return
        raise Terminated()
    return handler


def _stdout_is_gone() -> bool:
    """Whether stdout is a pipe whose reader has gone away (``agr-plan ... |
    head``): poll reports POLLERR on such a pipe, so a BrokenPipeError from
    any other pipe is not mistaken for it.  If gone, stdout is pointed at
    /dev/null so that the interpreter's last flush at exit stays quiet too."""
    try:
        fd = sys.stdout.fileno()
    except (AttributeError, ValueError, io.UnsupportedOperation):
        return False
    if hasattr(select, "poll"):
        poller = select.poll()
        poller.register(fd, select.POLLOUT)
        if not any(events & select.POLLERR for _, events in poller.poll(0)):
            return False
    try:
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, fd)
        os.close(devnull)
    except OSError:
        pass
    return True


def main(argv: Sequence[str] | None = None) -> int:
    """Run the command; returns the exit code (see the module docstring).
    Ctrl-C exits 130 ("agr-plan: interrupted"), SIGTERM 143 ("agr-plan:
    terminated"), a closed stdout (``| head``) 141 without a word."""
    argv = list(sys.argv[1:] if argv is None else argv)
    if argv and argv[0] not in SUBCOMMANDS and argv[0] not in ("-h", "--help"):
        argv = ["solve"] + argv
    err = _TrackedStream(sys.stderr)
    previous_stderr, sys.stderr = sys.stderr, err
    previous_sigterm = None
    if threading.current_thread() is threading.main_thread():
        previous_sigterm = signal.signal(signal.SIGTERM, _on_sigterm(os.getpid()))
    try:
        args = build_parser().parse_args(argv)
        if args.command is None:
            build_parser().print_help()
            return EXIT_INPUT
        commands = {"solve": cmd_solve, "generate": cmd_generate, "evaluate": cmd_evaluate,
                    "reproduce": cmd_reproduce, "recognize": cmd_recognize,
                    "sweep": cmd_sweep}
        return commands[args.command](args)
    except AgrError as e:
        _say(err, f"agr-plan: error: {error_text(e)}")
        return e.exit_code
    except Terminated:
        _say(err, "agr-plan: terminated")
        return EXIT_TERMINATED
    except KeyboardInterrupt:
        _say(err, "agr-plan: interrupted")
        return EXIT_INTERRUPTED
    except BrokenPipeError:
        if _stdout_is_gone():
            return EXIT_BROKEN_PIPE
        _say(err, "agr-plan: internal error: BrokenPipeError (a bug; rerun with AGR_PLAN_DEBUG=1 for the "
                  "traceback and please report it)")
        return EXIT_INTERNAL
    except RecursionError:
        _say(err, "agr-plan: internal error: recursion too deep (horizon too large for this build)")
        return EXIT_INTERNAL
    except Exception as e:  # a bug: one line, the traceback on request
        if os.environ.get("AGR_PLAN_DEBUG"):
            raise
        _say(err, f"agr-plan: internal error: {type(e).__name__}: {e} "
                  "(a bug; rerun with AGR_PLAN_DEBUG=1 for the traceback and please report it)")
        return EXIT_INTERNAL
    finally:
        sys.stderr = previous_stderr
        if previous_sigterm is not None:
            signal.signal(signal.SIGTERM, previous_sigterm)


if __name__ == "__main__":
    sys.exit(main())
