"""``agr-plan generate``: write a bundled domain at a chosen size."""

from __future__ import annotations

import argparse
from pathlib import Path

from agr_plan.commands.exits import OK
from agr_plan.commands.flags import FlagNames, Parser
from agr_plan.generators import scale
from agr_plan.generators.corridor import check_corridor_size, corridor_files
from agr_plan.generators.map import check_map_options, map_files
from agr_plan.outfiles import check_output_dir, make_dir, write_text

NAME = "generate"
HELP = "write a bundled domain at a chosen size"


def add_parser(sub) -> None:
    g = sub.add_parser(NAME, help=HELP)
    gsub = g.add_subparsers(dest="domain_kind", parser_class=Parser, required=True)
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


def run(args: argparse.Namespace, names: FlagNames) -> int:
    out = Path(args.out)
    if args.domain_kind == "corridor":
        check_corridor_size(args.size)
        check_output_dir(out, option="--out")
        inst = scale.scaled_corridor(args.size) if args.scaled else None
        files = inst.files if inst else corridor_files(args.size)
    else:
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
    return OK
