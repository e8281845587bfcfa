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
    exact: float  # the plan's exact expected value

    @property
    def stderr(self) -> float:
        return self.std / math.sqrt(self.episodes) if self.episodes else float("nan")


def returns_row(variant: str, episodes: list[Episode], exact: float) -> ReturnsRow:
    xs = [e.discounted_return for e in episodes]
    n = len(xs)
    mean = sum(xs) / n
    var = sum((x - mean) ** 2 for x in xs) / (n - 1) if n > 1 else 0.0
    return ReturnsRow(variant, n, mean, math.sqrt(var), min(xs), max(xs), exact)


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
    write_text(out / "returns.csv", _csv([fields] + [[r.variant, r.episodes] + [f"{getattr(r, k):.6f}" for k in fields[2:]]
                                                     for r in rows]))
    # strict JSON: a value that is not a number (no SARSOP value) is null, with the reason beside it
    write_text(out / "returns.json", dumps([asdict(r) for r in rows]) + "\n")
    write_text(out / "returns.md", returns_markdown(rows))


def _csv(rows: list[list]) -> str:
    buf = io.StringIO()
    csv.writer(buf, lineterminator="\n").writerows(rows)
    return buf.getvalue()


def returns_markdown(rows: list[ReturnsRow]) -> str:
    lines = ["| variant | episodes | mean | std | min | max | exact value |",
             "|---|---:|---:|---:|---:|---:|---:|"]
    for r in rows:
        lines.append(f"| {r.variant.upper()} | {r.episodes} | {r.mean:.1f} | {r.std:.1f} | {r.min:.1f} | "
                     f"{r.max:.1f} | {r.exact:.2f} |")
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
