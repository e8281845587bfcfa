"""The command layer (issue #23): the options are declared once, so every
command that solves has every solve option as a flag, with the same checks
and the same one-line errors; the options classes are frozen and
keyword-only; the exit codes are one table, shown in ``--help``."""

from __future__ import annotations

import argparse
import dataclasses
import json
from pathlib import Path

import pytest

from agr_plan.application import EvalOptions, SolveOptions
from agr_plan.commands import SUBCOMMANDS, build_parser, exits, main
from agr_plan.options import declarations
from tests.test_cli import CORRIDOR

#: the subcommands that solve P_AGR, and the flag each gives the anytime
#: search's processes (``--workers`` means episode or cell workers elsewhere)
SOLVING = {"solve": "--workers", "evaluate": "--search-workers", "reproduce": "--search-workers",
           "sweep": "--search-workers", "export": "--search-workers", "run": "--workers"}
#: solve options a command takes from elsewhere: reproduce's variants are
#: Table 1's; a sweep cell's model comes from its grid; run's solver is the
#: online observer
NOT_FLAGS = {"reproduce": {"variant"},
             # the online observer is the anytime search replanning at every step: no other solver, no plan
             "run": {"solver", "plan_depth", "workers", "pomdpsol", "sarsop_timeout", "precision"},
             "sweep": {"variant", "horizon", "discount", "target_model", "target_parameters", "goal_reward"}}


def _subparser(name: str) -> argparse.ArgumentParser:
    parser = build_parser()
    [sub] = [a for a in parser._actions if isinstance(a, argparse._SubParsersAction)]  # noqa: SLF001
    return sub.choices[name]


def _flags(parser: argparse.ArgumentParser) -> set[str]:
    return {s for a in parser._actions for s in a.option_strings}  # noqa: SLF001


@pytest.mark.parametrize("command", sorted(SOLVING))
def test_every_solve_option_is_a_flag_of_every_solving_command(command):
    flags = _flags(_subparser(command))
    for d in declarations(SolveOptions):
        if d.name in NOT_FLAGS.get(command, ()):
            continue
        want = SOLVING[command] if d.name == "workers" else d.flag_name
        assert want in flags, f"agr-plan {command} has no {want} (SolveOptions.{d.name})"


def test_the_sweep_takes_the_grid_options_from_its_configuration_only():
    flags = _flags(_subparser("sweep"))
    assert "--horizon" not in flags and "--target-model" not in flags and "--gap" in flags


def test_every_evaluate_option_is_a_flag():
    flags = _flags(_subparser("evaluate"))
    for d in declarations(EvalOptions):
        assert d.name == "solve" or d.flag_name in flags


def test_options_are_frozen_and_keyword_only():
    with pytest.raises(TypeError):
        SolveOptions("agr", 30)  # type: ignore[misc]
    with pytest.raises(TypeError):
        EvalOptions(SolveOptions())  # type: ignore[misc]
    with pytest.raises(dataclasses.FrozenInstanceError):
        SolveOptions().horizon = 3  # type: ignore[misc]
    # EvalOptions holds the solve options instead of copying their fields
    names = {f.name for f in dataclasses.fields(EvalOptions)}
    assert "solve" in names and not names & ({f.name for f in dataclasses.fields(SolveOptions)} - {"workers"})


def _one_error_line(capsys) -> str:
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1, err
    return err[0]


@pytest.mark.parametrize("argv", [["--gap", "0"], ["--horizon", "-1"], ["--discount", "2"],
                                  ["--target-model", "boltzmann", "--target-param", "beta=nan"],
                                  ["--max-memory", "-5"], ["--solver", "dfs"]])
def test_a_bad_solve_option_is_refused_alike_by_every_solving_command(tmp_path, capsys, argv):
    lines = {}
    for command in ("solve", "evaluate", "export"):
        extra = ["--out", str(tmp_path / f"{command}.out")] if command != "solve" else []
        if command == "export":
            extra = ["--out", str(tmp_path / "m.pomdp")]
        assert main([command, *CORRIDOR, *argv, *extra]) == exits.INPUT
        lines[command] = _one_error_line(capsys)
    same = {line.replace(f"agr-plan {command}:", "agr-plan COMMAND:") for command, line in lines.items()}
    assert len(same) == 1, lines
    flag = "--beta" if "beta=nan" in argv else argv[0]
    assert lines["solve"].startswith("agr-plan: error: ") and flag in lines["solve"], lines["solve"]


