"""External programs run in their own process group and never outlive the
call: on a timeout, on SIGINT / SIGTERM to agr-plan, and Fast Downward
with everything its driver started."""

from __future__ import annotations

import importlib.util
import os
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import pytest

from agr_plan import procs

ROOT = Path(__file__).resolve().parents[1]
# a program that starts a grandchild (sleep) and writes both pids, then waits
TREE = textwrap.dedent("""
    import subprocess, sys, time
    child = subprocess.Popen(["sleep", "60"])
    with open(sys.argv[1], "w") as f:
        f.write(f"{child.pid}\\n")
    time.sleep(60)
""")


def alive(pid: int) -> bool:
    """Running (not a zombie waiting for its reaper)."""
    try:
        state = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0]
    except (FileNotFoundError, ProcessLookupError):
        return False
    return state != "Z"


def wait_dead(pid: int, seconds: float = 10.0) -> bool:
    deadline = time.monotonic() + seconds
    while alive(pid) and time.monotonic() < deadline:
        time.sleep(0.05)
    return not alive(pid)


def wait_file(path: Path, seconds: float = 20.0) -> str:
    deadline = time.monotonic() + seconds
    while time.monotonic() < deadline:
        if path.exists() and path.read_text().endswith("\n"):
            return path.read_text()
        time.sleep(0.05)
    raise AssertionError(f"{path} was never written")


def test_output_and_exit_code():
    r = procs.run([sys.executable, "-c", "import sys; print('out'); print('err', file=sys.stderr); sys.exit(3)"])
    assert (r.returncode, r.stdout, r.stderr, r.timed_out) == (3, "out\n", "err\n", False)
    assert procs.live_groups() == ()


def test_standard_input_from_a_file_and_a_cpu_limit(tmp_path):
    src = tmp_path / "in.txt"
    src.write_text("line one\nline two\n")
    r = procs.run([sys.executable, "-c", "import sys; print(sys.stdin.read().upper(), end='')"], stdin=src)
    assert (r.returncode, r.stdout) == (0, "LINE ONE\nLINE TWO\n")
    t0 = time.monotonic()
    busy = procs.run([sys.executable, "-c", "while True: pass"], cpu_limit=1, timeout=30)
    assert busy.returncode in (-signal.SIGXCPU, -signal.SIGKILL) and not busy.timed_out
    assert time.monotonic() - t0 < 20
    assert procs.live_groups() == ()


def test_a_timeout_kills_the_program_and_its_children(tmp_path):
    pids = tmp_path / "pids"
    t0 = time.monotonic()
    r = procs.run([sys.executable, "-c", TREE, str(pids)], timeout=1.5)
    assert r.timed_out and r.returncode == -signal.SIGKILL
    assert time.monotonic() - t0 < 20
    grandchild = int(pids.read_text())
    assert wait_dead(grandchild), "the grandchild survived the timeout"
    assert procs.live_groups() == ()


# a program that starts a grandchild (sleep), writes its pid, then counts on stdout
COUNTER = textwrap.dedent("""
    import subprocess, sys, time
    child = subprocess.Popen(["sleep", "60"])
    with open(sys.argv[1], "w") as f:
        f.write(f"{child.pid}\\n")
    print("noise", file=sys.stderr, flush=True)
    for i in range(10_000):
        print(f"count {i}", flush=True)
        time.sleep(0.01)
""")


def test_a_line_of_output_can_stop_the_program_and_its_children(tmp_path):
    pids = tmp_path / "pids"
    seen = []

    def at_five(line: str) -> bool:
        seen.append(line)
        return line.strip() == "count 5"

    r = procs.run([sys.executable, "-c", COUNTER, str(pids)], timeout=30, stop_when=at_five)
    assert r.stopped_at == "count 5" and not r.timed_out and r.returncode == -signal.SIGKILL
    assert [x.strip() for x in seen] == [f"count {i}" for i in range(6)]  # each line once, in order
    assert r.stdout.splitlines()[:6] == [f"count {i}" for i in range(6)] and r.stderr == "noise\n"
    assert wait_dead(int(pids.read_text())), "the grandchild survived the stop"
    assert procs.live_groups() == ()
    # never true: the program runs until the timeout, which still holds
    r = procs.run([sys.executable, "-c", COUNTER, str(tmp_path / "pids2")], timeout=1.0, stop_when=lambda _: False)
    assert r.timed_out and r.stopped_at is None and r.stdout.startswith("count 0\n")
    assert wait_dead(int((tmp_path / "pids2").read_text()))
    # a program that ends by itself: its whole output, its exit code
    r = procs.run([sys.executable, "-c", "print('a'); print('b')"], stop_when=lambda _: False)
    assert (r.returncode, r.stdout, r.stopped_at, r.timed_out) == (0, "a\nb\n", None, False)


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM])
def test_a_signal_to_agr_plan_kills_the_program_group(tmp_path, sig):
    """A script that runs the tree through procs.run (as the Fast Downward
    planner does) gets the signal the way a terminal or `kill` sends it:
    the program group is gone when the script has exited."""
    pids = tmp_path / "pids"
    script = textwrap.dedent(f"""
        import sys
        from agr_plan import procs
        with procs.sigterm_raises():
            try:
                procs.run([sys.executable, "-c", {TREE!r}, {str(pids)!r}])
            except KeyboardInterrupt as e:
                print(type(e).__name__)
    """)
    p = subprocess.Popen([sys.executable, "-c", script], cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                         text=True, start_new_session=True)
    try:
        grandchild = int(wait_file(pids))
        os.kill(p.pid, sig)
        out, err = p.communicate(timeout=15)
    finally:
        if p.poll() is None:
            os.killpg(p.pid, signal.SIGKILL)
    assert out.strip() == ("Terminated" if sig == signal.SIGTERM else "KeyboardInterrupt"), err
    assert wait_dead(grandchild), "the program's child survived agr-plan's interruption"


