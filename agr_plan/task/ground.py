"""Reachability-based grounding of an :class:`~agr_plan.pddl.problem.AgrProblem`.

Algorithm: (1) a delete-relaxed fixpoint over both agents' action schemas,
where each schema's parameters are bound by joining its positive top-level
precondition atoms against the atoms reached so far (parameters that no such
atom binds range over their type) -- the cross product of all parameters is
never enumerated; conditional effects fire in the relaxation when their
positive condition atoms are reached.  (2) Predicates that no effect touches
are static: their atoms are evaluated against ``:init`` and compiled away,
as are fluent atoms that are never reached (always false) and equalities.
(3) The remaining atoms get bit positions in sorted name order and every
condition is brought to disjunctive normal form.
"""

from __future__ import annotations

import re
from collections import defaultdict
from typing import Callable, Iterable, Iterator, Union

from agr_plan.errors import GroundingError
from agr_plan.pddl import ast
from agr_plan.pddl.problem import AgrProblem
from agr_plan.task.task import FALSE, TRUE, Condition, Effect, GroundTask, Operator, RewardTerm, Sensor

#: A ground formula: an atom name, True/False, or ("not"|"and"|"or", children).
GFormula = Union[str, bool, tuple]
MAX_DNF_CLAUSES = 256
MAX_OPERATORS = 2_000_000


def natural_key(name: str) -> tuple:
    """Sort key that orders ``p2`` before ``p10`` (deterministic, no hashing)."""
    return tuple(int(t) if t.isdigit() else t for t in re.split(r"(\d+)", name))


def atom_name(pred: str, args: tuple[str, ...]) -> str:
    return f"({' '.join((pred, *args))})"


class FactStore:
    """Reached facts by predicate, with hash indices on one argument position
    built on demand and kept up to date as facts are added (so a join looks
    up ``adj c3_4 ?`` instead of scanning every ``adj`` fact)."""

    def __init__(self) -> None:
        self.by_pred: dict[str, set[tuple[str, ...]]] = defaultdict(set)
        self._index: dict[tuple[str, int], dict[str, list[tuple[str, ...]]]] = {}
        self._positions: dict[str, list[int]] = defaultdict(list)

    def add(self, pred: str, tup: tuple[str, ...]) -> bool:
        facts = self.by_pred[pred]
        if tup in facts:
            return False
        facts.add(tup)
        for pos in self._positions.get(pred, ()):
            self._index[(pred, pos)].setdefault(tup[pos], []).append(tup)
        return True

    def size(self, pred: str) -> int:
        return len(self.by_pred.get(pred, ()))

    def candidates(self, pred: str, pos: int | None, value: str | None) -> tuple[tuple[str, ...], ...]:
        """Facts of ``pred`` (whose argument ``pos`` equals ``value``)."""
        if pos is None:
            return tuple(self.by_pred.get(pred, ()))
        key = (pred, pos)
        idx = self._index.get(key)
        if idx is None:
            idx = self._index[key] = {}
            for tup in self.by_pred.get(pred, ()):
                idx.setdefault(tup[pos], []).append(tup)
            self._positions[pred].append(pos)
        return tuple(idx.get(value, ()))


def _no_check(stage: str) -> None:
    pass


