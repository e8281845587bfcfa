"""``agr-plan run``: the online observer over a line protocol, to drive it
from a simulator or a robot in any language.

At each step it prints one JSON object on a line of its own and flushes::

    {"t": 0, "action": "(work)", "lower": 176.2, "upper": 179.9, "goals": {"(passed p3)": 0.048, ...}}

(the action to take now, the certified bounds on the value from the current
belief over the remaining horizon, the goal posterior), then reads one line
``{"atoms": ["(at p1)", ...]}``: the atoms that hold after the step (the
semantics of ``Policy.observe``: what the observer owns or senses is kept,
the rest ignored).  After the horizon it prints ``{"t": H, "done": true,
"goals": {...}}`` and exits 0; at the end of its input it exits 0 too.  A
line that is not JSON, is not an object with a list ``atoms`` of strings,
names an unknown atom or an observation the belief rules out is one line
on stderr naming the input line, exit 2; stdout never holds a partial line.
"""

from __future__ import annotations

import argparse
import json
import sys

from agr_plan.application import online, stage_limit
from agr_plan.commands.common import add_input, add_solve_options, load_problem, print_warnings, solve_options
from agr_plan.commands.exits import OK
from agr_plan.commands.flags import FlagNames
from agr_plan.errors import AgrError, InputError, Location
from agr_plan.jsonout import clean

NAME = "run"
HELP = "the online observer over JSON lines: print the action, read the atoms that hold after it, repeat"


def add_parser(sub) -> None:
    p = sub.add_parser(NAME, help=HELP, description=__doc__.split("\n\n")[1])
    add_input(p)
    # the online observer is the anytime search in this process, replanning at every step
    add_solve_options(p, skip=("solver", "plan_depth", "workers", "pomdpsol", "sarsop_timeout", "precision"))
    p.add_argument("--step-time", type=float, required=True, metavar="S",
                   help="seconds of planning per step (wall clock, around the planning only)")
    p.add_argument("--seed", type=int, default=0, help="the seed of the search's trials (default 0)")
    p.add_argument("--setup-time", type=float, default=None, metavar="S",
                   help="seconds the first bounds may take before falling back to crude ones "
                        "(default: 10 s or 20 steps, whichever is longer)")


def _emit(record: dict) -> None:
    sys.stdout.write(json.dumps(clean(record), allow_nan=False) + "\n")
    sys.stdout.flush()


def _atoms(line: str, number: int) -> list[str]:
    where = Location("<stdin>", number)
    try:
        data = json.loads(line)
    except json.JSONDecodeError as e:
        raise InputError(f"not JSON: {e.msg} (expected {{\"atoms\": [...]}})", where) from None
    atoms = data.get("atoms") if isinstance(data, dict) else None
    if not isinstance(atoms, list) or not all(isinstance(a, str) for a in atoms):
        raise InputError("expected an object with \"atoms\": a list of atom strings such as \"(at p1)\"", where)
    return atoms


def run(args: argparse.Namespace, names: FlagNames) -> int:
    options = solve_options(args)
    observer = online(load_problem(args, stage_limit(options)), options, step_time=args.step_time, seed=args.seed,
                      setup_time=args.setup_time)
    print_warnings(observer.model.warnings, args)
    number = 0
    while not observer.done:
        action = observer.action()
        lower, upper = observer.bounds
        _emit({"t": observer.time, "action": action, "lower": lower, "upper": upper, "goals": observer.belief})
        line = sys.stdin.readline()
        if not line:
            return OK  # the end of the input: the simulator stopped
        number += 1
        atoms = _atoms(line, number)
        try:
            observer.observe(atoms)
        except AgrError as e:
            raise InputError(e.message, Location("<stdin>", number)) from None
    _emit({"t": observer.time, "done": True, "goals": observer.belief})
    return OK
