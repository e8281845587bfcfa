"""Malformed inputs: every one must raise an AgrError subclass whose one-line
message starts with ``file:line:col`` of the offending construct and names it.

Each test starts from the corridor texts (``corridor_files(2)``), changes one
thing, writes the three files into ``tmp_path`` and loads them.  Expected
lines and columns are computed from the text the test wrote (the line of the
offending token), never copied from the error.
"""

from __future__ import annotations

from pathlib import Path

import pytest

from agr_plan.errors import AgrError, GoalsError, InputError, PddlSemanticError, PddlSyntaxError
from agr_plan.generators.corridor import corridor_files
from agr_plan.pddl.loader import load_agr_problem

BASE = corridor_files(2)
DOMAIN, OBSERVER, GOALS = BASE["domain.pddl"], BASE["observer.pddl"], BASE["goals.txt"]


# --------------------------------------------------------------------------- helpers


def sub(text: str, old: str, new: str) -> str:
    """Replace the single occurrence of ``old`` (the mutation must be unambiguous)."""
    assert text.count(old) == 1, f"{old!r} occurs {text.count(old)} times"
    return text.replace(old, new)


def pos_of(text: str, needle: str, nth: int = 1) -> tuple[int, int]:
    """1-based (line, column) of the ``nth`` occurrence of ``needle``."""
    idx = -1
    for _ in range(nth):
        idx = text.index(needle, idx + 1)
    line = text.count("\n", 0, idx) + 1
    col = idx - (text.rfind("\n", 0, idx) + 1) + 1
    return line, col


def line_of(text: str, needle: str, nth: int = 1) -> int:
    return pos_of(text, needle, nth)[0]


class Inputs:
    """The three (or more) files of one test case."""

    def __init__(self, tmp_path: Path, domain: str = DOMAIN, observer: str = OBSERVER,
                 goals: str = GOALS) -> None:
        self.dir = tmp_path
        self.domain = self.write("domain.pddl", domain)
        self.observer = self.write("observer.pddl", observer)
        self.goals = self.write("goals.txt", goals)

    def write(self, name: str, text: str) -> Path:
        path = self.dir / name
        path.write_text(text, encoding="utf-8")
        return path

    def load(self, **kw):
        return load_agr_problem(self.domain, self.observer, self.goals, **kw)


def check(err: AgrError, cls: type, path: Path, line: int | None, *words: str,
          col: int | None = None) -> str:
    """The common contract: class, one line, file, line (and column), words."""
    assert type(err) is cls, f"{type(err).__name__}: {err}"
    msg = str(err)
    assert "\n" not in msg and "\r" not in msg, msg
    assert "Traceback" not in msg
    assert err.location is not None
    assert err.location.file == str(path)
    if line is None:
        assert msg.startswith(f"{path}: "), msg
    else:
        assert err.location.line == line, msg
        assert err.location.column >= 1, msg
        assert msg.startswith(f"{path}:{line}:{err.location.column}: "), msg
    if col is not None:
        assert err.location.column == col, msg
    low = err.message.lower()  # the message proper: the tmp_path prefix holds the test's name
    for w in words:
        assert w.lower() in low, f"{w!r} not in {msg!r}"
    return msg


def fails(inputs: Inputs, **kw) -> AgrError:
    with pytest.raises(AgrError) as info:
        inputs.load(**kw)
    return info.value


# --------------------------------------------------------------------------- S-expressions


def test_missing_paren_at_end_points_at_unclosed_problem(tmp_path):
    text = DOMAIN.rstrip()[:-1] + "\n"  # drop the problem's last ')'
    inp = Inputs(tmp_path, domain=text)
    line, col = pos_of(text, "(define (problem")
    check(fails(inp), PddlSyntaxError, inp.domain, line, "missing ')'", col=col)


def test_missing_paren_inside_action_points_at_define_and_hints_at_action(tmp_path):
    # the move action loses its closing ')': the whole domain is then unclosed
    text = sub(DOMAIN, "(at ?to)))", "(at ?to))")
    inp = Inputs(tmp_path, domain=text)
    line, col = pos_of(text, "(define (domain")
    msg = check(fails(inp), PddlSyntaxError, inp.domain, line, "missing ')'", col=col)
    move_line, move_col = pos_of(text, "(:action move")
    assert f"{move_line}:{move_col}" in msg  # indentation hint names the real culprit


def test_stray_paren_at_end(tmp_path):
    text = DOMAIN + ")\n"
    inp = Inputs(tmp_path, domain=text)
    line = text.count("\n")  # the ')' sits on the last line
    check(fails(inp), PddlSyntaxError, inp.domain, line, "unbalanced ')'", col=1)