HAVE_FD = importlib.util.find_spec("up_fast_downward") is not None


def hard_blocks(directory: Path, n: int = 12):
    """n blocks in three seeded random towers, a seeded random tower as the
    goal, nothing observed: tens of seconds of A* with LM-cut."""
    import random
    from agr_plan.recognize.loader import load_recognition_problem
    from tests.recognize.builders import BLOCKS_DOMAIN, blocks_template
    rnd = random.Random(1)
    blocks = [f"b{i}" for i in range(n)]
    start, goal = blocks[:], blocks[:]
    rnd.shuffle(start)
    rnd.shuffle(goal)
    directory.mkdir(parents=True, exist_ok=True)
    (directory / "domain.pddl").write_text(BLOCKS_DOMAIN)
    (directory / "template.pddl").write_text(blocks_template(blocks, [start[i::3] for i in range(3)]))
    (directory / "hyps.dat").write_text(",".join(f"(ON {a.upper()} {b.upper()})" for a, b in zip(goal, goal[1:]))
                                        + "\n")
    (directory / "obs.dat").write_text("")
    return load_recognition_problem(directory / "domain.pddl", directory / "template.pddl", directory / "hyps.dat",
                                    directory / "obs.dat")


def our_processes(marker: Path) -> list[int]:
    """Running processes whose working directory is under ``marker``."""
    out = []
    for d in Path("/proc").iterdir():
        if d.name.isdigit():
            try:
                cwd = os.readlink(d / "cwd")
            except OSError:
                continue
            if cwd.startswith(str(marker)) and alive(int(d.name)):
                out.append(int(d.name))
    return out


@pytest.mark.slow
@pytest.mark.skipif(not HAVE_FD, reason="up-fast-downward is not installed")
def test_no_fast_downward_process_survives_a_timeout(tmp_path, monkeypatch):
    import tempfile
    from agr_plan.recognize.astar import SearchBudgetError
    from agr_plan.recognize.planners import FastDownwardPlanner
    from agr_plan.recognize.recognizer import recognize

    rp = hard_blocks(tmp_path / "task")
    work = tmp_path / "work"
    work.mkdir()
    monkeypatch.setattr(tempfile, "tempdir", str(work))  # the planner's call folders go here
    planner = FastDownwardPlanner(time_limit=60, kill_after=3)  # our wall-clock limit fires first, mid-search
    t0 = time.monotonic()
    with pytest.raises(SearchBudgetError, match="killed after 3 s of wall time"):
        recognize(rp, planner)
    assert time.monotonic() - t0 < 8  # no orphan kept the output pipe open
    assert procs.live_groups() == ()
    deadline = time.monotonic() + 1
    while our_processes(work) and time.monotonic() < deadline:
        time.sleep(0.05)
    assert our_processes(work) == [], "a Fast Downward process survived the timeout"


@pytest.mark.skipif(not HAVE_FD, reason="up-fast-downward is not installed")
@pytest.mark.slow
@pytest.mark.parametrize("scheduler,sig", [("processes", signal.SIGINT), ("processes", signal.SIGTERM),
                                           ("local", signal.SIGTERM)])
def test_no_fast_downward_process_survives_a_stopped_dataset_run(tmp_path, scheduler, sig):
    """`recognize --dataset` with two workers, each in a long Fast Downward
    search, stopped by Ctrl-C (to the whole group, as a terminal sends it) or
    SIGTERM (to agr-plan alone): no search is left running."""
    from agr_plan.engine import have_dask
    if scheduler == "local" and not have_dask():
        pytest.skip("dask[distributed] is not installed")
    data = tmp_path / "data" / "hard"
    for i in range(4):  # more problems than workers, two planner calls each: a stopping worker must not start more
        hard_blocks(data / f"p{i}")
        goal = (data / f"p{i}" / "hyps.dat").read_text()
        (data / f"p{i}" / "hyps.dat").write_text(goal + goal.split(",", 1)[1])  # and all but its first atom
        (data / f"p{i}" / "real_hyp.dat").write_text(goal)
    work = tmp_path / "work"
    work.mkdir()
    env = {**os.environ, "PYTHONPATH": str(ROOT), "TMPDIR": str(work)}  # the planner's call folders go here
    p = subprocess.Popen([sys.executable, "-m", "agr_plan", "recognize", "--dataset", str(tmp_path / "data"),
                          "--planner", "fast-downward", "--workers", "2", "--scheduler", scheduler, "--no-progress"],
                         cwd=ROOT, env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                         start_new_session=True)
    try:
        deadline = time.monotonic() + 120
        # two searches (the search binary run alone on the SAS+ task; through the driver, two more)
        while len(our_processes(work)) < 2 and time.monotonic() < deadline:
            time.sleep(0.1)
        assert our_processes(work), "Fast Downward never started"
        if sig == signal.SIGINT:
            os.killpg(p.pid, sig)
        else:
            os.kill(p.pid, sig)
        out, err = p.communicate(timeout=60)
    finally:
        if p.poll() is None:
            os.killpg(p.pid, signal.SIGKILL)
            p.wait()
    assert p.returncode == (130 if sig == signal.SIGINT else 143), err
    assert err.strip().splitlines()[-1] == f"agr-plan: {'interrupted' if sig == signal.SIGINT else 'terminated'}"
    assert "Traceback" not in err
    deadline = time.monotonic() + 5
    while our_processes(work) and time.monotonic() < deadline:
        time.sleep(0.1)
    assert our_processes(work) == [], "Fast Downward outlived agr-plan"
