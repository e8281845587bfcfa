"""Every option is validated before any work (issue 11, items 3 and 4):
each bad value exits with code 2 and one line on stderr naming the flag;
output paths are checked before the inputs are even read; JSON output is
strict JSON."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

import agr_plan.commands.reproduce as reproduce_module
from agr_plan.commands import main
from tests.helpers import DOMAINS

INPUTS = [str(DOMAINS / "corridor" / f) for f in ("domain.pddl", "observer.pddl")]
GOALS = str(DOMAINS / "corridor" / "goals.txt")
CORRIDOR = INPUTS + ["--goals", GOALS]
MISSING = ["no-such-domain.pddl", "no-such-observer.pddl", "--goals", "no-such-goals.txt"]


def fails(capsys, argv: list[str], flag: str, text: str = "") -> str:
    """Run the command; it must exit 2 with one line naming ``flag``."""
    code = main(argv)
    err = capsys.readouterr().err
    assert code == 2, err
    lines = err.strip().splitlines()
    assert len(lines) == 1, err
    assert lines[0].startswith("agr-plan: error: ")
    assert flag in lines[0], lines[0]
    assert text in lines[0], lines[0]
    return lines[0]


@pytest.mark.parametrize("extra, flag, text", [
    (["--goal-reward", "nan"], "--goal-reward", "finite"),
    (["--goal-reward", "inf"], "--goal-reward", "finite"),
    (["--goal-reward=-inf"], "--goal-reward", "finite"),
    (["--time-limit", "nan"], "--time-limit", "finite"),
    (["--time-limit", "0"], "--time-limit", "positive"),
    (["--max-memory", "nan"], "--max-memory", "finite"),
    (["--max-memory", "inf"], "--max-memory", "finite"),
    (["--max-nodes", "0"], "--max-nodes", "positive"),
    (["--max-nodes", "-5"], "--max-nodes", "positive"),
    (["--discount", "nan"], "--discount", "finite"),
    (["--discount", "1.5"], "--discount", "(0, 1]"),
    (["--horizon", "1000000000000"], "--horizon", "from 0 to 10000"),
    (["--horizon", "-1"], "--horizon", "from 0 to 10000"),
    (["--beta", "2"], "--beta", "only with --target-model boltzmann"),
    (["--beta", "1"], "--beta", "only with --target-model boltzmann"),
    (["--target-model", "boltzmann", "--beta", "nan"], "--beta", "finite"),
    (["--target-model", "boltzmann", "--beta", "-1"], "--beta", "at least 0"),
    (["--steps", "-1"], "--steps", "at least 1"),
    (["--steps", "0"], "--steps", "at least 1"),
    (["--sarsop-timeout", "nan", "--sarsop"], "--sarsop-timeout", "positive"),
    (["--precision", "inf", "--sarsop"], "--precision", "positive"),
    (["--precision", "0.1"], "--precision", "needs --sarsop"),
    (["--time-indexed"], "--time-indexed", "needs --export-pomdp or --sarsop"),
    (["--tree", "plan.svgz"], "--tree plan.svgz", "unknown format '.svgz'"),
    (["--tree", "/no/such/dir/plan.txt"], "--tree", "does not exist"),
    (["--export-pomdp", "model.txt"], "--export-pomdp", "unknown format '.txt'"),
])
def test_bad_solve_options(capsys, extra, flag, text):
    fails(capsys, CORRIDOR + extra, flag, text)


@pytest.mark.parametrize("extra, flag", [
    (["--tree", "plan.svgz"], "--tree"),
    (["--export-pomdp", "/no/such/dir/m.pomdp"], "--export-pomdp"),
    (["--horizon", "-3"], "--horizon"),
])
def test_options_are_checked_before_the_inputs_are_read(capsys, extra, flag):
    line = fails(capsys, MISSING + extra, flag)
    assert "no-such" not in line


def test_an_output_may_not_overwrite_an_input(capsys, tmp_path):
    goals = tmp_path / "goals.txt"
    goals.write_text(Path(GOALS).read_text())
    before = goals.read_text()
    fails(capsys, INPUTS + ["--goals", str(goals), "--tree", str(goals)], "--tree", "would overwrite the input")
    assert goals.read_text() == before


def test_export_pomdp_may_not_overwrite_a_plan_tree_of_the_same_run(capsys, tmp_path):
    out = tmp_path / "x.pomdp"
    fails(capsys, CORRIDOR + ["--tree", str(tmp_path / "t.txt"), "--export-pomdp", str(out),
                              "--prior", str(out)], "--export-pomdp", "would overwrite the input")


@pytest.mark.parametrize("extra, flag, text", [
    (["--max-nodes", "0"], "--max-nodes", "positive"),
    (["--max-nodes", "-5"], "--max-nodes", "positive"),
    (["--time-limit", "0"], "--time-limit", "positive"),
    (["--time-limit", "-1"], "--time-limit", "positive"),
    (["--time-limit", "nan"], "--time-limit", "finite"),
    (["--episodes", "1"], "--episodes", "at least 2"),
    (["--workers", "0"], "--workers", "positive"),
    (["--sarsop-timeout", "inf"], "--sarsop-timeout", "finite"),
    (["--variants", "agr,xx"], "--variants", "xx"),
    (["--beta", "3"], "--beta", "only with --target-model boltzmann"),
    (["--goal-reward", "nan"], "--goal-reward", "finite"),
])
def test_bad_evaluate_options(capsys, extra, flag, text):
    fails(capsys, ["evaluate"] + MISSING + extra, flag, text)


def test_evaluate_out_must_be_a_writable_folder(capsys, tmp_path):
    f = tmp_path / "a-file"
    f.write_text("x")
    fails(capsys, ["evaluate"] + MISSING + ["--out", str(f)], "--out", "is a file")
    fails(capsys, ["evaluate"] + MISSING + ["--out", str(f / "sub")], "--out", "is not a directory")


@pytest.mark.parametrize("argv, flag, text", [
    (["map", "--width", "0"], "--width", "from 1 to"),
    (["map", "--height", "0"], "--height", "from 1 to"),
    (["map", "--width", "1000"], "--width", "from 1 to"),
    (["map", "--stations", "0"], "--stations", "positive"),
    (["map", "--stations", "-2"], "--stations", "positive"),
    (["map", "--width", "3", "--height", "3", "--stations", "20"], "--stations", "do not fit a 3x3 grid"),
    (["corridor", "--size", "-1"], "--size", "from 0 to"),
])
def test_bad_generate_options(capsys, tmp_path, argv, flag, text):
    fails(capsys, ["generate"] + argv + ["--out", str(tmp_path / "out")], flag, text)
    assert not (tmp_path / "out").exists()


def test_generate_out_under_a_file(capsys):
    fails(capsys, ["generate", "corridor", "--size", "2", "--out", "/dev/null/x"], "--out", "not a directory")


@pytest.mark.parametrize("extra, flag, text", [
    (["--out", "/dev/null/x"], "--out", "not a directory"),
    (["--episodes", "1"], "--episodes", "at least 2"),
    (["--workers", "0"], "--workers", "positive"),
])
def test_bad_reproduce_options(capsys, monkeypatch, extra, flag, text):
    monkeypatch.setattr(reproduce_module, "reproduce", lambda *a, **k: pytest.fail("ran before checking"))
    fails(capsys, ["reproduce"] + extra, flag, text)


def strict_json(text: str):
    def refuse(name: str):
        raise AssertionError(f"non-standard JSON constant {name}")
    return json.loads(text, parse_constant=refuse)


def test_solve_json_is_strict_json(capsys):
    assert main(CORRIDOR + ["--json", "--max-nodes", "30"]) == 3
    out = strict_json(capsys.readouterr().out)
    assert out["exact"] is False and out["lower"] <= out["upper"]
    assert out["beta"] is None and "non_finite" not in out


def test_library_errors_quoting_a_parameter_name_its_flag(capsys, tmp_path):
    # the SARSOP runner's error names `pomdpsol`; the command line says --pomdpsol
    line = fails(capsys, MISSING + ["--sarsop", "--pomdpsol", str(tmp_path / "nowhere")], "--pomdpsol",
                 "not an executable file")  # and before the inputs are read
    assert "`" not in line