def test_stray_paren_inside_domain_says_where_define_was_closed(tmp_path):
    text = sub(DOMAIN, "(at ?to)))", "(at ?to))))")
    inp = Inputs(tmp_path, domain=text)
    # the extra ')' closes (define (domain ...)) early, so the domain's own last
    # ')' (end of the pass action's line) is the one left over
    stray_line = line_of(text, "(passed ?p))))")
    stray_col = pos_of(text, "(passed ?p))))")[1] + len("(passed ?p))))") - 1
    msg = check(fails(inp), PddlSyntaxError, inp.domain, stray_line, "unbalanced ')'", col=stray_col)
    closed_line, closed_col = pos_of(text, "(at ?to))))")
    assert f"{closed_line}:{closed_col + len('(at ?to))))') - 1}" in msg


def test_token_outside_any_list(tmp_path):
    text = "garbage\n" + DOMAIN
    inp = Inputs(tmp_path, domain=text)
    check(fails(inp), PddlSyntaxError, inp.domain, 1, "garbage", col=1)


@pytest.mark.parametrize("text", ["", "; only a comment\n\n", "   \n"])
def test_file_without_define(tmp_path, text):
    inp = Inputs(tmp_path, observer=text)
    check(fails(inp), PddlSyntaxError, inp.observer, 1, "define")


def test_top_level_list_that_is_not_define(tmp_path):
    text = "; a domain without define\n(domain corridor-target (:types pos))\n"
    inp = Inputs(tmp_path, domain=text)
    check(fails(inp), PddlSyntaxError, inp.domain, 2, "define", col=1)


@pytest.mark.parametrize("text, needle, word", [
    ("(define)\n", "(define)", "define"),
    ("(define ())\n", "()", "domain"),
    ("(define (domain))\n", "(domain)", "domain"),
    ("(define (domain d)\n  (:action))\n", "(:action)", ":action"),
    ("(define (domain d)\n  (:sensor))\n", "(:sensor)", ":sensor"),
    ("(define (domain d)\n  (:action :parameters ()))\n", ":parameters", "name"),
    ("(define (domain d)\n  ())\n", "()", "section"),
    ("(define (domain d)\n  (:predicates ()))\n", "()", "predicate"),
    ("(define (domain d)\n  (:action a :parameters))\n", ":parameters", ":parameters"),
    ("(define (domain d)\n  (:action a :parameters (?x) :parameters (?y)))\n",
     ":parameters (?y)", "twice"),
    ("(define (domain d)\n  (:action a :parameters (?x ?x)))\n", "?x)", "?x"),
    ("(define (domain d)\n  (:predicates (p ?x))\n  (:action a :effect (p)))\n", "(p)", "arity"),
    ("(define (domain d)\n  (:predicates (p ?x))\n  (:action a :effect (not)))\n", "(not)", "not"),
    ("(define (domain d)\n  (:predicates (p x)))\n", "x)", "variable"),
])
def test_truncated_or_odd_forms_are_agr_errors(tmp_path, text, needle, word):
    """Forms cut short must not surface as IndexError / AttributeError."""
    inp = Inputs(tmp_path, domain=text)
    line, col = pos_of(text, needle)
    check(fails(inp), PddlSyntaxError if word not in ("arity",) else PddlSemanticError,
          inp.domain, line, word, col=col)


def test_problem_without_sections(tmp_path):
    text = sub(OBSERVER, "(:domain corridor-observer)", "()")
    inp = Inputs(tmp_path, observer=text)
    line, col = pos_of(text, "  ()\n")
    check(fails(inp), PddlSyntaxError, inp.observer, line, "section", col=col + 2)


# --------------------------------------------------------------------------- domain symbols


def test_unknown_predicate_in_precondition(tmp_path):
    text = sub(DOMAIN, "(adj ?from ?to))", "(adjacent ?from ?to))")
    inp = Inputs(tmp_path, domain=text)
    line, col = pos_of(text, "(adjacent")
    check(fails(inp), PddlSemanticError, inp.domain, line, "unknown predicate", "adjacent", col=col)


def test_unknown_predicate_in_init(tmp_path):
    text = sub(DOMAIN, "(:init (at p0)", "(:init (att p0)")
    inp = Inputs(tmp_path, domain=text)
    line, col = pos_of(text, "(att p0)")
    check(fails(inp), PddlSemanticError, inp.domain, line, "unknown predicate", "att", ":init", col=col)


def test_unknown_type_in_predicate(tmp_path):
    text = sub(DOMAIN, "(open ?p - pos)", "(open ?p - door)")
    inp = Inputs(tmp_path, domain=text)
    line = line_of(text, "(open ?p - door)")
    check(fails(inp), PddlSemanticError, inp.domain, line, "unknown type", "door")


def test_unknown_type_of_object(tmp_path):
    text = sub(DOMAIN, "p2 - pos)", "p2 - place)")
    inp = Inputs(tmp_path, domain=text)
    line, col = pos_of(text, "place")
    check(fails(inp), PddlSemanticError, inp.domain, line, "unknown type", "place", col=col)


