"""The good path of the frontend: the bundled corridor, merging, separate
problem files, and the goal-recognition benchmark format (domain.pddl +
template.pddl + hyps.dat)."""

from __future__ import annotations

import tarfile
from pathlib import Path

import pytest

from agr_plan.generators.corridor import corridor_files, position_name
from agr_plan.pddl.ast import Atom
from agr_plan.pddl.loader import load_agr_problem
from tests.helpers import BLOCKS_ACTIONS, GR_DATASETS

ROOT = Path(__file__).resolve().parents[2]
CORRIDOR = ROOT / "domains" / "corridor"
GR_BLOCKS = GR_DATASETS / "blocks-world"

BASE = corridor_files(2)
DOMAIN, OBSERVER, GOALS = BASE["domain.pddl"], BASE["observer.pddl"], BASE["goals.txt"]


def sub(text: str, old: str, new: str) -> str:
    assert text.count(old) == 1, f"{old!r} occurs {text.count(old)} times"
    return text.replace(old, new)


def write(tmp_path: Path, name: str, text: str) -> Path:
    tmp_path.mkdir(parents=True, exist_ok=True)
    path = tmp_path / name
    path.write_text(text, encoding="utf-8")
    return path


def corridor(tmp_path: Path, domain: str = DOMAIN, observer: str = OBSERVER, goals: str = GOALS, **kw):
    return load_agr_problem(write(tmp_path, "domain.pddl", domain), write(tmp_path, "observer.pddl", observer),
                            write(tmp_path, "goals.txt", goals), **kw)


def init_set(problem) -> set[str]:
    return {str(a) for a in problem.init}


def split_problem(text: str) -> tuple[str, str]:
    """A domain+problem file cut into a domain file and a problem file."""
    at = text.index("(define (problem")
    return text[:at], text[at:]


# --------------------------------------------------------------------------- the bundled corridor


def test_bundled_corridor_loads_with_21_goals():
    p = load_agr_problem(CORRIDOR / "domain.pddl", CORRIDOR / "observer.pddl", CORRIDOR / "goals.txt")
    names = [position_name(i) for i in range(-10, 11)]
    assert len(p.goals) == 21
    assert [str(g) for g in p.goals] == [f"(passed {n})" for n in names]
    assert [g.line for g in p.goals] == list(range(2, 23))  # line 1 is a comment
    assert p.prior == pytest.approx([1 / 21] * 21)
    assert sum(p.prior) == pytest.approx(1.0)
    assert p.goal_reward == 200
    assert p.objects == {n: "pos" for n in names}
    assert p.objects_of("pos") == tuple(sorted(names))
    assert {a.name for a in p.target_actions} == {"move", "pass"}
    assert {a.name for a in p.observer_actions} == {"idle", "work", "observe", "open-door"}
    assert p.sensors == ()
    # the corridor's observer declares only shared predicates (at, open)
    assert p.observer_predicates == frozenset()
    assert p.predicates == {"at": ("pos",), "adj": ("pos", "pos"), "open": ("pos",), "passed": ("pos",)}
    assert "(at p0)" in init_set(p) and len(p.init) == 1 + 2 * 20
    observe = next(a for a in p.observer_actions if a.name == "observe")
    assert [(o.params, str(o.atom)) for o in observe.observes] == [((("?p", "pos"),), "(at ?p)")]
    assert p.files["target"] == str(CORRIDOR / "domain.pddl")
    assert p.files["target-problem"] == p.files["target"]


def test_generated_corridor_matches_the_bundled_files():
    for name, text in corridor_files(10).items():
        assert (CORRIDOR / name).read_text(encoding="utf-8") == text


# --------------------------------------------------------------------------- merging


OBSERVER_WITH_OWN_STATE = sub(
    sub(OBSERVER, "(:predicates (at ?p - pos) (open ?p - pos))",
        "(:predicates (at ?p - pos) (open ?p - pos) (busy) (watching ?p - pos))"),
    "(:init (= (goal-reward) 200))", "(:init (= (goal-reward) 200) (busy) (watching p1) (at p0))")


def test_observer_predicates_are_those_declared_only_in_the_observer_file(tmp_path):
    p = corridor(tmp_path, observer=OBSERVER_WITH_OWN_STATE)
    assert p.observer_predicates == frozenset({"busy", "watching"})
    assert p.predicates["busy"] == () and p.predicates["watching"] == ("pos",)
    # shared predicates keep their one signature
    assert p.predicates["at"] == ("pos",)


