"""Record what the command line does, and compare two records (issue #23, item 8).

The re-cut of the package must not change behaviour: every case below runs
the command line in a subprocess and keeps its stdout, stderr, exit code and
every file it writes; two records (the starting commit and the re-cut tree)
must then be byte-identical once run-to-run noise is masked.  Standard library
only, so it runs against any checkout.

Usage (from the repository root; OUT_DIR must not exist or be empty)::

    git worktree add /tmp/agr-base c7407d9          # the commit before the re-cut of issue #23
    python bench/behaviour_snapshot.py record /tmp/snap-base --repo /tmp/agr-base --entry agr_plan.cli
    python bench/behaviour_snapshot.py record /tmp/snap-base2 --repo /tmp/agr-base --entry agr_plan.cli  # determinism
    python bench/behaviour_snapshot.py compare /tmp/snap-base /tmp/snap-base2
    python bench/behaviour_snapshot.py record /tmp/snap-new                          # this checkout
    python bench/behaviour_snapshot.py compare /tmp/snap-base /tmp/snap-new --expect help-   # exit 1 and diffs if anything moved
    python bench/behaviour_snapshot.py list            # the cases, one a line

``record`` runs ``sys.executable -m ENTRY ARGS...`` with the working
directory ``--repo`` (default: the checkout holding this script), so the
code under test is that checkout's; ``--entry`` names the command module
(default :data:`ENTRY`, ``agr_plan``; before the re-cut ``agr_plan.cli``).  ``--only TEXT``
records only the cases whose name contains TEXT (a quick look; compare full
records).  ``compare`` prints, per differing case and file, the first lines
of a unified diff of the masked texts and exits 1 if anything differs (0 if
nothing does).

What a record holds, per case ``OUT_DIR/<case>/``: ``argv.txt`` (the
arguments, the case's temporary folder written ``<TMP>``), ``stdout.txt``,
``stderr.txt``, ``exit_code.txt`` and ``files/<path>`` for every file the
case wrote into its output folder -- text files as written, binary pictures
(``.png``, ``.pdf``; ``.svg`` too, whose matplotlib metadata is not part of
the behaviour under test) only as a line saying the file exists.
``OUT_DIR/meta.json`` keeps the repository, its commit, the entry point, the
Python and the temporary folder's path.

Noise is masked when comparing, not when recording (the record keeps the raw
text): the temporary folder's path; timings (the JSON keys ``seconds``,
``exact_seconds`` and every number inside ``stage_seconds``; ``N s`` on text
lines beginning with ``stages`` or ``time:`` and on the ``sweep ...: N cells x
M episodes in T s`` line); memory figures (``N MB``);
search progress lines (``searching (...): ...``), which are written on a
clock, so whether there are any and what they show depends on the
machine's speed -- they are dropped; and the middle of a run of one
progress bar's lines (``agr  [###...] 7/30``): its first line (the first
update) and its last (the final state) are kept.  Everything else must match byte for byte.  Every case is
deterministic: the anytime search (a Boltzmann target) runs on node budgets
(``--max-nodes``) with ``--workers 1``, never on ``--time-limit``, and
``evaluate`` uses one worker of the process pool and ``--seed 0``.
"""

from __future__ import annotations

import argparse
import difflib
import json
import os
import re
import shutil
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path

#: the command module run as ``python -m ENTRY`` (``--entry`` overrides it)
ENTRY = "agr_plan"

ROOT = Path(__file__).resolve().parent.parent

#: suffixes recorded only as "present": pictures whose bytes carry renderer metadata
BINARY = (".png", ".pdf", ".svg")

#: the node budget of every anytime (Boltzmann) case: a second or two of search
BOLTZMANN_NODES = "500"

#: plan tree formats written by the ``--tree`` cases (those that need no Graphviz and are text)
TREE_FORMATS = (".txt", ".json", ".graphml", ".dot", ".html")

DOMAINS = ("corridor", "map", "kitchen")
VARIANTS = ("agr", "ub", "lb-a", "lb-t")


@dataclass(frozen=True)
class Case:
    """One command line: ``name`` (unique, a folder name) and its arguments;
    ``{tmp}`` in an argument is the case's own temporary folder (inputs and
    outputs), ``{out}`` its output folder ``{tmp}/out``."""

    name: str
    args: tuple[str, ...]
    inputs: tuple[tuple[str, str], ...] = ()  # (file name under {tmp}/in, text) written before the run


