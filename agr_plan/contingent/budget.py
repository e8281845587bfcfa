"""Search budgets: node count, wall-clock time and peak memory.

A :class:`Budget` is created when a solve starts and passed explicitly to
every stage that can take long (the fully observable bound, the trivial
policies, either search), so a run stops within its limits from the first
second.  ``spent()`` is the one check: once a limit is hit it stays hit and
``stopped_by`` names it.  ``soft_deadline`` is the point (a share of the time
limit) where precomputations switch to their cheaper fallbacks so that the
search and the plan extraction still fit in the limit.
"""

from __future__ import annotations

import math
import os
import time
from dataclasses import dataclass

from agr_plan.errors import OptionError
from agr_plan.limits import peak_memory_mb, stage_deadline


def machine_memory_mb() -> float | None:
    """Physical memory of the machine in MiB, where the OS tells."""
    try:
        return os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_PHYS_PAGES") / (1024 * 1024)
    except (ValueError, OSError, AttributeError):
        return None


#: share of the machine's memory a solve may use unless told otherwise
DEFAULT_MEMORY_SHARE = 0.5


def default_memory_limit_mb() -> float | None:
    """The default ``max_memory_mb``: half of the machine's physical memory."""
    total = machine_memory_mb()
    return None if total is None else DEFAULT_MEMORY_SHARE * total


@dataclass(frozen=True, slots=True, kw_only=True)
class SearchLimits:
    """Budgets of one solve; ``None`` means unlimited, 0 stops at once
    (the bounds of the root before any expansion).  ``gap`` is the
    relative gap ``(upper - lower) / max(|lower|, |upper|)`` at which the
    anytime search stops (certified: both bounds are valid)."""

    max_nodes: int | None = None
    time_limit: float | None = None
    max_memory_mb: float | None = None  # peak resident memory of the process
    gap: float | None = None

    def __post_init__(self) -> None:
        for name in ("max_nodes", "time_limit", "max_memory_mb"):
            v = getattr(self, name)
            if v is not None and not (isinstance(v, (int, float)) and math.isfinite(v) and v >= 0):
                raise OptionError(f"{name} must be a finite number >= 0, got {v!r}")
        if self.max_nodes is not None and not isinstance(self.max_nodes, int):
            raise OptionError(f"max_nodes must be an integer, got {self.max_nodes!r}")
        g = self.gap
        if g is not None and not (isinstance(g, (int, float)) and math.isfinite(g) and 0.0 < g < 1.0):
            raise OptionError(f"gap must lie strictly between 0 and 1, got {g!r}")