def test_merged_init_is_the_union_of_both_inits(tmp_path):
    target_only = corridor(tmp_path / "reference", observer=OBSERVER)
    p = corridor(tmp_path, observer=OBSERVER_WITH_OWN_STATE)
    assert init_set(p) == init_set(target_only) | {"(busy)", "(watching p1)"}
    # (at p0) is in both :init sections but appears once
    assert [str(a) for a in p.init].count("(at p0)") == 1
    assert len(p.init) == len(set(p.init))


def test_objects_with_the_same_name_are_one_object(tmp_path):
    obs = sub(OBSERVER, "(:domain corridor-observer)",
              "(:domain corridor-observer)\n  (:objects p0 p1 - pos desk - desk)")
    obs = sub(obs, "(:types pos)", "(:types pos desk)")
    p = corridor(tmp_path, observer=obs)
    assert p.objects["p0"] == "pos" and p.objects["desk"] == "desk"
    assert len(p.objects) == 6
    assert p.types["desk"] == "object"


def test_classical_observer_without_agr_extensions_loads(tmp_path):
    obs = """(define (domain plain-observer)
  (:requirements :strips :typing)
  (:types pos)
  (:predicates (done))
  (:action finish :parameters () :precondition (not (done)) :effect (done)))
(define (problem plain) (:domain plain-observer) (:init) (:goal (done)))
"""
    p = corridor(tmp_path, observer=obs)
    assert [a.name for a in p.observer_actions] == ["finish"]
    assert p.observer_predicates == frozenset({"done"})
    assert p.observer_goal == Atom("done", (), None)  # location is not compared
    assert p.goal_reward == 0.0 and p.observer_goal_reward == 0.0


def test_sensor_and_rewards_in_the_observer_file(tmp_path):
    obs = sub(OBSERVER, "\n  (:action idle",
              "\n  (:sensor look :parameters (?p - pos) :condition (open ?p) :sense (at ?p))\n  (:action idle")
    obs = sub(obs, "(= (goal-reward) 200)", "(= (goal-reward) 200) (= (observer-goal-reward) 7)")
    p = corridor(tmp_path, observer=obs, goal_reward=50)
    (s,) = p.sensors
    assert (s.name, s.params, str(s.sense)) == ("look", (("?p", "pos"),), "(at ?p)")
    assert p.goal_reward == 50  # the option wins over (= (goal-reward) 200)
    assert p.observer_goal_reward == 7


def test_prior_file_is_normalised(tmp_path):
    prior = write(tmp_path, "prior.txt", "; weights\n1\n1\n2   ; twice as likely\n0\n4\n")
    p = corridor(tmp_path, prior_path=prior)
    assert p.prior == pytest.approx([0.125, 0.125, 0.25, 0.0, 0.5])
    assert p.files["prior"] == str(prior)


def test_byte_order_mark_and_crlf_are_accepted(tmp_path):
    def dos(text: str) -> str:
        return "\ufeff" + text.replace("\n", "\r\n")
    p = corridor(tmp_path, domain=dos(DOMAIN), observer=dos(OBSERVER), goals=dos(GOALS))
    assert len(p.goals) == 5 and p.goals[0].line == 2
    assert "(at p0)" in init_set(p)


# --------------------------------------------------------------------------- separate problem files


def test_separate_target_and_observer_problem_files(tmp_path):
    combined = corridor(tmp_path / "reference")
    tdom, tprob = split_problem(DOMAIN)
    odom, oprob = split_problem(OBSERVER)
    p = load_agr_problem(write(tmp_path, "domain.pddl", tdom), write(tmp_path, "observer.pddl", odom),
                         write(tmp_path, "goals.txt", GOALS),
                         target_problem=write(tmp_path, "template.pddl", tprob),
                         observer_problem=write(tmp_path, "observer-problem.pddl", oprob))
    assert init_set(p) == init_set(combined)
    assert p.objects == combined.objects
    assert [str(g) for g in p.goals] == [str(g) for g in combined.goals]
    assert p.goal_reward == combined.goal_reward == 200
    assert p.files["target-problem"] == str(tmp_path / "template.pddl")
    assert p.files["observer-problem"] == str(tmp_path / "observer-problem.pddl")
    # locations of init atoms point into the problem file
    at_p0 = next(a for a in p.init if str(a) == "(at p0)")
    assert at_p0.loc.file == str(tmp_path / "template.pddl")
    assert at_p0.loc.line == tprob[:tprob.index("(at p0)")].count("\n") + 1


