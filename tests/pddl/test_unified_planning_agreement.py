"""Independent check of our PDDL reader against unified-planning's.

unified-planning (the field's reference Python reader) parses the classical
part of every bundled domain -- the AGR extensions (``:observe`` with
``forall``, ``(:sensor ...)``) are cut out of the text first, since UP does
not read them -- and a few benchmark domains; objects, predicate
signatures, actions with their parameters and the initial state must agree
with what our loader and grounder see.  Skipped when UP is absent.
"""

from __future__ import annotations

import re
import tarfile
from pathlib import Path

import pytest

from agr_plan.pddl.parser import parse_pddl_text
from agr_plan.pddl.sexpr import read_sexprs
from tests.helpers import GR_DATASETS

up_io = pytest.importorskip("unified_planning.io")
ROOT = Path(__file__).resolve().parents[2]
DATASETS = GR_DATASETS


def _split(text: str, filename: str) -> tuple[str, str]:
    """(domain text, problem text) of a file holding both."""
    lines = text.splitlines(keepends=True)
    offsets = [0]
    for ln in lines:
        offsets.append(offsets[-1] + len(ln))

    def off(loc) -> int:
        return offsets[loc.line - 1] + loc.column - 1

    tops = read_sexprs(text, filename)
    parts = {t.items[1].head(): text[off(t.loc):off(t.end) + 1] for t in tops}
    return parts["domain"], parts["problem"]


def _strip_extensions(text: str) -> str:
    """Remove ``:observe`` bodies and ``(:sensor ...)`` blocks by matching
    parentheses, and the ``:contingent`` requirement."""
    out = text.replace(":contingent", "")
    for pattern in (r":observe\s*", r"\(:sensor\b"):
        while True:
            m = re.search(pattern, out)
            if not m:
                break
            start = m.start()
            i = m.end() if pattern.startswith(":") else m.start()
            depth = 0
            while True:
                c = out[i]
                depth += c == "("
                depth -= c == ")"
                i += 1
                if depth == 0 and c == ")":
                    break
            out = out[:start] + out[i:]
    return out


def _up_problem(domain_text: str, problem_text: str):
    from unified_planning.shortcuts import get_environment
    env = get_environment()
    env.error_used_name = False
    return up_io.PDDLReader(env).parse_problem_string(domain_text, problem_text)


def _with_goal(problem_text: str, goal: str) -> str:
    """UP insists on a :goal section; ours are optional (the goals file)."""
    if ":goal" in problem_text:
        return problem_text
    end = problem_text.find("(:metric")
    if end < 0:
        end = problem_text.rstrip().rfind(")")
    return problem_text[:end] + f"(:goal {goal}) " + problem_text[end:]


def _compare(domain_text: str, problem_text: str, name: str, goal: str = "(and)") -> None:
    ups = _up_problem(domain_text, _with_goal(problem_text, goal))
    domains, problems = parse_pddl_text(domain_text + "\n" + problem_text, name)
    dom, prob = domains[0], problems[0]
    ours_actions = {a.name: len(a.params) for a in dom.actions}
    up_actions = {a.name.lower(): len(a.parameters) for a in ups.actions}
    assert ours_actions == up_actions
    up_fluents = {f.name.lower(): len(f.signature) for f in ups.fluents if f.type.is_bool_type()}
    ours_preds = {p: len(sig) for p, sig in dom.predicates.items()}
    assert ours_preds == up_fluents
    up_objects = {o.name.lower() for o in ups.all_objects}
    assert set(prob.objects) | set(dom.constants) == up_objects
    up_init = {str(k).lower().replace(", ", " ").replace("(", " ").replace(")", "").strip()
               for k, v in ups.explicit_initial_values.items() if v.is_true() and k.type.is_bool_type()}
    ours_init = {" ".join((a.predicate, *a.args)) for a in prob.init}
    assert ours_init == up_init


@pytest.mark.parametrize("domain", ["corridor", "map"])
@pytest.mark.parametrize("role", ["domain.pddl", "observer.pddl"])
def test_bundled_files_agree_with_unified_planning(domain, role):
    path = ROOT / "domains" / domain / role
    d, p = _split(_strip_extensions(path.read_text()), str(path))
    first_goal = (ROOT / "domains" / domain / "goals.txt").read_text().splitlines()
    goal = next(line for line in first_goal if line.strip() and not line.startswith(";"))
    _compare(d, p, str(path), "(and " + goal.replace(",", " ") + ")" if role == "domain.pddl" else "(and)")


@pytest.mark.skipif(not DATASETS.is_dir(), reason="no ../shared/gr-datasets")
@pytest.mark.parametrize("folder", ["blocks-world", "easy-ipc-grid", "logistics"])
def test_benchmark_domains_agree_with_unified_planning(folder):
    archive = sorted((DATASETS / folder / "100").glob("*.tar.bz2"))[0]
    with tarfile.open(archive) as tar:
        files = {m.name.split("/")[-1]: tar.extractfile(m).read().decode() for m in tar.getmembers() if m.isfile()}
    hyp = files["hyps.dat"].splitlines()[0]
    problem = files["template.pddl"].replace("<HYPOTHESIS>", hyp.replace(",", " "))
    _compare(files["domain.pddl"], problem, str(archive))