def domain_args(domain: str) -> tuple[str, ...]:
    d = f"domains/{domain}"
    return (f"{d}/domain.pddl", f"{d}/observer.pddl", "--goals", f"{d}/goals.txt")


def model_args(model: str) -> tuple[str, ...]:
    if model == "optimal":
        return ()
    return ("--target-model", "boltzmann", "--max-nodes", BOLTZMANN_NODES, "--workers", "1")


# a tiny passive-recognition instance: a 3x2 grid, two hypotheses, two observed moves
_CELLS = [(x, y) for y in range(2) for x in range(3)]
_EDGES = [(a, (a[0] + dx, a[1] + dy)) for a in _CELLS for dx, dy in ((1, 0), (-1, 0), (0, 1), (0, -1))
          if (a[0] + dx, a[1] + dy) in _CELLS]
RECOGNIZE_FILES = (
    ("domain.pddl", """(define (domain grid-nav)
  (:requirements :strips :typing)
  (:types cell)
  (:predicates (at ?c - cell) (adj ?a ?b - cell))
  (:action move
    :parameters (?from ?to - cell)
    :precondition (and (at ?from) (adj ?from ?to))
    :effect (and (not (at ?from)) (at ?to))))
"""),
    ("template.pddl", "(define (problem grid-test) (:domain grid-nav)\n  (:objects "
     + " ".join(f"c{x}-{y}" for x, y in _CELLS) + " - cell)\n  (:init (at c0-0) "
     + " ".join(f"(adj c{a[0]}-{a[1]} c{b[0]}-{b[1]})" for a, b in _EDGES)
     + ")\n  (:goal (and <HYPOTHESIS>)))\n"),
    ("hyps.dat", "(at c2-0)\n(at c2-1)\n(at c0-1)\n"),
    ("obs.dat", "(MOVE C0-0 C1-0)\n(MOVE C1-0 C2-0)\n"),
)


SWEEP_TOML = """episodes = 10
seed = 0

[[domains]]
name = "corridor-3"
generate = "corridor"
size = 3

[[domains]]
name = "map"
generate = "paper-map"

[grid]
variants = ["agr", "lb-t"]
horizon = [10, 20]
target_model = ["optimal"]
"""


