"""Target models from the user's code on the command line (issue #23):
``--plugin MODULE`` imports a module that registers a model, whose name is
then a ``--target-model`` choice and whose parameters ``--target-param``
sets, with the same checks as the library; the entry-point group
``agr_plan.target_models`` is read before the flags are built."""

from __future__ import annotations

import json
import sys

import pytest

import agr_plan
from agr_plan.commands import main
from agr_plan.compile.target_models import TARGET_MODELS, unregister_target_model
from agr_plan.generators.corridor import corridor_files

PLUGIN = "tests.plugin_epsilon"


@pytest.fixture
def corridor(tmp_path):
    for name, text in corridor_files(2).items():
        (tmp_path / name).write_text(text)
    return [str(tmp_path / "domain.pddl"), str(tmp_path / "observer.pddl"), "--goals", str(tmp_path / "goals.txt")]


@pytest.fixture(autouse=True)
def fresh_plugin():
    """Each test imports the plugin afresh and leaves no model behind."""
    sys.modules.pop(PLUGIN, None)
    yield
    sys.modules.pop(PLUGIN, None)
    if "plugin-epsilon" in TARGET_MODELS:
        unregister_target_model("plugin-epsilon")


def _solve(capsys, argv) -> tuple[int, dict | str]:
    code = main(argv)
    out, err = capsys.readouterr()
    return code, (json.loads(out) if code in (0, 3) else err)


def test_a_plugin_model_solves_with_its_parameter_from_the_command_line(capsys, corridor):
    common = [*corridor, "--horizon", "8", "--solver", "exact", "--json"]
    code, zero = _solve(capsys, ["--plugin", PLUGIN, *common, "--target-model", "plugin-epsilon",
                                 "--target-param", "epsilon=0"])
    assert code == 0
    code, optimal = _solve(capsys, [*common])
    # epsilon 0 is the optimal target: the same value to the last bit
    assert zero["value"] == optimal["value"] and zero["target_model"] == "plugin-epsilon"
    code, some = _solve(capsys, ["--plugin", PLUGIN, *common, "--target-model", "plugin-epsilon",
                                 "--target-param", "epsilon=0.3"])
    problem = agr_plan.load(corridor[0], corridor[1], corridor[3])
    api = agr_plan.solve(problem, horizon=8, solver="exact", target_model="plugin-epsilon",
                         target_parameters={"epsilon": 0.3})
    assert code == 0 and some["value"] == api.value and some["value"] < optimal["value"]
    assert some["target_parameters"] == {"epsilon": 0.3} and "target_parameters" not in optimal


@pytest.mark.parametrize("extra, needle", [
    (["--target-param", "eps=1"], "--target-param eps is not a parameter of target model 'plugin-epsilon' "
                                  "(its parameters: epsilon)"),
    (["--target-param", "epsilon=lots"], "--target-param epsilon: expected a float, got 'lots'"),
    (["--target-param", "epsilon"], "--target-param: expected NAME=VALUE, got 'epsilon'"),
    (["--beta", "2"], "--beta applies only with --target-model boltzmann, not 'plugin-epsilon'"),
])
def test_bad_plugin_parameters_are_one_line_naming_the_flag(capsys, corridor, extra, needle):
    code, err = _solve(capsys, ["--plugin", PLUGIN, *corridor, "--target-model", "plugin-epsilon", *extra])
    assert code == 2 and len(err.strip().splitlines()) == 1 and needle in err, err


def test_a_plugin_that_does_not_import_is_named(capsys, corridor):
    code, err = _solve(capsys, ["--plugin", "tests.no_such_plugin", *corridor])
    assert code == 2 and "--plugin" in err and "tests.no_such_plugin" in err, err


def test_without_the_plugin_its_model_is_unknown(capsys, corridor):
    code, err = _solve(capsys, [*corridor, "--target-model", "plugin-epsilon"])
    assert code == 2 and "invalid choice: 'plugin-epsilon'" in err


def test_entry_points_are_loaded_before_the_flags(capsys, corridor, monkeypatch):
    from agr_plan.compile import target_models

    class EntryPoint:
        name, value = "epsilon", PLUGIN

        def load(self):
            import tests.plugin_epsilon  # noqa: F401 - registering is its import's effect
            return None

    monkeypatch.setattr(target_models.importlib.metadata, "entry_points",
                        lambda group: [EntryPoint()] if group == target_models.ENTRY_POINT_GROUP else [])
    monkeypatch.setattr(target_models, "_LOADED_ENTRY_POINTS", set())
    code, out = _solve(capsys, [*corridor, "--horizon", "6", "--target-model", "plugin-epsilon",
                                "--target-param", "epsilon=0", "--solver", "exact", "--json"])
    assert code == 0 and out["target_model"] == "plugin-epsilon"
