"""Dataset runs as batch jobs: filters, the --out folder (complete JSON
lines only, resumable, settings checked), and resuming a run killed
mid-way gives the same table as a run never interrupted."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from agr_plan.errors import InputError, OptionError
from agr_plan.recognize.batch import ResultsLog, read_records, run_settings
from agr_plan.recognize.dataset import (
    DatasetResult,
    MethodResult,
    ProblemRecord,
    ProblemSource,
    Summary,
    discover,
    select,
    within_size,
)
from agr_plan.recognize.methods import MethodConfig
from agr_plan.recognize.report import domain_mean, summary_json, summary_text
from agr_plan.task.ground import ground
from tests.recognize.builders import (
    GRID_H,
    GRID_W,
    GRID_WALLS,
    blocks_instance,
    dijkstra_plan,
    grid_instance,
    observed_subsequence,
)

ROOT = Path(__file__).resolve().parents[2]


def sources(spec: dict[tuple[str, str], int]) -> list[ProblemSource]:
    out = []
    for (domain, level), n in spec.items():
        out += [ProblemSource(Path(f"/d/{domain}/{level}/p{i}"), f"{domain}/{level}/p{i}", domain, level)
                for i in range(n)]
    return out


def test_select_filters_and_samples_evenly_per_group():
    src = sources({("blocks", "30"): 9, ("blocks", "100"): 2, ("grid", "30"): 5})
    names = [s.name for s in select(src, limit=3)]
    assert names == ["blocks/30/p0", "blocks/30/p4", "blocks/30/p8", "blocks/100/p0", "blocks/100/p1",
                     "grid/30/p0", "grid/30/p2", "grid/30/p4"]
    assert [s.name for s in select(src, limit=1, levels={"30"})] == ["blocks/30/p0", "grid/30/p0"]
    assert [s.name for s in select(src, domains={"grid"}, levels={"100"})] == []
    assert len(select(src)) == 16


def record(name: str, hit: float = 1.0) -> ProblemRecord:
    return ProblemRecord(name, "d", "30", 3, 2, 0, (MethodResult("rg2010", (0,), hit, hit > 0, 0.5, 0.4),))


def test_results_log_appends_complete_lines_and_cuts_a_partial_one(tmp_path):
    settings = run_settings(tmp_path, [MethodConfig(method="rg2010")])
    with ResultsLog(tmp_path / "out", settings) as log:
        log.append(record("a"))
        log.append(record("b", 0.5))
    path = tmp_path / "out" / "results.jsonl"
    with open(path, "ab") as f:  # a line cut short, as by a machine going down mid-write
        f.write(b'{"name": "c", "dom')
    with ResultsLog(tmp_path / "out", settings) as log:
        assert [r.name for r in log.records] == ["a", "b"]
        assert log.records[1] == record("b", 0.5)
        log.append(record("c"))
    assert [r.name for r in read_records(path)] == ["a", "b", "c"]
    assert all(json.loads(line) for line in path.read_text().splitlines())


def test_results_log_refuses_other_settings_and_bad_lines(tmp_path):
    with ResultsLog(tmp_path / "out", run_settings(tmp_path, [MethodConfig(method="rg2010")])):
        pass
    with pytest.raises(OptionError, match="holds a run with other settings \\(methods differ\\)"):
        ResultsLog(tmp_path / "out", run_settings(tmp_path, [MethodConfig(method="rg2010", beta=2.0)]))
    (tmp_path / "out" / "results.jsonl").write_text('{"name": "x"}\n')
    with pytest.raises(InputError, match="results.jsonl:1: not a result record"):
        ResultsLog(tmp_path / "out", run_settings(tmp_path, [MethodConfig(method="rg2010")]))
    (tmp_path / "file").write_text("")
    with pytest.raises(OptionError, match="exists and is not a directory"):
        ResultsLog(tmp_path / "file", {})


@pytest.fixture
def dataset(tmp_path):
    """Eight small grid problems in two levels."""
    root = tmp_path / "data"
    for level, percent in (("30", 30), ("100", 100)):
        for i in range(4):
            inst = grid_instance(root / "grid" / level / f"p{i}")
            true = i % len(inst.goals)
            inst.write_obs(observed_subsequence(dijkstra_plan(inst, inst.goals[true])[1], percent))
            (inst.dir / "real_hyp.dat").write_text(inst.hyps.read_text().splitlines()[true] + "\n")
    return root


def test_within_size_keeps_the_problems_of_at_most_so_many_ground_atoms(dataset):
    """Two instances of different sizes: the grid's ground atoms are its
    free cells (``(at c)``, the only fluent: the adjacency is static), so
    a bound of that many keeps the grids and drops the blocks; an
    unreadable problem is kept, for its run to record the error."""
    blocks = blocks_instance(dataset / "blocks" / "30" / "p0")
    blocks.write_obs([])
    (blocks.dir / "real_hyp.dat").write_text(blocks.hyps.read_text().splitlines()[0] + "\n")
    broken = dataset / "broken" / "30" / "p0"
    broken.mkdir(parents=True)
    for f in ("domain.pddl", "template.pddl", "hyps.dat", "obs.dat", "real_hyp.dat"):
        (broken / f).write_text("(not pddl")
    free = GRID_W * GRID_H - len(GRID_WALLS)
    b = blocks.load(blocks.dir / "obs.dat")
    n_blocks = len(ground(b.problem).atoms)
    assert n_blocks > free  # the blocks instance is the larger one
    src = discover(dataset)
    grids = [s.name for s in src if s.domain == "grid"]
    assert len(grids) == 8
    assert [s.name for s in within_size(src, free)] == ["broken/30/p0"] + grids
    assert [s.name for s in within_size(src, free - 1)] == ["broken/30/p0"]
    assert [s.name for s in within_size(src, n_blocks)] == [s.name for s in src]
    # the limit applies to what the size keeps
    assert [s.name for s in select(within_size(src, free), limit=1, domains={"grid"})] == ["grid/30/p0", "grid/100/p0"]


def run_cli(args: list[str], **kw) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "agr_plan", *args], cwd=ROOT, capture_output=True, text=True,
                          env={**os.environ, "PYTHONPATH": str(ROOT)}, timeout=300, **kw)


def table(out: str) -> list[str]:
    """The summary table of the command's output without its seconds columns (wall and CPU)."""
    rows = [line.split() for line in out.splitlines() if line.startswith("  grid/") or line.startswith("  all ")]
    return [" ".join(r[:-2]) for r in rows]


