"""The exception hierarchy of agr-plan.

One root, :class:`AgrError`, and one subclass per pipeline stage (parse,
goals, ground, compile, search, export).  Input errors carry the file, line,
column and the offending construct and build their own one-line message, so
that the command layer (:mod:`agr_plan.commands`) -- the only place that maps errors to exit codes -- can print
``str(error)`` and exit without a traceback.
"""

from __future__ import annotations

import difflib
from collections.abc import Iterable
from dataclasses import dataclass


@dataclass(frozen=True, slots=True)
class Location:
    """A position in an input file (1-based line and column)."""

    file: str
    line: int = 0
    column: int = 0

    def __str__(self) -> str:
        if self.line and self.column:
            return f"{self.file}:{self.line}:{self.column}"
        if self.line:
            return f"{self.file}:{self.line}"
        return self.file


def did_you_mean(name: str, known: Iterable[str]) -> str:
    """``" (did you mean 'x'?)"`` or ``" (did you mean 'x' or 'y'?)"``: the
    known names closest to a misspelt ``name`` (difflib's ratio >= 0.6, at
    most three, closest first, then alphabetical), or ``""`` when none is
    close."""
    pool = sorted(set(known))
    close = difflib.get_close_matches(name, pool, n=3, cutoff=0.6)
    if not close:
        return ""
    quoted = [repr(c) for c in close]
    return f" (did you mean {', '.join(quoted[:-1]) + ' or ' if len(quoted) > 1 else ''}{quoted[-1]}?)"


class AgrError(Exception):
    """Root of every error agr-plan raises on purpose."""

    exit_code = 2

    def __init__(self, message: str, location: Location | None = None) -> None:
        self.message = message
        self.location = location
        super().__init__(f"{location}: {message}" if location else message)


class InputError(AgrError):
    """Bad input: a file the user gave cannot be used as it is."""


class PddlSyntaxError(InputError):
    """The text is not well-formed PDDL (parentheses, tokens, sections)."""


class PddlSemanticError(InputError):
    """Well-formed PDDL that names an unknown symbol, has a wrong arity, or
    uses a construct agr-plan does not support."""


class GoalsError(InputError):
    """A malformed goals (hyps.dat), prior or observation file."""


class OptionError(InputError):
    """An option value outside its domain (horizon, discount, gap, ...).

    ``parameter`` names the library parameter (``"horizon"``, ``"gap"``);
    the message is then ``"<parameter> <detail>"``, and the command layer -- which
    alone knows the flags -- rewrites it as ``"--<flag> <detail>"``."""

    def __init__(self, message: str, location: Location | None = None, *,
                 parameter: str | None = None) -> None:
        self.parameter = parameter
        self.detail = message
        super().__init__(f"{parameter} {message}" if parameter else message, location)


class GroundingError(AgrError):
    """The task cannot be grounded within the stated limits."""


class CompileError(AgrError):
    """The AGR model cannot be built (e.g. an observer precondition over a
    hidden fluent, a sensor over an observer-owned fluent)."""


class DegenerateModelError(CompileError):
    """The model is well-formed but degenerate: a goal that can never hold,
    a target that cannot leave its start, an observer without an applicable
    action -- solving it would silently answer a question nobody asked."""


class SearchError(AgrError):
    """The contingent search failed for a reason other than its budget."""


class ExportError(AgrError):
    """A POMDP export or external-solver bridge failed."""


class ToolError(ExportError):
    """An external program agr-plan runs (SARSOP's ``pomdpsol``) crashed,
    failed, hung past its limit or wrote what cannot be read: neither bad
    input nor a bug of agr-plan's (exit code 4).  The message says which,
    with the end of the program's output."""

    exit_code = 4


class BudgetError(AgrError):
    """A limit (``limit``: ``time-limit`` or ``max-memory``) ran out in a
    stage outside the search (``stage``: ``parse``, ``ground``,
    ``compile`` before it, ``export`` after it), ``seconds`` into the run
    (the search itself answers with the bounds it has instead).  The
    message says what ran out where; the text adds what that leaves: no
    file (an export), the grounded task's bounds (``lower``/``upper``, set
    by a stop while compiling), or no bound yet.  Not a bug: exit code 3."""

    exit_code = 3

    #: certified bounds on the optimal value known when it stopped (None:
    #: none yet; a stop while compiling has the grounded task's trivial
    #: ones, :func:`agr_plan.compile.trivial.trivial_bounds`)
    lower: float | None = None
    upper: float | None = None

    def __init__(self, limit: str, stage: str, seconds: float, message: str) -> None:
        self.limit = limit
        self.stage = stage
        self.seconds = seconds
        super().__init__(message)

    def __str__(self) -> str:
        said = super().__str__()
        if self.stage == "export":
            return f"{said}: no file was written"
        if self.upper is not None:
            low = "-inf" if self.lower is None else f"{self.lower:.4f}"
            return (f"{said}: no search bound exists yet; from the grounded task alone the value lies in "
                    f"[{low}, {self.upper:.4f}]")
        return f"{said}: no bound exists yet"


class ExecutionError(AgrError):
    """Running a plan online failed: an observation the belief rules out,
    an atom that names nothing in the task, or a step past the horizon."""
