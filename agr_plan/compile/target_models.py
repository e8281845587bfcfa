"""The registry of target models: how the target chooses its next action
(docs/design.md §3).

Each entry maps the target's options in a state -- for every applicable
action index ``i``, ``q_i = c(a_i) + h*(s_{a_i}, g)``, the cost of acting
and then following an optimal plan -- and the optimal cost ``h = h*(s, g)``
to a distribution ``((probability, i), ...)``:

* ``optimal`` (Ramírez & Geffner 2009): uniform over the actions that start
  an optimal plan, ``q_i = h``;
* ``boltzmann`` (Ramírez & Geffner 2010, cost differences):
  ``π(a_i | s, g) ∝ exp(-β (q_i - h))``, parameter ``beta`` (β >= 0; β = 0
  is the uniform random walk over actions that can still reach g, β → ∞
  the optimal model).

A model declares its parameters (:class:`~agr_plan.options.Declaration`:
type, default, check, help); the compiler checks a model's parameter
values against them (:meth:`TargetModelSpec.check_parameters`), and the
command line's choices, the option checks and the sweep's grid read the
names and declarations from here.  Users add models from their own code
with :func:`register_target_model`, from a module named on the command
line (:func:`load_plugin`) or from the entry-point group
``agr_plan.target_models`` of an installed package
(:func:`load_entry_point_models`).  Importing this module registers the
built-in models only: plugins load when asked.
"""

from __future__ import annotations

import importlib
import importlib.metadata
import math
import re
from dataclasses import dataclass, field
from types import MappingProxyType, ModuleType
from typing import Callable, Mapping, Sequence

from agr_plan.errors import OptionError
from agr_plan.options import Declaration, check_parameters, number
from agr_plan.registry import Registry

INF = math.inf
#: tolerance on "q_i = h" (costs are sums of floats)
EPS = 1e-9
#: tolerance on a rule's probabilities summing to 1
SUM_TOLERANCE = 1e-9
#: the entry-point group of installed packages' target models
ENTRY_POINT_GROUP = "agr_plan.target_models"

Distribution = tuple[tuple[float, int], ...]
#: ``rule(q, h, params)``: ``q = [(action index, c(a) + h*(s_a, g)), ...]``
#: over the applicable actions, ``h = h*(s, g)`` (finite), ``params`` the
#: model's checked parameter values -> ``((probability, action index), ...)``
Rule = Callable[[list[tuple[int, float]], float, Mapping[str, float]], Distribution]

_PARAMETER = re.compile(r"[A-Za-z_][A-Za-z0-9_]*\Z")


def _optimal(q: list[tuple[int, float]], h: float, params: Mapping[str, float]) -> Distribution:
    best = [i for i, v in q if v <= h + EPS]
    return tuple((1.0 / len(best), i) for i in best)


def _boltzmann(q: list[tuple[int, float]], h: float, params: Mapping[str, float]) -> Distribution:
    beta = params["beta"]
    w = [(i, math.exp(-beta * (v - h))) for i, v in q if v < INF]
    z = sum(v for _, v in w)
    return tuple((v / z, i) for i, v in w if v > 0)


@dataclass(frozen=True, slots=True, kw_only=True)
class TargetModelSpec:
    """One target model: its name (the ``target_model`` value), a
    description with its source, the rule (:data:`Rule`), its declared
    parameters (name -> :class:`~agr_plan.options.Declaration`), and
    whether it ``spreads``: gives moves that start no optimal plan a
    positive probability, so that beliefs spread at every step (the
    solvers' "stochastic target"; the optimal target spreads only over ties
    between optimal moves).

    ``trusted`` is set for the built-in models only: their rules are checked
    by the tests (tests/compile/test_user_target_models.py), so the compiler
    does not re-check each distribution they return (the check would run on
    every state the search meets); every other rule's output is checked where the compiler computes it
    (:meth:`agr_plan.compile.target.TargetModel.action_distribution`)."""

    name: str
    description: str
    rule: Rule
    parameters: Mapping[str, Declaration] = field(default_factory=dict)
    spreads: bool = False
    trusted: bool = False

    def takes(self, parameter: str) -> bool:
        """Whether the model has the parameter ``parameter``."""
        return parameter in self.parameters

    @property
    def defaults(self) -> dict[str, object]:
        """The parameters' default values (``None``: required)."""
        return {name: d.default for name, d in self.parameters.items()}

    def check_parameters(self, values: Mapping[str, object] | None = None) -> dict[str, object]:
        """``values`` checked against the declared parameters and completed
        with the defaults (None: the defaults).  An unknown, a missing or a
        bad value raises :class:`OptionError` naming the parameter and the
        model's parameters."""
        return check_parameters(f"target model {self.name!r}", self.parameters, {} if values is None else values)

    def distribution(self, q: list[tuple[int, float]], h: float,
                     params: Mapping[str, object] | None = None) -> Distribution:
        """The rule on ``q`` and ``h`` with ``params`` (None: the defaults),
        unchecked."""
        return self.rule(q, h, self.defaults if params is None else params)


