"""External programs in their own process group, never left running.

Fast Downward's driver starts the translator and the search as children of
its own, so killing the driver alone orphans the search (it ran on until
its own time limit).  :func:`run` therefore starts every external program
with ``start_new_session=True``: the program leads a new session and process
group, a terminal's Ctrl-C reaches agr-plan only, and ``killpg`` reaches the
program *and everything it started*.  The group is killed with SIGKILL

* when the call's wall-clock ``timeout`` expires (the result says so);
* when the wait is left by any exception: KeyboardInterrupt (SIGINT),
  :class:`Terminated` (SIGTERM, see :func:`sigterm_raises`), SystemExit,
  an error;
* after the program exits, in case a grandchild outlived it.

Live groups are recorded in a process-wide registry (the one piece of
module state here: it describes this process's children, not
configuration), so that :func:`kill_all` -- called from threads that did
not start the programs and at interpreter exit -- and :func:`shutdown` --
called by worker processes that are being stopped, after which no program
is started any more -- can end them.  A process killed with SIGKILL
cannot clean up: its program groups run on until their own limits.

This is not an executor of batches: a task run by :mod:`agr_plan.engine`
calls :func:`run` for the programs it needs, and the engine's workers call
:func:`shutdown` when they are stopped.
"""

from __future__ import annotations

import atexit
import contextlib
import os
import signal
import subprocess
import threading
import time
from dataclasses import dataclass
from typing import Callable, Iterator, Mapping, Sequence

_LIVE: set[int] = set()  # process-group ids of programs started by run() and not yet reaped
_LOCK = threading.Lock()
_CLOSED: list[bool] = [False]  # set by shutdown(): this process starts no more programs


class Terminated(KeyboardInterrupt):
    """SIGTERM, raised in the main thread by the handler of
    :func:`sigterm_raises` so that cleanups (``finally``, ``with``) run as
    they do for Ctrl-C."""


def _raise_terminated(signum, frame) -> None:
    raise Terminated()


@contextlib.contextmanager
def sigterm_raises() -> Iterator[None]:
    """Within the block, SIGTERM raises :class:`Terminated` in the main
    thread; the previous handler is restored after it.  Does nothing when
    called from another thread (signals go to the main thread only)."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    old = signal.signal(signal.SIGTERM, _raise_terminated)
    try:
        yield
    finally:
        signal.signal(signal.SIGTERM, old)


@dataclass(frozen=True, slots=True)
class Finished:
    """How a program ended: its exit code (negative: killed by that
    signal), its output, its wall time, whether :func:`run` killed it for
    exceeding the timeout, and the line of its standard output on which
    :func:`run`'s ``stop_when`` stopped it (None: not stopped so)."""

    returncode: int
    stdout: str
    stderr: str
    seconds: float
    timed_out: bool
    stopped_at: str | None = None


def kill_group(pgid: int) -> None:
    """SIGKILL every process of group ``pgid`` (nothing if it is empty)."""
    try:
        os.killpg(pgid, signal.SIGKILL)
    except (ProcessLookupError, PermissionError):
        pass


def kill_all() -> None:
    """Kill every program group :func:`run` started and has not reaped."""
    with _LOCK:
        groups = sorted(_LIVE)
    for g in groups:
        kill_group(g)


def shutdown() -> None:
    """This process is going away: kill its programs, and make every later
    :func:`run` (from a thread still running a task) raise
    :class:`Terminated` instead of starting one.  Starting and registering a
    program happen under one lock, so none slips between the two."""
    with _LOCK:
        _CLOSED[0] = True
    kill_all()


def _forget_inherited() -> None:
    """In a forked child: the parent's programs are not ours to kill."""
    global _LOCK
    _LIVE.clear()
    _LOCK = threading.Lock()
    _CLOSED[0] = False


atexit.register(kill_all)
os.register_at_fork(after_in_child=_forget_inherited)


def live_groups() -> tuple[int, ...]:
    """The process groups of programs still running (for tests and
    diagnostics)."""
    with _LOCK:
        return tuple(sorted(_LIVE))


