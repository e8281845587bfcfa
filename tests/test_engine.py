"""The execution engine: the same results on every backend, task errors
raised as they were, a dead worker reported, and Ctrl-C / SIGTERM during a
real ``agr-plan evaluate --workers 2`` ending in one line, exit 130 / 143
and no surviving process.  Dask backends skip without Dask."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from agr_plan.engine import Engine, EngineError, ProcessEngine, check_scheduler, have_dask, make_engine
from agr_plan.errors import OptionError

ROOT = Path(__file__).resolve().parents[1]
needs_dask = pytest.mark.skipif(not have_dask(), reason="dask[distributed] is not installed")


def affine(shared, x):
    a, b = shared
    return a * x + b


def fail_on_three(shared, x):
    if x == 3:
        raise OptionError(f"task {x} refuses")
    return x


def die_on_two(shared, x):
    if x == 2:
        os._exit(7)
    time.sleep(0.2)
    return x


def run_all(engine, fn, shared, tasks):
    with engine:
        return sorted(engine.map(fn, shared, tasks))


def test_process_pool_gives_the_serial_results():
    tasks = list(range(40))
    want = [(i, 3 * x + 1) for i, x in enumerate(tasks)]
    assert run_all(Engine(1), affine, (3, 1), tasks) == want
    assert run_all(ProcessEngine(2), affine, (3, 1), tasks) == want
    assert run_all(ProcessEngine(2), affine, (3, 1), []) == []


def test_process_pool_raises_the_task_error():
    with pytest.raises(OptionError, match="task 3 refuses"):
        run_all(ProcessEngine(2), fail_on_three, None, list(range(8)))


def test_process_pool_reports_a_dead_worker():
    with pytest.raises(EngineError, match="worker process died \\(exit code 7\\)"):
        run_all(ProcessEngine(2), die_on_two, None, list(range(6)))


def test_scheduler_option():
    check_scheduler("local")
    check_scheduler("processes")
    for bad in ("tcp://", "udp://x:1", "threads"):
        with pytest.raises(OptionError, match="must be local, processes or tcp://HOST:PORT") as info:
            check_scheduler(bad)
        assert info.value.parameter == "scheduler"
    assert make_engine("local", 1).name == "serial"
    assert make_engine("processes", 3).name == "processes"
    with pytest.raises(OptionError, match="must be positive") as info:
        make_engine("local", 0)
    assert info.value.parameter == "workers"


def test_the_command_names_the_flag(capsys):
    from agr_plan.commands import main
    c = ROOT / "domains" / "corridor"
    argv = ["evaluate", str(c / "domain.pddl"), str(c / "observer.pddl"), "--goals", str(c / "goals.txt")]
    assert main(argv + ["--scheduler", "udp://x:1"]) == 2
    assert capsys.readouterr().err.strip() == ("agr-plan: error: --scheduler must be local, processes or "
                                               "tcp://HOST:PORT, got 'udp://x:1'")


def test_tcp_scheduler_without_dask_names_the_extra(monkeypatch):
    import agr_plan.engine as engine
    monkeypatch.setattr(engine, "have_dask", lambda: False)
    with pytest.raises(OptionError, match=r"pip install 'agr-plan\[distributed\]'"):
        engine.check_scheduler("tcp://127.0.0.1:8786")


@pytest.mark.slow
@needs_dask
def test_local_cluster_gives_the_serial_results():
    tasks = list(range(12))
    with make_engine("local", 2) as engine:
        assert engine.name == "dask"
        got = sorted(engine.map(affine, (2, 5), tasks))
        with pytest.raises(OptionError, match="task 3 refuses"):
            list(engine.map(fail_on_three, None, list(range(5))))
    assert got == [(i, 2 * x + 5) for i, x in enumerate(tasks)]


# ----------------------------------------------------------------------------- signals


def group_alive(pgid: int) -> list[str]:
    out = subprocess.run(["ps", "-o", "pid=,stat=,args=", "-g", str(pgid)], capture_output=True, text=True).stdout
    return [line for line in out.splitlines() if line.split()[1][0] != "Z"]


def evaluate_then_signal(tmp_path, scheduler: str, sig: int, to_group: bool):
    """Start ``agr-plan evaluate --workers 2`` on the corridor with far too
    many episodes, wait for episodes to be running, send ``sig`` (to the
    whole process group, as a terminal's Ctrl-C does, or to agr-plan alone,
    as `kill` does)."""
    c = ROOT / "domains" / "corridor"
    cmd = [sys.executable, "-m", "agr_plan", "evaluate", str(c / "domain.pddl"), str(c / "observer.pddl"),
           "--goals", str(c / "goals.txt"), "--episodes", "200000", "--workers", "2", "--scheduler", scheduler,
           "--variants", "agr", "--out", str(tmp_path / "out")]
    p = subprocess.Popen(cmd, cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                         env={**os.environ, "PYTHONPATH": str(ROOT)}, start_new_session=True)
    try:
        os.set_blocking(p.stderr.fileno(), False)
        seen, deadline = b"", time.monotonic() + 90
        while b"/200000" not in seen and time.monotonic() < deadline:  # the progress bar: episodes are running
            seen += p.stderr.read() or b""
            time.sleep(0.05)
        assert b"/200000" in seen, seen.decode(errors="replace")
        if to_group:
            os.killpg(p.pid, sig)
        else:
            os.kill(p.pid, sig)
        os.set_blocking(p.stderr.fileno(), True)
        out, err = p.communicate(timeout=60)
        err = (seen + err).decode(errors="replace")
        deadline = time.monotonic() + 10
        while group_alive(p.pid) and time.monotonic() < deadline:
            time.sleep(0.1)
        return p.returncode, err, group_alive(p.pid)
    finally:
        if p.poll() is None or group_alive(p.pid):
            os.killpg(p.pid, signal.SIGKILL)
            p.wait()


def check_one_line(rc, err, left, code, word):
    assert rc == code, err[-2000:]
    lines = err.replace("\r", "\n").strip().splitlines()
    assert lines[-1] == f"agr-plan: {word}", err[-2000:]
    assert "Traceback" not in err and "Error" not in err
    assert left == [], f"processes left behind: {left}"


def test_ctrl_c_stops_the_process_pool_cleanly(tmp_path):
    check_one_line(*evaluate_then_signal(tmp_path, "processes", signal.SIGINT, True), 130, "interrupted")


def test_sigterm_stops_the_process_pool_cleanly(tmp_path):
    check_one_line(*evaluate_then_signal(tmp_path, "processes", signal.SIGTERM, False), 143, "terminated")


@needs_dask
@pytest.mark.slow
def test_ctrl_c_stops_the_local_cluster_cleanly(tmp_path):
    check_one_line(*evaluate_then_signal(tmp_path, "local", signal.SIGINT, True), 130, "interrupted")
