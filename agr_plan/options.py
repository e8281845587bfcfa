"""Option declarations: each option's name, type, default, help and check,
written once.

An options dataclass (``SolveOptions``, ``EvalOptions``, ...) declares its
fields with :func:`option`; a registry entry (a target model, a recognition
method) declares its parameters as :class:`Declaration` objects.  Everything
else reads these declarations instead of repeating them:

* :func:`check_declared` runs every field's type and value check and raises
  :class:`~agr_plan.errors.OptionError` naming the *parameter*
  (``horizon``), never a flag;
* the command layer (:mod:`agr_plan.commands`) generates one flag per
  declared field (``horizon`` -> ``--horizon``) with its type, default,
  choices and help, so the flags of every command that takes the same
  options cannot drift apart;
* sweep configurations check each value with the declaration of the option
  it stands for.

A check is a callable ``check(parameter, value)`` that raises
:class:`OptionError` naming ``parameter``; :func:`check_finite` is the one
numeric check the declarations build on.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from typing import Any, Callable, Iterable, Mapping, Sequence

from agr_plan.errors import OptionError

#: ``check(parameter, value)``: raise :class:`OptionError` naming ``parameter``
Check = Callable[[str, Any], None]

_METADATA_KEY = "agr_plan.declaration"


def check_finite(parameter: str, value: object, *, positive: bool = False, minimum: float | None = None,
                 maximum: float | None = None, integer: bool = False) -> None:
    """Raise :class:`OptionError` naming ``parameter`` unless ``value`` is a
    finite number (an integer if ``integer``) within the given bounds."""
    kind = "an integer" if integer else "a finite number"
    ok_type = (isinstance(value, int) if integer else isinstance(value, (int, float))) and not isinstance(value, bool)
    if not ok_type or (not integer and not math.isfinite(value)):  # type: ignore[arg-type]
        raise OptionError(f"must be {kind}, got {value!r}", parameter=parameter)
    if positive and not value > 0:  # type: ignore[operator]
        raise OptionError(f"must be positive, got {value}", parameter=parameter)
    if minimum is not None and value < minimum:  # type: ignore[operator]
        raise OptionError(f"must be at least {minimum:g}, got {value}", parameter=parameter)
    if maximum is not None and value > maximum:  # type: ignore[operator]
        raise OptionError(f"must be at most {maximum:g}, got {value}", parameter=parameter)


def number(*, positive: bool = False, minimum: float | None = None, maximum: float | None = None,
           integer: bool = False) -> Check:
    """The check of :func:`check_finite` with these bounds."""
    def check(parameter: str, value: object) -> None:
        check_finite(parameter, value, positive=positive, minimum=minimum, maximum=maximum, integer=integer)
    return check


def one_of(names: Callable[[], Iterable[str]]) -> Check:
    """A check that the value is one of ``names()`` (read when checking, so
    that a registry extended at run time is seen)."""
    def check(parameter: str, value: object) -> None:
        known = tuple(names())
        if value not in known:
            raise OptionError(f"must be one of {', '.join(known)}, got {value!r}", parameter=parameter)
    return check


@dataclass(frozen=True, slots=True, kw_only=True)
class Declaration:
    """One option or parameter.

    ``kind`` is the value's type as the command line reads it (``int``,
    ``float``, ``str``, ``bool``; ``dict`` for a mapping of named values
    such as a target model's parameters); ``default`` its value when not
    given (``None``: unset, which every check accepts); ``check`` raises
    :class:`OptionError` on a bad value; ``choices`` lists the allowed
    values (a function, so that it reads a registry when asked); ``flag``
    overrides the command line's spelling (default ``--`` + the name with
    ``-`` for ``_``); ``metavar`` is the placeholder in ``--help``."""

    name: str
    kind: type
    default: Any = None
    help: str = ""
    check: Check | None = None
    choices: Callable[[], Sequence[str]] | None = None
    flag: str | None = None
    metavar: str | None = None

    @property
    def flag_name(self) -> str:
        """The command line's flag for this option (``--max-memory``)."""
        return self.flag or "--" + self.name.replace("_", "-")

    def validate(self, value: object) -> None:
        """Raise :class:`OptionError` naming this option unless ``value``
        is allowed (``None`` always is: the option is unset)."""
        if value is None:
            return
        if self.choices is not None:
            one_of(self.choices)(self.name, value)
        if self.check is not None:
            self.check(self.name, value)
        elif self.kind in (int, float) and self.choices is None:
            check_finite(self.name, value, integer=self.kind is int)