_BUILTIN = (
    TargetModelSpec(name="optimal", rule=_optimal, trusted=True,
                    description="uniform over the actions that start an optimal plan (Ramírez & Geffner 2009)"),
    TargetModelSpec(name="boltzmann", rule=_boltzmann, spreads=True, trusted=True,
                    description="pi(a | s, g) ~ exp(-beta (c(a) + h*(s_a, g) - h*(s, g))) (Ramírez & Geffner 2010)",
                    parameters=MappingProxyType({"beta": Declaration(
                        name="beta", kind=float, default=1.0, check=number(minimum=0.0), metavar="B",
                        help="the Boltzmann target's rationality (>= 0; 0: a random walk over the moves that can "
                             "still reach the goal, large: near optimal)")})),
)

#: the registered target models by name, in registration order (the
#: built-ins first); extend it with :func:`register_target_model`
TARGET_MODELS: Registry[TargetModelSpec] = Registry("model", "target_model", _BUILTIN)


def target_model_names() -> tuple[str, ...]:
    """The registered target models' names, in registry order."""
    return TARGET_MODELS.names()


def target_model_spec(name: str) -> TargetModelSpec:
    """The registered target model ``name``; an unknown name raises
    :class:`OptionError` (parameter ``target_model``) listing the known ones."""
    return TARGET_MODELS.spec(name)


def models_taking(parameter: str) -> tuple[str, ...]:
    """The registered target models that have the parameter ``parameter``,
    in registry order."""
    return tuple(m.name for m in TARGET_MODELS.values() if m.takes(parameter))


def parse_target_parameters(model: str, texts: Sequence[str]) -> dict[str, object]:
    """``["NAME=VALUE", ...]`` (the command line's ``target_param``) read as
    the parameter values of the target model ``model``, each converted to
    its declared kind (``int``, ``float``, ``bool``: true/false, ``str``)
    and then checked (:meth:`TargetModelSpec.check_parameters`, defaults
    filled in).  A malformed text, a name given twice or a value that is
    not of its kind raises :class:`OptionError` naming the parameter."""
    spec = target_model_spec(model)
    known = ", ".join(sorted(spec.parameters)) or "none"
    out: dict[str, object] = {}
    for text in texts:
        name, sep, raw = str(text).partition("=")
        name, raw = name.strip(), raw.strip()
        if not sep or not name or not raw:
            raise OptionError(f"must be NAME=VALUE, got {text!r} (the parameters of target model {model!r}: "
                              f"{known})", parameter="target_param")
        if name in out:
            raise OptionError(f"is given twice (target model {model!r})", parameter=name)
        d = spec.parameters.get(name)
        if d is None:  # check_parameters names it with the model's parameters
            out[name] = raw
            continue
        try:
            if d.kind is bool:
                if raw.lower() not in ("true", "false"):
                    raise ValueError(raw)
                out[name] = raw.lower() == "true"
            else:
                out[name] = d.kind(raw)
        except ValueError:
            raise OptionError(f"of target model {model!r} must be {d.kind.__name__}, got {raw!r} "
                              f"(its parameters: {known})", parameter=name) from None
    return spec.check_parameters(out)


def _declaration(model: str, name: object, value: object) -> Declaration:
    if not isinstance(name, str) or not _PARAMETER.match(name):
        raise OptionError(f"of target model {model!r}: a parameter name must be an identifier, got {name!r}",
                          parameter="parameters")
    if isinstance(value, Declaration):
        if value.name != name:
            raise OptionError(f"of target model {model!r}: the declaration of {name!r} is named {value.name!r}",
                              parameter="parameters")
        return value
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        raise OptionError(f"of target model {model!r}: {name!r} needs a finite number as its default or a "
                          f"Declaration, got {value!r}", parameter="parameters")
    kind = int if isinstance(value, int) else float
    return Declaration(name=name, kind=kind, default=value, help=f"parameter of the target model {model!r}")