def test_unknown_type_of_object_in_separate_problem_file(tmp_path):
    split = DOMAIN.index("(define (problem")
    problem = sub(DOMAIN[split:], "p2 - pos)", "p2 - place)")
    inp = Inputs(tmp_path, domain=DOMAIN[:split])
    ppath = inp.write("template.pddl", problem)
    line, col = pos_of(problem, "place")
    check(fails(inp, target_problem=ppath), PddlSemanticError, ppath, line,
          "unknown type", "place", "m2", col=col)


def test_unknown_object_in_init(tmp_path):
    text = sub(DOMAIN, "(:init (at p0)", "(:init (at p7)")
    inp = Inputs(tmp_path, domain=text)
    line = line_of(text, "(at p7)")
    check(fails(inp), PddlSemanticError, inp.domain, line, "unknown object", "p7")


def test_unknown_constant_in_action_body(tmp_path):
    text = sub(OBSERVER, "(when (at ?p) (open ?p))", "(when (at p0) (open ?p))")
    inp = Inputs(tmp_path, observer=text)
    line, col = pos_of(text, "p0)")
    check(fails(inp), PddlSemanticError, inp.observer, line, "unknown constant", "p0", col=col)


def test_wrong_arity_in_precondition(tmp_path):
    text = sub(DOMAIN, "(adj ?from ?to))", "(adj ?from))")
    inp = Inputs(tmp_path, domain=text)
    line, col = pos_of(text, "(adj ?from)")
    check(fails(inp), PddlSemanticError, inp.domain, line, "arity", "adj", col=col)


def test_wrong_arity_in_init(tmp_path):
    text = sub(DOMAIN, "(:init (at p0)", "(:init (at p0 p1)")
    inp = Inputs(tmp_path, domain=text)
    line, col = pos_of(text, "(at p0 p1)")
    check(fails(inp), PddlSemanticError, inp.domain, line, "arity", "'at'", ":init", col=col)


def test_type_mismatch_in_init(tmp_path):
    dom = sub(DOMAIN, "(:types pos)", "(:types pos door)")
    dom = sub(dom, "(:objects m2 m1 p0 p1 p2 - pos)", "(:objects m2 m1 p0 p1 p2 - pos d - door)")
    dom = sub(dom, "(:init (at p0)", "(:init (at d)")
    obs = sub(OBSERVER, "(:types pos)", "(:types pos door)")
    inp = Inputs(tmp_path, domain=dom, observer=obs)
    line = line_of(dom, "(at d)")
    check(fails(inp), PddlSemanticError, inp.domain, line, "type mismatch", "door")


def test_unbound_variable(tmp_path):
    text = sub(DOMAIN, "(at ?to)))", "(at ?dest)))")
    inp = Inputs(tmp_path, domain=text)
    line, col = pos_of(text, "?dest")
    check(fails(inp), PddlSemanticError, inp.domain, line, "unbound variable", "?dest", col=col)


def test_duplicate_parameter(tmp_path):
    text = sub(DOMAIN, "(?from ?to - pos)", "(?from ?from - pos)")
    inp = Inputs(tmp_path, domain=text)
    line, col = pos_of(text, "?from - pos")
    check(fails(inp), PddlSyntaxError, inp.domain, line, "?from", "twice", col=col)


# --------------------------------------------------------------------------- unsupported PDDL


@pytest.mark.parametrize("req", [":durative-actions", ":object-fluents",
                                 ":derived-predicates", ":timed-initial-literals"])
def test_unsupported_requirement(tmp_path, req):
    text = sub(DOMAIN, ":strips :typing)", f":strips :typing {req})")
    inp = Inputs(tmp_path, domain=text)
    line, col = pos_of(text, req)
    # names the requirement, says what to do and lists what is read instead
    check(fails(inp), PddlSemanticError, inp.domain, line, "unsupported requirement", req, "remove it",
          ":strips", ":numeric-fluents", col=col)


def test_unsupported_requirement_in_problem(tmp_path):
    text = sub(OBSERVER, "(:domain corridor-observer)",
               "(:domain corridor-observer)\n  (:requirements :durative-actions)")
    inp = Inputs(tmp_path, observer=text)
    line, col = pos_of(text, ":durative-actions")
    check(fails(inp), PddlSemanticError, inp.observer, line, "unsupported requirement",
          ":durative-actions", col=col)


def test_derived_predicate_is_refused(tmp_path):
    text = sub(DOMAIN, "\n  (:action move",
               "\n  (:derived (free ?p - pos) (not (at ?p)))\n  (:action move")
    inp = Inputs(tmp_path, domain=text)
    line, col = pos_of(text, "(:derived")
    check(fails(inp), PddlSemanticError, inp.domain, line, "unsupported construct", ":derived", col=col)


def test_numeric_effect_on_another_function(tmp_path):
    text = sub(OBSERVER, "(increase (reward) 10)", "(increase (fuel) 10)")
    inp = Inputs(tmp_path, observer=text)
    line, col = pos_of(text, "(fuel)")
    check(fails(inp), PddlSemanticError, inp.observer, line, "unsupported construct", "fuel", col=col)


