"""``agr-plan export``: compile P_AGR and write its flat POMDP (Cassandra
``.pomdp`` or ``.pomdpx``) for SARSOP or any POMDP solver, without
searching."""

from __future__ import annotations

import argparse
import time

from agr_plan.application import build_model, stage_limit
from agr_plan.commands.common import (
    add_input,
    add_solve_options,
    input_paths,
    load_problem,
    print_warnings,
    solve_options,
)
from agr_plan.commands.exits import OK
from agr_plan.commands.flags import FlagNames
from agr_plan.errors import BudgetError
from agr_plan.jsonout import dumps
from agr_plan.outfiles import check_output_path
from agr_plan.pomdp import export as pomdp_export

NAME = "export"
HELP = "write the flat POMDP of P_AGR (.pomdp or .pomdpx) without solving"


def add_parser(sub) -> None:
    p = sub.add_parser(NAME, help=HELP, description="Compile the model and write its flat POMDP; the same "
                                                     "export as solve --export-pomdp, without the search.")
    add_input(p)
    add_solve_options(p)
    p.add_argument("--out", required=True, metavar="FILE",
                   help="the file to write; format from the suffix: .pomdp (Cassandra) or .pomdpx")
    p.add_argument("--time-indexed", action="store_true",
                   help="export the finite-horizon problem exactly (the state carries t) instead of the "
                        "stationary infinite-horizon one")
    p.add_argument("--json", action="store_true", help="print one JSON object instead of text")


def run(args: argparse.Namespace, names: FlagNames) -> int:
    options = solve_options(args)
    pomdp = pomdp_export.PomdpOptions(export_pomdp=args.out, time_indexed=args.time_indexed)
    pomdp.check()
    check_output_path(args.out, option="--out", formats=pomdp_export.WRITERS, inputs=input_paths(args))
    t0 = time.perf_counter()
    limit = stage_limit(options, t0)  # parsing, grounding, compiling and the export itself
    try:
        model, _ = build_model(load_problem(args, limit), options, check=limit)
        print_warnings(model.warnings, args)
        out = pomdp_export.run(pomdp, model, None, check=limit)
    except BudgetError as e:
        if args.json:  # what stopped it and where; no file was written
            print(dumps({"pomdp": None, "stopped_by": e.limit, "stopped_in": e.stage, "seconds": e.seconds}))
        raise
    out["pomdp"]["seconds"]["compile"] = time.perf_counter() - t0 - sum(out["pomdp"]["seconds"].values())
    if args.json:
        print(dumps(out))
    else:
        for line in pomdp_export.render_text(out):
            print(line.strip())
    return OK