def _limit_cpu(pid: int, seconds: int) -> None:
    """Set a started child's CPU-time limit (SIGXCPU at ``seconds``,
    SIGKILL a second later).  Set from the parent with ``prlimit`` rather
    than in a ``preexec_fn``, which is not safe while other threads run
    (the planner's parallel calls); where ``prlimit`` is missing (not
    Linux) the wall-clock ``timeout`` is the only limit."""
    import resource
    if hasattr(resource, "prlimit"):
        with contextlib.suppress(ProcessLookupError):
            resource.prlimit(pid, resource.RLIMIT_CPU, (seconds, seconds + 1))


def run(cmd: Sequence[str], *, cwd: str | os.PathLike | None = None, env: Mapping[str, str] | None = None,
        timeout: float | None = None, stdin: str | os.PathLike | None = None,
        cpu_limit: int | None = None, stop_when: Callable[[str], bool] | None = None) -> Finished:
    """Run ``cmd`` in a new process group, capture its output, and make
    sure no process of the group survives the call (module docstring).
    ``stdin``: a file the program reads as its standard input (default:
    none); ``cpu_limit``: CPU seconds the program may use (``RLIMIT_CPU``,
    for a program that has no time limit of its own); ``stop_when``: called
    on each line of standard output as it is written, and the group is
    killed at the first line it is true of (``stopped_at``).  Raises
    OSError when the program cannot be started."""
    t0 = time.perf_counter()
    source = open(stdin, "rb") if stdin is not None else subprocess.DEVNULL
    try:
        with _LOCK:
            if _CLOSED[0]:
                raise Terminated()
            proc = subprocess.Popen(list(cmd), cwd=cwd, env=None if env is None else dict(env),
                                    stdin=source, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                                    errors="replace", start_new_session=True)
            if cpu_limit is not None:
                _limit_cpu(proc.pid, cpu_limit)
            pgid = proc.pid  # the session leader's pid is the group id
            _LIVE.add(pgid)
    finally:
        if stdin is not None:
            source.close()
    timed_out, stopped_at = False, None
    try:
        if stop_when is not None:
            out, err, timed_out, stopped_at = _watch(proc, pgid, timeout, stop_when)
        else:
            try:
                out, err = proc.communicate(timeout=timeout)
            except subprocess.TimeoutExpired:
                timed_out = True
                kill_group(pgid)
                out, err = proc.communicate()
    except BaseException:
        kill_group(pgid)
        proc.wait()
        raise
    finally:
        kill_group(pgid)
        with _LOCK:
            _LIVE.discard(pgid)
    return Finished(proc.returncode, out or "", err or "", time.perf_counter() - t0, timed_out, stopped_at)


def _watch(proc: subprocess.Popen, pgid: int, timeout: float | None,
           stop_when: Callable[[str], bool]) -> tuple[str, str, bool, str | None]:
    """Read ``proc``'s standard output line by line, killing its group at
    the first line ``stop_when`` is true of or when ``timeout`` expires;
    standard error is read by a thread of its own (so neither pipe fills).
    Returns (stdout, stderr, timed out, the stopping line)."""
    errs: list[str] = []
    reader = threading.Thread(target=lambda: errs.append(proc.stderr.read()), daemon=True)
    reader.start()
    expired = threading.Event()

    def expire() -> None:
        expired.set()
        kill_group(pgid)

    timer = threading.Timer(timeout, expire) if timeout is not None else None
    if timer is not None:
        timer.daemon = True
        timer.start()
    lines, stopped_at = [], None
    try:
        for line in proc.stdout:
            lines.append(line)
            if stop_when(line):
                stopped_at = line.rstrip("\n")
                kill_group(pgid)
                break
        lines.append(proc.stdout.read())  # what is left once the group is gone (EOF)
        proc.wait()
    finally:
        if timer is not None:
            timer.cancel()
    reader.join()
    return "".join(lines), "".join(errs), expired.is_set() and stopped_at is None, stopped_at
