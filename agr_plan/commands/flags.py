"""Flags generated from the option declarations, and the way back.

:func:`add_declared` gives an argparse parser one flag per declared field
of an options class (:mod:`agr_plan.options`): its spelling, kind, default,
choices and help come from the declaration, so every command that takes
:class:`~agr_plan.application.SolveOptions` has the same flags.
:func:`declared_from` builds the options from the parsed flags.

The target model's parameters are one repeatable flag, ``--target-param
NAME=VALUE``; each parameter of a built-in model also gets the flag
``--NAME`` as its alias (the Boltzmann model's ``--beta B``), unless a flag
of that spelling exists already.

:func:`error_text` turns a library error, which names *parameters*
(``horizon``, or `` `max_nodes` `` in backticks), into the line the user
reads, which names the *flags* (``--horizon``, ``--max-nodes``).
"""

from __future__ import annotations

import argparse
import re
from typing import Any, Iterable, Mapping

from agr_plan.compile.target_models import TARGET_MODELS
from agr_plan.errors import AgrError, OptionError
from agr_plan.options import Declaration, declarations

#: the dest of ``--target-param`` and of the parameters' alias flags
PARAMS_DEST = "target_parameters"


class Parser(argparse.ArgumentParser):
    """argparse that raises instead of exiting, so errors stay one line."""

    def error(self, message: str) -> None:  # type: ignore[override]
        raise OptionError(f"{self.prog}: {message}")


def target_parameter_declarations() -> dict[str, Declaration]:
    """Every parameter of a registered target model (first declaration of
    each name wins, in registry order)."""
    out: dict[str, Declaration] = {}
    for spec in TARGET_MODELS.values():
        for name, d in spec.parameters.items():
            out.setdefault(name, d)
    return out


def alias_declarations() -> dict[str, Declaration]:
    """The parameters of the built-in target models, each of which has a
    flag of its own as the alias of ``--target-param NAME=VALUE`` (a user
    model's parameters are set with ``--target-param`` alone, so that no
    name of theirs can collide with another flag)."""
    out: dict[str, Declaration] = {}
    for spec in TARGET_MODELS.values():
        if spec.name in TARGET_MODELS.builtins:
            for name, d in spec.parameters.items():
                out.setdefault(name, d)
    return out


def _owners(name: str) -> str:
    return " or ".join(m.name for m in TARGET_MODELS.values() if name in m.parameters)


def add_declared(parser: argparse.ArgumentParser | Any, options_class: type, *, skip: Iterable[str] = (),
                 flags: Mapping[str, str] | None = None, dests: Mapping[str, str] | None = None) -> None:
    """A flag per declared field of ``options_class`` on ``parser`` (or an
    argument group).  ``skip``: fields the command does not offer;
    ``flags``: another spelling of a field's flag in this command;
    ``dests``: another destination (when two options classes of one command
    share a field name)."""
    skip, flags, dests = set(skip), dict(flags or {}), dict(dests or {})
    for d in declarations(options_class):
        if d.name in skip:
            continue
        flag = flags.get(d.name, d.flag_name)
        dest = dests.get(d.name, d.name)
        if d.kind is dict:
            parser.add_argument(flag, dest=dest, action="append", default=None, metavar=d.metavar, help=d.help)
            taken = {s for a in parser._actions for s in a.option_strings}  # noqa: SLF001 - a group shares them
            for name, p in alias_declarations().items():
                alias = "--" + name.replace("_", "-")
                if alias in taken:
                    continue
                default = f"default {p.default:g}; " if isinstance(p.default, (int, float)) else ""
                parser.add_argument(alias, dest=f"{dest}:{name}", type=p.kind if p.kind in (int, float) else str,
                                    metavar=p.metavar or name.upper()[:1],
                                    help=f"{p.help or name} ({default}{flag} {name}=VALUE; only with "
                                         f"--target-model {_owners(name)})")
        elif d.kind is bool:
            parser.add_argument(flag, dest=dest, action="store_true", help=d.help)
        elif d.kind is tuple:
            parser.add_argument(flag, dest=dest, default=",".join(d.default), metavar=d.metavar, help=d.help)
        else:
            choices = tuple(d.choices()) if d.choices is not None else None
            parser.add_argument(flag, dest=dest, type=d.kind, default=d.default, choices=choices,
                                metavar=d.metavar, help=d.help)