def cases() -> list[Case]:
    """Every case, sorted by name."""
    out: list[Case] = []
    corridor = domain_args("corridor")
    # README: the first command (solve without the subcommand), and the help of each command
    out.append(Case("readme-first-command", corridor))
    for cmd in ("solve", "evaluate", "generate", "sweep", "recognize", "reproduce"):
        out.append(Case(f"help-{cmd}", (cmd, "--help")))
    out.append(Case("help-top", ("--help",)))
    # solve --json: every domain x variant x target model; text for agr
    for domain in DOMAINS:
        for model in ("optimal", "boltzmann"):
            for variant in VARIANTS:
                out.append(Case(f"solve-json-{domain}-{model}-{variant}",
                                ("solve", *domain_args(domain), "--variant", variant, *model_args(model), "--json")))
            out.append(Case(f"solve-text-{domain}-{model}-agr",
                            ("solve", *domain_args(domain), *model_args(model))))
            trees = tuple(a for fmt in TREE_FORMATS for a in ("--tree", "{out}/plan" + fmt))
            out.append(Case(f"solve-tree-{domain}-{model}", ("solve", *domain_args(domain), *model_args(model),
                                                             *trees, "--tree", "{out}/plan.svg")))
    out.append(Case("solve-tree-corridor-optimal-full", ("solve", *corridor, "--tree-style", "full",
                                                         "--tree", "{out}/plan.dot", "--tree", "{out}/plan.html")))
    out.append(Case("solve-text-corridor-steps-9", ("solve", *corridor, "--steps", "9")))
    out.append(Case("solve-json-corridor-horizon-10-discount-1", ("solve", *corridor, "--horizon", "10",
                                                                  "--discount", "1", "--json")))
    out.append(Case("solve-json-corridor-boltzmann-beta-5-gap", ("solve", *corridor, "--target-model", "boltzmann",
                                                                 "--beta", "5", "--gap", "0.2", "--workers", "1",
                                                                 "--max-nodes", "5000", "--json")))
    out.append(Case("solve-json-corridor-anytime-optimal", ("solve", *corridor, "--solver", "anytime",
                                                            "--max-nodes", BOLTZMANN_NODES, "--workers", "1",
                                                            "--json")))
    out.append(Case("solve-export-pomdp-corridor", ("solve", *corridor, "--horizon", "5",
                                                    "--export-pomdp", "{out}/model.pomdp")))
    out.append(Case("solve-export-pomdpx-corridor-time-indexed", ("solve", *corridor, "--horizon", "3",
                                                                  "--time-indexed", "--export-pomdp",
                                                                  "{out}/model.pomdpx")))
    # sweep (a small grid, optimal cells: the anytime search has no node budget in a sweep) and reproduce
    out.append(Case("sweep-corridor-map", ("sweep", "{tmp}/in/sweep.toml", "--out", "{out}/sweep", "--workers",
                                           "1", "--scheduler", "processes"), (("sweep.toml", SWEEP_TOML),)))
    out.append(Case("sweep-corridor-map-json", ("sweep", "{tmp}/in/sweep.toml", "--out", "{out}/sweep",
                                                "--workers", "1", "--scheduler", "processes", "--json"),
                    (("sweep.toml", SWEEP_TOML),)))
    out.append(Case("reproduce-20-episodes", ("reproduce", "--episodes", "20", "--seed", "0", "--workers", "1",
                                              "--out", "{out}/docs")))
    # evaluate --seed 0 on the corridor, all variants, optimal and boltzmann
    for model in ("optimal", "boltzmann"):
        out.append(Case(f"evaluate-corridor-{model}", ("evaluate", *corridor, *model_args(model)[:4], "--seed", "0",
                                                       "--episodes", "30", "--workers", "1", "--scheduler",
                                                       "processes", "--out", "{out}/eval")))
    out.append(Case("evaluate-corridor-json-agr-lb-t", ("evaluate", *corridor, "--variants", "agr,lb-t", "--seed",
                                                        "0", "--episodes", "30", "--workers", "1", "--scheduler",
                                                        "processes", "--out", "{out}/eval", "--json")))
    out.append(Case("evaluate-map-optimal", ("evaluate", *domain_args("map"), "--seed", "0", "--episodes", "30",
                                             "--workers", "1", "--scheduler", "processes", "--out", "{out}/eval")))
    # generate
    for scaled in ((), ("--scaled",)):
        tag = "-scaled" if scaled else ""
        out.append(Case(f"generate-corridor{tag}", ("generate", "corridor", "--size", "4", "--out", "{out}/gen",
                                                    *scaled)))
        out.append(Case(f"generate-map{tag}", ("generate", "map", "--width", "4", "--height", "3", "--stations",
                                               "3", "--seed", "1", "--out", "{out}/gen", *scaled)))
    # recognize on a tiny bundled-in grid instance
    rec = ("recognize", "{tmp}/in/domain.pddl", "{tmp}/in/template.pddl", "--goals", "{tmp}/in/hyps.dat",
           "--obs", "{tmp}/in/obs.dat")
    for method in ("rg2010", "rg2009", "landmarks-gc", "landmarks-uniq"):
        out.append(Case(f"recognize-grid-{method}", (*rec, "--method", method), RECOGNIZE_FILES))
    out.append(Case("recognize-grid-rg2010-json", (*rec, "--json"), RECOGNIZE_FILES))
    # bad input: exit 2 and one line
    for name, bad in (("horizon-negative", ("--horizon", "-1")), ("gap-zero", ("--gap", "0")),
                      ("discount-two", ("--discount", "2")), ("variant-unknown", ("--variant", "bogus")),
                      ("max-nodes-zero", ("--max-nodes", "0")), ("beta-without-boltzmann", ("--beta", "2")),
                      ("tree-unknown-suffix", ("--tree", "{out}/plan.xyz")),
                      ("workers-zero", ("--workers", "0"))):
        out.append(Case(f"error-solve-{name}", ("solve", *corridor, *bad)))
    out.append(Case("error-solve-missing-goals-file", ("solve", *corridor[:3], "{tmp}/no-such-goals.txt")))
    out.append(Case("error-evaluate-episodes-zero", ("evaluate", *corridor, "--episodes", "0", "--out",
                                                     "{out}/eval")))
    out.append(Case("generate-corridor-size-0", ("generate", "corridor", "--size", "0", "--out",
                                                          "{out}/gen")))
    out.append(Case("error-unknown-command-option", ("solve", *corridor, "--no-such-option")))
    names = [c.name for c in out]
    assert len(names) == len(set(names)), "case names must be unique"
    return sorted(out, key=lambda c: c.name)


# ----------------------------------------------------------------------------- record

