"""A second, independent check of our reader and grounder: tarski's.

tarski (Francès, Ramírez et al.) reads the classical part -- the target's
domain and start problem -- of the bundled domains and of three benchmark
domains, and its reachability grounder (an answer-set program solved by
clingo) computes the ground actions and the fluent atoms reachable from the
start under the delete relaxation.  Ours must agree: the same objects,
predicate signatures, action parameters and initial atoms, the same ground
target operators and the same fluent atoms.

One known difference is normalised, on tarski's side and from tarski's own
reading of the schema: its relaxation ignores negated equalities, so it keeps
groundings such as ``(stack a a)`` that a top-level ``(not (= ?x ?y))``
rules out; ours evaluates equality while grounding.  Skipped when tarski (or
clingo, its grounder's solver) is absent.
"""

from __future__ import annotations

import tarfile
from pathlib import Path

import pytest

tarski_io = pytest.importorskip("tarski.io")
pytest.importorskip("clingo")

from tarski.grounding import LPGroundingStrategy  # noqa: E402
from tarski.syntax import Atom, CompoundFormula, Connective  # noqa: E402
from tarski.syntax.builtins import BuiltinPredicateSymbol  # noqa: E402

from agr_plan.pddl.loader import load_agr_sources  # noqa: E402
from agr_plan.pddl.parser import parse_pddl_text  # noqa: E402
from agr_plan.pddl.source import Source  # noqa: E402
from agr_plan.task.ground import ground  # noqa: E402
from tests.helpers import DOMAINS, GR_DATASETS  # noqa: E402

#: an observer that can only wait: grounding then sees the target's domain alone
IDLE_OBSERVER = ("(define (domain idle-observer) (:requirements :strips) (:predicates)\n"
                 "  (:action idle :parameters ()))\n"
                 "(define (problem idle) (:domain idle-observer) (:init))\n")


def tarski_problem(tmp_path: Path, domain: str, problem: str):
    (tmp_path / "domain.pddl").write_text(domain)
    (tmp_path / "problem.pddl").write_text(problem)
    reader = tarski_io.PDDLReader(raise_on_error=True)
    reader.parse_domain(str(tmp_path / "domain.pddl"))
    return reader.parse_instance(str(tmp_path / "problem.pddl"))


def distinct_parameters(action) -> list[tuple[int, int]]:
    """Index pairs of parameters that a top-level ``(not (= ?a ?b))`` of the
    action's precondition (as tarski read it) requires to differ."""
    params = [str(p.symbol) for p in action.parameters]
    pre = action.precondition
    conjuncts = pre.subformulas if isinstance(pre, CompoundFormula) and pre.connective == Connective.And else (pre,)
    pairs = []
    for c in conjuncts:
        if isinstance(c, CompoundFormula) and c.connective == Connective.Not:
            (inner,) = c.subformulas
            if isinstance(inner, Atom) and inner.predicate.symbol == BuiltinPredicateSymbol.EQ:
                a, b = (str(t) for t in inner.subterms)
                if a in params and b in params:
                    pairs.append((params.index(a), params.index(b)))
    return pairs


def name(symbol: str, args) -> str:
    return "(" + " ".join([symbol.lower()] + [str(a).lower() for a in args]) + ")"


def tarski_grounding(problem) -> tuple[set[str], set[str]]:
    """(ground action names, reachable fluent atoms) by tarski's grounder."""
    g = LPGroundingStrategy(problem)
    actions = set()
    for schema, bindings in g.ground_actions().items():
        distinct = distinct_parameters(problem.get_action(schema))
        for args in bindings:
            if all(args[i] != args[j] for i, j in distinct):
                actions.add(name(schema, args))
    atoms = {name(v.symbol.name, v.binding) for v in g.ground_state_variables()}
    return actions, atoms


def compare(tmp_path: Path, domain: str, problem: str, goals: str) -> None:
    theirs = tarski_problem(tmp_path, domain, problem)
    # the reader: objects, predicates, action parameters, initial atoms
    domains, problems = parse_pddl_text(domain + "\n" + problem, "domain+problem")
    dom, prob = domains[0], problems[0]
    lang = theirs.language
    assert {a.name: len(a.params) for a in dom.actions} == \
        {n.lower(): len(a.parameters) for n, a in theirs.actions.items()}
    their_preds = {str(p.symbol).lower(): p.arity for p in lang.predicates if not p.builtin}
    assert {p: len(sig) for p, sig in dom.predicates.items()} == their_preds
    assert set(prob.objects) | set(dom.constants) == {str(c.symbol).lower() for c in lang.constants()}
    their_init = {name(a.predicate.symbol, a.subterms) for a in theirs.init.as_atoms()}
    assert {str(a) for a in prob.init} == their_init
    # the grounding: target operators and reachable fluent atoms
    ours = ground(load_agr_sources(Source("<domain>", domain), Source("<observer>", IDLE_OBSERVER),
                                   Source("<goals>", goals), target_problem=Source("<problem>", problem)))
    actions, atoms = tarski_grounding(theirs)
    assert {op.name for op in ours.target_operators} == actions
    assert set(ours.atoms) == atoms
    assert actions  # a check that compares something


def with_goal(problem: str, goal: str) -> str:
    """tarski needs a :goal; ours are the goals file (and may be absent)."""
    return problem if ":goal" in problem else problem.rstrip()[:-1] + f" (:goal {goal}))\n"


@pytest.mark.parametrize("bundled", ["corridor", "map"])
def test_bundled_target_domains_agree_with_tarski(tmp_path, bundled):
    text = (DOMAINS / bundled / "domain.pddl").read_text()
    cut = text.index("(define (problem")
    goals = (DOMAINS / bundled / "goals.txt").read_text()
    compare(tmp_path, text[:cut], with_goal(text[cut:], "(and)"), goals)


@pytest.mark.skipif(not GR_DATASETS.is_dir(), reason="the goal-recognition benchmarks are not here")
@pytest.mark.parametrize("folder", ["blocks-world", "easy-ipc-grid", "logistics"])
def test_benchmark_domains_agree_with_tarski(tmp_path, folder):
    archive = sorted((GR_DATASETS / folder / "100").glob("*.tar.bz2"))[0]
    with tarfile.open(archive) as tar:
        files = {m.name.split("/")[-1]: tar.extractfile(m).read().decode() for m in tar.getmembers() if m.isfile()}
    hyp = files["hyps.dat"].splitlines()[0]
    problem = files["template.pddl"].replace("<HYPOTHESIS>", hyp.replace(",", " "))
    compare(tmp_path, files["domain.pddl"], problem, files["hyps.dat"])