class _Grounder:
    def __init__(self, problem: AgrProblem, check: Callable[[str], None] | None = None) -> None:
        self.p = problem
        self.check = check or _no_check
        self.by_type: dict[str, tuple[str, ...]] = {}
        self._typed_cache: dict[ast.Params, dict[str, frozenset[str]]] = {}
        self.fluent_predicates = ast.written_predicates(problem.target_actions + problem.observer_actions)
        self.init_names = frozenset(atom_name(a.predicate, a.args) for a in problem.init)
        self.static_facts = FactStore()
        for a in problem.init:
            if a.predicate not in self.fluent_predicates:
                self.static_facts.add(a.predicate, a.args)

    def quantified(self, params: ast.Params, condition: ast.Formula | None,
                   b: dict[str, str]) -> Iterator[dict[str, str]]:
        """Bindings of ``params`` (extending ``b``) for a ``forall`` effect,
        observe or sensor: joined against the static facts of the positive
        top-level atoms of ``condition`` (a binding that fails them could
        never fire), the remaining parameters ranging over their types."""
        names = {v for v, _ in params}
        lits = []
        if condition is not None:
            for a in _top_atoms(condition):
                if a.predicate not in self.fluent_predicates and any(x in names for x in a.args):
                    lits.append(ast.Atom(a.predicate, tuple(b.get(x, x) if x not in names else x
                                                            for x in a.args), a.loc))
        for nb in self.bindings(params, lits, self.static_facts, {}):
            yield {**b, **nb}

    def forall_bindings(self, e: ast.ForallEffect, b: dict[str, str]) -> Iterator[dict[str, str]]:
        cond = e.effects[0].condition if len(e.effects) == 1 and isinstance(e.effects[0], ast.When) else None
        return self.quantified(e.params, cond, b)

    def objects(self, typ: str) -> tuple[str, ...]:
        if typ not in self.by_type:
            self.by_type[typ] = self.p.objects_of(typ)
        return self.by_type[typ]

    # -- instantiation -------------------------------------------------
    def instantiate(self, f: ast.Formula, b: dict[str, str]) -> GFormula:
        if isinstance(f, ast.Atom):
            return atom_name(f.predicate, tuple(b.get(x, x) for x in f.args))
        if isinstance(f, ast.Not):
            return ("not", self.instantiate(f.arg, b))
        if isinstance(f, ast.And):
            return ("and", tuple(self.instantiate(x, b) for x in f.args))
        if isinstance(f, ast.Or):
            return ("or", tuple(self.instantiate(x, b) for x in f.args))
        if isinstance(f, ast.Equals):
            return b.get(f.left, f.left) == b.get(f.right, f.right)
        if isinstance(f, ast.Quantified):
            parts = tuple(self.instantiate(f.body, {**b, **dict(zip((v for v, _ in f.params), combo))})
                          for combo in self.combos(f.params))
            return ("and" if f.universal else "or", parts)
        raise AssertionError(f)

    def combos(self, params: ast.Params) -> Iterator[tuple[str, ...]]:
        def rec(i: int, acc: tuple[str, ...]) -> Iterator[tuple[str, ...]]:
            if i == len(params):
                yield acc
                return
            for o in self.objects(params[i][1]):
                yield from rec(i + 1, acc + (o,))
        return rec(0, ())

    def truth(self, name: str, reached: set[str]) -> bool | None:
        pred = name[1:].split(" ", 1)[0].rstrip(")")
        if pred not in self.fluent_predicates:
            return name in self.init_names
        if name not in reached:
            return False
        return None

    def simplify(self, f: GFormula, reached: set[str]) -> GFormula:
        if isinstance(f, bool):
            return f
        if isinstance(f, str):
            t = self.truth(f, reached)
            return f if t is None else t
        op, args = f
        if op == "not":
            x = self.simplify(args, reached)
            return (not x) if isinstance(x, bool) else ("not", x)
        out = []
        for a in args:
            x = self.simplify(a, reached)
            if isinstance(x, bool):
                if x == (op == "or"):
                    return x
                continue
            out.append(x)
        if not out:
            return op == "and"
        return out[0] if len(out) == 1 else (op, tuple(out))

    # -- relaxed reachability ------------------------------------------
    def _unify(self, lit: ast.Atom, tup: tuple[str, ...], b: dict[str, str],
               types: dict[str, frozenset[str]]) -> dict[str, str] | None:
        nb = b
        for x, o in zip(lit.args, tup):
            if x in types:
                bound = nb.get(x)
                if bound is None:
                    if o not in types[x]:
                        return None
                    if nb is b:
                        nb = dict(b)
                    nb[x] = o
                elif bound != o:
                    return None
            elif x != o:
                return None
        return nb

    def _typed(self, params: ast.Params) -> dict[str, frozenset[str]]:
        key = params
        t = self._typed_cache.get(key)
        if t is None:
            t = self._typed_cache[key] = {v: frozenset(self.objects(ty)) for v, ty in params}
        return t

    def bindings(self, params: ast.Params, literals: list[ast.Atom], facts: FactStore,
                 start: dict[str, str]) -> Iterator[dict[str, str]]:
        """Extensions of ``start`` that match every atom of ``literals``
        against ``facts``; parameters no literal binds range over their type."""
        typed = self._typed(params)
        literals = _join_order(literals, start, typed, facts)

        def rec(i: int, b: dict[str, str]) -> Iterator[dict[str, str]]:
            if i == len(literals):
                free = [(v, t) for v, t in params if v not in b]
                for combo in self.combos(tuple(free)):
                    yield {**b, **dict(zip((v for v, _ in free), combo))}
                return
            lit = literals[i]
            pos = value = None
            for k, x in enumerate(lit.args):
                v = b.get(x) if x in typed else x
                if v is not None:
                    pos, value = k, v
                    break
            for tup in facts.candidates(lit.predicate, pos, value):
                nb = self._unify(lit, tup, b, typed)
                if nb is not None:
                    yield from rec(i + 1, nb)
        return rec(0, start)

    def reach(self) -> tuple[set[str], list[tuple[str, ast.Action, dict[str, str]]]]:
        """Semi-naive delete-relaxed fixpoint: every newly reached fact is
        joined once with each schema atom of its predicate; bindings whose
        full precondition (or an effect's condition) does not yet hold in
        the relaxation are re-checked after every round."""
        reached = set(self.init_names)
        facts = FactStore()
        for a in self.p.init:
            facts.add(a.predicate, a.args)
        schemas = [("target", a) for a in self.p.target_actions] + [("observer", a) for a in self.p.observer_actions]
        by_pred: dict[str, list[tuple[str, ast.Action, int, list[ast.Atom]]]] = defaultdict(list)
        seen: dict[tuple[str, tuple[str, ...]], tuple[str, ast.Action, dict[str, str]]] = {}
        waiting: dict[tuple[str, tuple[str, ...]], tuple[str, ast.Action, dict[str, str]]] = {}
        pending: list[tuple[GFormula, tuple[ast.Effect, ...], dict[str, str]]] = []
        queue: list[tuple[str, tuple[str, ...]]] = []

        def add(name: str) -> None:
            if name not in reached:
                reached.add(name)
                pred, *args = name[1:-1].split(" ")
                facts.add(pred, tuple(args))
                queue.append((pred, tuple(args)))

        def effects(effs: tuple[ast.Effect, ...], b: dict[str, str]) -> None:
            for e in effs:
                if isinstance(e, ast.Literal):
                    if e.positive:
                        add(atom_name(e.atom.predicate, tuple(b.get(x, x) for x in e.atom.args)))
                elif isinstance(e, ast.When):
                    cond = self.instantiate(e.condition, b)
                    if _relaxed_holds(cond, reached, self):
                        effects(e.effects, b)
                    else:
                        pending.append((cond, e.effects, b))
                elif isinstance(e, ast.ForallEffect):
                    for nb in self.forall_bindings(e, b):
                        effects(e.effects, nb)

        def fire(agent: str, a: ast.Action, b: dict[str, str]) -> None:
            key = (a.name, tuple(b[v] for v, _ in a.params))
            if key in seen:
                return
            if not _relaxed_holds(self.instantiate(a.precondition, b), reached, self):
                waiting[key] = (agent, a, b)
                return
            waiting.pop(key, None)
            seen[key] = (agent, a, b)
            if len(seen) > MAX_OPERATORS:
                raise GroundingError(
                    f"more than {MAX_OPERATORS} ground actions (limit); reached {len(reached)} atoms so far")
            effects(a.effects, b)

        typed_of = {a.name: {v: frozenset(self.objects(t)) for v, t in a.params} for _, a in schemas}
        for agent, a in schemas:
            types = dict(a.params)
            lits = [x for x in _top_atoms(a.precondition) if any(v in types for v in x.args)]
            if not lits:
                for b in self.bindings(a.params, [], facts, {}):
                    fire(agent, a, b)
            for i, lit in enumerate(lits):
                by_pred[lit.predicate].append((agent, a, i, lits))
            # ground literals (no parameter) only filter; checked in fire()
        for a in self.p.init:
            queue.append((a.predicate, a.args))
        while True:
            while queue:
                pred, tup = queue.pop()
                if not len(queue) & 1023:
                    self.check("ground")
                for agent, a, i, lits in by_pred.get(pred, ()):
                    typed = typed_of[a.name]
                    start = self._unify(lits[i], tup, {}, typed)
                    if start is None:
                        continue
                    for b in self.bindings(a.params, lits[:i] + lits[i + 1:], facts, start):
                        fire(agent, a, b)
            before = len(reached)
            for agent, a, b in list(waiting.values()):
                fire(agent, a, b)
            still = []
            for cond, effs, b in pending:
                if _relaxed_holds(cond, reached, self):
                    effects(effs, b)
                else:
                    still.append((cond, effs, b))
            pending[:] = still
            if not queue and len(reached) == before:
                break
        return reached, sorted(seen.values(), key=lambda x: (
            x[0] != "target", natural_key(atom_name(x[1].name, tuple(x[2][v] for v, _ in x[1].params)))))


