"""``agr-plan recognize``: passive goal recognition (Ramírez & Geffner;
landmarks) on benchmark files, one problem or a dataset."""

from __future__ import annotations

import argparse
import dataclasses

from agr_plan.commands.flags import FlagNames
from agr_plan.recognize import command as recognize_command
from agr_plan.recognize.heuristics import HEURISTICS
from agr_plan.recognize.methods import METHODS
from agr_plan.recognize.noise import NOISE_POLICIES
from agr_plan.recognize.planners import PLANNERS

NAME = "recognize"
HELP = "passive goal recognition (Ramirez & Geffner; landmarks) on benchmark files"


def add_parser(sub) -> None:
    p = sub.add_parser(
        NAME, help=HELP,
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


def run(args: argparse.Namespace, names: FlagNames) -> int:
    cls = recognize_command.RecognizeOptions
    options = cls(**{f.name: getattr(args, f.name) for f in dataclasses.fields(cls)})
    options.check()
    command_line = None
    if options.dataset is not None and options.report is not None:
        command_line = " ".join(["agr-plan recognize"] + [f"{names.flag(k)} {v}"
                                                          for k, v in options.report_settings()])
    return recognize_command.run(options, name_flags=names.name_flags, command_line=command_line)
