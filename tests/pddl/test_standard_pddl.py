"""Standard PDDL that agr-plan accepts: ``:numeric-fluents`` / ``:fluents``
requirements (meaning the reward functions), ``(either t1 t2)`` types, and
``?`` starting a token (``(at?a ?c)``, as Fast Downward's tokenizer reads
it) -- each checked against an equivalent file written without the
construct, so the expected result never comes from the code under test."""

from __future__ import annotations

import tarfile
from pathlib import Path

import pytest

from agr_plan.compile import compile_agr
from agr_plan.contingent.exact import AndOrSearch
from agr_plan.errors import PddlSemanticError, PddlSyntaxError
from agr_plan.pddl.loader import load_agr_problem
from agr_plan.pddl.sexpr import read_sexprs
from agr_plan.task.ground import ground
from tests.helpers import GR_DATASETS as DATASETS, write_files


#: a zeno-travel-like target: `at` over (either person aircraft), and
#: tokens glued to their variables as in the zeno-travel GR benchmark
ZENO_DOMAIN = """(define (domain zeno-lite)
  (:requirements :strips :typing)
  (:types aircraft person city)
  (:predicates (at ?x - (either person aircraft) ?c - city) (in ?p - person ?a - aircraft)
               (plane?a - aircraft))
  (:action board :parameters (?p - person ?a - aircraft ?c - city)
    :precondition (and (at?p ?c) (at ?a?c) (plane?a))
    :effect (and (not (at ?p ?c)) (in ?p ?a)))
  (:action debark :parameters (?p - person ?a - aircraft ?c - city)
    :precondition (and (in ?p ?a) (at ?a ?c))
    :effect (and (not (in ?p ?a)) (at ?p ?c)))
  (:action fly :parameters (?a - aircraft ?from ?to - city)
    :precondition (at ?a ?from)
    :effect (and (not (at ?a ?from)) (at ?a ?to))))
(define (problem zeno-lite-start) (:domain zeno-lite)
  (:objects plane1 - aircraft alice bob - person c1 c2 c3 - city)
  (:init (at plane1 c1) (at alice c2) (at bob c1) (plane plane1)))
"""
ZENO_OBSERVER = """(define (domain zeno-watch)
  (:requirements :strips :typing REQ)
  (:types aircraft person city)
  (:predicates (at ?x - (either person aircraft) ?c - city))
  (:functions (reward) - number (goal-reward) - number)
  (:action wait :parameters () :effect (increase (reward) 1))
  (:action look :parameters (?c - city)
    :effect (decrease (reward) 1)
    :observe (forall (?p - person) (at ?p ?c))))
(define (problem zeno-watch-task) (:domain zeno-watch)
  (:init (= (goal-reward) 20))
  (:metric maximize (reward)))
"""
ZENO_GOALS = "(at alice c3)\n(at bob c3)\n(in alice plane1)\n"

#: the same task without either types or glued tokens
PLAIN_DOMAIN = (ZENO_DOMAIN.replace("(:types aircraft person city)", "(:types aircraft person - locatable city)")
                .replace("?x - (either person aircraft)", "?x - locatable")
                .replace("(plane?a - aircraft)", "(plane ?a - aircraft)")
                .replace("(at?p ?c) (at ?a?c) (plane?a)", "(at ?p ?c) (at ?a ?c) (plane ?a)"))
PLAIN_OBSERVER = (ZENO_OBSERVER.replace("(:types aircraft person city)", "(:types aircraft person - locatable city)")
                  .replace("?x - (either person aircraft)", "?x - locatable"))


def load(directory: Path, domain: str, observer: str, goals: str = ZENO_GOALS):
    return load_agr_problem(*write_files(directory, {"domain.pddl": domain, "observer.pddl": observer,
                                                     "goals.txt": goals}))


def test_question_mark_starts_a_token():
    glued = read_sexprs("(p (aircraft?a) (at?x ?c) (q ?a?b))", "f")[0]
    spaced = read_sexprs("(p (aircraft ?a) (at ?x ?c) (q ?a ?b))", "f")[0]

    def texts(node):
        return [texts(x) for x in node.items] if hasattr(node, "items") else node.text
    assert texts(glued) == texts(spaced) == ["p", ["aircraft", "?a"], ["at", "?x", "?c"], ["q", "?a", "?b"]]
    # columns still point at the characters
    assert [s.loc.column for s in glued.items[1].items] == [5, 13]


@pytest.mark.parametrize("req", [":numeric-fluents", ":fluents"])
def test_zeno_like_task_equals_its_plain_rewrite(tmp_path, req):
    zeno = load(tmp_path / "zeno", ZENO_DOMAIN, ZENO_OBSERVER.replace("REQ", req))
    plain = load(tmp_path / "plain", PLAIN_DOMAIN, PLAIN_OBSERVER.replace("REQ", ""))
    a, b = ground(zeno), ground(plain)
    assert a.atoms == b.atoms
    assert [o.name for o in a.target_operators] == [o.name for o in b.target_operators]
    assert [o.name for o in a.observer_operators] == [o.name for o in b.observer_operators]
    assert a.init == b.init and a.goals == b.goals
    # boarding needs the plane and the person in one city: bob at c1 boards at once
    assert "(board bob plane1 c1)" in [o.name for o in a.target_operators]
    # the person-typed observe ranges over persons only (no plane1 atom is observed)
    look = next(o for o in a.observer_operators if o.name == "(look c1)")
    assert {a.atoms[i] for i in range(len(a.atoms)) if look.observes >> i & 1} == {"(at alice c1)", "(at bob c1)"}
    va = AndOrSearch(compile_agr(zeno, horizon=4)).solve()
    vb = AndOrSearch(compile_agr(plain, horizon=4)).solve()
    assert va.exact and va.value == pytest.approx(vb.value, abs=1e-12)