def register_target_model(name: str, rule: Rule, *, parameters: Mapping[str, float | Declaration] = {},
                          spreads: bool = False, description: str = "", replace: bool = False) -> TargetModelSpec:
    """Register the target model ``name`` with ``rule`` (see :data:`Rule`)
    and return its spec.

    ``parameters`` declares the rule's parameters, each as its default
    number (``{"epsilon": 0.1}``: a float parameter, any finite value; an
    ``int`` default declares an integer parameter) or as a
    :class:`~agr_plan.options.Declaration` (with its own check and help).
    ``spreads``: whether the rule gives moves that start no optimal plan a
    positive probability (it selects what the solvers do for a stochastic
    target: which search ``solver="auto"`` runs, and the anytime search's
    upper bound at the corners).  ``name`` must look like an
    identifier (``-`` allowed); an existing name is refused unless
    ``replace`` (a built-in never is replaced).  The rule's distributions are
    checked when they are computed: a negative probability, a sum off 1 by
    more than 1e-9 or an action index outside ``q`` is a
    :class:`~agr_plan.errors.CompileError` naming the model, the state and
    the goal."""
    TARGET_MODELS.check_name(name, replace=replace)
    if not callable(rule):
        raise OptionError(f"of target model {name!r} must be callable as rule(q, h, params), got {rule!r}",
                          parameter="rule")
    if not isinstance(parameters, Mapping):
        raise OptionError(f"of target model {name!r} must be a mapping, got {type(parameters).__name__}",
                          parameter="parameters")
    declared = MappingProxyType({k: _declaration(name, k, v) for k, v in parameters.items()})
    spec = TargetModelSpec(name=name, description=str(description) or "(user model)", rule=rule,
                           parameters=declared, spreads=bool(spreads))
    return TARGET_MODELS.add(spec, replace=replace)


def unregister_target_model(name: str) -> None:
    """Remove the user model ``name`` (for tests); the built-ins, or an
    unknown name, are refused with :class:`OptionError`."""
    TARGET_MODELS.remove(name)


def _one_line(exc: BaseException) -> str:
    lines = str(exc).strip().splitlines()
    return f"{type(exc).__name__}: {lines[0]}" if lines else type(exc).__name__


def load_plugin(module_name: str) -> ModuleType:
    """Import the module ``module_name`` (dotted, on ``sys.path``), which
    registers its models when imported; importing it again does nothing.
    A failing import raises :class:`OptionError` (parameter ``plugin``)
    naming the module and the exception's first line."""
    if not isinstance(module_name, str) or not module_name.strip():
        raise OptionError(f"must name a module, got {module_name!r}", parameter="plugin")
    try:
        return importlib.import_module(module_name.strip())
    except Exception as exc:  # noqa: BLE001 - any failure of a user's module is reported, not raised
        raise OptionError(f"{module_name!r} failed to load: {_one_line(exc)}", parameter="plugin") from exc


_LOADED_ENTRY_POINTS: set[str] = set()


def load_entry_point_models() -> tuple[str, ...]:
    """Load every entry point of the group ``agr_plan.target_models``
    (installed packages' models), sorted by name; an entry point whose
    object is callable is called with no arguments after loading (so it can
    register its models).  Each entry point loads once per process (calling
    again does nothing).  A failing one raises :class:`OptionError` naming
    it and the exception's first line.  Returns the names loaded now."""
    loaded = []
    for ep in sorted(importlib.metadata.entry_points(group=ENTRY_POINT_GROUP), key=lambda e: (e.name, e.value)):
        key = f"{ep.name} = {ep.value}"
        if key in _LOADED_ENTRY_POINTS:
            continue
        try:
            obj = ep.load()
            if callable(obj):
                obj()
        except Exception as exc:  # noqa: BLE001 - any failure of an installed plugin is reported, not raised
            raise OptionError(f"entry point {key!r} of group {ENTRY_POINT_GROUP} failed: {_one_line(exc)}",
                              parameter="plugin") from exc
        _LOADED_ENTRY_POINTS.add(key)
        loaded.append(ep.name)
    return tuple(loaded)
