"""The one registry type: specs by name, built-in ones first, extended from
the user's code.

Target models, variants, recognition methods, generators and solvers are
each a :class:`Registry`: a ``dict`` from name to spec (so it iterates in
registration order and ``in``, ``[]`` and ``.values()`` work as on any
dict) that knows what it holds and which parameter names it, for its
errors.  Lookups of unknown names, bad or taken names and removing a
built-in are :class:`~agr_plan.errors.OptionError` naming that parameter.
"""

from __future__ import annotations

import re
from typing import Iterable, TypeVar

from agr_plan.errors import OptionError

T = TypeVar("T")

#: a registered name: letters, digits, ``_`` and ``-``, not starting with a digit or ``-``
NAME = re.compile(r"[A-Za-z_][A-Za-z0-9_-]*\Z")


class Registry(dict[str, T]):
    """Specs by name.  ``what`` is what one entry is called in messages
    (``"model"``), ``parameter`` the option that names an entry
    (``"target_model"``); the ``entries`` given at construction are the
    built-ins, which cannot be replaced or removed."""

    def __init__(self, what: str, parameter: str, entries: Iterable[T] = ()) -> None:
        super().__init__((e.name, e) for e in entries)  # type: ignore[attr-defined]
        self.what = what
        self.parameter = parameter
        self.builtins = frozenset(self)

    def copy(self) -> "Registry[T]":
        """A registry with the same entries, built-ins and messages."""
        other: Registry[T] = Registry(self.what, self.parameter)
        other.update(self)
        other.builtins = self.builtins
        return other

    def names(self) -> tuple[str, ...]:
        """The registered names, in registration order."""
        return tuple(self)

    def spec(self, name: str) -> T:
        """The entry ``name``; an unknown one is an :class:`OptionError`
        listing the known names."""
        spec = self.get(name) if isinstance(name, str) else None
        if spec is None:
            raise OptionError(f"must be one of {', '.join(self)}, got {name!r}", parameter=self.parameter)
        return spec

    def check_name(self, name: object, *, replace: bool = False) -> str:
        """``name`` if an entry may be registered under it: a well-formed
        name, not taken (or ``replace``, and not a built-in)."""
        if not isinstance(name, str) or not NAME.match(name):
            raise OptionError(f"must be a name of letters, digits, '_' and '-' (not starting with a digit or '-'), "
                              f"got {name!r}", parameter=self.parameter)
        if name in self and (not replace or name in self.builtins):
            why = f"a built-in {self.what}" if name in self.builtins else "pass replace=True to replace it"
            raise OptionError(f"{name!r} is already registered ({why})", parameter=self.parameter)
        return name

    def add(self, spec: T, *, replace: bool = False) -> T:
        """Register ``spec`` under its name (:meth:`check_name`)."""
        self[self.check_name(spec.name, replace=replace)] = spec  # type: ignore[attr-defined]
        return spec

    def remove(self, name: str) -> None:
        """Remove the user entry ``name``; a built-in or an unknown name is refused."""
        if name in self.builtins:
            raise OptionError(f"{name!r} is a built-in {self.what} and cannot be unregistered",
                              parameter=self.parameter)
        self.spec(name)
        del self[name]
