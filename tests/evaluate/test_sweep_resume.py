"""Bounded and resumable sweeps (issue #26, item 2): the grid's size is
shown and capped before any work, every finished cell is one JSON line at
once, ``--resume`` runs only the cells not yet finished and gives the table
a fresh run gives, and an interrupt keeps every finished cell."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from agr_plan.application import sweep as sweep_module
from agr_plan.commands import main
from tests.helpers import bundled_paths

ROOT = Path(__file__).resolve().parents[2]

CONFIG = """episodes = {episodes}
seed = 3

[[domains]]
name = "corridor"
domain = "{d}"
observer = "{o}"
goals = "{g}"

[grid]
variants = ["agr", "lb-a"]
horizon = {horizons}
"""


def write_config(path: Path, horizons=(6, 8), episodes: int = 5) -> Path:
    d, o, g = bundled_paths("corridor")
    path.write_text(CONFIG.format(d=d, o=o, g=g, horizons=list(horizons), episodes=episodes))
    return path


def sweep(*argv: str) -> int:
    return main(["sweep", *argv, "--workers", "1"])


def test_the_grid_is_shown_and_capped_before_any_work(tmp_path, capsys, monkeypatch):
    cfg = write_config(tmp_path / "s.toml")
    ran = []
    monkeypatch.setattr(sweep_module, "run_cell", lambda shared, t: ran.append(t) or {})
    assert sweep(str(cfg), "--out", str(tmp_path / "o"), "--max-cells", "3") == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "has 4 cells, more than 3: raise --max-cells" in err[0], err
    assert ran == []
    assert sweep(str(cfg), "--out", str(tmp_path / "o"), "--max-cells", "0") == 2
    assert "max-cells" in capsys.readouterr().err


def test_resume_runs_only_the_unfinished_cells_and_gives_the_same_table(tmp_path, capsys, monkeypatch):
    cfg = write_config(tmp_path / "s.toml")
    assert sweep(str(cfg), "--out", str(tmp_path / "fresh")) == 0
    fresh = (tmp_path / "fresh" / "sweep.csv").read_text()
    lines = (tmp_path / "fresh" / "cells.jsonl").read_text().splitlines()
    assert len(lines) == 4 and all(json.loads(line)["key"] for line in lines)
    assert "4 cells x 5 episodes" in capsys.readouterr().err
    # a run cut after two cells: its folder holds those two lines and its settings
    cut = tmp_path / "cut"
    cut.mkdir()
    (cut / "cells.jsonl").write_text("\n".join(lines[:2]) + "\n" + lines[2][:10])  # and a partial line
    (cut / "sweep-run.json").write_text((tmp_path / "fresh" / "sweep-run.json").read_text())
    real = sweep_module.run_cell
    ran = []
    monkeypatch.setattr(sweep_module, "run_cell", lambda shared, t: ran.append(t.cell) or real(shared, t))
    assert sweep(str(cfg), "--out", str(cut), "--resume") == 0
    assert len(ran) == 2
    assert (cut / "sweep.csv").read_text() == fresh
    assert len((cut / "cells.jsonl").read_text().splitlines()) == 4
    # another configuration does not resume this one
    write_config(cfg, horizons=(6, 9))
    assert sweep(str(cfg), "--out", str(cut), "--resume") == 2
    assert "other settings (config differ)" in capsys.readouterr().err
    # without --resume a sweep starts afresh
    ran.clear()
    assert sweep(str(cfg), "--out", str(cut)) == 0
    assert len(ran) == 4


@pytest.mark.slow
@pytest.mark.parametrize("sig, code", [(signal.SIGINT, 130), (signal.SIGTERM, 143)])
def test_an_interrupt_keeps_every_finished_cell(tmp_path, sig, code):
    cfg = write_config(tmp_path / "s.toml", horizons=(6, 8, 10, 12, 14, 16), episodes=40)
    out = tmp_path / "o"
    proc = subprocess.Popen([sys.executable, "-m", "agr_plan", "sweep", str(cfg), "--out", str(out), "--workers", "1"],
                            cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    cells = out / "cells.jsonl"
    deadline = time.monotonic() + 120
    while time.monotonic() < deadline and not (cells.exists() and cells.read_text().count("\n") >= 2):
        time.sleep(0.05)
    proc.send_signal(sig)
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == code, err
    text = cells.read_text()
    assert text.endswith("\n") and all(json.loads(line)["row"]["mean"] is not None for line in text.splitlines())
    assert 2 <= len(text.splitlines()) < 12
    assert not (out / "sweep.csv").exists()  # the tables are written only when every cell is done
    assert sorted(os.listdir(out)) == ["cells.jsonl", "sweep-run.json", "traces"]
    # every finished cell's traces, whole; nothing partial (no temporary file)
    traces = sorted(os.listdir(out / "traces"))
    assert traces == [f"cell-{i:02d}.jsonl" for i in range(1, len(traces) + 1)] and len(traces) >= len(text.splitlines())
    for name in traces:
        assert all(json.loads(line)["cell"] == int(name[5:7]) for line in (out / "traces" / name).read_text().splitlines())


def test_the_progress_bar_gives_the_rate_and_the_time_left(monkeypatch):
    from agr_plan.evaluate import simulate

    shown = []

    class Recorder:
        def __init__(self, stream) -> None:
            pass

        def show(self, text: str) -> None:
            shown.append(text)

        def close(self) -> None:
            shown.append("closed")

    monkeypatch.setattr(simulate, "ProgressLine", Recorder)
    times = iter([100.0, 104.0, 300.0])
    bar = simulate.progress_bar("cells", clock=lambda: next(times))
    bar(3, 10)  # three done by an earlier run: not in the rate
    bar(5, 10)  # two more in 4 s
    assert shown[0].endswith("3/10") and shown[1].endswith("5/10  0.5/s, about 10 s left")
    bar(10, 10)
    assert shown[-2].endswith("10/10") and shown[-1] == "closed"
    assert [simulate.format_seconds(s) for s in (42, 200, 7500)] == ["42 s", "3 min 20 s", "2 h 05 min"]
