"""How the command ends when it is cut short or its input is degenerate:
Ctrl-C and SIGTERM (one line, on its own line, exit 130 / 143), a closed
stdout (``| head``: quietly, exit 141), too-deep nesting (an input error,
exit 2), model-check errors (exit 2) and warnings (``agr-plan: warning:``)."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from agr_plan.commands import solve as solve_command
from agr_plan.commands import main
from agr_plan.generators.corridor import corridor_files

ROOT = Path(__file__).resolve().parents[1]
CORRIDOR = [str(ROOT / "domains/corridor/domain.pddl"), str(ROOT / "domains/corridor/observer.pddl"),
            "--goals", str(ROOT / "domains/corridor/goals.txt")]
COMMAND = [sys.executable, "-m", "agr_plan"]


def write(tmp_path: Path, files: dict[str, str]) -> list[str]:
    for name, text in files.items():
        (tmp_path / name).write_text(text)
    return [str(tmp_path / "domain.pddl"), str(tmp_path / "observer.pddl"), "--goals", str(tmp_path / "goals.txt")]


def children(pid: int) -> set[int]:
    """The live child processes of ``pid`` (Linux /proc; empty elsewhere)."""
    out: set[int] = set()
    for task in Path(f"/proc/{pid}/task").glob("*/children"):
        out |= {int(c) for c in task.read_text().split()}
    return out


def run_until_progress_then(sig: int, extra: tuple[str, ...] = (), seen: set | None = None) -> tuple[int, str]:
    """Start a search that takes minutes (the Boltzmann corridor at horizon
    30), wait for its progress line, send ``sig``; ``seen`` collects the
    command's child processes at that moment."""
    proc = subprocess.Popen(COMMAND + CORRIDOR + ["--target-model", "boltzmann", "--time-limit", "120", *extra],
                            cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    os.set_blocking(proc.stderr.fileno(), False)  # type: ignore[union-attr]
    err = b""
    deadline = time.monotonic() + 60
    while b"searching" not in err and time.monotonic() < deadline and proc.poll() is None:
        time.sleep(0.05)
        err += proc.stderr.read() or b""  # type: ignore[union-attr]
    if seen is not None:
        seen |= children(proc.pid)
    proc.send_signal(sig)
    _, rest = proc.communicate(timeout=60)
    return proc.returncode, (err + rest).decode()


@pytest.mark.slow
@pytest.mark.parametrize("sig,code,word", [(signal.SIGINT, 130, "interrupted"), (signal.SIGTERM, 143, "terminated")])
def test_a_signal_mid_search_ends_with_one_line_of_its_own(sig, code, word):
    rc, err = run_until_progress_then(sig)
    assert rc == code, err
    assert "searching (" in err and "Traceback" not in err
    # the progress line ('\r  searching: ...') is ended before the message
    assert err.endswith(f"MB\nagr-plan: {word}\n"), repr(err[-200:])


@pytest.mark.slow
@pytest.mark.skipif(not Path("/proc/self/task").exists(), reason="reads child processes from /proc")
@pytest.mark.parametrize("sig,code", [(signal.SIGINT, 130), (signal.SIGTERM, 143)])
def test_a_signal_ends_the_helper_processes_too(sig, code):
    helpers: set[int] = set()
    rc, err = run_until_progress_then(sig, ("--workers", "2"), helpers)
    assert rc == code and "Traceback" not in err, err
    assert helpers, "the search forked no helper"
    # ended with the command, not left to notice it later
    alive = _still_alive(helpers, 0.5)
    assert not alive, f"helpers outlived the command: {alive}"


@pytest.mark.slow
@pytest.mark.skipif(not Path("/proc/self/task").exists(), reason="reads child processes from /proc")
def test_helpers_do_not_outlive_a_killed_command():
    """SIGKILL leaves no clean-up to the command: each helper's watchdog
    notices that its parent is gone and ends it, even when the helper is
    blocked reading a message the parent died writing."""
    helpers: set[int] = set()
    rc, _ = run_until_progress_then(signal.SIGKILL, ("--workers", "2"), helpers)
    assert rc == -signal.SIGKILL and helpers
    alive = _still_alive(helpers, 10.0)
    assert not alive, f"helpers outlived the killed command: {alive}"


def _still_alive(pids: set[int], seconds: float) -> set[int]:
    """The processes of ``pids`` still running (not zombies) after waiting
    up to ``seconds`` for them to end."""
    deadline = time.monotonic() + seconds
    alive = set(pids)
    while alive and time.monotonic() < deadline:
        alive = {p for p in alive if Path(f"/proc/{p}").exists() and "Z" not in _state(p)}
        time.sleep(0.05)
    return alive


def _state(pid: int) -> str:
    try:
        return Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0]
    except (OSError, IndexError):
        return "Z"