def test_either_in_objects_constants_and_type_declarations(tmp_path):
    domain = """(define (domain ships)
  (:requirements :typing)
  (:types aircraft boat place - object seaplane - (either aircraft boat))
  (:constants hub - (either place boat))
  (:predicates (flies ?a - aircraft) (floats ?b - boat) (at ?x - (either aircraft boat) ?p - place))
  (:action fly :parameters (?a - aircraft ?p - place) :precondition (flies ?a) :effect (at ?a ?p))
  (:action sail :parameters (?b - boat ?p - place) :precondition (floats ?b) :effect (at ?b ?p)))
(define (problem ships-start) (:domain ships)
  (:objects s1 - seaplane jet - aircraft ferry - boat x - (either aircraft boat) home - place)
  (:init (flies s1) (floats s1) (flies jet) (floats ferry) (flies x) (floats x)))
"""
    observer = """(define (domain w) (:requirements :strips) (:action idle :parameters ()))
(define (problem w0) (:domain w) (:init))
"""
    p = load(tmp_path, domain, observer, "(at s1 home)\n(at ferry hub)\n")
    # declared `- (either a b)`: an a and a b; a parameter of (either a b): either
    assert p.objects_of("aircraft") == ("jet", "s1", "x")
    assert p.objects_of("boat") == ("ferry", "hub", "s1", "x")
    assert p.objects_of("place") == ("home", "hub")
    assert p.objects_of("(either aircraft boat)") == ("ferry", "hub", "jet", "s1", "x")
    names = {o.name for o in ground(p).target_operators}
    # s1 and x are aircraft and boats: they both fly and sail; jet only flies, ferry only sails
    assert {"(fly s1 home)", "(sail s1 home)", "(fly x hub)", "(sail x hub)", "(fly jet home)",
            "(sail ferry hub)"} <= names
    assert not {"(sail jet home)", "(fly ferry home)"} & names


@pytest.mark.parametrize("bad,what", [("(either)", "either"), ("(oneof a b)", "either"),
                                      ("(either (a))", "either")])
def test_malformed_either_is_refused_with_its_position(tmp_path, bad, what):
    domain = ZENO_DOMAIN.replace("?x - (either person aircraft)", f"?x - {bad}")
    with pytest.raises(PddlSyntaxError) as info:
        load(tmp_path, domain, ZENO_OBSERVER.replace("REQ", ""))
    line = domain[:domain.index(bad)].count("\n") + 1
    assert str(info.value).startswith(f"{tmp_path / 'domain.pddl'}:{line}:") and what in str(info.value)


def test_either_with_an_unknown_member_names_it(tmp_path):
    domain = ZENO_DOMAIN.replace("?x - (either person aircraft)", "?x - (either person boat)")
    with pytest.raises(PddlSemanticError, match=r"domain.pddl:4:\d+: unknown type 'boat'"):
        load(tmp_path, domain, ZENO_OBSERVER.replace("REQ", ""))


def test_unsupported_numeric_function_says_what_to_write(tmp_path):
    observer = ZENO_OBSERVER.replace("REQ", ":fluents").replace(
        "(goal-reward) - number)", "(goal-reward) - number (fuel ?a - aircraft))")
    with pytest.raises(PddlSemanticError) as info:
        load(tmp_path, ZENO_DOMAIN, observer)
    msg = str(info.value)
    assert msg.startswith(f"{tmp_path / 'observer.pddl'}:5:") and "(fuel ...)" in msg
    assert "(reward)" in msg and "(increase (reward) N)" in msg


# ------------------------------------------------------------------ the benchmarks still load


def _first_problem(domain: str) -> Path:
    tars = sorted((DATASETS / domain).glob("*/*.tar.bz2"))
    if not tars:
        pytest.skip(f"no benchmark archives under {DATASETS / domain}")
    return tars[0]


@pytest.mark.parametrize("domain", ["blocks-world", "easy-ipc-grid", "logistics"])
def test_benchmark_problems_still_load_and_ground(tmp_path, domain):
    with tarfile.open(_first_problem(domain)) as tar:
        for m in tar.getmembers():
            if Path(m.name).name in ("domain.pddl", "template.pddl", "hyps.dat") and m.isfile():
                (tmp_path / Path(m.name).name).write_bytes(tar.extractfile(m).read())  # type: ignore[union-attr]
    (tmp_path / "observer.pddl").write_text("(define (domain w) (:requirements :strips) (:action idle))\n"
                                            "(define (problem w0) (:domain w) (:init))\n")
    p = load_agr_problem(tmp_path / "domain.pddl", tmp_path / "observer.pddl", tmp_path / "hyps.dat",
                         target_problem=tmp_path / "template.pddl")
    task = ground(p)
    hyps = [ln for ln in (tmp_path / "hyps.dat").read_text().splitlines() if ln.strip()]
    assert len(task.goals) == len(set(frozenset(h.lower().replace(" ", "").split("),(")) for h in hyps))
    assert task.target_operators and not any(g.is_false for g in task.goals)
