"""A small S-expression reader that keeps source positions.

PDDL is read in two passes: this module turns text into nested
:class:`SList` / :class:`Symbol` nodes, each knowing its file, line and
column; ``parser.py`` then interprets them.  Names are case-insensitive in
PDDL and are lower-cased here, once.  Comments run from ``;`` to the end of
the line.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Union

from agr_plan.errors import Location, PddlSyntaxError


@dataclass(frozen=True, slots=True)
class Symbol:
    """An atom of the S-expression: a name, variable, number or keyword."""

    text: str
    loc: Location

    @property
    def is_variable(self) -> bool:
        return self.text.startswith("?")

    @property
    def is_keyword(self) -> bool:
        return self.text.startswith(":")


@dataclass(frozen=True, slots=True)
class SList:
    """A parenthesised list; ``loc`` is the position of its ``(``."""

    items: tuple["Node", ...]
    loc: Location
    end: Location

    def __len__(self) -> int:
        return len(self.items)

    def head(self) -> str | None:
        """The lower-cased first symbol, or None for ``()`` or ``((...``."""
        if self.items and isinstance(self.items[0], Symbol):
            return self.items[0].text
        return None


Node = Union[Symbol, SList]


def read_sexprs(text: str, filename: str) -> list[SList]:
    """Read every top-level list of ``text``.

    Raises :class:`PddlSyntaxError` naming the position of an unclosed ``(``,
    a stray ``)`` or a top-level token outside any list.
    """
    stack: list[tuple[Location, list[Node]]] = []
    top: list[SList] = []
    line, col = 1, 1
    i, n = 0, len(text)
    while i < n:
        c = text[i]
        if c == "\n":
            line, col = line + 1, 1
            i += 1
            continue
        if c in " \t\r\f\v":
            i += 1
            col += 1
            continue
        if c == ";":
            while i < n and text[i] != "\n":
                i += 1
            continue
        here = Location(filename, line, col)
        if c == "(":
            stack.append((here, []))
            i += 1
            col += 1
            continue
        if c == ")":
            if not stack:
                raise PddlSyntaxError("unbalanced ')': no '(' is open here", here)
            start, items = stack.pop()
            node = SList(tuple(items), start, here)
            if stack:
                stack[-1][1].append(node)
            else:
                top.append(node)
            i += 1
            col += 1
            continue
        j = i
        while j < n and text[j] not in " \t\r\n\f\v();":
            j += 1
        token = text[i:j]
        if not stack:
            raise PddlSyntaxError(f"unexpected token {token!r} outside any '(...)'", here)
        stack[-1][1].append(Symbol(token.lower(), here))
        col += j - i
        i = j
    if stack:
        start, _ = stack[-1]
        raise PddlSyntaxError(
            f"missing ')': the '(' opened here is never closed ({len(stack)} open at end of file)",
            start,
        )
    return top
