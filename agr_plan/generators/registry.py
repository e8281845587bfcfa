"""The registry of domain generators: what ``generate`` and the sweep's
``[[domains]] generate = ...`` can write.

Each :class:`GeneratorSpec` declares its parameters
(:class:`~agr_plan.options.Declaration`: type, default, help) and the
checks of their combination (the corridor's size:
:func:`~agr_plan.generators.corridor.check_corridor_size`; a random map's
sides and stations: :func:`~agr_plan.generators.map.check_map_options`), and
the function that returns the files.  :func:`generate` checks the values --
an unknown name, a value of the wrong type or out of range is an
:class:`~agr_plan.errors.OptionError` naming the parameter -- and returns
the files, with the horizon and discount of a ``scaled`` instance
(:mod:`agr_plan.generators.scale`).  The command line's choices and flags and
the sweep's keys read the names and declarations from here.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from types import MappingProxyType
from typing import Callable, Mapping

from agr_plan.errors import OptionError
from agr_plan.generators import scale
from agr_plan.generators.corridor import check_corridor_size, corridor_files
from agr_plan.generators.map import check_map_options, map_files, paper_map_files
from agr_plan.options import Declaration, check_parameters
from agr_plan.registry import Registry


def _boolean(parameter: str, value: object) -> None:
    if not isinstance(value, bool):
        raise OptionError(f"must be true or false, got {value!r}", parameter=parameter)


def _integer(name: str, default: int, help: str) -> Declaration:
    return Declaration(name=name, kind=int, default=default, help=help)


_SCALED = Declaration(name="scaled", kind=bool, default=False, check=_boolean,
                      help="set the horizon, discount and goal reward from the size so the instance stays "
                           "non-trivial (written to README.md)")


@dataclass(frozen=True, slots=True)
class Generated:
    """What a generator wrote: ``files`` (name -> text); for a ``scaled``
    instance, its :class:`~agr_plan.generators.scale.ScaledInstance` (the
    horizon and discount to solve it with), else None."""

    files: dict[str, str]
    scaled: scale.ScaledInstance | None = None


@dataclass(frozen=True, slots=True, kw_only=True)
class GeneratorSpec:
    """One generator: its name, a description, its declared parameters,
    ``check(values)`` on their combination (raising :class:`OptionError`
    naming a parameter), and ``make(values) -> Generated`` on checked
    values."""

    name: str
    description: str
    parameters: Mapping[str, Declaration]
    make: Callable[[Mapping[str, object]], Generated]
    check: Callable[[Mapping[str, object]], None] = field(default=lambda values: None)

    def check_parameters(self, values: Mapping[str, object] | None = None) -> dict[str, object]:
        """``values`` checked (each against its declaration, then their
        combination) and completed with the defaults."""
        out = check_parameters(f"generator {self.name!r}", self.parameters, {} if values is None else values)
        self.check(out)
        return out


def _corridor(v: Mapping[str, object]) -> Generated:
    if v["scaled"]:
        inst = scale.scaled_corridor(v["size"])
        return Generated(inst.files, inst)
    return Generated(corridor_files(v["size"]))


def _map(v: Mapping[str, object]) -> Generated:
    if v["scaled"]:
        inst = scale.scaled_map(v["width"], v["height"], v["stations"], v["seed"])
        return Generated(inst.files, inst)
    return Generated(map_files(v["width"], v["height"], v["stations"], v["seed"]))


GENERATORS: Registry[GeneratorSpec] = Registry("generator", "generator", (
    GeneratorSpec(
        name="corridor", make=_corridor, check=lambda v: check_corridor_size(v["size"]),
        description="Amato & Baisero's corridor: doors -size..size, the target walking to its goal door",
        parameters=MappingProxyType({
            "size": _integer("size", 10, "doors -size..size (0 to 10000)"),
            "scaled": _SCALED})),
    GeneratorSpec(
        name="map", make=_map, check=lambda v: check_map_options(v["width"], v["height"], v["stations"]),
        description="a random connected grid map with task stations (Amato & Baisero's map domain)",
        parameters=MappingProxyType({
            "width": _integer("width", 5, "grid columns (1 to 40)"),
            "height": _integer("height", 5, "grid rows (1 to 40)"),
            "stations": _integer("stations", 4, "task stations (the candidate goals)"),
            "seed": _integer("seed", 0, "the seed of the random layout (deterministic)"),
            "scaled": _SCALED})),
    GeneratorSpec(
        name="paper-map", make=lambda v: Generated(paper_map_files()),
        description="the paper's map (domains/map/)", parameters=MappingProxyType({})),
))


def generator_names() -> tuple[str, ...]:
    """The registered generators' names, in registry order."""
    return GENERATORS.names()


def generator_spec(name: str) -> GeneratorSpec:
    """The generator ``name``; an unknown one raises :class:`OptionError`
    (parameter ``generator``) listing the known ones."""
    return GENERATORS.spec(name)


def generate(name: str, parameters: Mapping[str, object] | None = None) -> Generated:
    """The files of the generator ``name`` with ``parameters`` (None or
    missing ones: the defaults), checked first (:meth:`GeneratorSpec.check_parameters`)."""
    spec = generator_spec(name)
    return spec.make(spec.check_parameters(parameters))
