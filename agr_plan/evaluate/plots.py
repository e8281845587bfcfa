"""The goal-entropy figure in the style of the paper's Figure 3: per time
step the mean normalised entropy (dots) and its min-max range (vertical
bars); the transitions between adjacent steps as line segments whose
opacity grows with their frequency.  One panel per variant, always in the
order AGR, UB, LB-A, LB-T (:data:`agr_plan.compile.VARIANTS`), whatever
order the episodes were run in; the run's PDDL names and goals in the title, a legend below.
The PNG is byte-identical across runs and written atomically."""

from __future__ import annotations

import math
from pathlib import Path

from agr_plan.compile import VARIANTS
from agr_plan.errors import ExportError
from agr_plan.evaluate.report import entropy_steps, entropy_transitions
from agr_plan.evaluate.simulate import Episode
from agr_plan.outfiles import atomic_output

MEAN, RANGE, TRANSITION = "tab:red", "0.4", "tab:blue"


def panel_order(variants) -> list[str]:
    """The variants in the order of :data:`VARIANTS`, unknown ones last."""
    rank = {v: k for k, v in enumerate(VARIANTS)}
    return sorted(variants, key=lambda v: (rank.get(v, len(rank)), v))


def plot_entropy(per_variant: dict[str, list[Episode]], path: Path, title: str = "", goals: str = "") -> None:
    """Write :func:`entropy_figure` as a PNG to ``path``."""
    fig = entropy_figure(per_variant, title, goals)
    with atomic_output(path, "wb", encoding=None) as f:
        fig.savefig(f, format=Path(path).suffix.lstrip(".").lower() or "png", dpi=110,
                    metadata={"Software": None})