class Budget:
    """The running account of one solve's :class:`SearchLimits`."""

    #: share of the time (or memory) limit after which precomputations use fallbacks
    SOFT_SHARE = 0.6

    def __init__(self, limits: SearchLimits = SearchLimits(), start: float | None = None) -> None:
        self.limits = limits
        self.start = time.perf_counter() if start is None else start
        self.nodes = 0
        self.stopped_by: str | None = None
        self._checks = 0
        self._soft_deadline: float | None = None  # set by within() (perf_counter)
        self._peak = 0.0       # the last peak memory read (MiB)
        self._rise = 0.0       # the largest rise of the peak between two readings (MiB)
        self._peak_at = -1.0   # when it was read (perf_counter)

    def elapsed(self) -> float:
        return time.perf_counter() - self.start

    def restart(self) -> None:
        """Count afresh from now: a new episode of the online observer
        (its time and node limits hold per episode)."""
        self.start = time.perf_counter()
        self.nodes = 0
        self.stopped_by = None

    def time_left(self) -> float | None:
        """Seconds until the time limit (at least 0; None without one): what
        a solver that runs an external program may give it."""
        lim = self.limits.time_limit
        return None if lim is None else max(0.0, lim - self.elapsed())

    def stage_deadline(self) -> float | None:
        """The ``time.perf_counter()`` reading by which the stages after the
        search (plan extraction) must be done: the time limit's promise,
        as for the stages before it (:func:`agr_plan.limits.stage_deadline`;
        None without a time limit)."""
        return stage_deadline(self.start, self.limits.time_limit)

    def spent(self) -> bool:
        """True once any limit is reached (and from then on)."""
        if self.stopped_by is not None:
            return True
        lim = self.limits
        self._checks += 1
        if lim.max_nodes is not None and self.nodes >= lim.max_nodes:
            self.stopped_by = "max-nodes"
        elif lim.time_limit is not None and self.elapsed() >= lim.time_limit:
            self.stopped_by = "time-limit"
        elif (lim.max_memory_mb is not None
              and self._memory_mb(self._checks % 64 == 0) + self._rise >= lim.max_memory_mb):
            self.stopped_by = "max-memory"
        return self.stopped_by is not None

    #: the peak memory is read at least this often (seconds) while checks come
    MEMORY_PERIOD = 0.25

    def _memory_mb(self, due: bool) -> float:
        """The process's peak memory, read when ``due`` or when the last
        reading is older than :attr:`MEMORY_PERIOD` (a few expansions of a
        large model can take seconds and gigabytes), else the last reading.

        The memory limit is checked between pieces of work, so a piece can
        carry the peak past it: :meth:`spent` counts the limit as reached
        once the peak is within the largest rise seen between two readings
        (``_rise``) of it, so that the next piece, if it is as large as the
        largest so far, still fits."""
        now = time.perf_counter()
        if due or now - self._peak_at >= self.MEMORY_PERIOD:
            peak = peak_memory_mb()
            if self._peak_at >= 0.0:  # not the first reading: that one holds everything before the search
                self._rise = max(self._rise, peak - self._peak)
            self._peak, self._peak_at = peak, now
        return self._peak

    def within(self, seconds: float | None) -> None:
        """From now on precomputations must also fit in ``seconds`` (their
        soft deadline is :attr:`SOFT_SHARE` of it from now; None: no such
        deadline): what the online observer gives its first bounds, then
        each step.  The limits themselves are unchanged."""
        self._soft_deadline = None if seconds is None else time.perf_counter() + self.SOFT_SHARE * seconds

    def soft_spent(self, ahead: float = 0.0, ahead_mb: float = 0.0) -> bool:
        """Precomputations should switch to their cheap fallbacks now: past
        :attr:`SOFT_SHARE` of the time limit or of the memory limit (or the
        deadline of :meth:`within`), or past it within ``ahead`` seconds
        (the estimated cost of the work about to start: a layer of a large
        model can take minutes, and a limit checked only after it is not
        kept), or past that share of the memory limit with ``ahead_mb``
        more."""
        if self.stopped_by is not None:
            return True
        lim = self.limits.time_limit
        if lim is not None and self.elapsed() + ahead >= self.SOFT_SHARE * lim:
            return True
        if self._soft_deadline is not None and time.perf_counter() + ahead >= self._soft_deadline:
            return True
        return self.memory_soft_spent(ahead_mb)

    def memory_soft_spent(self, ahead_mb: float = 0.0) -> bool:
        """Past :attr:`SOFT_SHARE` of the memory limit, with ``ahead_mb`` more
        (never without a memory limit)."""
        mem = self.limits.max_memory_mb
        return mem is not None and self._memory_mb(False) + ahead_mb >= self.SOFT_SHARE * mem

    def overrun(self) -> bool:
        """Past the time limit by its tolerance (10 % + 0.5 s), or at the
        memory limit (within the largest rise of the peak seen, as
        :meth:`spent` counts it): even plan extraction must stop adding
        detail.  The peak is read at least every :attr:`MEMORY_PERIOD`
        seconds here too: the work after a stop (plan extraction) makes no
        other budget checks that would read it."""
        lim = self.limits.time_limit
        if lim is not None and self.elapsed() > 1.1 * lim + 0.5:
            return True
        mem = self.limits.max_memory_mb
        return mem is not None and self._memory_mb(False) + self._rise >= mem
