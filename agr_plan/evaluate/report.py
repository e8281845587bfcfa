"""Statistics of simulated episodes: the returns table (the paper's Table 1)
and per-step goal-entropy summaries (the data of its Figure 3)."""

from __future__ import annotations

import csv
import io
import math
from collections import Counter
from dataclasses import asdict, dataclass
from pathlib import Path

from agr_plan.evaluate.simulate import Episode
from agr_plan.jsonout import dumps
from agr_plan.outfiles import write_text

#: the files an evaluation writes into its output folder
RETURNS_FILES = ("returns.md", "returns.csv", "returns.json", "entropy.csv", "entropy_transitions.csv",
                 "entropy.png")


@dataclass(frozen=True, slots=True)
class ReturnsRow:
    variant: str
    episodes: int
    mean: float
    std: float  # sample standard deviation (n - 1)
    min: float
    max: float
    exact: float  # the plan's exact expected value (NaN where none is known: the online observer)
    #: the online observer only: mean planning seconds per step, and its
    #: certified bounds after the first step of the first episode
    plan_seconds_per_step: float | None = None
    first_lower: float | None = None
    first_upper: float | None = None

    def as_dict(self) -> dict:
        """The row as JSON: the online observer's fields only where set."""
        d = asdict(self)
        for k in ONLINE_FIELDS:
            if d[k] is None:
                del d[k]
        return d

    @property
    def stderr(self) -> float:
        return self.std / math.sqrt(self.episodes) if self.episodes else float("nan")


#: the columns only the online observer has
ONLINE_FIELDS = ("plan_seconds_per_step", "first_lower", "first_upper")


def returns_row(variant: str, episodes: list[Episode], exact: float) -> ReturnsRow:
    """The statistics of ``episodes``; an online observer's episodes
    (``first_bounds`` set) add its planning time per step and first bounds."""
    xs = [e.discounted_return for e in episodes]
    n = len(xs)
    mean = sum(xs) / n
    var = sum((x - mean) ** 2 for x in xs) / (n - 1) if n > 1 else 0.0
    online: dict = {}
    if episodes[0].first_bounds is not None:
        steps = sum(len(e.actions) for e in episodes)
        online = {"plan_seconds_per_step": sum(e.plan_seconds for e in episodes) / max(1, steps),
                  "first_lower": episodes[0].first_bounds[0], "first_upper": episodes[0].first_bounds[1]}
    return ReturnsRow(variant, n, mean, math.sqrt(var), min(xs), max(xs), exact, **online)


@dataclass(frozen=True, slots=True)
class EntropyStep:
    t: int
    mean: float
    min: float
    max: float


def entropy_steps(episodes: list[Episode]) -> list[EntropyStep]:
    steps = []
    for t in range(len(episodes[0].entropy)):
        hs = [e.entropy[t] for e in episodes]
        steps.append(EntropyStep(t, sum(hs) / len(hs), min(hs), max(hs)))
    return steps


def entropy_transitions(episodes: list[Episode], digits: int = 4) -> list[tuple[int, float, float, int]]:
    """(t, H_g(t), H_g(t+1), count) over all episodes, sorted."""
    c: Counter[tuple[int, float, float]] = Counter()
    for e in episodes:
        for t in range(len(e.entropy) - 1):
            c[(t, round(e.entropy[t], digits), round(e.entropy[t + 1], digits))] += 1
    return sorted((t, a, b, n) for (t, a, b), n in c.items())


def write_returns(rows: list[ReturnsRow], out: Path) -> None:
    """returns.md, returns.csv and returns.json in ``out`` (each written atomically)."""
    fields = ["variant", "episodes", "mean", "std", "min", "max", "exact"]
    if any(r.first_lower is not None for r in rows):
        fields += list(ONLINE_FIELDS)
    write_text(out / "returns.csv", _csv([fields] + [[r.variant, r.episodes]
                                                     + [_number(getattr(r, k)) for k in fields[2:]] for r in rows]))
    # strict JSON: a value that is not a number (no SARSOP value) is null, with the reason beside it
    write_text(out / "returns.json", dumps([r.as_dict() for r in rows]) + "\n")
    write_text(out / "returns.md", returns_markdown(rows))


def _number(x: float | None) -> str:
    return "" if x is None else f"{x:.6f}"


def _csv(rows: list[list]) -> str:
    buf = io.StringIO()
    csv.writer(buf, lineterminator="\n").writerows(rows)
    return buf.getvalue()


def returns_markdown(rows: list[ReturnsRow]) -> str:
    """The returns table; an online observer's rows add the planning
    seconds per step and the bounds at the first step."""
    online = any(r.first_lower is not None for r in rows)
    lines = ["| variant | episodes | mean | std | min | max | exact value |"
             + (" plan s / step | first-step bounds |" if online else ""),
             "|---|---:|---:|---:|---:|---:|---:|" + ("---:|---|" if online else "")]
    for r in rows:
        extra = ""
        if online:
            extra = (f" {r.plan_seconds_per_step:.3f} | [{r.first_lower:.2f}, {r.first_upper:.2f}] |"
                     if r.first_lower is not None else " | |")
        lines.append(f"| {r.variant.upper()} | {r.episodes} | {r.mean:.1f} | {r.std:.1f} | {r.min:.1f} | "
                     f"{r.max:.1f} | {r.exact:.2f} |" + extra)
    return "\n".join(lines) + "\n"


def write_entropy_csv(per_variant: dict[str, list[Episode]], out: Path) -> None:
    """entropy.csv and entropy_transitions.csv in ``out`` (each written atomically)."""
    write_text(out / "entropy.csv", _csv(
        [["variant", "t", "mean", "min", "max"]]
        + [[v, s.t, f"{s.mean:.6f}", f"{s.min:.6f}", f"{s.max:.6f}"]
           for v, eps in per_variant.items() for s in entropy_steps(eps)]))
    write_text(out / "entropy_transitions.csv", _csv(
        [["variant", "t", "from", "to", "count"]]
        + [[v, t, f"{a:.4f}", f"{b:.4f}", n] for v, eps in per_variant.items() for t, a, b, n in entropy_transitions(eps)]))
