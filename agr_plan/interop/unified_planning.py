"""Problems built with unified-planning's Python API (Micheli et al., "Unified
Planning: Modeling, manipulating and solving AI planning problems in Python",
SoftwareX 2025) as agr-plan inputs.

:func:`from_unified_planning` takes

* ``target``: a UP ``Problem`` -- the target's domain and its start state
  (its initial values; its goals are ignored, the candidate goals are
  ``goals``); a ``MinimizeActionCosts`` metric gives the target's action
  costs (else every action costs 1);
* ``observer``: a UP ``Problem`` or ``ContingentProblem`` -- the observer's
  actions, its initial values and optionally its goal.  A ``SensingAction``'s
  observed fluents become its ``:observe`` atoms.  Fluents are matched by
  name: one declared in both problems is shared, one declared only in the
  observer's problem is the observer's own (always known), every other one is
  hidden (docs/design.md §1).  Increase/decrease effects on the numeric fluent
  ``reward_fluent`` (default ``reward``) are the observer's rewards;
* ``goals``: the candidate goals, each a ground fluent expression, an ``And``
  of them, a list of them, or a goals-file line such as ``"(passed p3)"``.

What UP has no construct for is passed as arguments: ``goal_reward`` and
``observer_goal_reward`` (docs/design.md §2), ``action_rewards`` (a constant
reward per observer action name, added to its reward effects), ``sensors``
(implicit sensors, each written as the PDDL block ``(:sensor NAME
:parameters (...) :condition C :sense ATOM)``) and ``prior`` (one weight per
goal).  UP's own ``hidden_fluents`` and initial ``oneof``/``or`` constraints
are not read: hidden means "not the observer's own" here, and the target's
start is known.

The problems are written as the PDDL dialect of docs/design.md §1
(:func:`to_pddl_texts`, useful for seeing what was read) and loaded with the
ordinary reader, so every check and every error of the PDDL front end
applies; error locations name ``<up:domain>``, ``<up:observer>`` and
``<up:goals>``.  unified-planning is imported when a function here is
called; without it they raise :class:`~agr_plan.errors.InputError` saying how
to install it.
"""

from __future__ import annotations

import re
from fractions import Fraction
from typing import Any, Iterable, Mapping, Sequence

from agr_plan.errors import InputError
from agr_plan.pddl.loader import load_agr_sources
from agr_plan.pddl.problem import AgrProblem
from agr_plan.pddl.source import Source

REQUIREMENTS = (":strips", ":typing", ":negative-preconditions", ":equality", ":conditional-effects",
                ":quantified-preconditions", ":disjunctive-preconditions")
_NAME = re.compile(r"[A-Za-z][A-Za-z0-9_\-]*$")


def _require_up() -> Any:
    try:
        import unified_planning.model as up_model
    except ImportError:
        raise InputError("from_unified_planning needs the unified-planning package: "
                         "pip install unified-planning") from None
    return up_model


def _name(name: str, what: str) -> str:
    if not _NAME.match(name):
        raise InputError(f"the unified-planning {what} name {name!r} is not a PDDL name "
                         "(a letter, then letters, digits, '-' or '_')")
    return name.lower()


def _number(node: Any, what: str) -> float:
    if node.is_int_constant() or node.is_real_constant():
        v = node.constant_value()
        return float(Fraction(v)) if not isinstance(v, (int, float)) else float(v)
    raise InputError(f"{what} must be a numeric constant, got {node}")


