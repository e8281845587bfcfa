"""The goal-entropy figure in the style of the paper's Figure 3: per time
step the mean normalised entropy (dots) and its min-max range (vertical
bars); the transitions between adjacent steps as line segments whose
opacity grows with their frequency.  One panel per variant."""

from __future__ import annotations

from pathlib import Path

from agr_plan.errors import ExportError
from agr_plan.evaluate.report import entropy_steps, entropy_transitions
from agr_plan.evaluate.simulate import Episode
from agr_plan.outfiles import atomic_output


def plot_entropy(per_variant: dict[str, list[Episode]], path: Path, title: str = "") -> None:
    try:
        import matplotlib
        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError:
        raise ExportError("entropy plots need matplotlib: pip install matplotlib") from None
    names = list(per_variant)
    cols = 2 if len(names) > 1 else 1
    rows = (len(names) + cols - 1) // cols
    fig, axes = plt.subplots(rows, cols, figsize=(5.5 * cols, 3.2 * rows), squeeze=False, sharey=True)
    for k, v in enumerate(names):
        ax = axes[k // cols][k % cols]
        eps = per_variant[v]
        trans = entropy_transitions(eps)
        n = len(eps)
        for t, a, b, c in trans:
            ax.plot([t, t + 1], [a, b], color="tab:blue", alpha=min(1.0, 0.05 + 0.95 * c / n), lw=1.0)
        steps = entropy_steps(eps)
        ts = [s.t for s in steps]
        ax.vlines(ts, [s.min for s in steps], [s.max for s in steps], color="0.4", lw=2.0, alpha=0.6)
        ax.plot(ts, [s.mean for s in steps], "o", color="tab:red", ms=3.5, zorder=3)
        ax.set_title(v.upper())
        ax.set_xlim(-0.5, ts[-1] + 0.5)
        ax.set_ylim(-0.03, 1.03)
        ax.set_xlabel("time step")
        if k % cols == 0:
            ax.set_ylabel("normalised goal entropy $H_g$")
        ax.grid(alpha=0.2)
    for k in range(len(names), rows * cols):
        axes[k // cols][k % cols].axis("off")
    if title:
        fig.suptitle(title)
    fig.tight_layout()
    try:
        with atomic_output(path, "wb", encoding=None) as f:
            fig.savefig(f, format=Path(path).suffix.lstrip(".").lower() or "png", dpi=110,
                        metadata={"Software": None})
    finally:
        plt.close(fig)
