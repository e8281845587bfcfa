"""Budgets are promises (issue #26, item 1): on instances whose first node
alone would take minutes and gigabytes, ``agr-plan solve`` returns within
1.2 T + 1 s of its time limit (the stages before the search included) and
within its memory limit, with exit 3 and finite certified bounds.  Time and
peak memory are measured here, of the subprocess, not by the code under
test.  Slow: each run takes its time limit."""

from __future__ import annotations

import json
import math
import subprocess
import sys
import time
from pathlib import Path

import pytest

from agr_plan.generators.scale import scaled_map

ROOT = Path(__file__).resolve().parents[1]

pytestmark = pytest.mark.slow


@pytest.fixture(scope="module")
def big_map(tmp_path_factory):
    """The scaled 20x20 map with 4 stations: unbudgeted, its fully
    observable pass alone meets 4 x 10^6 hypotheses."""
    inst = scaled_map(20, 20, 4, 0)
    d = tmp_path_factory.mktemp("map20")
    for name, text in inst.files.items():
        (d / name).write_text(text)
    return d, inst


#: runs the command and, whatever it does, reports its own peak memory last
#: on stderr -- as the budget reads it (VmHWM where there is one: getrusage's
#: ru_maxrss keeps the high-water mark of the process that started it, here
#: pytest's, across exec)
MEASURED = """
import runpy, sys
sys.argv = ["agr_plan"] + sys.argv[1:]
try:
    runpy.run_module("agr_plan", run_name="__main__")
finally:
    from agr_plan.limits import peak_memory_mb
    print("PEAK_KB", round(peak_memory_mb() * 1024), file=sys.stderr)
"""


def solve(directory: Path, inst, *flags: str) -> tuple[subprocess.CompletedProcess, float, float]:
    """(process, wall seconds, its peak MB)."""
    t0 = time.perf_counter()
    proc = subprocess.run([sys.executable, "-c", MEASURED, "solve", str(directory / "domain.pddl"),
                           str(directory / "observer.pddl"), "--goals", str(directory / "goals.txt"),
                           "--horizon", str(inst.horizon), "--discount", str(inst.discount),
                           "--target-model", "boltzmann", "--json", *flags],
                          capture_output=True, text=True, cwd=ROOT, timeout=600)
    wall = time.perf_counter() - t0
    peak = [line for line in proc.stderr.splitlines() if line.startswith("PEAK_KB ")]
    assert peak, proc.stderr
    return proc, wall, int(peak[-1].split()[1]) / 1024


@pytest.mark.parametrize("limit", [2.0, 8.0])
def test_the_time_limit_holds_from_the_first_node(big_map, limit):
    d, inst = big_map
    proc, wall, _ = solve(d, inst, "--time-limit", str(limit))
    assert proc.returncode == 3, proc.stderr
    out = json.loads(proc.stdout)
    assert out["stopped_by"] == "time-limit"
    assert math.isfinite(out["lower"]) and math.isfinite(out["upper"]) and out["lower"] <= out["upper"]
    assert wall <= 1.2 * limit + 1.0 + 1.5, wall  # + the interpreter's start and the imports


def test_the_memory_limit_holds_from_the_first_node(big_map):
    d, inst = big_map
    proc, _, peak = solve(d, inst, "--max-memory", "700", "--time-limit", "120")
    assert proc.returncode == 3, proc.stderr
    out = json.loads(proc.stdout)
    assert out["stopped_by"] in ("max-memory", "time-limit")
    assert math.isfinite(out["lower"]) and math.isfinite(out["upper"])
    assert peak <= 700, peak
