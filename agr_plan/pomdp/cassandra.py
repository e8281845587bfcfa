"""Writer of Cassandra's ``.pomdp`` format, the one SARSOP's ``pomdpsol``
reads (spec: SARSOP's ``doc/POMDP/PomdpFileFormat.html``, after Tony
Cassandra's ``pomdp-solve``).

The file is a preamble (``discount``, ``values: reward``, name lists of
states, actions and observations), a dense ``start:`` distribution, then one
explicit line per non-zero entry, in index order::

    T: <action> : <state> : <next state> <probability>
    O: <action> : <next state> : <observation> <probability>
    R: <action> : * : * : * <default reward of the action>
    R: <action> : <state> : * : * <reward>

Rewards are written per ``(a, s)``, as the expected immediate reward
``R(a, s) = sum_s' T(s, a, s') R(s, a, s')`` (``FlatArrays.reward`` of
:mod:`~agr_plan.pomdp.arrays`): the AGR goal reward can depend on the next
state, but every value -- and SARSOP, which computes exactly this sum when
it loads a file -- depends on the rewards only through ``R(a, s)``, and
nothing here depends on the observation.  Per action, the most frequent
``R(a, s)`` (ties: ``0.0`` if it is among them, else the smallest) is
written first with state wildcards, unless it is ``0.0`` (the format's
default); then one line per state whose reward differs.  The order
matters: a later line overrides an earlier one, so the default must come
first.  So there are at most ``#actions + #(a, s) differing from their
default`` ``R:`` lines.  That is what makes the file fast to load: SARSOP's
``.pomdp`` loader appends each ``R:`` line to a linked list by walking it,
quadratic in their number.  One line per ``(s, a, s')`` where the reward
depends on ``s'``, as this writer once wrote them, made the time-indexed
bundled corridor with a Boltzmann target take SARSOP far longer and far
more memory to load than the file this form gives (the measurements:
README, "POMDP export").

Numbers are Python's shortest round-trip repr, written positionally with a
decimal point (the format asks for a digit on both sides of the point), so
a file reads back to the very same floats.  Nothing depends on hash
order: two runs -- with any ``PYTHONHASHSEED`` -- write the same bytes.
"""

from __future__ import annotations

import functools
from decimal import Decimal
from pathlib import Path
from typing import IO, Callable, Iterable, Iterator

import numpy as np

from agr_plan.errors import ExportError
from agr_plan.pomdp.flat import FlatPomdp, IndexMaps, valid_name, write_lines

#: words the format reserves; none may be used as a name
RESERVED = frozenset({"discount", "values", "states", "actions", "observations", "T", "O", "R", "uniform",
                      "identity", "reward", "cost", "start", "include", "exclude", "reset"})
#: lines of name lists and the start distribution are wrapped at this width
WIDTH = 100


def format_number(x: float) -> str:
    """``x`` as a decimal literal with a point: ``1.0``, ``0.05``,
    ``0.000001`` (never an exponent), that reads back to ``x`` exactly."""
    r = repr(float(x))
    if r in ("inf", "-inf", "nan"):
        raise ExportError(f"cannot write the number {r}")
    if "e" in r or "E" in r:
        r = format(Decimal(r), "f")
    return r if "." in r else r + ".0"


def wrap(words: Iterable[str], first: str, width: int = WIDTH) -> Iterator[str]:
    """Lines ``first word word ...`` no wider than ``width`` (at least one
    word a line); continuation lines are indented."""
    line = first
    empty = True
    for w in words:
        if not empty and len(line) + 1 + len(w) > width:
            yield line
            line, empty = "   ", True
        line += " " + w
        empty = False
    yield line


def check_names(pomdp: FlatPomdp) -> None:
    """Raise :class:`ExportError` unless every name is a valid, unreserved
    mnemonic, unique within its list."""
    for kind, names in (("state", pomdp.states), ("action", pomdp.actions), ("observation", pomdp.observations)):
        seen: set[str] = set()
        for n in names:
            if not valid_name(n) or n in RESERVED:
                raise ExportError(f"{kind} name {n!r} is not a valid POMDP mnemonic")
            if n in seen:
                raise ExportError(f"{kind} name {n!r} appears twice")
            seen.add(n)


def cassandra_lines(pomdp: FlatPomdp) -> Iterator[str]:
    """The lines of the ``.pomdp`` text of a checked model."""
    S, A, O = pomdp.states, pomdp.actions, pomdp.observations
    for c in pomdp.comments:
        yield f"# {c}"
    yield f"discount: {format_number(pomdp.discount)}"
    yield "values: reward"
    yield from wrap(S, "states:")
    yield from wrap(A, "actions:")
    yield from wrap(O, "observations:")
    dense = ["0.0"] * len(S)
    for s, p in pomdp.start:
        dense[s] = format_number(p)
    yield from wrap(dense, "start:")
    yield ""
    for a, rows in enumerate(pomdp.transitions):
        name = A[a]
        for s, row in enumerate(rows):
            head = f"T: {name} : {S[s]} : "
            for s2, p, _ in row:
                if p > 0.0:
                    yield f"{head}{S[s2]} {format_number(p)}"
    yield ""
    for a, rows in enumerate(pomdp.emissions):
        name = A[a]
        for s2, row in enumerate(rows):
            head = f"O: {name} : {S[s2]} : "
            for o, p in row:
                if p > 0.0:
                    yield f"{head}{O[o]} {format_number(p)}"
    yield ""
    yield from reward_lines(pomdp)


def default_rewards(reward: np.ndarray) -> np.ndarray:
    """Per row of ``reward`` (one row per action): its most frequent value;
    among equally frequent values ``0.0`` if it is one, else the smallest."""
    out = np.zeros(len(reward))
    for a, row in enumerate(reward):
        values, counts = np.unique(row, return_counts=True)  # sorted ascending
        top = values[counts == counts.max()]
        out[a] = 0.0 if (top == 0.0).any() else top[0]
    return out


def reward_lines(pomdp: FlatPomdp) -> Iterator[str]:
    """The ``R:`` lines: per action, the default expected reward with state
    wildcards (omitted when ``0.0``), then the states whose expected reward
    differs from it, in index order (see the module docstring)."""
    S, A = pomdp.states, pomdp.actions
    reward = pomdp.arrays().reward
    number = functools.lru_cache(maxsize=None)(format_number)  # few distinct rewards, many lines

    for a, default in enumerate(default_rewards(reward).tolist()):
        row = reward[a]
        if default != 0.0:
            yield f"R: {A[a]} : * : * : * {number(default)}"
        for s in np.flatnonzero(row != default).tolist():
            yield f"R: {A[a]} : {S[s]} : * : * {number(float(row[s]))}"


def write_cassandra(pomdp: FlatPomdp, out: str | Path | IO[str],
                    check: Callable[[str], None] | None = None) -> IndexMaps:
    """Write ``pomdp`` as a ``.pomdp`` file (a path or a text stream).

    Refuses (:class:`ExportError`) a model whose transition or observation
    rows or start belief do not sum to 1, or whose names are not valid
    mnemonics.  Returns the index maps the file uses.  ``check``: a stage
    limit, as for :func:`~agr_plan.pomdp.flat.write_lines`."""
    pomdp.check()
    check_names(pomdp)
    write_lines(cassandra_lines(pomdp), out, "utf-8", check)
    return pomdp.index_maps()