def test_evaluate_stops_a_boltzmann_plan_at_a_gap(tmp_path, capsys):
    # the flags evaluate lacked before the options were declared once
    from agr_plan.generators.corridor import corridor_files
    for name, text in corridor_files(2).items():
        (tmp_path / name).write_text(text)
    inputs = [str(tmp_path / "domain.pddl"), str(tmp_path / "observer.pddl"), "--goals", str(tmp_path / "goals.txt")]
    code = main(["evaluate", *inputs, "--target-model", "boltzmann", "--gap", "0.02", "--solver", "anytime",
                 "--max-memory", "4000", "--horizon", "8", "--variants", "agr", "--episodes", "20", "--workers", "1",
                 "--scheduler", "processes", "--out", str(tmp_path / "out"), "--json"])
    out = capsys.readouterr().out
    [row] = json.loads(out)
    assert code == exits.OK  # stopped within the requested gap, as solve exits
    solved = main(["solve", *inputs, "--target-model", "boltzmann", "--gap", "0.02", "--solver", "anytime",
                   "--horizon", "8", "--json"])
    sol = json.loads(capsys.readouterr().out)
    assert solved == exits.OK and sol["stopped_by"] == "gap" and sol["gap"] <= 0.02
    # the same search from the same options: evaluate simulates the plan whose value solve reports
    assert row["exact"] == pytest.approx(sol["value"], rel=1e-12)


def test_the_exit_code_table_is_in_the_help_and_the_readme(capsys):
    from pathlib import Path
    with pytest.raises(SystemExit):
        build_parser().parse_args(["--help"])
    shown = capsys.readouterr().out
    readme = (Path(__file__).resolve().parents[1] / "README.md").read_text(encoding="utf-8")
    for code, meaning in exits.TABLE:
        assert f"{code:>3}  {meaning}" in shown
        assert f"| {code} |" in readme, f"README.md lacks exit code {code}"


def test_every_subcommand_is_one_module_with_a_parser_and_a_run():
    for name, module in SUBCOMMANDS.items():
        assert module.NAME == name and callable(module.add_parser) and callable(module.run)


@pytest.mark.parametrize("argv", [["--policy", "online"], ["--step-time", "0.1"]])
def test_evaluate_online_needs_its_policy_and_its_step_time_together(tmp_path, capsys, argv):
    assert main(["evaluate", *CORRIDOR, *argv, "--out", str(tmp_path / "o")]) == exits.INPUT
    assert "--policy online and --step-time go together" in _one_error_line(capsys)


def test_an_error_names_the_flag_of_its_own_subcommand(tmp_path, capsys):
    # the anytime search's processes are --workers in solve, --search-workers where --workers means episodes
    assert main(["evaluate", *CORRIDOR, "--search-workers", "0", "--out", str(tmp_path / "o")]) == exits.INPUT
    assert _one_error_line(capsys).startswith("agr-plan: error: --search-workers must be at least 1")
    assert main(["solve", *CORRIDOR, "--workers", "0"]) == exits.INPUT
    assert _one_error_line(capsys).startswith("agr-plan: error: --workers must be at least 1")
    assert main(["evaluate", *CORRIDOR, "--workers", "0", "--out", str(tmp_path / "o")]) == exits.INPUT
    assert _one_error_line(capsys).startswith("agr-plan: error: --workers must be positive")


def test_options_hold_their_mappings_immutably():
    options = SolveOptions(target_model="boltzmann", target_parameters={"beta": 2.0})
    with pytest.raises(TypeError):
        options.target_parameters["beta"] = 5.0  # type: ignore[index]
    with pytest.raises(TypeError):
        EvalOptions().solve.target_parameters["beta"] = 5.0  # type: ignore[index]
    assert hash(options) == hash(SolveOptions(target_model="boltzmann", target_parameters={"beta": 2.0}))
    assert SolveOptions().target_parameters == {}


def test_reproduce_takes_no_step_time(capsys):
    from agr_plan.application.reproduce import reproduce
    from agr_plan.errors import OptionError
    with pytest.raises(OptionError) as info:
        reproduce(Path("unused"), EvalOptions(step_time=0.1))
    assert info.value.parameter == "step_time"
    assert "--step-time" not in _flags(_subparser("reproduce"))
