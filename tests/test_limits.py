"""The stage limits (agr_plan/limits.py): parsing, grounding and compiling
stop with a BudgetError naming the limit and the stage once the time limit's
slack (1.2 T + 0.75 s) has passed or the memory limit is reached, and not
before; the search still answers with bounds when the stages fit."""

from __future__ import annotations

import json
import subprocess
import sys
import time
from pathlib import Path

import pytest

from agr_plan import limits
from agr_plan.compile import compile_agr
from agr_plan.errors import AgrError, BudgetError
from agr_plan.generators.scale import scaled_map
from agr_plan.limits import STAGE_SHARE, STAGE_SLACK, StageLimit
from agr_plan.pddl.loader import load_agr_problem, load_agr_sources
from agr_plan.pddl.source import Source
from agr_plan.task.ground import ground

ROOT = Path(__file__).resolve().parents[1]
CORRIDOR = ROOT / "domains" / "corridor"


def expired(time_limit: float = 0.0) -> StageLimit:
    """A limit whose slack ran out a minute ago."""
    return StageLimit(time_limit=time_limit, start=time.perf_counter() - 60.0)


def corridor(check=None):
    return load_agr_problem(CORRIDOR / "domain.pddl", CORRIDOR / "observer.pddl", CORRIDOR / "goals.txt",
                            check=check)


def test_the_deadline_is_the_promise_s_slack():
    lim = StageLimit(time_limit=2.0, start=100.0)
    assert lim.deadline == pytest.approx(100.0 + STAGE_SHARE * 2.0 + STAGE_SLACK)
    assert StageLimit().deadline is None
    StageLimit(time_limit=0.0)("parse")  # fresh: within the slack even with no time at all
    StageLimit()("ground")  # no limits: never stops


def test_a_spent_limit_stops_the_stage_naming_it():
    problem = corridor()
    with pytest.raises(BudgetError) as info:
        ground(problem, expired())
    e = info.value
    assert (e.limit, e.stage, e.exit_code) == ("time-limit", "ground", 3)
    assert "ran out while grounding" in str(e) and "no bound exists yet" in str(e)
    assert isinstance(e, AgrError) and e.seconds >= 60


def test_parsing_stops_too():
    with pytest.raises(BudgetError, match="ran out while parsing") as info:
        corridor(expired())
    assert info.value.stage == "parse"


def test_the_memory_limit_stops_a_stage_that_reaches_it(monkeypatch):
    # the peak as the limit reads it: 100 MB when the run starts, 150 MB once the stage has worked
    readings = iter([100.0] + [150.0] * 64)
    monkeypatch.setattr(limits, "peak_memory_mb", lambda: next(readings))
    lim = StageLimit(max_memory_mb=140.0)
    with pytest.raises(BudgetError, match="memory limit of 140 MB was reached while compiling \\(peak 150 MB\\)") as e:
        for _ in range(64):  # the peak is read every few calls
            lim("compile")
    assert (e.value.limit, e.value.stage) == ("max-memory", "compile")


def test_a_memory_limit_below_the_start_does_not_stop_the_stages():
    lim = StageLimit(max_memory_mb=1.0)  # below any interpreter's footprint: the search reports crude bounds
    for _ in range(64):
        lim("compile")


@pytest.fixture(scope="module")
def map8():
    inst = scaled_map(8, 8, 4, 0)
    f = inst.files
    problem = load_agr_sources(Source("<domain>", f["domain.pddl"]), Source("<observer>", f["observer.pddl"]),
                               Source("<goals>", f["goals.txt"]))
    return problem, ground(problem), inst


def test_compiling_stops_in_the_target_s_exploration_and_leaves_no_limit_behind(map8):
    problem, task, inst = map8
    with pytest.raises(BudgetError) as info:
        compile_agr(problem, horizon=inst.horizon, discount=inst.discount, task=task, check=expired())
    assert info.value.stage == "compile"
    model = compile_agr(problem, horizon=inst.horizon, discount=inst.discount, task=task,
                        check=StageLimit(time_limit=600.0))
    assert model.target.check is None  # later explorations (during the search) are the search's budget's


def run_solve(*flags: str, directory: Path = CORRIDOR) -> tuple[subprocess.CompletedProcess, float]:
    t0 = time.perf_counter()
    proc = subprocess.run([sys.executable, "-m", "agr_plan", "solve", str(directory / "domain.pddl"),
                           str(directory / "observer.pddl"), "--goals", str(directory / "goals.txt"), "--json",
                           *flags], capture_output=True, text=True, cwd=ROOT, timeout=600)
    return proc, time.perf_counter() - t0


def test_a_model_that_compiles_in_the_slack_is_still_searched():
    proc, _ = run_solve("--time-limit", "0.01")
    assert proc.returncode == 3, proc.stderr
    out = json.loads(proc.stdout)
    assert out["lower"] is not None and out["lower"] <= out["upper"]
    assert out["stopped_by"] == "time-limit"