def test_assign_effect(tmp_path):
    text = sub(OBSERVER, "(increase (reward) 10)", "(assign (reward) 10)")
    inp = Inputs(tmp_path, observer=text)
    line, col = pos_of(text, "(assign")
    check(fails(inp), PddlSemanticError, inp.observer, line, "unsupported construct", "assign", col=col)


def test_numeric_function_declaration(tmp_path):
    text = sub(OBSERVER, "(:functions (reward) (goal-reward))", "(:functions (reward) (fuel ?p - pos))")
    inp = Inputs(tmp_path, observer=text)
    line, col = pos_of(text, "(fuel")
    check(fails(inp), PddlSemanticError, inp.observer, line, "unsupported construct", "fuel", col=col)


def test_numeric_comparison_in_precondition(tmp_path):
    text = sub(OBSERVER, ":effect (increase (reward) 10)",
               ":precondition (> (reward) 3)\n    :effect (increase (reward) 10)")
    inp = Inputs(tmp_path, observer=text)
    line, col = pos_of(text, "(>")
    check(fails(inp), PddlSemanticError, inp.observer, line, "unsupported construct", "(>", col=col)


@pytest.mark.parametrize("amount", ["inf", "nan", "1e999"])
def test_non_finite_reward(tmp_path, amount):
    text = sub(OBSERVER, "(increase (reward) 10)", f"(increase (reward) {amount})")
    inp = Inputs(tmp_path, observer=text)
    line, col = pos_of(text, amount)
    check(fails(inp), PddlSemanticError, inp.observer, line, "finite", "reward", col=col)


@pytest.mark.parametrize("old,amount", [("(increase (reward) 10)", "(increase (reward) 1e308)"),
                                        ("(decrease (reward) 2)", "(decrease (reward) 2e12)"),
                                        ("(= (goal-reward) 200)", "(= (goal-reward) -1e13)")])
def test_absurdly_large_number(tmp_path, old, amount):
    # 1e308 is finite, but two of them overflow: refused where it is written
    text = sub(OBSERVER, old, amount)
    inp = Inputs(tmp_path, observer=text)
    number = amount.split()[-1].rstrip(")")
    line, col = pos_of(text, number)
    check(fails(inp), PddlSemanticError, inp.observer, line, number, "too large", "1e+12", col=col)


def test_numeric_initial_value_on_another_function(tmp_path):
    text = sub(OBSERVER, "(= (goal-reward) 200)", "(= (fuel) 200)")
    inp = Inputs(tmp_path, observer=text)
    line, col = pos_of(text, "(= (fuel)")
    check(fails(inp), PddlSemanticError, inp.observer, line, "unsupported construct", "numeric", col=col)


def test_unsupported_metric(tmp_path):
    text = sub(OBSERVER, "(:metric maximize (reward))", "(:metric minimize (total-time))")
    inp = Inputs(tmp_path, observer=text)
    line, col = pos_of(text, "(:metric")
    check(fails(inp), PddlSemanticError, inp.observer, line, ":metric", col=col)


def test_unknown_domain_section(tmp_path):
    text = sub(DOMAIN, "(:types pos)", "(:types pos)\n  (:constraints (always (at p0)))")
    inp = Inputs(tmp_path, domain=text)
    line, col = pos_of(text, "(:constraints")
    check(fails(inp), PddlSyntaxError, inp.domain, line, ":constraints", col=col)


def test_negated_observe_is_refused(tmp_path):
    text = sub(OBSERVER, ":observe (forall (?p - pos) (at ?p))", ":observe (not (at p0))")
    inp = Inputs(tmp_path, observer=text)
    line, col = pos_of(text, "(not (at p0))")
    check(fails(inp), PddlSemanticError, inp.observer, line, ":observe", "not", col=col)


# --------------------------------------------------------------------------- merging


def test_shared_predicate_with_conflicting_signature(tmp_path):
    text = sub(OBSERVER, "(open ?p - pos)", "(open ?p ?q - pos)")
    text = sub(text, "(when (at ?p) (open ?p))", "(when (at ?p) (open ?p ?p))")  # consistent use
    inp = Inputs(tmp_path, observer=text)
    line, col = pos_of(text, "(open ?p ?q - pos)")
    msg = check(fails(inp), PddlSemanticError, inp.observer, line, "'open'", "signature", col=col)
    assert f"{inp.domain}:{line_of(DOMAIN, '(open ?p - pos)')}" in msg  # names the other declaration


def test_object_with_two_types_in_one_problem(tmp_path):
    dom = sub(DOMAIN, "(:types pos)", "(:types pos door)")
    dom = sub(dom, "(:objects m2 m1 p0 p1 p2 - pos)", "(:objects m2 m1 p0 p1 p2 - pos\n    p1 - door)")
    inp = Inputs(tmp_path, domain=dom)
    line, col = pos_of(dom, "p1 - door")
    check(fails(inp), PddlSemanticError, inp.domain, line, "'p1'", "door", "pos", col=col)


