"""The exit codes of ``agr-plan``, defined once: the command layer returns
them, ``--help`` and the README show this table."""

from __future__ import annotations

OK = 0
INTERNAL = 1
INPUT = 2
BUDGET = 3
TOOL = 4
#: check found warnings only: not a clean answer, not bad input (the budget's code, as its row says)
WARNINGS = BUDGET
#: 128 + the signal's number, as a shell reports a process killed by it
INTERRUPTED = 130
BROKEN_PIPE = 141
TERMINATED = 143

#: (code, meaning), in the order shown
TABLE: tuple[tuple[int, str], ...] = (
    (OK, "solved (the value is exact, or within the requested --gap)"),
    (INTERNAL, "internal error (a bug: please report it)"),
    (INPUT, "bad input or option (one line on stderr: file:line:col: message)"),
    (BUDGET, "stopped by a budget (--max-nodes, --time-limit, --max-memory): the bounds reached so far are printed; "
             "check: warnings only"),
    (TOOL, "an external program (SARSOP's pomdpsol) crashed, failed, hung past its limit or wrote what cannot be "
           "read: the message says which, with the end of its output"),
    (INTERRUPTED, "interrupted (Ctrl-C / SIGINT)"),
    (BROKEN_PIPE, "stdout was closed by its reader (agr-plan ... | head)"),
    (TERMINATED, "terminated (SIGTERM)"),
)


def table_text() -> str:
    """The table as ``--help`` shows it."""
    return "exit codes:\n" + "\n".join(f"  {code:>3}  {meaning}" for code, meaning in TABLE)