@pytest.mark.slow
def test_a_large_map_stops_before_the_search_within_the_promise(tmp_path):
    inst = scaled_map(20, 20, 4, 0)  # parsing, grounding and compiling it take longer than 1.2 T + 0.75 s
    for name, text in inst.files.items():
        (tmp_path / name).write_text(text)
    limit = 0.1
    proc, wall = run_solve("--horizon", str(inst.horizon), "--discount", str(inst.discount), "--target-model",
                           "boltzmann", "--time-limit", str(limit), directory=tmp_path)
    assert proc.returncode == 3, proc.stderr
    out = json.loads(proc.stdout)
    assert out["stopped_by"] == "time-limit" and out["stopped_in"] in ("parse", "ground", "compile")
    assert "Traceback" not in proc.stderr
    if "ran out while" in proc.stderr:  # stopped before the search
        stage = out["stopped_in"]
        assert f"ran out while {dict(parse='parsing', ground='grounding', compile='compiling')[stage]}" \
            in proc.stderr
        if stage == "compile":  # the grounded task's trivial bounds
            assert out["upper"] is not None and (out["lower"] is None or out["lower"] <= out["upper"])
        else:
            assert out["lower"] is None and out["upper"] is None
    else:  # compiled within the slack (a fast machine): searched, with certified bounds
        assert out["lower"] is not None and out["lower"] <= out["upper"]
    assert wall <= 1.2 * limit + 1.0 + 1.5, wall  # + the interpreter's start and the imports


@pytest.mark.skipif(not Path("/proc/self/status").exists(), reason="reads /proc (Linux)")
def test_the_peak_memory_is_this_process_own_not_its_parents():
    """A process started by a large parent reads its own peak (getrusage's
    ru_maxrss survives exec: on Linux the child would read the parent's)."""
    import numpy as np

    ballast = np.ones(300 * 1024 * 1024 // 8)  # 300 MB in the parent
    code = "from agr_plan.limits import peak_memory_mb; print(peak_memory_mb())"
    ours = float(subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout)
    assert ballast.sum() > 0
    assert 0 < ours < 200


def test_the_export_stops_at_the_limit_and_writes_no_file(map8, tmp_path):
    """Flattening and writing check the stage limit (stage "export"); an
    export stopped mid-file leaves nothing behind."""
    from agr_plan.pomdp import export as pomdp_export
    from agr_plan.pomdp.cassandra import write_cassandra
    from agr_plan.pomdp.flat import flatten

    problem, task, inst = map8
    model = compile_agr(problem, horizon=inst.horizon, discount=inst.discount, task=task)
    with pytest.raises(BudgetError, match="while writing the POMDP export .*no file was written") as info:
        pomdp_export.run(pomdp_export.PomdpOptions(export_pomdp=str(tmp_path / "m.pomdp")), model, None,
                         check=expired())
    assert info.value.stage == "export"
    flat = flatten(model)  # the writer checks too, between chunks of lines
    with pytest.raises(BudgetError):
        write_cassandra(flat, tmp_path / "m.pomdp", check=expired())
    assert list(tmp_path.iterdir()) == []


def test_export_and_solve_export_keep_the_time_limit(tmp_path):
    """On the command line (a subprocess, timed here): export stops with
    exit 3 and names the stage; solve --export-pomdp keeps its plan and
    bounds and says that the export was not written."""
    inst = scaled_map(8, 8, 4, 0)
    for name, text in inst.files.items():
        (tmp_path / name).write_text(text)
    common = [str(tmp_path / "domain.pddl"), str(tmp_path / "observer.pddl"), "--goals", str(tmp_path / "goals.txt"),
              "--horizon", str(inst.horizon), "--discount", str(inst.discount), "--time-limit", "0.01", "--json"]
    t0 = time.perf_counter()
    proc = subprocess.run([sys.executable, "-m", "agr_plan", "export", *common, "--out", str(tmp_path / "m.pomdp")],
                          capture_output=True, text=True, timeout=600)
    wall = time.perf_counter() - t0
    assert proc.returncode == 3, proc.stderr
    out = json.loads(proc.stdout)
    assert out["pomdp"] is None and out["stopped_by"] == "time-limit"
    assert out["stopped_in"] in ("parse", "ground", "compile", "export") and "Traceback" not in proc.stderr
    assert not (tmp_path / "m.pomdp").exists()
    assert wall <= 1.2 * 0.01 + 1.0 + 1.5, wall  # + the interpreter's start and the imports
    proc = subprocess.run([sys.executable, "-m", "agr_plan", "solve", *common, "--export-pomdp",
                           str(tmp_path / "m.pomdp")], capture_output=True, text=True, timeout=600)
    assert proc.returncode == 3, proc.stderr
    if proc.stdout.strip():  # the model compiled within the slack: the plan's bounds stand
        out = json.loads(proc.stdout)
        assert out["lower"] <= out["upper"] and out["pomdp"] is None and out["pomdp_stopped_by"] == "time-limit"
        assert "no file was written; the plan and bounds above stand" in proc.stderr
    assert not (tmp_path / "m.pomdp").exists()


@pytest.mark.parametrize("variant", ["agr", "ub", "lb-a", "lb-t"])
def test_a_stop_while_compiling_carries_the_task_s_trivial_bounds(variant):
    """They bracket the exact value the search finds (issue #26: when no
    belief has a bound yet, the certified bounds that always exist)."""
    from agr_plan.application import SolveOptions, build_model, solve

    problem = corridor()
    options = SolveOptions(variant=variant, horizon=12)
    with pytest.raises(BudgetError) as info:
        build_model(problem, options, ground(problem), check=expired())
    e = info.value
    assert e.stage == "compile" and e.lower is not None and e.upper is not None
    assert f"[{e.lower:.4f}, {e.upper:.4f}]" in str(e)
    exact = solve(problem, options)
    assert exact.exact
    assert e.lower - 1e-9 <= exact.value <= e.upper + 1e-9
    # by hand: work pays 10 a step and applies always (lb-t penalises it: then idle, 0), the goal reward 200 once
    weight = sum(0.95 ** k for k in range(12))
    assert e.upper == pytest.approx(10 * weight + 200)
    assert e.lower == pytest.approx(0.0 if variant == "lb-t" else 10 * weight)