def _join_order(literals: list[ast.Atom], bound: Iterable[str], params: dict[str, frozenset[str]],
                facts: FactStore) -> list[ast.Atom]:
    """The order in which :meth:`_Grounder.bindings` joins ``literals``:
    greedily a literal with an argument already bound (by ``bound``, the
    literals before it, or a constant) -- it is looked up by that argument
    (:meth:`FactStore.candidates`) instead of scanned --, among those the
    one with the fewest arguments left to bind, then the fewest facts.
    Binding early what later literals share keeps the partial bindings few:
    sokoban's ``push``, five parameters over four literals, met each new
    robot position with every clear cell times every box before its
    ``adjacent`` literals cut them.  The order changes only how fast the
    bindings come, not which."""
    rest = list(literals)
    bound = set(bound)

    def key(k: int) -> tuple[bool, int, int]:
        a = rest[k]
        unbound = sum(1 for x in a.args if x in params and x not in bound)
        return (unbound == len(a.args), unbound, facts.size(a.predicate))

    out = []
    while rest:
        lit = rest.pop(min(range(len(rest)), key=key))
        out.append(lit)
        bound.update(x for x in lit.args if x in params)
    return out


def _relaxed_holds(f: GFormula, reached: set[str], g: _Grounder) -> bool:
    """Delete-relaxed truth: negative literals are assumed satisfiable."""
    if isinstance(f, bool):
        return f
    if isinstance(f, str):
        t = g.truth(f, reached)
        return True if t is None else t
    op, args = f
    if op == "not":
        inner = args
        if isinstance(inner, str):
            t = g.truth(inner, reached)
            return True if t is None else not t
        return True
    if op == "and":
        return all(_relaxed_holds(x, reached, g) for x in args)
    return any(_relaxed_holds(x, reached, g) for x in args)