def test_resume_after_a_killed_run_gives_the_same_table(dataset, tmp_path):
    # slowed down so that it can be killed mid-way: rg2010 with h^max-guided A* per goal, one worker
    args = ["recognize", "--dataset", str(dataset), "--method", "rg2010,landmarks-gc", "--heuristic", "hmax",
            "--workers", "1", "--no-progress"]
    out = tmp_path / "out"
    p = subprocess.Popen([sys.executable, "-m", "agr_plan", *args, "--out", str(out)], cwd=ROOT,
                         stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                         env={**os.environ, "PYTHONPATH": str(ROOT)}, start_new_session=True)
    results = out / "results.jsonl"
    try:
        deadline = time.monotonic() + 120
        while time.monotonic() < deadline and not (results.exists() and results.read_text().count("\n") >= 2):
            time.sleep(0.01)
        os.killpg(p.pid, signal.SIGKILL)  # no chance to clean up
        p.wait()
    finally:
        if p.poll() is None:
            os.killpg(p.pid, signal.SIGKILL)
            p.wait()
    lines = results.read_text().splitlines(keepends=True)
    assert 2 <= len(lines) < 8, "the run was not killed mid-way"
    assert all(line.endswith("\n") and json.loads(line) for line in lines)  # only complete lines
    resumed = run_cli(args + ["--out", str(out)])
    assert resumed.returncode == 0, resumed.stderr
    assert f"from an earlier run in {out}" in resumed.stdout
    fresh = run_cli(args + ["--out", str(tmp_path / "fresh")])
    assert table(resumed.stdout) == table(fresh.stdout) and len(table(fresh.stdout)) == 6
    names = [json.loads(line)["name"] for line in results.read_text().splitlines()]
    assert sorted(names) == sorted(set(names)) and len(names) == 8  # every problem once
    assert (out / "summary.md").read_text().count("grid/") == 4