def test_object_with_two_types_across_files(tmp_path):
    obs = sub(OBSERVER, "(:types pos)", "(:types pos door)")
    obs = sub(obs, "(:domain corridor-observer)", "(:domain corridor-observer)\n  (:objects p1 - door)")
    inp = Inputs(tmp_path, observer=obs)
    line, col = pos_of(obs, "p1 - door")
    msg = check(fails(inp), PddlSemanticError, inp.observer, line, "'p1'", "door", "pos", col=col)
    assert f"{inp.domain}:{line_of(DOMAIN, '(:objects')}" in msg


def test_constant_with_two_types(tmp_path):
    obs = sub(OBSERVER, "(:types pos)", "(:types pos door)\n  (:constants p0 - door)")
    inp = Inputs(tmp_path, observer=obs)
    line, col = pos_of(obs, "p0 - door")
    check(fails(inp), PddlSemanticError, inp.observer, line, "'p0'", "door", col=col)


def test_type_with_two_parents(tmp_path):
    dom = sub(DOMAIN, "(:types pos)", "(:types pos door - object)")
    obs = sub(OBSERVER, "(:types pos)", "(:types door - pos pos)")
    inp = Inputs(tmp_path, domain=dom, observer=obs)
    line, col = pos_of(obs, "door - pos")
    check(fails(inp), PddlSemanticError, inp.observer, line, "type 'door'", "parent", col=col)


def test_observe_on_target_action(tmp_path):
    text = sub(DOMAIN, "(passed ?p))))", "(passed ?p))\n    :observe (at ?p)))")
    inp = Inputs(tmp_path, domain=text)
    line = line_of(text, ":observe")
    check(fails(inp), PddlSemanticError, inp.domain, line, ":observe", "'pass'")


def test_sensor_in_target_file(tmp_path):
    text = sub(DOMAIN, "\n  (:action move",
               "\n  (:sensor see :parameters (?p - pos) :condition (at ?p) :sense (open ?p))\n"
               "  (:action move")
    inp = Inputs(tmp_path, domain=text)
    line, col = pos_of(text, "(:sensor")
    check(fails(inp), PddlSemanticError, inp.domain, line, ":sensor", col=col)


def test_sensor_without_sense(tmp_path):
    text = sub(OBSERVER, "\n  (:action idle",
               "\n  (:sensor look :parameters (?p - pos) :condition (open ?p))\n  (:action idle")
    inp = Inputs(tmp_path, observer=text)
    line, col = pos_of(text, "(:sensor")
    check(fails(inp), PddlSyntaxError, inp.observer, line, "'look'", ":sense", col=col)


def test_action_defined_by_both_agents(tmp_path):
    text = sub(OBSERVER, "(:action idle", "(:action move")
    inp = Inputs(tmp_path, observer=text)
    line, col = pos_of(text, "(:action move")
    msg = check(fails(inp), PddlSemanticError, inp.observer, line, "'move'", "both", col=col)
    assert f"{inp.domain}:{line_of(DOMAIN, '(:action move')}" in msg


def test_goal_reward_in_target_init(tmp_path):
    text = sub(DOMAIN, "(:init (at p0)", "(:init (at p0) (= (goal-reward) 5)")
    inp = Inputs(tmp_path, domain=text)
    line, col = pos_of(text, "(= (goal-reward)")
    check(fails(inp), PddlSemanticError, inp.domain, line, "goal-reward", "observer", col=col)


def test_target_file_without_problem(tmp_path):
    text = DOMAIN[:DOMAIN.index("(define (problem")]
    inp = Inputs(tmp_path, domain=text)
    line = line_of(text, "(define (domain")
    check(fails(inp), PddlSyntaxError, inp.domain, line, "target problem", "`target_problem`")


def test_two_domains_in_one_file(tmp_path):
    text = DOMAIN + sub(OBSERVER[:OBSERVER.index("(define (problem")], "corridor-observer", "second")
    inp = Inputs(tmp_path, domain=text)
    line, col = pos_of(text, "(define (domain", nth=2)
    check(fails(inp), PddlSyntaxError, inp.domain, line, "exactly one", "domain", col=col)


def test_target_problem_given_twice(tmp_path):
    inp = Inputs(tmp_path)
    ppath = inp.write("template.pddl", DOMAIN[DOMAIN.index("(define (problem"):])
    line, col = pos_of(DOMAIN, "(define (problem")
    check(fails(inp, target_problem=ppath), PddlSemanticError, inp.domain, line, "twice", col=col)


# --------------------------------------------------------------------------- goals


def goals_case(tmp_path, old: str, new: str) -> tuple[Inputs, str]:
    text = sub(GOALS, old, new)
    return Inputs(tmp_path, goals=text), text


def test_goal_over_unknown_predicate(tmp_path):
    inp, text = goals_case(tmp_path, "(passed p1)", "(gone p1)")
    line, col = pos_of(text, "(gone p1)")
    check(fails(inp), GoalsError, inp.goals, line, "unknown predicate", "gone", col=col)