def _parse_params(texts: list[str] | None, flag: str) -> dict[str, object]:
    """``NAME=VALUE`` texts, each value read as the kind its name is declared
    with by the registered target models (a number when no model declares
    it; the model's check then names it)."""
    kinds = {name: d.kind for name, d in target_parameter_declarations().items()}
    out: dict[str, object] = {}
    for text in texts or ():
        name, sep, value = text.partition("=")
        name, value = name.strip(), value.strip()
        if not sep or not name:
            raise OptionError(f"{flag}: expected NAME=VALUE, got {text!r}")
        if name in out:
            raise OptionError(f"{flag} {name}: given twice")
        kind = kinds.get(name, float)
        try:
            if kind is bool:
                if value.lower() not in ("true", "false"):
                    raise ValueError(value)
                out[name] = value.lower() == "true"
            else:
                out[name] = kind(value)
        except ValueError:
            raise OptionError(f"{flag} {name}: expected {'true or false' if kind is bool else f'a {kind.__name__}'}, "
                              f"got {value!r}") from None
    return out


def declared_from(options_class: type, args: argparse.Namespace, *, skip: Iterable[str] = (),
                  dests: Mapping[str, str] | None = None, **overrides: Any) -> Any:
    """``options_class`` built from the parsed flags (fields in ``skip``,
    and those the command offers no flag for, keep their defaults;
    ``overrides`` win)."""
    skip, dests = set(skip), dict(dests or {})
    values: dict[str, Any] = {}
    for d in declarations(options_class):
        if d.name in skip or d.name in overrides:
            continue
        dest = dests.get(d.name, d.name)
        if not hasattr(args, dest):
            continue
        if d.kind is dict:
            params = _parse_params(getattr(args, dest, None), d.flag_name)
            for name in alias_declarations():
                value = getattr(args, f"{dest}:{name}", None)
                if value is not None:
                    params[name] = value
            values[d.name] = params
        elif d.kind is tuple:
            text = getattr(args, dest)
            values[d.name] = tuple(v.strip() for v in text.split(",") if v.strip())
        else:
            values[d.name] = getattr(args, dest)
    values.update(overrides)
    return options_class(**values)


def _flag_map(parser: argparse.ArgumentParser) -> dict[str, str]:
    """dest -> the first spelling of its flag, over ``parser`` and its
    subcommands (first seen wins)."""
    out: dict[str, str] = {}
    for action in parser._actions:  # noqa: SLF001 - argparse offers no public walk
        if action.option_strings and action.dest not in out:
            out[action.dest] = action.option_strings[0]
        if isinstance(action, argparse._SubParsersAction):  # noqa: SLF001
            for sub in action.choices.values():
                for dest, flag in _flag_map(sub).items():
                    out.setdefault(dest, flag)
    return out


def _subparser(parser: argparse.ArgumentParser, command: str) -> argparse.ArgumentParser:
    for action in parser._actions:  # noqa: SLF001 - argparse offers no public walk
        if isinstance(action, argparse._SubParsersAction) and command in action.choices:  # noqa: SLF001
            return action.choices[command]
    return parser


class FlagNames:
    """Library parameter -> flag for one command line: the flags of the
    parser (its destinations), the declared options' spellings, and the
    target models' parameters (``--NAME`` where that alias exists, else
    ``--target-param NAME``)."""

    def __init__(self, parser: argparse.ArgumentParser | None = None, *options_classes: type,
                 command: str | None = None) -> None:
        self.flags: dict[str, str] = {}
        for cls in options_classes:
            for d in declarations(cls):
                self.flags.setdefault(d.name, d.flag_name)
        if parser is not None:
            # the subcommand's own spellings first (``search_workers`` is ``--workers`` in solve only)
            flag_map = _flag_map(parser)
            if command is not None:
                flag_map = {**flag_map, **_flag_map(_subparser(parser, command))}
            for dest, flag in flag_map.items():
                if ":" in dest:
                    self.flags.setdefault(dest.split(":", 1)[1], flag)
                else:
                    self.flags[dest] = flag
        for name in target_parameter_declarations():
            self.flags.setdefault(name, f"--target-param {name}")

    def flag(self, parameter: str) -> str:
        return self.flags.get(parameter, "--" + parameter.replace("_", "-"))

    def name_flags(self, text: str) -> str:
        """``text`` with every library parameter it quotes in backticks
        named by its flag (`` `time_limit` `` -> ``--time-limit``); other
        backticked words are left as they are."""
        return re.sub(r"`([a-z][a-z0-9_]*)`",
                      lambda m: self.flag(m.group(1)) if m.group(1) in self.flags else m.group(0), text)

    def error_text(self, e: AgrError) -> str:
        """The one-line message of ``e``, with library parameters named by
        their flags: an :class:`OptionError`'s ``parameter`` (``horizon``
        -> ``--horizon``), and any parameter the message quotes in
        backticks."""
        if isinstance(e, OptionError) and e.parameter:
            return self.name_flags(f"{self.flag(e.parameter)} {e.detail}")
        return self.name_flags(str(e))