def test_report_names_no_dataset_path(dataset, tmp_path):
    report = tmp_path / "recognition.md"
    r = run_cli(["recognize", "--dataset", str(dataset), "--method", "landmarks-gc,landmarks-uniq", "--workers", "1",
                 "--report", str(report), "--no-progress", "--levels", "100"])
    assert r.returncode == 0, r.stderr
    text = report.read_text()
    assert str(dataset) not in text and str(tmp_path) not in text.replace(str(report), "")
    assert "| 100 % | 4 |" in text and "30 %" not in text
    assert "## grid" in text and "landmarks-uniq" in text
    # the command line the report names is the command layer's, in flags
    assert (f"Generated by `agr-plan recognize --dataset {dataset.name} --method landmarks-gc,landmarks-uniq "
            f"--levels 100 --workers 1 --report {report}`.") in text


def test_the_mean_of_domains_counts_each_domain_once_and_the_pool_each_problem():
    """Three problems of one domain (hits 1, 1, 0; top sets of 1, 2, 3
    goals) and one of another (a hit, 4 goals): pooled, ACC 3/4 and SPR
    10/4; the mean of the domains, ACC (2/3 + 1) / 2 and SPR (2 + 4) / 2."""
    def rec(name, domain, top, hit, seconds):
        r = MethodResult("lp", top, hit, hit > 0, seconds, seconds / 2, cpu_seconds=seconds)
        return ProblemRecord(name, domain, "30", 4, 2, 0, (r,))

    records = [rec("a1", "a", (0,), 1.0, 1.0), rec("a2", "a", (0, 1), 0.5, 2.0), rec("a3", "a", (1, 2, 3), 0.0, 3.0),
               rec("b1", "b", (0, 1, 2, 3), 0.25, 8.0)]
    pooled = Summary.of(records, "lp")
    assert (pooled.accuracy, pooled.mean_spread, pooled.mean_seconds) == (0.75, 2.5, 3.5)
    mean = domain_mean(records, "lp")
    assert mean.accuracy == pytest.approx((2 / 3 + 1) / 2)
    assert mean.mean_spread == pytest.approx((2 + 4) / 2)
    assert mean.expected_precision == pytest.approx(((1 + 0.5 + 0) / 3 + 0.25) / 2)
    assert mean.mean_seconds == pytest.approx((2 + 8) / 2) and mean.mean_cpu_seconds == pytest.approx(5.0)
    assert (mean.problems, mean.solved, mean.max_seconds) == (4, 4, 8.0)
    result = DatasetResult(("lp",), records)
    text = "\n".join(summary_text(result))
    assert "mean of domains" in text
    assert summary_json(result)["mean_of_domains"]["lp"]["mean_spread"] == pytest.approx(3.0)
    one = DatasetResult(("lp",), records[:3])  # one domain: its mean is its pool, and not shown twice
    assert "mean of domains" not in "\n".join(summary_text(one))
    assert domain_mean(records[:3], "lp").accuracy == pytest.approx(Summary.of(records[:3], "lp").accuracy)


def test_a_dataset_of_linked_domain_folders_is_found_under_the_links_names(dataset, tmp_path):
    """A folder assembled from links to domain folders (as from the public
    dataset's): every problem is found, grouped under the link's name, and
    a link back to a parent folder does not loop."""
    mixed = tmp_path / "mixed"
    mixed.mkdir()
    (mixed / "maze").symlink_to(dataset / "grid", target_is_directory=True)
    (mixed / "maze" / "30" / "loop").symlink_to(mixed, target_is_directory=True)
    try:
        found = discover(mixed)
    finally:
        (dataset / "grid" / "30" / "loop").unlink()
    assert [s.name for s in found] == [f"maze/{lv}/p{i}" for lv in ("30", "100") for i in range(4)]
    assert {(s.domain, s.level) for s in found} == {("maze", "30"), ("maze", "100")}
    assert [s.name for s in discover(dataset)] == [f"grid/{lv}/p{i}" for lv in ("30", "100") for i in range(4)]
