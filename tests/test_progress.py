"""Progress lines: redrawn in place on a terminal, a line of their own
every few seconds anywhere else (a log file, a pipe)."""

from __future__ import annotations

import io
from pathlib import Path

from agr_plan.commands import main
from agr_plan.progress import ProgressLine, is_terminal

ROOT = Path(__file__).resolve().parents[1]
CORRIDOR = [str(ROOT / "domains/corridor/domain.pddl"), str(ROOT / "domains/corridor/observer.pddl"),
            "--goals", str(ROOT / "domains/corridor/goals.txt")]


class Clock:
    def __init__(self) -> None:
        self.now = 0.0

    def __call__(self) -> float:
        return self.now


class Terminal(io.StringIO):
    def isatty(self) -> bool:
        return True


def test_a_terminal_gets_one_line_redrawn_and_blanked():
    out = Terminal()
    line = ProgressLine(out)
    assert line.live
    line.show("searching: 1000 nodes")
    line.show("done: 7")
    line.close()
    # the shorter text blanks what the longer one left, and the line is ended
    assert out.getvalue() == "\rsearching: 1000 nodes" + "\r" + "done: 7".ljust(21) + "\n"


def test_a_log_gets_a_line_every_few_seconds_and_the_last_state():
    out, clock = io.StringIO(), Clock()
    line = ProgressLine(out, log_every=10.0, clock=clock)
    assert not line.live
    for k, t in enumerate((0.0, 1.0, 9.9, 10.0, 12.0, 15.0)):
        clock.now = t
        line.show(f"step {k}")
    line.close()
    # at 0 and 10 s, then what was shown last (at 15 s) when closed
    assert out.getvalue() == "step 0\nstep 3\nstep 5\n"
    line.close()  # nothing more to say
    assert out.getvalue() == "step 0\nstep 3\nstep 5\n"


def test_a_log_closed_right_after_a_line_adds_nothing():
    out, clock = io.StringIO(), Clock()
    line = ProgressLine(out, clock=clock)
    line.show("only")
    line.close()
    assert out.getvalue() == "only\n"


def test_streams_without_a_terminal_are_not_terminals():
    closed = io.StringIO()
    closed.close()
    assert not is_terminal(io.StringIO()) and not is_terminal(closed) and not is_terminal(object())
    assert is_terminal(Terminal())


def test_search_progress_in_a_log_has_whole_lines(capsys):
    # a budgeted Boltzmann search reports about once a second; captured
    # stderr is no terminal, so each report is a line of its own
    assert main(CORRIDOR + ["--target-model", "boltzmann", "--time-limit", "2.5"]) == 3
    err = capsys.readouterr().err
    assert "\r" not in err
    lines = [ln for ln in err.splitlines() if "searching (anytime)" in ln]
    assert lines and all(ln.endswith(" MB") for ln in lines), err
