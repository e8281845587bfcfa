"""``agr-plan generate NAME``: write a bundled domain at a chosen size, one
subcommand per registered generator (:mod:`agr_plan.generators.registry`),
its flags generated from the generator's declared parameters."""

from __future__ import annotations

import argparse
from pathlib import Path

from agr_plan.commands.exits import OK
from agr_plan.commands.flags import FlagNames, Parser
from agr_plan.generators.registry import GENERATORS, generator_spec
from agr_plan.outfiles import check_output_dir, make_dir, write_text

NAME = "generate"
HELP = "write a bundled domain at a chosen size"


def add_parser(sub) -> None:
    g = sub.add_parser(NAME, help=HELP)
    gsub = g.add_subparsers(dest="domain_kind", parser_class=Parser, required=True)
    for spec in GENERATORS.values():
        p = gsub.add_parser(spec.name, help=spec.description)
        for d in spec.parameters.values():
            if d.kind is bool:
                p.add_argument(d.flag_name, dest=d.name, action="store_true", help=d.help)
            else:
                p.add_argument(d.flag_name, dest=d.name, type=d.kind, default=d.default, help=d.help)
        p.add_argument("--out", required=True, help="the folder to write the domain's files into")


def run(args: argparse.Namespace, names: FlagNames) -> int:
    spec = generator_spec(args.domain_kind)
    values = spec.check_parameters({name: getattr(args, name) for name in spec.parameters})
    out = Path(args.out)
    check_output_dir(out, option="--out")
    made = spec.make(values)
    make_dir(out, "--out")
    for name, text in sorted(made.files.items()):
        write_text(out / name, text)
    print(f"wrote {', '.join(sorted(made.files))} to {out}")
    if made.scaled is not None:
        print(f"solve with --horizon {made.scaled.horizon} --discount {made.scaled.discount} (see README.md)")
    return OK
