"""docs/tutorial.md runs as written (issue #28, item 4): in an empty
folder, every file block (```pddl file=PATH, ```toml file=PATH, ...) is
written, and every ``$ command`` of a ```console block runs in order; its
output must be the output the page shows under it.

The comparison is exact but for two things that differ from run to run
and mean nothing to a reader: durations (``0.013 s``, normalised to
``<s> s``) and the progress bars on stderr (redrawn in place on a
terminal, a line now and then in a log).  ``$ echo $?`` shows the exit
code of the command before it; ``agr-plan`` runs as ``python -m
agr_plan``, ``python`` as this interpreter."""

from __future__ import annotations

import os
import re
import shlex
import subprocess
import sys
from dataclasses import dataclass
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
TUTORIAL = ROOT / "docs" / "tutorial.md"

FENCE = re.compile(r"^```(\w+)(?:[ \t]+file=(\S+))?[ \t]*\n(.*?)^```[ \t]*$", re.MULTILINE | re.DOTALL)
SECONDS = re.compile(r"\b\d+(?:\.\d+)? s\b")
PROGRESS = re.compile(r"^\s*\S+(?: \S+)?\s+\[[#.]+\] \d+/\d+")


@dataclass(frozen=True)
class Step:
    kind: str  # "file" or "command"
    text: str  # the file's content, or the command line
    path: str = ""  # the file's path
    expected: str = ""  # the command's output as shown


def steps(page: str) -> list[Step]:
    """The page's file blocks and commands, in the page's order."""
    out: list[Step] = []
    for lang, path, body in FENCE.findall(page):
        if path:
            out.append(Step("file", body, path))
        elif lang == "console":
            for chunk in re.split(r"^\$ ", body, flags=re.MULTILINE)[1:]:
                command, _, shown = chunk.partition("\n")
                out.append(Step("command", command, expected=shown))
    return out


def normalise(text: str) -> str:
    lines = [SECONDS.sub("<s> s", ln.rstrip()) for ln in text.splitlines() if not PROGRESS.match(ln)]
    return "\n".join(lines).strip("\n")


def run(command: str, cwd: Path) -> subprocess.CompletedProcess:
    argv = shlex.split(command)
    if argv[0] == "agr-plan":
        argv = [sys.executable, "-m", "agr_plan", *argv[1:]]
    elif argv[0] == "python":
        argv = [sys.executable, *argv[1:]]
    else:
        raise AssertionError(f"the tutorial runs agr-plan and python only, not {argv[0]!r}")
    env = {**os.environ, "PYTHONUNBUFFERED": "1", "PYTHONHASHSEED": "0", "COLUMNS": "100"}
    return subprocess.run(argv, cwd=cwd, env=env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
                          timeout=300)


def test_the_tutorial_has_files_and_commands():
    found = steps(TUTORIAL.read_text(encoding="utf-8"))
    files = [s.path for s in found if s.kind == "file"]
    commands = [s.text.split()[:2] for s in found if s.kind == "command"]
    assert {"gallery/domain.pddl", "gallery/observer.pddl", "gallery/goals.txt"} <= set(files)
    # the path: check, solve (with a picture and the explorer), evaluate, Boltzmann, sweep
    for sub in ("check", "evaluate", "sweep"):
        assert ["agr-plan", sub] in commands, sub
    text = " ".join(s.text for s in found if s.kind == "command")
    assert "--tree" in text and ".html" in text and "--target-model boltzmann" in text


def test_the_tutorial_runs_as_written(tmp_path):
    """From an empty folder, every command prints what the page shows, and
    a command that exits non-zero is followed by ``$ echo $?`` showing its
    code, so that the reader knows."""
    found = steps(TUTORIAL.read_text(encoding="utf-8"))
    ran = 0
    for k, step in enumerate(found):
        if step.kind == "file":
            path = tmp_path / step.path
            path.parent.mkdir(parents=True, exist_ok=True)
            path.write_text(step.text, encoding="utf-8")
        elif step.text.strip() != "echo $?":
            done = run(step.text, tmp_path)
            ran += 1
            assert normalise(done.stdout) == normalise(step.expected), f"$ {step.text}"
            follows = found[k + 1] if k + 1 < len(found) else None
            if follows is not None and follows.kind == "command" and follows.text.strip() == "echo $?":
                assert normalise(follows.expected) == str(done.returncode), f"$ {step.text}"
            else:
                assert done.returncode == 0, f"$ {step.text} exits {done.returncode}; the page shows no echo $?"
    assert ran >= 8