def test_a_closed_stdout_exits_quietly():
    read_end, write_end = os.pipe()
    os.close(read_end)  # the reader is gone before the first line is printed, as after `| head` exits
    try:
        proc = subprocess.run(COMMAND + CORRIDOR, cwd=ROOT, stdout=write_end, stderr=subprocess.PIPE, timeout=120)
    finally:
        os.close(write_end)
    assert proc.returncode == 141 and proc.stderr == b""


def test_a_broken_pipe_that_is_not_stdout_is_still_a_bug(monkeypatch, capsys):
    def broken(args, names):
        raise BrokenPipeError(32, "Broken pipe")  # e.g. a worker's pipe; stdout (captured here) is fine
    monkeypatch.setattr(solve_command, "run", broken)
    assert main(CORRIDOR) == 1
    assert "internal error: BrokenPipeError" in capsys.readouterr().err


def test_interrupted_is_not_glued_to_the_progress_line(monkeypatch, capsys):
    def interrupted(args, names):
        print("\r  searching: 512 nodes expanded", end="", file=sys.stderr, flush=True)
        raise KeyboardInterrupt
    monkeypatch.setattr(solve_command, "run", interrupted)
    before = signal.getsignal(signal.SIGTERM)
    assert main(CORRIDOR) == 130
    assert capsys.readouterr().err == "\r  searching: 512 nodes expanded\nagr-plan: interrupted\n"
    assert signal.getsignal(signal.SIGTERM) is before  # main() puts the previous handler back


def test_too_deep_nesting_is_an_input_error(tmp_path, capsys):
    files = corridor_files(2)
    cond = "(at ?from)"
    for _ in range(500):
        cond = f"(and {cond})"
    files["domain.pddl"] = files["domain.pddl"].replace("(and (at ?from) (adj ?from ?to))",
                                                        f"(and {cond} (adj ?from ?to))")
    argv = write(tmp_path, files)
    assert main(argv) == 2
    err = capsys.readouterr().err
    line = files["domain.pddl"][:files["domain.pddl"].index(cond)].count("\n") + 1
    assert err.startswith(f"agr-plan: error: {tmp_path / 'domain.pddl'}:{line}:") and err.count("\n") == 1
    assert "nesting too deep" in err and "'(and ...'" in err and "recursion" not in err


def test_a_degenerate_model_is_refused_before_solving(tmp_path, capsys):
    files = corridor_files(2)
    files["domain.pddl"] = files["domain.pddl"].replace("(:init (at p0)", "(:init")
    argv = write(tmp_path, files)
    assert main(argv) == 2
    out = capsys.readouterr()
    assert out.out == "" and out.err.count("\n") == 1
    assert out.err.startswith(f"agr-plan: error: {tmp_path / 'domain.pddl'}:")
    assert "the target cannot move from its start" in out.err


def test_model_warnings_are_printed_and_the_plan_is_solved(tmp_path, capsys):
    files = corridor_files(2)
    files["goals.txt"] += "(at p0)\n"
    argv = write(tmp_path, files)
    assert main(argv + ["--horizon", "5"]) == 0
    out = capsys.readouterr()
    line = files["goals.txt"].splitlines().index("(at p0)") + 1
    assert f"agr-plan: warning: {tmp_path / 'goals.txt'}:{line}:1: goal (at p0) already holds" in out.err
    assert "value" in out.out and "(exact)" in out.out


def test_model_warnings_are_in_the_json_too(tmp_path, capsys):
    import json
    files = corridor_files(2)
    files["goals.txt"] += "(at p0)\n"
    argv = write(tmp_path, files)
    assert main(argv + ["--horizon", "5", "--json"]) == 0
    out = capsys.readouterr()
    warnings = json.loads(out.out)["warnings"]
    assert len(warnings) == 1 and "goal (at p0) already holds" in warnings[0]
    assert f"agr-plan: warning: {warnings[0]}" in out.err


def test_a_stdout_closed_from_the_start_is_an_error():
    # `agr-plan ... >&-`: the output would go nowhere, so say so and exit non-zero (a pipe closed later is 141)
    proc = subprocess.run(["sh", "-c", " ".join([sys.executable, "-m", "agr_plan", *CORRIDOR]) + " >&-"], cwd=ROOT,
                          stderr=subprocess.PIPE, text=True, timeout=120)
    assert proc.returncode == 2
    assert proc.stderr.strip().splitlines() == ["agr-plan: error: stdout is closed: there is nowhere to write the output"]