def test_goal_over_unknown_object(tmp_path):
    inp, text = goals_case(tmp_path, "(passed p1)", "(passed   p7)")
    line, col = pos_of(text, "p7")
    check(fails(inp), GoalsError, inp.goals, line, "unknown object", "p7", col=col)


def test_goal_with_wrong_arity(tmp_path):
    inp, text = goals_case(tmp_path, "(passed p1)", "(passed p1 p2)")
    line, col = pos_of(text, "(passed p1 p2)")
    check(fails(inp), GoalsError, inp.goals, line, "arity", "passed", col=col)


def test_goal_with_a_variable(tmp_path):
    inp, text = goals_case(tmp_path, "(passed p1)", "(passed ?p)")
    line, col = pos_of(text, "?p")
    check(fails(inp), GoalsError, inp.goals, line, "variable", "?p", col=col)


def test_goal_type_mismatch(tmp_path):
    dom = sub(DOMAIN, "(:types pos)", "(:types pos door)")
    dom = sub(dom, "(:objects m2 m1 p0 p1 p2 - pos)", "(:objects m2 m1 p0 p1 p2 - pos d1 - door)")
    obs = sub(OBSERVER, "(:types pos)", "(:types pos door)")
    goals = GOALS + "(passed d1)\n"
    inp = Inputs(tmp_path, domain=dom, observer=obs, goals=goals)
    line, col = pos_of(goals, "d1")
    check(fails(inp), GoalsError, inp.goals, line, "type mismatch", "d1", col=col)


@pytest.mark.parametrize("text", ["", "\n\n", "; nothing here\n   ; still nothing\n\n"])
def test_empty_goals_file(tmp_path, text):
    inp = Inputs(tmp_path, goals=text)
    check(fails(inp), GoalsError, inp.goals, 1, "empty", "goal")


def test_duplicate_goal_names_both_lines(tmp_path):
    text = GOALS + "(passed p0)   ; again\n"
    inp = Inputs(tmp_path, goals=text)
    first, second = line_of(text, "(passed p0)"), line_of(text, "(passed p0)", nth=2)
    msg = check(fails(inp), GoalsError, inp.goals, second, "duplicate goal", col=1)
    assert f"line {first}" in msg


def test_duplicate_goal_in_another_order(tmp_path):
    text = "(passed p0), (passed p1)\n(passed m1)\n (PASSED P1),(passed p0)\n"
    inp = Inputs(tmp_path, goals=text)
    msg = check(fails(inp), GoalsError, inp.goals, 3, "duplicate goal", col=2)
    assert "line 1" in msg


def test_garbage_between_goal_atoms(tmp_path):
    inp, text = goals_case(tmp_path, "(passed p1)", "(passed p1),  and (passed p2)")
    line, col = pos_of(text, " and (")
    check(fails(inp), GoalsError, inp.goals, line, "'and'", "between atoms", col=col + 1)


def test_garbage_after_goal_atoms(tmp_path):
    inp, text = goals_case(tmp_path, "(passed p1)", "(passed p1) passed p2")
    line, col = pos_of(text, "passed p2")
    check(fails(inp), GoalsError, inp.goals, line, "passed p2", col=col)


@pytest.mark.parametrize("new, needle, offset", [
    ("(passed p1", "(passed p1", 0),       # the '(' that is never closed
    ("passed p1)", "passed p1)", 0),       # text that is not an atom
    ("(passed p1) )", " )", 1),            # a ')' without '('
    ("(passed p1)), (passed p2)", ")), ", 1),
    ("(passed p1), (passed p2", "(passed p2", 0),
    ("(passed (p1))", "(passed (p1))", 8),  # no nested terms: points at the inner '(' 
])
def test_unbalanced_goal_line(tmp_path, new, needle, offset):
    inp, text = goals_case(tmp_path, "(passed p1)", new)
    line, col = pos_of(text, needle)
    check(fails(inp), GoalsError, inp.goals, line, col=col + offset)


def test_empty_goal_atom(tmp_path):
    inp, text = goals_case(tmp_path, "(passed p1)", "(passed p1), ( )")
    line, col = pos_of(text, "( )")
    check(fails(inp), GoalsError, inp.goals, line, "empty atom", col=col)


def test_goal_line_of_only_commas(tmp_path):
    inp, text = goals_case(tmp_path, "(passed p1)", " , ,")
    line = line_of(text, " , ,")
    check(fails(inp), GoalsError, inp.goals, line, "no atom")


# --------------------------------------------------------------------------- prior


def test_prior_with_too_few_weights(tmp_path):
    inp = Inputs(tmp_path)
    text = "; weights\n1\n2\n\n3\n"
    prior = inp.write("prior.txt", text)
    with pytest.raises(AgrError) as info:
        inp.load(prior_path=prior)
    check(info.value, GoalsError, prior, text.count("\n"), "3 weight", "5 goal")