def _top_atoms(f: ast.Formula) -> list[ast.Atom]:
    if isinstance(f, ast.Atom):
        return [f]
    if isinstance(f, ast.And):
        return [a for x in f.args for a in _top_atoms(x)]
    return []


def to_dnf(f: GFormula, index: dict[str, int], what: str) -> Condition:
    """Negation normal form, then distribution; refuses more than
    :data:`MAX_DNF_CLAUSES` clauses."""
    clauses = _dnf(f, index, False, what)
    # drop contradictory clauses and duplicates, keep a sorted order
    out = sorted({c for c in clauses if not c[0] & c[1]})
    if any(c == (0, 0) for c in out):
        return TRUE
    return Condition(tuple(out)) if out else FALSE


def _dnf(f: GFormula, index: dict[str, int], negated: bool, what: str) -> list[tuple[int, int]]:
    if isinstance(f, bool):
        return [(0, 0)] if f != negated else []
    if isinstance(f, str):
        bit = 1 << index[f]
        return [(0, bit)] if negated else [(bit, 0)]
    op, args = f
    if op == "not":
        return _dnf(args, index, not negated, what)
    conj = (op == "and") != negated
    parts = [_dnf(a, index, negated, what) for a in args]
    if not conj:
        return [c for p in parts for c in p]
    acc = [(0, 0)]
    for p in parts:
        acc = [(a[0] | c[0], a[1] | c[1]) for a in acc for c in p]
        if len(acc) > MAX_DNF_CLAUSES:
            raise GroundingError(
                f"the condition of {what} has more than {MAX_DNF_CLAUSES} disjuncts in DNF (limit)")
    return acc


