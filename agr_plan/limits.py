"""The limits the stages outside the search check: parsing, grounding and
compiling (the target's distances and policies) before it, the POMDP
export (flattening and writing) after it.

The search counts its own budgets (:mod:`agr_plan.contingent.budget`) and,
when one runs out, still answers with the bounds found so far.  The stages
before it have no bound to answer with, so they are given the slack of the
promise a time limit makes -- a run returns within ``1.2 T + 1`` seconds --
and stop only past :data:`STAGE_SHARE` ``T +`` :data:`STAGE_SLACK`: a model
that fits in that time is still searched and answers with (possibly crude)
bounds; one that does not stops with a :class:`~agr_plan.errors.BudgetError`
naming the limit and the stage, and no bound (exit code 3).  Memory the same
way: a stage whose work takes the peak memory to the memory limit stops (a
limit the process was already above before any work, the interpreter and
its imports, cannot be kept by stopping a stage: then the stages run and
the search answers at once with crude bounds).  The export after the search
checks the same limit: past it the export stops and writes no file, and
the search's plan and bounds stand.

A :class:`StageLimit` is passed explicitly to the stages that can take long,
which call it with their name every so often (a few thousand tokens, atoms
or states): a call costs a clock reading and, every few calls, a reading of
the peak memory.
"""

from __future__ import annotations

import sys
import time

from agr_plan.errors import BudgetError

#: the stages before the search may run until STAGE_SHARE * T + STAGE_SLACK
STAGE_SHARE = 1.2
STAGE_SLACK = 0.75


def peak_memory_mb() -> float:
    """Peak resident memory of this process in MiB (0 where unknown).

    On Linux the high-water mark of this process's own address space
    (``VmHWM`` of /proc/self/status): ``getrusage``'s ``ru_maxrss`` survives
    ``exec``, so a process started by a large parent (a test runner, a
    shell in a big session) would read the parent's peak as its own and
    stop at once.  Elsewhere ``ru_maxrss``."""
    try:
        with open("/proc/self/status", "rb") as f:
            for line in f:
                if line.startswith(b"VmHWM:"):
                    return int(line.split()[1]) / 1024  # kB
    except (OSError, ValueError, IndexError):
        pass
    try:
        import resource
    except ImportError:  # not on this platform
        return 0.0
    peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
    return peak / (1024 * 1024) if sys.platform == "darwin" else peak / 1024


def stage_deadline(start: float, time_limit: float | None) -> float | None:
    """The ``time.perf_counter()`` reading past which a stage outside the
    search stops: ``STAGE_SHARE * time_limit + STAGE_SLACK`` after ``start``
    (None without a time limit)."""
    return None if time_limit is None else start + STAGE_SHARE * time_limit + STAGE_SLACK


class StageLimit:
    """A run's time and memory limits as the stages before the search see
    them: ``limit(stage)`` raises :class:`~agr_plan.errors.BudgetError`
    once the time since ``start`` (a ``time.perf_counter()`` reading)
    passes ``STAGE_SHARE * time_limit + STAGE_SLACK``, or the peak memory
    reaches ``max_memory_mb`` (when it was below it at the start);
    otherwise it returns at once.  ``None`` limits are not checked."""

    __slots__ = ("time_limit", "max_memory_mb", "start", "deadline", "_calls", "_memory_checked")

    def __init__(self, *, time_limit: float | None = None, max_memory_mb: float | None = None,
                 start: float | None = None) -> None:
        self.time_limit = time_limit
        self.max_memory_mb = max_memory_mb
        self.start = time.perf_counter() if start is None else start
        self.deadline = stage_deadline(self.start, time_limit)
        self._calls = 0
        self._memory_checked = max_memory_mb is not None and peak_memory_mb() < max_memory_mb

    def __call__(self, stage: str) -> None:
        now = time.perf_counter()
        if self.deadline is not None and now > self.deadline:
            raise BudgetError("time-limit", stage, now - self.start,
                              f"the time limit of {self.time_limit:g} s ran out while {_doing(stage)} "
                              f"({now - self.start:.2f} s in)")
        self._calls += 1
        if self._memory_checked and self._calls % 16 == 0:
            peak = peak_memory_mb()
            if peak >= self.max_memory_mb:
                raise BudgetError("max-memory", stage, now - self.start,
                                  f"the memory limit of {self.max_memory_mb:g} MB was reached while "
                                  f"{_doing(stage)} (peak {peak:.0f} MB)")


def _doing(stage: str) -> str:
    return {"parse": "parsing", "ground": "grounding", "compile": "compiling", "export": "writing the POMDP export",
            "plan": "extracting the plan"}.get(stage, f"in stage {stage}")
