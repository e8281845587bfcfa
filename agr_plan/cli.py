"""The ``agr-plan`` command.  ``main(argv) -> int`` is the only place that
maps errors to exit codes (documented in the README):

* 0 -- solved (the value is exact);
* 2 -- bad input or option (one line on stderr: ``file:line:col: message``);
* 3 -- stopped by a budget (``--max-nodes`` / ``--time-limit`` /
  ``--max-memory``): the bounds
  reached so far are printed;
* 1 -- an internal error (a bug: please report it);
* 130 -- interrupted (Ctrl-C), 143 -- terminated (SIGTERM): one line, and
  every child process (Fast Downward, worker pools) is ended first.

Subcommands: ``solve`` (the default: ``agr-plan domain.pddl observer.pddl
--goals goals.txt``), ``evaluate``, ``reproduce``, ``recognize``, ``sweep``
and ``generate``.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import os
import sys
import time
from pathlib import Path
from typing import Sequence

from agr_plan import procs
from agr_plan.compile import TARGET_MODELS, VARIANTS, check_options, compile_agr
from agr_plan.contingent.plantree import build_plan_tree
from agr_plan.contingent.search import AndOrSearch, SearchLimits, SearchStats, peak_memory_mb
from agr_plan.engine import check_scheduler, make_engine
from agr_plan.errors import AgrError, OptionError
from agr_plan.evaluate.report import returns_markdown
from agr_plan.evaluate.run import EvalConfig, evaluate, write_outputs
from agr_plan.evaluate import sweep_command
from agr_plan.evaluate.simulate import progress_bar
from agr_plan.generators.corridor import corridor_files
from agr_plan.pddl.loader import load_agr_problem
from agr_plan.pomdp import command as pomdp_command
from agr_plan.progress import end_open_line
from agr_plan.pomdp.sarsop import find_pomdpsol
from agr_plan.recognize import command as recognize_command
from agr_plan.task.ground import ground
from agr_plan.viz import FORMATS, render_text, write_tree

SUBCOMMANDS = ("solve", "generate", "evaluate", "reproduce", "recognize", "sweep")
EXIT_OK, EXIT_INTERNAL, EXIT_INPUT, EXIT_BUDGET = 0, 1, 2, 3
EXIT_INTERRUPTED, EXIT_TERMINATED = 130, 143  # 128 + SIGINT, 128 + SIGTERM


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
    p.add_argument("--variant", default="agr", choices=VARIANTS, help="model variant (default agr)")
    p.add_argument("--horizon", type=int, default=30, help="finite horizon H (default 30)")
    p.add_argument("--discount", type=float, default=0.95, help="discount in (0, 1] (default 0.95)")
    p.add_argument("--target-model", default="optimal", choices=TARGET_MODELS,
                   help="target policy: optimal (R&G 2009) or boltzmann (R&G 2010)")
    p.add_argument("--beta", type=float, default=1.0, help="Boltzmann rationality (default 1.0)")


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(prog="agr-plan", description="Active goal recognition as contingent planning.",
                     epilog="Without a subcommand, `agr-plan DOMAIN.pddl OBSERVER.pddl --goals GOALS.txt` "
                            "runs `solve`; `agr-plan solve --help` lists its options.  Exit codes: 0 solved "
                            "exactly, 2 bad input, 3 stopped by a budget, 1 internal error.")
    sub = parser.add_subparsers(dest="command", parser_class=_Parser)
    s = sub.add_parser("solve", help="compile and solve P_AGR (the default subcommand)")
    _add_input(s)
    _add_model(s)
    s.add_argument("--max-nodes", type=int, help="stop after expanding this many OR nodes")
    s.add_argument("--time-limit", type=float, help="stop the search after S seconds")
    s.add_argument("--max-memory", type=float, metavar="MB",
                   help="stop the search when the process's peak memory reaches MB")
    s.add_argument("--tree", action="append", default=[], metavar="FILE",
                   help="write the plan tree; format from the suffix .txt/.json/.dot/.png (repeatable)")
    s.add_argument("--steps", type=int, default=4, help="time steps of the plan shown (default 4)")
    s.add_argument("--json", action="store_true", help="print one JSON object instead of text")
    pomdp_command.add_arguments(s)
    e = sub.add_parser("evaluate", help="simulate episodes per variant: returns table and entropy plots")
    _add_input(e)
    _add_model(e)
    e.add_argument("--episodes", type=int, default=1000, help="episodes per variant (default 1000)")
    e.add_argument("--seed", type=int, default=0, help="seed of the episodes (default 0)")
    e.add_argument("--variants", default="agr,ub,lb-a,lb-t", help="comma-separated variants")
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
    recognize_command.add_parser(sub)
    sweep_command.add_parser(sub)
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
    return parser


def _stage(timings: dict[str, float], name: str, fn, *args, **kwargs):
    t0 = time.perf_counter()
    out = fn(*args, **kwargs)
    timings[name] = time.perf_counter() - t0
    return out


def _progress(stats: SearchStats) -> None:
    print(f"\r  searching: {stats.expanded} nodes expanded, {stats.seconds:.1f} s, "
          f"{peak_memory_mb():.0f} MB", end="",
          file=sys.stderr, flush=True)


def _allow_depth(horizon: int) -> None:
    """The search and its bounds recurse once or twice per time step."""
    sys.setrecursionlimit(max(sys.getrecursionlimit(), 8 * horizon + 1000))


def cmd_solve(args: argparse.Namespace) -> int:
    check_options(args.horizon, args.discount, args.target_model, args.beta)
    _allow_depth(args.horizon)
    for flag, v in (("--max-nodes", args.max_nodes), ("--time-limit", args.time_limit),
                    ("--max-memory", args.max_memory)):
        if v is not None and v <= 0:
            raise OptionError(f"{flag} must be positive, got {v}")
    pomdp_command.check_options(args)
    for path in args.tree:
        if Path(path).suffix.lower() not in FORMATS:
            raise OptionError(f"--tree {path}: unknown format {Path(path).suffix!r}; use one of {', '.join(FORMATS)}")
    timings: dict[str, float] = {}
    problem = _stage(timings, "parse", load_agr_problem, args.domain, args.observer, args.goals,
                     target_problem=args.target_problem, observer_problem=args.observer_problem,
                     prior_path=args.prior, goal_reward=args.goal_reward)
    task = _stage(timings, "ground", ground, problem)
    model = _stage(timings, "compile", compile_agr, problem, args.variant, args.horizon, args.discount,
                   args.target_model, args.beta, task=task)
    shown = [False]

    def progress(stats: SearchStats) -> None:
        shown[0] = True
        _progress(stats)

    search = AndOrSearch(model, SearchLimits(args.max_nodes, args.time_limit, args.max_memory),
                         progress=None if args.json else progress)
    result = _stage(timings, "search", search.solve)
    if shown[0]:
        print(file=sys.stderr)
    tree = build_plan_tree(search)
    for path in args.tree:
        write_tree(tree, task.goal_names, path)
    pomdp = (_stage(timings, "pomdp", pomdp_command.run, args, model, result.value if result.exact else None)
             if pomdp_command.requested(args) else {})
    n_states, n_observations = model.explored()
    sizes = {"states": n_states, "actions": len(model.actions), "observations": n_observations,
             "goals": model.n_goals, "atoms": len(task.atoms), "target_operators": len(task.target_operators),
             "initial_hypotheses": len(model.initial_belief().entries)}
    kinds = model.counts()
    if args.json:
        out = {
            "value": result.value, "lower": result.lower, "upper": result.upper, "exact": result.exact,
            "variant": args.variant, "horizon": args.horizon, "discount": args.discount,
            "target_model": args.target_model, "beta": args.beta if args.target_model == "boltzmann" else None,
            "nodes": result.stats.expanded, "seconds": sum(timings.values()),
            "stage_seconds": timings, "stopped_by": result.stats.stopped_by, "sizes": sizes,
            "action_kinds": kinds, "first_action": tree.action,
        }
        out.update(pomdp)
        print(json.dumps(out, indent=1, sort_keys=True))
    else:
        print(f"agr-plan: {args.domain} + {args.observer}, goals {args.goals}")
        print(f"  model    {sizes['goals']} goals, {sizes['atoms']} atoms, {len(task.target_operators)} target "
              f"operators, {len(model.actions)} observer actions ({kinds['P']} A_P / {kinds['O']} A_O / "
              f"{kinds['D']} A_D), {len(task.sensors)} sensor groundings")
        print(f"  variant  {args.variant}, horizon {args.horizon}, discount {args.discount}, "
              f"target {args.target_model}" + (f" (beta {args.beta})" if args.target_model == "boltzmann" else ""))
        print("  stages   " + ", ".join(f"{k} {v:.3f} s" for k, v in timings.items()))
        print(f"  search   {result.stats.expanded} nodes expanded, {sizes['states']} hypothesis states, "
              f"{sizes['observations']} observations seen")
        if result.exact:
            print(f"  value    {result.value:.4f} (exact)")
        else:
            print(f"  value    in [{result.lower:.4f}, {result.upper:.4f}] -- stopped by {result.stats.stopped_by}; "
                  "the plan below earns at least the lower bound")
        for line in pomdp_command.render_text(pomdp):
            print(line)
        print(f"  plan (first {args.steps} steps):")
        text = render_text(tree, task.goal_names, max_depth=args.steps - 1)
        print("\n".join("    " + line for line in text.splitlines()))
    return EXIT_OK if result.exact else EXIT_BUDGET


def cmd_generate(args: argparse.Namespace) -> int:
    out = Path(args.out)
    if args.domain_kind == "corridor":
        if args.size < 0:
            raise OptionError(f"--size must be >= 0, got {args.size}")
        files = corridor_files(args.size)
    else:
        from agr_plan.generators.map import map_files
        files = map_files(args.width, args.height, args.stations, args.seed)
    try:
        out.mkdir(parents=True, exist_ok=True)
        for name, text in sorted(files.items()):
            (out / name).write_text(text)
    except OSError as e:
        raise OptionError(f"cannot write to {out}: {e.strerror}") from None
    print(f"wrote {', '.join(sorted(files))} to {out}")
    return EXIT_OK


def _variants(text: str) -> tuple[str, ...]:
    names = tuple(v.strip() for v in text.split(",") if v.strip())
    bad = [v for v in names if v not in VARIANTS]
    if bad or not names:
        raise OptionError(f"--variants: unknown variant(s) {', '.join(bad) or '(none given)'}; "
                          f"choose from {', '.join(VARIANTS)}")
    return names


def cmd_evaluate(args: argparse.Namespace) -> int:
    check_options(args.horizon, args.discount, args.target_model, args.beta)
    _allow_depth(args.horizon)
    if args.episodes < 2:
        raise OptionError(f"--episodes must be at least 2, got {args.episodes}")
    if args.workers is not None and args.workers < 1:
        raise OptionError(f"--workers must be positive, got {args.workers}")
    check_scheduler(args.scheduler)
    if args.policy == "sarsop":
        find_pomdpsol(args.pomdpsol)  # fail before solving anything
    problem = load_agr_problem(args.domain, args.observer, args.goals, target_problem=args.target_problem,
                               observer_problem=args.observer_problem, prior_path=args.prior,
                               goal_reward=args.goal_reward)
    config = EvalConfig(_variants(args.variants), args.horizon, args.discount, args.target_model, args.beta,
                        args.episodes, args.seed, args.workers, args.max_nodes, args.time_limit,
                        args.policy, args.pomdpsol, args.sarsop_timeout)
    with make_engine(args.scheduler, args.workers) as engine:
        result = evaluate(problem, ground(problem), config, progress=lambda v: progress_bar(f"{v:5s}"), engine=engine)
    paths = write_outputs(result, Path(args.out), Path(args.domain).parent.name)
    if args.json:
        print(json.dumps([dataclasses.asdict(r) for r in result.rows], indent=1))
    else:
        print(returns_markdown(list(result.rows)), end="")
        print("wrote " + ", ".join(str(p) for p in paths))
    return EXIT_OK if all(result.exact.values()) else EXIT_BUDGET


def cmd_reproduce(args: argparse.Namespace) -> int:
    from agr_plan.evaluate.reproduce import reproduce
    path = reproduce(Path(args.out), args.episodes, args.seed, args.workers,
                     progress=lambda v: progress_bar(v))
    print(f"wrote {path}")
    return EXIT_OK


def main(argv: Sequence[str] | None = None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    if argv and argv[0] not in SUBCOMMANDS and argv[0] not in ("-h", "--help"):
        argv = ["solve"] + argv
    with procs.sigterm_raises():
        return _run(argv)


def _run(argv: list[str]) -> int:
    try:
        args = build_parser().parse_args(argv)
        if args.command is None:
            build_parser().print_help()
            return EXIT_INPUT
        commands = {"solve": cmd_solve, "generate": cmd_generate, "evaluate": cmd_evaluate,
                    "reproduce": cmd_reproduce, "recognize": recognize_command.run,
                    "sweep": sweep_command.run}
        return commands[args.command](args)
    except AgrError as e:
        print(f"agr-plan: error: {e}", file=sys.stderr)
        return e.exit_code
    except KeyboardInterrupt as e:  # Ctrl-C, or SIGTERM (procs.Terminated): children are gone by now
        end_open_line()
        terminated = isinstance(e, procs.Terminated)
        print(f"agr-plan: {'terminated' if terminated else 'interrupted'}", file=sys.stderr)
        return EXIT_TERMINATED if terminated else EXIT_INTERRUPTED
    except RecursionError:
        print("agr-plan: internal error: recursion too deep (horizon too large for this build)", file=sys.stderr)
        return EXIT_INTERNAL
    except Exception as e:  # a bug: one line, the traceback on request
        if os.environ.get("AGR_PLAN_DEBUG"):
            raise
        print(f"agr-plan: internal error: {type(e).__name__}: {e} "
              "(a bug; rerun with AGR_PLAN_DEBUG=1 for the traceback and please report it)", file=sys.stderr)
        return EXIT_INTERNAL


if __name__ == "__main__":
    sys.exit(main())