def test_prior_with_too_many_weights(tmp_path):
    inp = Inputs(tmp_path)
    text = "1\n1\n1\n1\n1\n; sixth:\n1\n1\n"
    prior = inp.write("prior.txt", text)
    with pytest.raises(AgrError) as info:
        inp.load(prior_path=prior)
    check(info.value, GoalsError, prior, 7, "7 weight", "5 goal", col=1)


@pytest.mark.parametrize("bad, word", [("-0.5", "non-negative"), ("nan", "finite"),
                                       ("inf", "finite"), ("heavy", "number")])
def test_prior_with_a_bad_weight(tmp_path, bad, word):
    inp = Inputs(tmp_path)
    text = f"1\n1\n  {bad}\n1\n1\n"
    prior = inp.write("prior.txt", text)
    with pytest.raises(AgrError) as info:
        inp.load(prior_path=prior)
    check(info.value, GoalsError, prior, 3, word, bad, col=3)


def test_prior_of_zeros(tmp_path):
    inp = Inputs(tmp_path)
    prior = inp.write("prior.txt", "0\n0\n0\n0\n0\n")
    with pytest.raises(AgrError) as info:
        inp.load(prior_path=prior)
    check(info.value, GoalsError, prior, 1, "sum")


# --------------------------------------------------------------------------- files


@pytest.mark.parametrize("role", ["domain", "observer", "goals", "prior", "target_problem",
                                  "observer_problem"])
def test_missing_file_is_an_input_error(tmp_path, role):
    inp = Inputs(tmp_path)
    missing = tmp_path / "nowhere" / f"{role}.txt"
    kw = {}
    if role in ("domain", "observer", "goals"):
        setattr(inp, role, missing)
    elif role == "target_problem":
        inp.domain = inp.write("domain-only.pddl", DOMAIN[:DOMAIN.index("(define (problem")])
        kw[role] = missing
    elif role == "observer_problem":
        inp.observer = inp.write("observer-only.pddl", OBSERVER[:OBSERVER.index("(define (problem")])
        kw[role] = missing
    else:
        kw["prior_path"] = missing
    err = fails(inp, **kw)
    assert isinstance(err, InputError)
    msg = check(err, type(err), missing, None, "cannot read")
    assert "no such file" in msg.lower()


def test_directory_instead_of_file(tmp_path):
    inp = Inputs(tmp_path)
    inp.goals = tmp_path
    err = fails(inp)
    assert isinstance(err, InputError)
    check(err, type(err), tmp_path, None, "cannot read")


# --------------------------------------------------------------------------- odds and ends


def test_locations_in_a_crlf_file_with_byte_order_mark(tmp_path):
    text = "\ufeff" + sub(DOMAIN, "(adj ?from ?to))", "(adjacent ?from ?to))").replace("\n", "\r\n")
    inp = Inputs(tmp_path, domain=text)
    line, col = pos_of(text.replace("\r\n", "\n").lstrip("\ufeff"), "(adjacent")
    check(fails(inp), PddlSemanticError, inp.domain, line, "adjacent", col=col)


def test_unknown_object_in_observer_goal(tmp_path):
    text = sub(OBSERVER, "(:metric maximize (reward))", "(:goal (open p9))\n  (:metric maximize (reward))")
    inp = Inputs(tmp_path, observer=text)
    line, col = pos_of(text, "p9")
    check(fails(inp), PddlSemanticError, inp.observer, line, "unknown object", "p9", col=col)


def test_comma_inside_a_goal_atom(tmp_path):
    inp, text = goals_case(tmp_path, "(passed p1)", "(passed p1,)")
    line, col = pos_of(text, ",)")
    check(fails(inp), GoalsError, inp.goals, line, "','", col=col)


def test_missing_paren_in_flush_left_template_gives_no_false_hint(tmp_path):
    # GR benchmark templates write sections flush left; that alone is no hint
    domain, problem = DOMAIN[:DOMAIN.index("(define (problem")], (
        "(define (problem p)\n(:domain corridor-target)\n(:objects\np0 p1 - pos\n)\n"
        "(:init\n(at p0)\n)\n(:goal (and\n<HYPOTHESIS>\n))\n")  # the final ')' is missing
    inp = Inputs(tmp_path, domain=domain)
    ppath = inp.write("template.pddl", problem)
    msg = check(fails(inp, target_problem=ppath), PddlSyntaxError, ppath, 1, "missing ')'", col=1)
    assert "indentation" not in msg


# --------------------------------------------------------------------------- once silently accepted


def test_problem_for_another_domain(tmp_path):
    text = sub(OBSERVER, "(:domain corridor-observer)", "(:domain corridor-target)")
    inp = Inputs(tmp_path, observer=text)
    line, col = pos_of(text, "(:domain corridor-target)")
    msg = check(fails(inp), PddlSemanticError, inp.observer, line, "(:domain corridor-target)",
                "(domain corridor-observer)", col=col)
    assert f"{inp.observer}:{line_of(text, '(define (domain')}" in msg  # names the domain it is read with


