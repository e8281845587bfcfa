"""Load and merge the three AGR inputs (docs/design.md §1).

``domain.pddl`` holds D_T and (unless ``target_problem`` is given) a problem
whose ``:init`` is the target's start; its ``:goal``, if any, is ignored (the
goals come from ``goals.txt``; a benchmark ``template.pddl`` with its
``<HYPOTHESIS>`` placeholder loads unchanged).  ``observer.pddl`` holds P_O:
a domain and (unless ``observer_problem`` is given) a problem.

Merging: objects and constants with the same name are one object (their
types must agree); a predicate declared in both files is shared and must
have the same signature; types are united (a type declared in both must have
the same parent); the joint initial state is the union of both ``:init``\\ s.
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

from agr_plan.errors import GoalsError, Location, PddlSemanticError, PddlSyntaxError, did_you_mean
from agr_plan.pddl.ast import Atom, Domain, Effect, ForallEffect, Problem, Reward, When, type_members
from agr_plan.pddl.goals import parse_goals_source, parse_prior_source
from agr_plan.pddl.parser import Scope, Vocabulary, parse_formula, parse_pddl_text
from agr_plan.pddl.problem import AgrProblem
from agr_plan.pddl.source import Source, read_source


def _domain_and_problem(src: Source, problem_src: Source | None, role: str,
                        check: Callable[[str], None] | None = None) -> tuple[Domain, Problem | None, str]:
    domains, problems = parse_pddl_text(src.text, src.name, check=check)
    if len(domains) != 1:
        where = domains[1].loc if domains else (problems[0].loc if problems else Location(src.name, 1, 1))
        raise PddlSyntaxError(
            f"the {role} file must hold exactly one (define (domain ...)), found {len(domains)}", where)
    pname = src.name
    if problem_src is not None:
        if problems:
            raise PddlSemanticError(
                f"the {role} problem is given twice: in this file and in {problem_src.name}",
                problems[0].loc)
        pdomains, problems = parse_pddl_text(problem_src.text, problem_src.name, domains[0], check=check)
        if pdomains:
            raise PddlSyntaxError("a problem file must not define a domain", pdomains[0].loc)
        pname = problem_src.name
    if len(problems) > 1:
        raise PddlSyntaxError(f"more than one {role} problem", problems[1].loc)
    if problems:
        check_domain_name(domains[0], problems[0])
    return domains[0], (problems[0] if problems else None), pname


def check_domain_name(domain: Domain, problem: Problem) -> None:
    """A problem's ``(:domain NAME)`` must name the domain it is read with
    (a mismatch is usually the wrong file); a problem without one is fine."""
    if problem.domain_name and problem.domain_name != domain.name:
        raise PddlSemanticError(
            f"(:domain {problem.domain_name}) does not match the domain it is read with, "
            f"(domain {domain.name}) at {domain.loc}; write (:domain {domain.name}) or pass the right file",
            problem.section_locs.get(":domain", problem.loc))


def check_target_costs(domain: Domain) -> None:
    """Target actions may only have non-negative ``total-cost`` effects:
    rewards are the observer's, and h* is a shortest path (negative costs
    would make it meaningless)."""
    def walk(effects: tuple[Effect, ...], action: str) -> None:
        for e in effects:
            if isinstance(e, Reward):
                if not e.cost and e.amount:
                    raise PddlSemanticError(
                        f"target action {action!r} has a reward effect: rewards belong to observer actions "
                        "(the target's only numeric effect is its cost, (increase (total-cost) N))", e.loc)
                if e.cost < 0:
                    raise PddlSemanticError(
                        f"target action {action!r} has a negative cost ({e.cost:g}): the target's costs "
                        "must be non-negative (its h* is a shortest path); write (increase (total-cost) N), N >= 0",
                        e.loc)
            elif isinstance(e, (When, ForallEffect)):
                walk(e.effects, action)
    for a in domain.actions:
        walk(a.effects, a.name)


def _merge_vocabulary(target: Domain, observer: Domain, problems: list[Problem]) -> Vocabulary:
    v = Vocabulary()
    for dom in (target, observer):
        for t, parent in dom.types.items():
            if t == "object":
                continue
            old = v.types.get(t)
            if old is not None and old != parent and dom is observer:
                there = target.type_locs.get(t, target.loc)
                raise PddlSemanticError(
                    f"type {t!r} has parent {parent!r} here but {old!r} at {there}",
                    observer.type_locs.get(t, observer.loc))
            v.types[t] = parent
    for name, sig in target.predicates.items():
        v.predicates[name] = sig
        v.predicate_locs[name] = target.predicate_locs[name]
    for name, sig in observer.predicates.items():
        if name in v.predicates and v.predicates[name] != sig:
            raise PddlSemanticError(
                f"predicate {name!r} is shared but its signature ({' '.join(sig) or 'no arguments'}) "
                f"differs from {v.predicate_locs[name]} ({' '.join(v.predicates[name]) or 'no arguments'})",
                observer.predicate_locs[name])
        v.predicates.setdefault(name, sig)
        v.predicate_locs.setdefault(name, observer.predicate_locs[name])
    # target file first (its constants, then its problem), then the observer's
    v.constants = {}
    v.objects = merge_objects(v.types, [constants_of(target)] + [objects_of(p) for p in problems[:1]]
                              + [constants_of(observer)] + [objects_of(p) for p in problems[1:]])
    return v


#: one table for :func:`merge_objects`: (what its entries are, name -> type,
#: their locations, the location of those without one)
ObjectTable = tuple[str, dict[str, str], dict[str, Location], Location]


def constants_of(domain: Domain) -> ObjectTable:
    return ("constant", domain.constants, domain.constant_locs, domain.loc)


def objects_of(problem: Problem) -> ObjectTable:
    return ("object", problem.objects, problem.object_locs, problem.loc)


def merge_objects(types: dict[str, str], tables: list[ObjectTable]) -> dict[str, str]:
    """name -> type of every object and constant in ``tables``, read in order:
    a name in several tables is one object, so its types must agree."""
    objects: dict[str, str] = {}
    where: dict[str, Location] = {}
    for what, table, locs, default in tables:
        for o, t in table.items():
            loc = locs.get(o, default)
            unknown = [m for m in type_members(t) if m not in types]
            if unknown:
                raise PddlSemanticError(f"unknown type {unknown[0]!r} of object {o!r}"
                                        + did_you_mean(unknown[0], types), loc)
            if o in objects and objects[o] != t:
                raise PddlSemanticError(
                    f"{what} {o!r} is a {t} here but a {objects[o]} at {where[o]}", loc)
            objects[o] = t
            where.setdefault(o, loc)
    return objects


def check_init(problem: Problem, scope: Scope) -> list[Atom]:
    """The atoms of ``problem``'s ``:init``, each checked against the merged
    vocabulary of ``scope``: known predicate, arity, objects and their types."""
    out = []
    for atom in problem.init:
        if atom.predicate not in scope.domain.predicates:
            raise PddlSemanticError(f"unknown predicate {atom.predicate!r} in :init"
                                    + did_you_mean(atom.predicate, scope.domain.predicates), atom.loc)
        sig = scope.domain.predicates[atom.predicate]
        if len(sig) != len(atom.args):
            raise PddlSemanticError(
                f"wrong arity for predicate {atom.predicate!r} in :init: expected {len(sig)} argument(s), "
                f"got {len(atom.args)}", atom.loc)
        for arg, want in zip(atom.args, sig):
            have = scope.domain.objects.get(arg)  # type: ignore[union-attr]
            if have is None:
                raise PddlSemanticError(f"unknown object {arg!r} in :init"
                                        + did_you_mean(arg, scope.domain.objects or ()), atom.loc)
            if not scope.domain.is_subtype(have, want):
                raise PddlSemanticError(
                    f"type mismatch in {atom}: {arg!r} is a {have}, expected {want}", atom.loc)
        out.append(atom)
    return out


def load_agr_problem(
    domain_path: str | Path,
    observer_path: str | Path,
    goals_path: str | Path,
    *,
    target_problem: str | Path | None = None,
    observer_problem: str | Path | None = None,
    prior_path: str | Path | None = None,
    goal_reward: float | None = None,
    check: Callable[[str], None] | None = None,
) -> AgrProblem:
    """Read D_T, P_O and G_T from files, merge them, and check every symbol
    (see :func:`load_agr_sources`)."""
    def opt(path: str | Path | None, error=PddlSyntaxError, what: str = "file") -> Source | None:
        return read_source(path, error, what) if path is not None else None

    return load_agr_sources(
        read_source(domain_path), read_source(observer_path), read_source(goals_path, GoalsError, "goals file"),
        target_problem=opt(target_problem), observer_problem=opt(observer_problem),
        prior=opt(prior_path, GoalsError, "prior file"), goal_reward=goal_reward, check=check)


def load_agr_sources(
    domain: Source,
    observer: Source,
    goals_source: Source,
    *,
    target_problem: Source | None = None,
    observer_problem: Source | None = None,
    prior: Source | None = None,
    goal_reward: float | None = None,
    check: Callable[[str], None] | None = None,
) -> AgrProblem:
    """Merge D_T, P_O and G_T given as texts, and check every symbol; error
    locations carry each source's name.  ``check``: a stage limit
    (:class:`agr_plan.limits.StageLimit`), called with ``"parse"`` as the
    texts are read.

    ``goal_reward`` overrides ``(= (goal-reward) R)`` of the observer's
    ``:init`` (default 0 when neither is given).
    """
    tdom, tprob, tppath = _domain_and_problem(domain, target_problem, "target", check)
    odom, oprob, oppath = _domain_and_problem(observer, observer_problem, "observer", check)
    if tprob is None:
        raise PddlSyntaxError(
            "no target problem: add (define (problem ...) (:init ...)) after the domain, "
            "or pass `target_problem`", tdom.loc)
    if tdom.sensors:
        raise PddlSemanticError(
            f"(:sensor {tdom.sensors[0].name} ...) in the target's file: sensors belong in the observer's file",
            tdom.sensors[0].loc)
    check_target_costs(tdom)
    for a in tdom.actions:
        if a.observes:
            raise PddlSemanticError(
                f"target action {a.name!r} has :observe; sensing belongs to observer actions",
                a.observes[0].atom.loc)
    for a in tdom.actions:
        if any(a.name == b.name for b in odom.actions):
            b = next(b for b in odom.actions if b.name == a.name)
            raise PddlSemanticError(
                f"action {a.name!r} is defined by both agents (also at {a.loc})", b.loc)
    problems = [tprob] + ([oprob] if oprob else [])
    vocab = _merge_vocabulary(tdom, odom, problems)
    scope = Scope(vocab, {})
    init = check_init(tprob, scope) + (check_init(oprob, scope) if oprob else [])
    observer_goal = None
    numeric: dict[str, float] = {}
    if oprob is not None:
        numeric = dict(oprob.numeric_init)
        if oprob.goal_node is not None:
            observer_goal = parse_formula(oprob.goal_node, scope)  # type: ignore[arg-type]
    for key in ("goal-reward", "observer-goal-reward"):
        if key in tprob.numeric_init:
            raise PddlSemanticError(f"(= ({key}) ...) belongs in the observer's :init, not the target's",
                                    tprob.numeric_locs.get(key, tprob.loc))
    goals = parse_goals_source(goals_source, scope)
    weights = parse_prior_source(prior, len(goals)) if prior is not None else tuple(1.0 / len(goals) for _ in goals)
    gr = goal_reward if goal_reward is not None else numeric.get("goal-reward", 0.0)
    observer_preds = frozenset(set(odom.predicates) - set(tdom.predicates))
    uses_costs = uses_action_costs(tdom)
    files = {"target": domain.name, "observer": observer.name, "goals": goals_source.name,
             "target-problem": tppath, "observer-problem": oppath}
    if prior is not None:
        files["prior"] = prior.name
    return AgrProblem(
        types=dict(vocab.types), objects=dict(vocab.objects or {}), predicates=dict(vocab.predicates),
        observer_predicates=observer_preds, target_actions=tdom.actions,
        observer_actions=odom.actions, sensors=odom.sensors, init=tuple(dict.fromkeys(init)),
        observer_goal=observer_goal, goals=goals, prior=weights, goal_reward=gr,
        observer_goal_reward=numeric.get("observer-goal-reward", 0.0),
        target_uses_costs=uses_costs, files=files, domain_name=tdom.name,
        problem_name=oprob.name if oprob is not None else odom.name,
        locations={"target-domain": tdom.loc, "observer-domain": odom.loc,
                   "target-init": tprob.section_locs.get(":init", tprob.loc),
                   "observer-init": oprob.section_locs.get(":init", oprob.loc) if oprob is not None else odom.loc,
                   **{f"predicate {p}": loc for dom in (odom, tdom) for p, loc in dom.predicate_locs.items()}},
    )


def uses_action_costs(domain: Domain) -> bool:
    """Whether ``domain`` declares ``:action-costs`` or any of its actions has
    a cost effect."""
    return ":action-costs" in domain.requirements or any(_has_cost(a.effects) for a in domain.actions)


def _has_cost(effects: tuple[Effect, ...]) -> bool:
    for e in effects:
        if isinstance(e, Reward) and e.cost:
            return True
        if isinstance(e, (When, ForallEffect)) and _has_cost(e.effects):
            return True
    return False