class _Writer:
    """Writes UP expressions, effects and actions in the PDDL dialect."""

    def __init__(self, reward_fluent: str) -> None:
        self.reward = reward_fluent

    def term(self, node: Any) -> str:
        if node.is_parameter_exp():
            return "?" + _name(node.parameter().name, "parameter")
        if node.is_variable_exp():
            return "?" + _name(node.variable().name, "variable")
        if node.is_object_exp():
            return _name(node.object().name, "object")
        raise InputError(f"unsupported unified-planning term {node} (objects, parameters and variables only)")

    def atom(self, node: Any) -> str:
        f = node.fluent()
        if not f.type.is_bool_type():
            raise InputError(f"unsupported numeric fluent {node} in a condition (only Boolean fluents)")
        args = "".join(" " + self.term(a) for a in node.args)
        return f"({_name(f.name, 'fluent')}{args})"

    def condition(self, node: Any) -> str:
        if node.is_fluent_exp():
            return self.atom(node)
        if node.is_true():
            return "(and)"
        if node.is_false():
            return "(or)"
        if node.is_and():
            return "(and " + " ".join(self.condition(a) for a in node.args) + ")"
        if node.is_or():
            return "(or " + " ".join(self.condition(a) for a in node.args) + ")"
        if node.is_not():
            return f"(not {self.condition(node.arg(0))})"
        if node.is_implies():
            return f"(imply {self.condition(node.arg(0))} {self.condition(node.arg(1))})"
        if node.is_iff():
            a, b = self.condition(node.arg(0)), self.condition(node.arg(1))
            return f"(and (imply {a} {b}) (imply {b} {a}))"
        if node.is_exists() or node.is_forall():
            head = "exists" if node.is_exists() else "forall"
            return f"({head} ({self.variables(node.variables())}) {self.condition(node.arg(0))})"
        if node.is_equals():
            return f"(= {self.term(node.arg(0))} {self.term(node.arg(1))})"
        raise InputError(f"unsupported unified-planning condition {node}")

    @staticmethod
    def variables(vs: Iterable[Any]) -> str:
        return " ".join(f"?{_name(v.name, 'variable')} - {_type_name(v.type)}" for v in vs)

    def effect(self, e: Any) -> str:
        f = e.fluent.fluent()
        if f.type.is_bool_type():
            if not (e.is_assignment() and e.value.is_bool_constant()):
                raise InputError(f"unsupported effect {e}: Boolean fluents are assigned True or False")
            lit = self.atom(e.fluent)
            text = lit if e.value.bool_constant_value() else f"(not {lit})"
        elif f.name in (self.reward, "total-cost") and not e.fluent.args and (e.is_increase() or e.is_decrease()):
            head = "increase" if e.is_increase() else "decrease"
            fn = "reward" if f.name == self.reward else "total-cost"
            text = f"({head} ({fn}) {_number(e.value, f'the amount of {e}'):.17g})"
        else:
            raise InputError(f"unsupported effect {e}: numeric effects only increase or decrease "
                             f"the reward fluent {self.reward!r}")
        if e.is_conditional():
            text = f"(when {self.condition(e.condition)} {text})"
        if e.is_forall():
            text = f"(forall ({self.variables(e.forall)}) {text})"
        return text

    def action(self, a: Any, extra_effects: Sequence[str] = ()) -> str:
        params = " ".join(f"?{_name(p.name, 'parameter')} - {_type_name(p.type)}" for p in a.parameters)
        pre = "(and " + " ".join(self.condition(c) for c in a.preconditions) + ")"
        effects = [self.effect(e) for e in a.effects] + list(extra_effects)
        lines = [f"  (:action {_name(a.name, 'action')}", f"    :parameters ({params})"]
        if a.preconditions:
            lines.append(f"    :precondition {pre}")
        if effects:
            lines.append("    :effect (and " + " ".join(effects) + ")")
        observed = getattr(a, "observed_fluents", None)
        if observed:
            lines.append("    :observe (and " + " ".join(self.atom(f) for f in observed) + ")")
        return "\n".join(lines) + ")"


def _type_name(t: Any) -> str:
    if t.is_user_type():
        return _name(t.name, "type")
    raise InputError(f"unsupported parameter type {t} (user types only)")


def _types(problem: Any) -> str:
    parts = []
    for t in problem.user_types:
        father = t.father
        parts.append(f"{_name(t.name, 'type')} - {_name(father.name, 'type') if father else 'object'}")
    return " ".join(parts)


def _predicates(problem: Any) -> str:
    out = []
    for f in problem.fluents:
        if f.type.is_bool_type():
            args = "".join(f" ?{_name(p.name, 'parameter')} - {_type_name(p.type)}" for p in f.signature)
            out.append(f"({_name(f.name, 'fluent')}{args})")
    return " ".join(out)


def _objects(problem: Any) -> str:
    return " ".join(f"{_name(o.name, 'object')} - {_type_name(o.type)}" for o in problem.all_objects)


def _init(problem: Any, w: _Writer) -> str:
    facts = []
    for fluent, value in problem.initial_values.items():
        if fluent.fluent().type.is_bool_type() and value.is_true():
            facts.append(w.atom(fluent))
    return " ".join(sorted(facts))


def _action_costs(problem: Any) -> dict[str, float] | None:
    up_model = _require_up()
    for metric in problem.quality_metrics:
        if isinstance(metric, up_model.metrics.MinimizeActionCosts):
            costs = {}
            for a in problem.actions:
                c = metric.get_action_cost(a)
                costs[a.name] = 0.0 if c is None else _number(c, f"the cost of action {a.name}")
            return costs
    return None