def git_commit(repo: Path) -> str:
    try:
        r = subprocess.run(["git", "rev-parse", "HEAD"], cwd=repo, capture_output=True, text=True, check=True)
        dirty = subprocess.run(["git", "status", "--porcelain", "--untracked-files=no"], cwd=repo,
                               capture_output=True, text=True, check=True).stdout.strip()
        return r.stdout.strip() + (" (modified)" if dirty else "")
    except (OSError, subprocess.CalledProcessError):
        return "unknown"


def run_env() -> dict[str, str]:
    """The environment of every case: this one, with the settings that shape
    output pinned (terminal width of argparse's help, matplotlib's backend,
    the text encoding)."""
    env = dict(os.environ)
    env.update({"COLUMNS": "100", "MPLBACKEND": "Agg", "PYTHONIOENCODING": "utf-8", "LC_ALL": "C.UTF-8"})
    env.pop("PYTHONPATH", None)  # the code under test is the --repo checkout's, found from the cwd
    return env


def record(out_dir: Path, repo: Path, entry: str, only: str | None) -> int:
    """Run every case (or those whose name contains ``only``) into ``out_dir``."""
    if out_dir.exists() and any(out_dir.iterdir()):
        print(f"behaviour_snapshot: {out_dir} exists and is not empty", file=sys.stderr)
        return 2
    out_dir.mkdir(parents=True, exist_ok=True)
    tmp_root = Path(tempfile.mkdtemp(prefix="agr-snapshot-"))
    env = run_env()
    meta = {"repo": str(repo), "commit": git_commit(repo), "entry": entry, "python": sys.version.split()[0],
            "tmp": str(tmp_root), "only": only}
    (out_dir / "meta.json").write_text(json.dumps(meta, indent=1, sort_keys=True) + "\n")
    start = time.monotonic()
    try:
        for case in cases():
            if only and only not in case.name:
                continue
            t0 = time.monotonic()
            tmp = tmp_root / case.name
            (tmp / "out").mkdir(parents=True)
            for fname, text in case.inputs:
                (tmp / "in").mkdir(exist_ok=True)
                (tmp / "in" / fname).write_text(text)
            argv = [a.replace("{out}", str(tmp / "out")).replace("{tmp}", str(tmp)) for a in case.args]
            r = subprocess.run([sys.executable, "-m", entry, *argv], cwd=repo, env=env, capture_output=True,
                               stdin=subprocess.DEVNULL, timeout=300, check=False)
            dest = out_dir / case.name
            dest.mkdir()
            (dest / "argv.txt").write_text("\n".join(a.replace(str(tmp), "<TMP>") for a in argv) + "\n")
            (dest / "stdout.txt").write_bytes(r.stdout)
            (dest / "stderr.txt").write_bytes(r.stderr)
            (dest / "exit_code.txt").write_text(f"{r.returncode}\n")
            for f in sorted(p for p in (tmp / "out").rglob("*") if p.is_file()):
                rel = f.relative_to(tmp / "out")
                target = dest / "files" / rel
                target.parent.mkdir(parents=True, exist_ok=True)
                if f.suffix in BINARY:
                    target.with_name(target.name + ".present").write_text(f"{f.suffix} file written\n")
                else:
                    shutil.copyfile(f, target)
            print(f"{case.name}: exit {r.returncode} ({time.monotonic() - t0:.1f} s)", file=sys.stderr, flush=True)
    finally:
        shutil.rmtree(tmp_root, ignore_errors=True)
    print(f"recorded into {out_dir} in {time.monotonic() - start:.0f} s", file=sys.stderr)
    return 0


# ----------------------------------------------------------------------------- compare

_NUM = r"-?\d+(?:\.\d+)?(?:[eE][-+]?\d+)?"
_JSON_TIME = re.compile(r'("(?:seconds|exact_seconds)"\s*:\s*)' + _NUM)
_JSON_STAGES = re.compile(r'"stage_seconds"\s*:\s*\{[^{}]*\}')
_MEMORY = re.compile(_NUM + r"(\s*MB)")
_SECONDS = re.compile(_NUM + r"(\s*s\b)")
_PROGRESS = re.compile(r"^\s*searching \(")
_BAR = re.compile(r"^(\s*\S+\s+)\[[#.]+\] \d+/\d+")
_TIMED = re.compile(r"^\s*(stages\b|time:|sweep .*: \d+ cells x \d+ episodes in )")