def ground(problem: AgrProblem, check: Callable[[str], None] | None = None) -> GroundTask:
    """Ground ``problem`` into a :class:`GroundTask` (see module docstring).
    ``check``: a stage limit (:class:`agr_plan.limits.StageLimit`), called
    with ``"ground"`` every thousand facts, actions or sensors."""
    g = _Grounder(problem, check)
    reached, bound = g.reach()
    fluent = sorted((n for n in reached if g.truth(n, reached) is None), key=natural_key)
    index = {n: i for i, n in enumerate(fluent)}
    observer_mask = 0
    for n, i in index.items():
        if n[1:-1].split(" ", 1)[0] in problem.observer_predicates:
            observer_mask |= 1 << i

    def cond(f: GFormula, what: str) -> Condition:
        return to_dnf(g.simplify(f, reached), index, what)

    target_ops: list[Operator] = []
    observer_ops: list[Operator] = []
    for k, (agent, a, b) in enumerate(bound):
        if not k & 1023:
            g.check("ground")
        args = tuple(b[v] for v, _ in a.params)
        name = atom_name(a.name, args)
        pre = cond(g.instantiate(a.precondition, b), f"action {name}")
        if pre.is_false:
            continue
        effects: list[Effect] = []
        rewards: list[RewardTerm] = []
        costs: list[float] = []
        _ground_effects(g, a.effects, b, TRUE, effects, rewards, costs, index, reached, name)
        observes = 0
        for ob in a.observes:
            for combo in g.combos(ob.params):
                bb = {**b, **dict(zip((v for v, _ in ob.params), combo))}
                n = atom_name(ob.atom.predicate, tuple(bb.get(x, x) for x in ob.atom.args))
                if n in index:
                    observes |= 1 << index[n]
        if agent == "target":
            cost = sum(costs) if problem.target_uses_costs else 1.0
            op = Operator(name, a.name, args, pre, tuple(effects), (), cost, 0)
            if any(not r.condition.is_true for r in rewards if r.amount) and problem.target_uses_costs:
                raise GroundingError(f"target action {name} has a conditional cost (not supported)")
            target_ops.append(op)
        else:
            observer_ops.append(Operator(name, a.name, args, pre, tuple(effects), tuple(rewards), 0.0, observes))
    sensors: list[Sensor] = []
    for s in problem.sensors:
        for k, b in enumerate(g.quantified(s.params, s.condition, {})):
            if not k & 1023:
                g.check("ground")
            combo = tuple(b[v] for v, _ in s.params)
            n = atom_name(s.sense.predicate, tuple(b.get(x, x) for x in s.sense.args))
            if n not in index:
                continue  # never true: sensing it tells nothing
            c = cond(g.instantiate(s.condition, b), f"sensor {s.name}")
            if not c.is_false:
                sensors.append(Sensor(atom_name(s.name, combo), c, index[n]))
    goals = tuple(cond(("and", tuple(atom_name(x.predicate, x.args) for x in h.atoms)), f"goal {h}")
                  for h in problem.goals)
    ogoal = cond(g.instantiate(problem.observer_goal, {}), "the observer's goal") \
        if problem.observer_goal is not None else None
    init = 0
    for n in g.init_names:
        if n in index:
            init |= 1 << index[n]
    return GroundTask(tuple(fluent), init, tuple(target_ops), tuple(observer_ops), tuple(sensors),
                      goals, tuple(str(h) for h in problem.goals), ogoal, observer_mask, index)


def _ground_effects(g: _Grounder, effects: tuple[ast.Effect, ...], b: dict[str, str], condition: Condition,
                    out: list[Effect], rewards: list[RewardTerm], costs: list[float],
                    index: dict[str, int], reached: set[str], what: str) -> None:
    adds = dels = 0
    for e in effects:
        if isinstance(e, ast.Literal):
            n = atom_name(e.atom.predicate, tuple(b.get(x, x) for x in e.atom.args))
            if n not in index:
                continue  # an unreached atom (delete of a false atom); adds are always reached
            if e.positive:
                adds |= 1 << index[n]
            else:
                dels |= 1 << index[n]
        elif isinstance(e, ast.Reward):
            rewards.append(RewardTerm(condition, e.amount))
            if condition.is_true:
                costs.append(e.cost)
        elif isinstance(e, ast.When):
            inner = to_dnf(g.simplify(g.instantiate(e.condition, b), reached), index, what)
            c = _conjoin(condition, inner, what)
            if not c.is_false:
                _ground_effects(g, e.effects, b, c, out, rewards, costs, index, reached, what)
        elif isinstance(e, ast.ForallEffect):
            for nb in g.forall_bindings(e, b):
                _ground_effects(g, e.effects, nb,
                                condition, out, rewards, costs, index, reached, what)
    if adds or dels:
        out.append(Effect(condition, adds, dels))


def _conjoin(a: Condition, b: Condition, what: str) -> Condition:
    clauses = sorted({(x[0] | y[0], x[1] | y[1]) for x in a.clauses for y in b.clauses
                      if not (x[0] | y[0]) & (x[1] | y[1])})
    if len(clauses) > MAX_DNF_CLAUSES:
        raise GroundingError(f"an effect condition of {what} has more than {MAX_DNF_CLAUSES} disjuncts (limit)")
    return Condition(tuple(clauses))
