"""The POMDP export / SARSOP options (agr_plan.pomdp.export.PomdpOptions):
option checks, the export it writes, and the SARSOP report (with a stand-in
pomdpsol, and with the real one when it is on PATH)."""

from __future__ import annotations

import json
import shutil

import pytest

from agr_plan.compile import compile_agr
from agr_plan.contingent.exact import AndOrSearch
from agr_plan.errors import ExportError, OptionError
from agr_plan.pomdp import export as command
from agr_plan.pomdp.export import PomdpOptions, SarsopSettings
from agr_plan.pomdp.evaluate import optimal_value
from agr_plan.pomdp.reader import read_pomdp
from agr_plan.application import SolveOptions
from agr_plan.commands import main
from tests.helpers import corridor_problem
from tests.test_cli import CORRIDOR
from tests.pomdp.pomdp_cases import fake_pomdpsol


@pytest.fixture(scope="module")
def model(tmp_path_factory):
    return compile_agr(corridor_problem(tmp_path_factory.mktemp("corridor"), 2), "agr", horizon=30)


def test_defaults_ask_for_nothing(model):
    options = PomdpOptions()
    assert not options.requested and SarsopSettings().sarsop_timeout == command.DEFAULT_TIMEOUT
    assert command.run(options, model, None) == {}


@pytest.mark.parametrize("kwargs, parameter, message", [
    ({"export_pomdp": "out.txt"}, "export_pomdp", "unknown format '.txt'"),
    ({"time_indexed": True}, "time_indexed", "needs `export_pomdp` or `sarsop`"),
])
def test_bad_options(model, kwargs, parameter, message):
    with pytest.raises(OptionError, match=message) as e:
        command.run(PomdpOptions(**kwargs), model, None)
    assert e.value.parameter == parameter


@pytest.mark.parametrize("kwargs, parameter, message", [
    ({"sarsop_timeout": 0}, "sarsop_timeout", "must be a positive"),
    ({"sarsop_timeout": float("nan")}, "sarsop_timeout", "must be a positive"),
    ({"precision": -1}, "precision", "must be positive"),
])
def test_bad_sarsop_settings_are_solve_options(kwargs, parameter, message):
    # SARSOP's settings are declared once, with the solve options (the sarsop solver and --sarsop share them)
    with pytest.raises(OptionError, match=message) as e:
        SolveOptions(**kwargs).check()
    assert e.value.parameter == parameter


def test_sarsop_settings_need_sarsop(capsys):
    assert main([*CORRIDOR, "--export-pomdp", "a.pomdp", "--precision", "0.1"]) == 2
    assert "--precision needs --sarsop" in capsys.readouterr().err


@pytest.mark.parametrize("suffix", [".pomdp", ".pomdpx"])
@pytest.mark.parametrize("time_indexed", [False, True])
def test_export_writes_the_file_and_reports_its_sizes(tmp_path, model, suffix, time_indexed):
    path = tmp_path / f"out{suffix}"
    out = command.run(PomdpOptions(export_pomdp=str(path), time_indexed=time_indexed), model, 1.0)
    json.dumps(out)  # JSON-ready
    p = out["pomdp"]
    assert p["file"] == str(path) and p["format"] == suffix[1:]
    assert p["mode"] == ("time-indexed" if time_indexed else "stationary")
    assert p["actions"] == len(model.actions) and p["inapplicable_reward"] is None
    assert path.exists() and "sarsop" not in out
    if suffix == ".pomdp":
        flat = read_pomdp(path)
        assert (len(flat.states), len(flat.observations)) == (p["states"], p["observations"])
        assert optimal_value(flat, 30) == pytest.approx(AndOrSearch(model).solve().value, rel=1e-9)
    assert command.render_text(out)[0].startswith("  pomdp    " + p["mode"])


def test_sarsop_with_a_missing_binary(tmp_path, model, monkeypatch):
    monkeypatch.setenv("PATH", str(tmp_path))
    with pytest.raises(ExportError, match="not on PATH"):
        command.run(PomdpOptions(sarsop=True), model, None)
    assert list(tmp_path.iterdir()) == []  # it failed before exporting anything


def test_sarsop_report_with_a_stand_in_binary(tmp_path, model):
    exe = fake_pomdpsol(tmp_path / "bin")
    out = command.run(PomdpOptions(sarsop=True), model, 123.0, SarsopSettings(pomdpsol=str(exe), precision=0.5))
    s = out["sarsop"]
    assert (s["lower"], s["upper"], s["stopped_by"], s["search_value"]) == (204.805, 204.806, "precision", 123.0)
    assert s["policy_file"] is None and out["pomdp"]["file"] is None  # temporary files
    assert s["objective"] == "infinite-horizon discounted"
    # the stand-in's policy always takes action 0: idle, worth 0
    assert s["first_action"] == model.actions[0].name and s["policy_value"] == pytest.approx(0.0)
    text = command.render_text(out)
    assert "sarsop   [204.8050, 204.8060]" in text[1] and "search: 123.0000" in text[2]
    kept = tmp_path / "kept.pomdp"
    out = command.run(PomdpOptions(export_pomdp=str(kept), time_indexed=True, sarsop=True), model, None,
                      SarsopSettings(pomdpsol=str(exe)))
    assert out["sarsop"]["policy_file"] == str(tmp_path / "kept.policy") and out["sarsop"]["objective"] == "30-step"


@pytest.mark.skipif(shutil.which("pomdpsol") is None, reason="SARSOP's pomdpsol is not on PATH")
def test_sarsop_report_with_the_real_binary(tmp_path, model):
    exact = AndOrSearch(model).solve().value
    out = command.run(PomdpOptions(time_indexed=True, sarsop=True), model, exact, SarsopSettings(sarsop_timeout=60))
    s = out["sarsop"]
    assert s["lower"] - 1e-2 <= exact <= s["upper"] + 1e-2
    assert s["policy_value"] <= exact + 1e-9 and s["policy_value"] >= s["lower"] - 1e-2