def entropy_figure(per_variant: dict[str, list[Episode]], title: str = "", goals: str = ""):
    """The figure (a matplotlib ``Figure``, no pyplot state); ``title``
    (the run's PDDL names, :attr:`AgrProblem.title`) opens the heading,
    ``goals`` (:meth:`AgrProblem.goals_summary`) is its second line."""
    try:
        import matplotlib
        from matplotlib.figure import Figure
        from matplotlib.lines import Line2D
    except ImportError:
        raise ExportError("entropy plots need matplotlib: pip install matplotlib") from None
    names = panel_order(per_variant)
    cols = 2 if len(names) > 1 else 1
    rows = (len(names) + cols - 1) // cols
    with matplotlib.rc_context({"font.family": "DejaVu Sans"}):
        fig = Figure(figsize=(5.5 * cols, 3.2 * rows + 0.9))
        axes = fig.subplots(rows, cols, squeeze=False, sharey=True)
        for k, v in enumerate(names):
            ax = axes[k // cols][k % cols]
            eps = per_variant[v]
            n = len(eps)
            for t, a, b, c in entropy_transitions(eps):
                ax.plot([t, t + 1], [a, b], color=TRANSITION, alpha=min(1.0, 0.05 + 0.95 * c / n), lw=1.0)
            steps = entropy_steps(eps)
            ts = [s.t for s in steps]
            ax.vlines(ts, [s.min for s in steps], [s.max for s in steps], color=RANGE, lw=2.0, alpha=0.6)
            ax.plot(ts, [s.mean for s in steps], "o", color=MEAN, ms=3.5, zorder=3)
            ax.set_title(v.upper())
            ax.set_xlim(-0.5, ts[-1] + 0.5)
            ax.set_ylim(-0.03, 1.03)
            ax.set_xlabel("time step")
            if k % cols == 0:
                ax.set_ylabel("normalised goal entropy $H_g$")
            ax.grid(alpha=0.2)
        for k in range(len(names), rows * cols):
            axes[k // cols][k % cols].axis("off")
        episodes = len(next(iter(per_variant.values()))) if per_variant else 0
        fig.suptitle((f"{title}: " if title else "") +
                     f"goal-belief entropy per time step ({episodes} episodes per variant)" +
                     (f"\n{goals}" if goals else ""), fontsize=11 if goals else None)
        handles = [Line2D([], [], color=MEAN, marker="o", ls="none", ms=4, label="mean over episodes"),
                   Line2D([], [], color=RANGE, lw=2.0, alpha=0.6, label="min\u2013max over episodes"),
                   Line2D([], [], color=TRANSITION, lw=1.0,
                          label="step-to-step transitions (opacity: share of episodes)")]
        fig.legend(handles=handles, loc="lower center", ncol=3, frameon=False, fontsize=9)
        fig.tight_layout(rect=(0, 0.06 if rows > 1 else 0.1, 1, 1))
    return fig


#: the returns figure's colours: mean with its 95 % confidence interval, exact value
RETURN, EXACT = "tab:blue", "tab:red"


def returns_figure(rows, title: str = "", goals: str = ""):
    """Mean discounted return per variant (order of :data:`VARIANTS`) with
    its confidence interval at 1.96 standard errors, and the plan's
    exact expected value beside it where it is known (a matplotlib
    ``Figure``, no pyplot state); ``title`` and ``goals`` as for
    :func:`entropy_figure`."""
    try:
        import matplotlib
        from matplotlib.figure import Figure
        from matplotlib.lines import Line2D
    except ImportError:
        raise ExportError("returns plots need matplotlib: pip install matplotlib") from None
    by = {r.variant: r for r in rows}
    names = panel_order(by)
    with matplotlib.rc_context({"font.family": "DejaVu Sans"}):
        fig = Figure(figsize=(1.6 + 1.3 * len(names), 3.6))
        ax = fig.subplots()
        xs = list(range(len(names)))
        means = [by[v].mean for v in names]
        ci = [1.96 * by[v].stderr if by[v].episodes > 1 else 0.0 for v in names]
        ax.errorbar(xs, means, yerr=ci, fmt="o", color=RETURN, capsize=4, ms=5, zorder=3)
        exact = [(x + 0.18, by[v].exact) for x, v in zip(xs, names) if math.isfinite(by[v].exact)]
        if exact:
            ax.plot([x for x, _ in exact], [y for _, y in exact], "x", color=EXACT, ms=7, mew=2, zorder=3)
        ax.set_xticks(xs, [v.upper() for v in names])
        ax.set_xlim(-0.6, len(names) - 0.4)
        ax.set_ylabel("discounted return")
        ax.grid(alpha=0.2, axis="y")
        episodes = by[names[0]].episodes if names else 0
        ax.set_title((f"{title}: " if title else "") + f"returns ({episodes} episodes per variant)" +
                     (f"\n{goals}" if goals else ""), fontsize=10 if not goals else 8)
        handles = [Line2D([], [], color=RETURN, marker="o", ls="none", label="mean, 95 % confidence interval")]
        if exact:
            handles.append(Line2D([], [], color=EXACT, marker="x", ls="none", mew=2, label="the plan's exact value"))
        ax.legend(handles=handles, loc="best", fontsize=8, frameon=False)
        fig.tight_layout()
    return fig


def plot_returns(rows, path: Path, title: str = "", goals: str = "") -> None:
    """Write :func:`returns_figure` to ``path`` (format from its suffix:
    png, svg or pdf), byte-identical across runs."""
    import matplotlib

    fig = returns_figure(rows, title, goals)
    fmt = Path(path).suffix.lstrip(".").lower() or "png"
    metadata = {"Software": None} if fmt == "png" else ({"Date": None} if fmt == "svg" else {"CreationDate": None})
    # a fixed salt for SVG's element ids: the same figure, the same bytes
    with matplotlib.rc_context({"svg.hashsalt": "agr-plan"}), atomic_output(path, "wb", encoding=None) as f:
        fig.savefig(f, format=fmt, dpi=110, metadata=metadata)