def mask(text: str, tmp: str) -> str:
    """``text`` with run-to-run noise replaced by placeholders (see the module docstring)."""
    if tmp:
        text = text.replace(tmp, "<TMP>")
    text = _JSON_TIME.sub(r"\1<t>", text)
    text = _JSON_STAGES.sub(lambda m: re.sub(r"(:\s*)" + _NUM, r"\1<t>", m.group(0)), text)
    text = _MEMORY.sub(r"<mem>\1", text)
    lines: list[str] = []
    bar_run = 0  # how many lines of the current run of one progress bar's lines are kept
    for line in text.split("\n"):
        if _PROGRESS.match(line):
            continue
        bar = _BAR.match(line)
        if bar and lines and bar_run and lines[-1].startswith(bar.group(1)) and _BAR.match(lines[-1]):
            if bar_run == 2:
                lines[-1] = line  # a run of one bar's lines: its first and its last are kept
            else:
                lines.append(line)
                bar_run = 2
            continue
        bar_run = 1 if bar else 0
        if _TIMED.match(line):
            line = _SECONDS.sub(r"<t>\1", line)
        lines.append(line)
    return "\n".join(lines)


def load_record(d: Path) -> tuple[dict[str, bytes], str]:
    """All files of a record by their path relative to it, and its temporary folder."""
    meta = json.loads((d / "meta.json").read_text())
    files = {str(p.relative_to(d)): p.read_bytes() for p in sorted(d.rglob("*")) if p.is_file()}
    files.pop("meta.json")
    return files, meta.get("tmp", "")


def compare(a_dir: Path, b_dir: Path, lines: int = 40, expected: tuple[str, ...] = ()) -> int:
    """Print what differs between two records; 1 if anything does, else 0.
    Cases whose name starts with one of ``expected`` are compared and shown
    but do not count (e.g. ``help-``: a change that adds flags changes the
    help texts, and only those)."""
    a, a_tmp = load_record(a_dir)
    b, b_tmp = load_record(b_dir)
    differ: list[str] = []
    for path in sorted(set(a) | set(b)):
        if path.startswith(expected) and expected:
            ta = mask(a.get(path, b"").decode("utf-8", "replace"), a_tmp)
            tb = mask(b.get(path, b"").decode("utf-8", "replace"), b_tmp)
            if ta != tb:
                print(f"== {path}: differs (expected)")
            continue
        if path not in a or path not in b:
            differ.append(path)
            print(f"== {path}: only in {a_dir if path in a else b_dir}")
            continue
        ta = mask(a[path].decode("utf-8", "replace"), a_tmp)
        tb = mask(b[path].decode("utf-8", "replace"), b_tmp)
        if ta != tb:
            differ.append(path)
            diff = list(difflib.unified_diff(ta.splitlines(), tb.splitlines(), f"{a_dir}/{path}",
                                             f"{b_dir}/{path}", lineterm=""))
            print(f"== {path}: differs")
            print("\n".join(diff[:lines]) + ("\n..." if len(diff) > lines else ""))
    cases_a = {p.split("/")[0] for p in a}
    print(f"{len(differ)} file(s) differ in {len({p.split('/')[0] for p in differ})} case(s); "
          f"{len(cases_a)} cases in {a_dir}, {len({p.split('/')[0] for p in b})} in {b_dir}")
    return 1 if differ else 0


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    sub = ap.add_subparsers(dest="command", required=True)
    r = sub.add_parser("record", help="run every case and keep its outputs in OUT_DIR")
    r.add_argument("out_dir", type=Path)
    r.add_argument("--repo", type=Path, default=ROOT, help="the checkout to run (default: this script's)")
    r.add_argument("--entry", default=ENTRY, help=f"the command module run with -m (default {ENTRY})")
    r.add_argument("--only", metavar="TEXT", help="only the cases whose name contains TEXT")
    c = sub.add_parser("compare", help="print the cases whose masked outputs differ; exit 1 if any")
    c.add_argument("a_dir", type=Path)
    c.add_argument("b_dir", type=Path)
    c.add_argument("--lines", type=int, default=40, help="diff lines shown per file (default 40)")
    c.add_argument("--expect", action="append", default=[], metavar="PREFIX",
                   help="cases whose name starts with PREFIX may differ (shown, not counted); repeatable")
    sub.add_parser("list", help="print the cases")
    args = ap.parse_args(argv)
    if args.command == "record":
        return record(args.out_dir.resolve(), args.repo.resolve(), args.entry, args.only)
    if args.command == "compare":
        return compare(args.a_dir, args.b_dir, args.lines, tuple(args.expect))
    for case in cases():
        print(case.name, " ".join(case.args))
    return 0


if __name__ == "__main__":
    sys.exit(main())