class Frozen(Mapping[str, Any]):
    """An immutable, hashable mapping: a mapping-valued option (a target
    model's parameters) inside a frozen options object."""

    __slots__ = ("_items",)

    def __init__(self, data: Mapping[str, Any] | Iterable[tuple[str, Any]] = ()) -> None:
        self._items = dict(data)

    def __getitem__(self, key: str) -> Any:
        return self._items[key]

    def __iter__(self):
        return iter(self._items)

    def __len__(self) -> int:
        return len(self._items)

    def __hash__(self) -> int:
        return hash(tuple(sorted(self._items.items(), key=lambda kv: kv[0])))

    def __repr__(self) -> str:
        return repr(self._items)

    def __getstate__(self) -> dict:
        return self._items

    def __setstate__(self, state: dict) -> None:
        self._items = dict(state)


def frozen_mappings(options: Any) -> None:
    """Replace every mapping-valued declared field of the frozen
    ``options`` by a :class:`Frozen` copy (call from ``__post_init__``)."""
    for d in declarations(options):
        value = getattr(options, d.name)
        if d.kind is dict and isinstance(value, Mapping) and not isinstance(value, Frozen):
            object.__setattr__(options, d.name, Frozen(value))


def option(default: Any = None, *, kind: type, help: str, check: Check | None = None,
           choices: Callable[[], Sequence[str]] | None = None, flag: str | None = None,
           metavar: str | None = None) -> Any:
    """A dataclass field declared as an option (see :class:`Declaration`;
    the field's name is the option's name).  A mutable default (a mapping)
    is an immutable :class:`Frozen` copy."""
    meta = {_METADATA_KEY: dict(kind=kind, default=default, help=help, check=check, choices=choices, flag=flag,
                                metavar=metavar)}
    if isinstance(default, Mapping):
        frozen = Frozen(default)
        return dataclasses.field(default_factory=lambda: frozen, metadata=meta)
    return dataclasses.field(default=default, metadata=meta)


def declarations(cls_or_instance: Any) -> tuple[Declaration, ...]:
    """The declared options of an options dataclass, in field order."""
    return tuple(Declaration(name=f.name, **f.metadata[_METADATA_KEY])
                 for f in dataclasses.fields(cls_or_instance) if _METADATA_KEY in f.metadata)


def declaration(cls_or_instance: Any, name: str) -> Declaration:
    """The declaration of the option ``name`` (KeyError if it has none)."""
    for d in declarations(cls_or_instance):
        if d.name == name:
            return d
    raise KeyError(name)


def check_declared(options: Any) -> None:
    """Run every declared field's check on ``options``, in field order;
    the first bad value raises :class:`OptionError` naming its field."""
    for d in declarations(options):
        d.validate(getattr(options, d.name))


def check_parameters(owner: str, declared: Mapping[str, Declaration], values: Mapping[str, object]) -> dict:
    """``values`` checked against the ``declared`` parameters of ``owner``
    (a target model, a method) and completed with their defaults.

    An unknown name, a missing one (declared without a default) or a bad
    value raises :class:`OptionError` naming the parameter and the
    parameters ``owner`` has."""
    if not isinstance(values, Mapping):
        raise OptionError(f"must be a mapping of parameter names to values, got {type(values).__name__}",
                          parameter="target_parameters")
    known = ", ".join(sorted(declared)) or "none"
    for name in values:
        if name not in declared:
            raise OptionError(f"is not a parameter of {owner} (its parameters: {known})", parameter=str(name))
    out: dict[str, object] = {}
    for name, d in declared.items():
        value = values.get(name, d.default)
        if value is None:
            raise OptionError(f"is required by {owner} (its parameters: {known})", parameter=name)
        if d.kind is float and isinstance(value, int) and not isinstance(value, bool):
            value = float(value)
        if d.kind in (int, float) and not (isinstance(value, (int, float)) and not isinstance(value, bool)):
            raise OptionError(f"of {owner} must be a number, got {value!r} (its parameters: {known})",
                              parameter=name)
        d.validate(value)
        out[name] = value
    return out