# --------------------------------------------------------------------------- benchmark format


BLOCKS_DOMAIN = """;;; a 4-op blocks world, written the way the GR benchmarks are
(define (domain BLOCKS)
  (:requirements :strips :typing :equality)
  (:types block)
  (:predicates (on ?x ?y - block) (ontable ?x - block) (clear ?x - block)
               (handempty) (holding ?x - block))
""" + BLOCKS_ACTIONS + ")\n"

BLOCKS_TEMPLATE = """(define (problem blocks_words)
\t(:domain blocks)
(:objects
A B C - block
)
(:init
(HANDEMPTY)
(CLEAR A) (ONTABLE A)
(CLEAR B) (ON B C) (ONTABLE C)
)
(:goal (and
<HYPOTHESIS>
))
)
"""

BLOCKS_HYPS = """(ON A B),(CLEAR A),(ONTABLE B)
(ON A C),(ON C B),(CLEAR A)
(CLEAR C),(ON C A), (ON A B)
"""

TRIVIAL_OBSERVER = """(define (domain watcher)
  (:requirements :strips)
  (:action idle :parameters ()))
(define (problem watch) (:domain watcher) (:init))
"""


def test_benchmark_format_with_template_and_hyps(tmp_path):
    p = load_agr_problem(write(tmp_path, "domain.pddl", BLOCKS_DOMAIN),
                         write(tmp_path, "observer.pddl", TRIVIAL_OBSERVER),
                         write(tmp_path, "hyps.dat", BLOCKS_HYPS),
                         target_problem=write(tmp_path, "template.pddl", BLOCKS_TEMPLATE))
    assert p.objects == {"a": "block", "b": "block", "c": "block"}
    assert init_set(p) == {"(handempty)", "(clear a)", "(ontable a)", "(clear b)", "(on b c)", "(ontable c)"}
    assert [str(g) for g in p.goals] == [
        "(on a b), (clear a), (ontable b)",
        "(on a c), (on c b), (clear a)",
        "(clear c), (on c a), (on a b)",
    ]
    # columns of atoms written without spaces after the commas
    assert [a.loc.column for a in p.goals[0].atoms] == [1, 10, 20]
    assert p.observer_predicates == frozenset()
    assert {a.name for a in p.target_actions} == {"pick-up", "put-down", "stack", "unstack"}
    assert [a.name for a in p.observer_actions] == ["idle"]


def _first_benchmark() -> Path:
    if not GR_BLOCKS.is_dir():
        pytest.skip(f"{GR_BLOCKS} is not available")
    tars = sorted(GR_BLOCKS.glob("*/*.tar.bz2"))
    if not tars:
        pytest.skip(f"no .tar.bz2 under {GR_BLOCKS}")
    return tars[0]


def test_real_blocks_world_benchmark_loads_as_target(tmp_path):
    archive = _first_benchmark()
    with tarfile.open(archive) as tar:
        for member in tar.getmembers():
            name = Path(member.name).name
            if name in ("domain.pddl", "template.pddl", "hyps.dat") and member.isfile():
                (tmp_path / name).write_bytes(tar.extractfile(member).read())  # type: ignore[union-attr]
    for name in ("domain.pddl", "template.pddl", "hyps.dat"):
        assert (tmp_path / name).is_file(), f"{archive} has no {name}"
    p = load_agr_problem(tmp_path / "domain.pddl", write(tmp_path, "observer.pddl", TRIVIAL_OBSERVER),
                         tmp_path / "hyps.dat", target_problem=tmp_path / "template.pddl")
    hyps = [line for line in (tmp_path / "hyps.dat").read_text().splitlines() if line.strip()]
    assert len(p.goals) == len(hyps) > 1
    assert p.prior == pytest.approx([1 / len(hyps)] * len(hyps))
    assert {a.name for a in p.target_actions} == {"pick-up", "put-down", "stack", "unstack"}
    assert set(p.objects.values()) == {"block"}
    assert "(handempty)" in init_set(p)
    for g, line in zip(p.goals, hyps):
        # names are case-insensitive: the atoms are the line, lower-cased
        assert str(g).replace(" ", "") == line.strip().lower().replace(" ", "")
        for atom in g.atoms:
            assert all(arg in p.objects for arg in atom.args)