def _domain_text(problem: Any, name: str, w: _Writer, extra: Mapping[str, list[str]], requirements: Sequence[str],
                 functions: str, tail: Sequence[str] = ()) -> str:
    lines = [f"(define (domain {name})", f"  (:requirements {' '.join(requirements)})"]
    if problem.user_types:
        lines.append(f"  (:types {_types(problem)})")
    objects = _objects(problem)
    if objects:
        lines.append(f"  (:constants {objects})")
    lines.append(f"  (:predicates {_predicates(problem)})")
    if functions:
        lines.append(f"  (:functions {functions})")
    lines += list(tail)
    lines += [w.action(a, extra.get(a.name, [])) for a in problem.actions]
    return "\n".join(lines) + ")\n"


def _goal_line(goal: Any, w: _Writer) -> str:
    if isinstance(goal, str):
        return goal.strip()
    if isinstance(goal, (list, tuple)):
        return ", ".join(_goal_line(g, w) for g in goal)
    if hasattr(goal, "is_and") and goal.is_and():
        return ", ".join(_goal_line(g, w) for g in goal.args)
    if hasattr(goal, "is_fluent_exp") and goal.is_fluent_exp():
        return w.atom(goal)
    raise InputError(f"a goal is a ground fluent expression, an And of them, a list of them, or a string "
                     f"like '(passed p3)'; got {goal!r}")


def to_pddl_texts(target: Any, observer: Any, goals: Sequence[Any], *, goal_reward: float = 0.0,
                  observer_goal_reward: float = 0.0, reward_fluent: str = "reward",
                  action_rewards: Mapping[str, float] | None = None, sensors: Sequence[str] = (),
                  prior: Sequence[float] | None = None) -> dict[str, str]:
    """The PDDL texts :func:`from_unified_planning` reads: ``domain.pddl``,
    ``observer.pddl``, ``goals.txt`` (and ``prior.txt`` when a prior is
    given)."""
    _require_up()
    w = _Writer(reward_fluent)
    costs = _action_costs(target)
    target_extra = {a: [f"(increase (total-cost) {c:.17g})"] for a, c in (costs or {}).items()}
    requirements = REQUIREMENTS + ((":action-costs",) if costs is not None else ())
    domain = _domain_text(target, "up-target", w, target_extra, requirements,
                          "(total-cost)" if costs is not None else "")
    domain += f"(define (problem up-target-start) (:domain up-target)\n  (:init {_init(target, w)}))\n"
    rewards = dict(action_rewards or {})
    unknown = sorted(set(rewards) - {a.name for a in observer.actions})
    if unknown:
        raise InputError(f"action_rewards names no observer action: {', '.join(unknown)}")
    observer_extra = {a: [f"(increase (reward) {r:.17g})"] for a, r in rewards.items()}
    observer_text = _domain_text(observer, "up-observer", w, observer_extra, REQUIREMENTS + (":contingent",),
                                 "(reward) (goal-reward) (observer-goal-reward)",
                                 tail=["  " + s.strip() for s in sensors])
    init = f"(= (goal-reward) {float(goal_reward):.17g}) (= (observer-goal-reward) {float(observer_goal_reward):.17g})"
    goal = ""
    if observer.goals:
        goal = "\n  (:goal (and " + " ".join(w.condition(g) for g in observer.goals) + "))"
    observer_text += (f"(define (problem up-observer-task) (:domain up-observer)\n  (:init {_init(observer, w)} "
                      f"{init}){goal}\n  (:metric maximize (reward)))\n")
    texts = {"domain.pddl": domain, "observer.pddl": observer_text,
             "goals.txt": "".join(_goal_line(g, w) + "\n" for g in goals)}
    if prior is not None:
        texts["prior.txt"] = "".join(f"{float(p):.17g}\n" for p in prior)
    return texts


def from_unified_planning(target: Any, observer: Any, goals: Sequence[Any], *, goal_reward: float = 0.0,
                          observer_goal_reward: float = 0.0, reward_fluent: str = "reward",
                          action_rewards: Mapping[str, float] | None = None, sensors: Sequence[str] = (),
                          prior: Sequence[float] | None = None) -> AgrProblem:
    """The AGR problem of UP problems for the target and the observer (see
    the module docstring)."""
    texts = to_pddl_texts(target, observer, goals, goal_reward=goal_reward,
                          observer_goal_reward=observer_goal_reward, reward_fluent=reward_fluent,
                          action_rewards=action_rewards, sensors=sensors, prior=prior)
    prior_src = Source("<up:prior>", texts["prior.txt"]) if "prior.txt" in texts else None
    return load_agr_sources(Source("<up:domain>", texts["domain.pddl"]),
                            Source("<up:observer>", texts["observer.pddl"]),
                            Source("<up:goals>", texts["goals.txt"]), prior=prior_src)