def test_separate_problem_file_for_another_domain(tmp_path):
    start = DOMAIN.index("(define (problem")
    template = sub(DOMAIN[start:], "(:domain corridor-target)", "(:domain blocks)")
    inp = Inputs(tmp_path, domain=DOMAIN[:start])
    tpl = inp.write("template.pddl", template)
    line, col = pos_of(template, "(:domain blocks)")
    check(fails(inp, target_problem=tpl), PddlSemanticError, tpl, line, "(:domain blocks)", "corridor-target",
          col=col)


def test_duplicate_goal_reward(tmp_path):
    text = sub(OBSERVER, "(= (goal-reward) 200)", "(= (goal-reward) 200)\n         (= (goal-reward) 50)")
    inp = Inputs(tmp_path, observer=text)
    line, col = pos_of(text, "(= (goal-reward) 50)")
    msg = check(fails(inp), PddlSemanticError, inp.observer, line, "(goal-reward)", "twice", col=col)
    assert f"{inp.observer}:{line_of(text, '(= (goal-reward) 200)')}" in msg


@pytest.mark.parametrize("effect", ["(increase (reward) 3)", "(when (at ?to) (decrease (reward) 3))"])
def test_reward_effect_on_a_target_action(tmp_path, effect):
    text = sub(DOMAIN, "(at ?to)))", f"(at ?to) {effect}))")
    inp = Inputs(tmp_path, domain=text)
    needle = effect if effect.startswith("(increase") else "(decrease (reward) 3)"
    line, col = pos_of(text, needle)
    check(fails(inp), PddlSemanticError, inp.domain, line, "target action 'move'", "reward",
          "(increase (total-cost) N)", col=col)


@pytest.mark.parametrize("effect", ["(decrease (total-cost) 2)", "(increase (total-cost) -2)"])
def test_negative_target_cost(tmp_path, effect):
    text = sub(DOMAIN, "(at ?to)))", f"(at ?to) {effect}))")
    inp = Inputs(tmp_path, domain=text)
    line, col = pos_of(text, effect)
    check(fails(inp), PddlSemanticError, inp.domain, line, "'move'", "negative cost", col=col)


@pytest.mark.parametrize("fn", ["reward", "total-cost"])
def test_nonzero_initial_objective(tmp_path, fn):
    text = sub(OBSERVER, "(= (goal-reward) 200)", f"(= (goal-reward) 200) (= ({fn}) 5)")
    inp = Inputs(tmp_path, observer=text)
    line, col = pos_of(text, f"(= ({fn}) 5)")
    check(fails(inp), PddlSemanticError, inp.observer, line, f"(= ({fn}) 5)", f"(= ({fn}) 0)", col=col)


def test_zero_initial_objective_is_standard_and_accepted(tmp_path):
    text = sub(OBSERVER, "(= (goal-reward) 200)", "(= (goal-reward) 200) (= (total-cost) 0) (= (reward) 0)")
    assert Inputs(tmp_path, observer=text).load().goal_reward == 200


@pytest.mark.parametrize("metric", ["(:metric minimize (reward))", "(:metric maximize (total-cost))"])
def test_metric_in_the_wrong_direction_is_refused(tmp_path, metric):
    text = sub(OBSERVER, "(:metric maximize (reward))", metric)
    inp = Inputs(tmp_path, observer=text)
    line, col = pos_of(text, metric)
    # the message names the construct and lists exactly the forms that are accepted
    check(fails(inp), PddlSemanticError, inp.observer, line, metric, "(:metric maximize (reward))",
          "(:metric minimize (total-cost))", col=col)


@pytest.mark.parametrize("depth", [500, 101])
def test_too_deep_nesting_names_the_construct(tmp_path, depth):
    # (and (and ... (at ?from))) in move's precondition, the innermost '(' at level `depth`
    cond = "(at ?from)"
    for _ in range(depth - 4):  # define, :action, the outer (and ...) hold three levels
        cond = f"(and {cond})"
    text = sub(DOMAIN, ":precondition (and (at ?from) (adj ?from ?to))", f":precondition (and {cond} (adj ?from ?to))")
    inp = Inputs(tmp_path, domain=text)
    line, outer = pos_of(text, ":precondition (and")
    col = outer + len(":precondition ") + 5 * (101 - 3)  # the '(' that opens level 101
    msg = check(fails(inp), PddlSyntaxError, inp.domain, line, "nesting too deep", "level 101", "'(and ...'",
                col=col)
    assert "recursion" not in msg


def test_nesting_at_the_limit_is_read(tmp_path):
    cond = "(at ?from)"
    for _ in range(100 - 4):
        cond = f"(and {cond})"
    text = sub(DOMAIN, ":precondition (and (at ?from) (adj ?from ?to))", f":precondition (and {cond} (adj ?from ?to))")
    p = Inputs(tmp_path, domain=text).load()
    assert [a.name for a in p.target_actions] == ["move", "pass"]
