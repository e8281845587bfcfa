"""Draw a :class:`~agr_plan.viz.scene.Scene` with matplotlib: PNG, SVG, PDF.

No Graphviz needed (the layout may come from either engine, the drawing is
always this one): a title (domain, variant, horizon, value) and subtitle
(what is drawn), the graph, and a legend of the node shapes, edge styles
and the entropy colour scale.  Coordinates are inches, so text is drawn at
its true size at any resolution; PNGs are 100 dpi (less for very large
trees, to stay under 20000 pixels a side).  SVG keeps text as text
(searchable, small), and every format is byte-identical across runs
(no dates, a fixed SVG id salt).
"""

from __future__ import annotations

import io

from agr_plan.errors import ExportError
from agr_plan.viz.labels import (
    DETERMINISTIC_COLOUR,
    EDGE_COLOUR,
    FRONTIER_FILL,
    HORIZON_FILL,
    LEGEND,
    entropy_colour,
    entropy_rgb,
)
from agr_plan.viz.scene import EDGE_PT, FONT, LINE, NODE_PT, Scene

MARGIN = 0.3
TITLE_H = 0.62
LEGEND_H = 1.0
DPI = 100
MAX_PIXELS = 20000
FORMATS = ("png", "svg", "pdf")


def _bezier_path(points):
    from matplotlib.path import Path
    codes = [Path.MOVETO] + [Path.CURVE4] * (len(points) - 1)
    return Path(points, codes)


def _arrowhead(ax, tip, before, colour, z):
    from matplotlib.patches import Polygon
    (x1, y1), (x0, y0) = tip, before
    dx, dy = x1 - x0, y1 - y0
    norm = (dx * dx + dy * dy) ** 0.5 or 1.0
    ux, uy = dx / norm, dy / norm
    length, half = 0.085, 0.033
    bx, by = x1 - ux * length, y1 - uy * length
    ax.add_patch(Polygon([(x1, y1), (bx - uy * half, by + ux * half), (bx + uy * half, by - ux * half)],
                         closed=True, fc=colour, ec="none", zorder=z))


def _node_patch(ax, kind, x, y, w, h, fill, z=3):
    from matplotlib.patches import Ellipse, FancyBboxPatch
    if kind == "horizon":
        ax.add_patch(Ellipse((x, y), w, h, fc=fill, ec="#666666", lw=0.8, zorder=z))
        return
    style = "round,pad=0,rounding_size=0.05"
    if kind == "run":
        ax.add_patch(FancyBboxPatch((x - w / 2 + 0.04, y - h / 2 + 0.04), w, h, boxstyle=style, fc=fill,
                                    ec="#333333", lw=0.7, zorder=z - 0.5))
    ax.add_patch(FancyBboxPatch((x - w / 2, y - h / 2), w, h, boxstyle=style, fc=fill, ec="#333333",
                                lw=1.0 if kind != "frontier" else 0.9,
                                ls="--" if kind == "frontier" else "-", zorder=z))


def _node_text(ax, lines, kind, x, y, h, z=4):
    lh = LINE * NODE_PT / 72.0
    top = y - h / 2 + (h - len(lines) * lh) / 2
    for k, s in enumerate(lines):
        ax.text(x, top + (k + 0.5) * lh, s, ha="center", va="center", fontsize=NODE_PT,
                fontweight="bold" if k == 0 and kind in ("action", "run") else "normal", zorder=z)


def _legend_columns() -> list[float]:
    """Widths of the legend's three columns (a symbol, then its text)."""
    from agr_plan.viz.scene import text_width
    return [0.55 + max(text_width(LEGEND[k][1], EDGE_PT) for k in range(c, len(LEGEND), 3)) + 0.35
            for c in range(3)]


def legend_width() -> float:
    return max(sum(_legend_columns()), 5.6)


def _legend(ax, x0, y0):
    """Shapes and edge styles in two rows, the colour scale below."""
    from matplotlib.patches import Rectangle
    cols = _legend_columns()
    for k, (kind, text) in enumerate(LEGEND):
        cx = x0 + sum(cols[:k % 3])
        cy = y0 + 0.22 + (k // 3) * 0.36
        if kind in ("edge", "deterministic"):
            colour = EDGE_COLOUR if kind == "edge" else DETERMINISTIC_COLOUR
            ax.plot([cx, cx + 0.36], [cy, cy], color=colour, lw=1.0 if kind == "edge" else 0.8, zorder=3)
            _arrowhead(ax, (cx + 0.42, cy), (cx, cy), colour, 3)
        else:
            fill = {"horizon": HORIZON_FILL, "frontier": FRONTIER_FILL}.get(kind, entropy_colour(0.5))
            _node_patch(ax, kind, cx + 0.2, cy, 0.36 if kind != "horizon" else 0.4, 0.22, fill)
        ax.text(cx + 0.55, cy, text, ha="left", va="center", fontsize=EDGE_PT)
    # entropy scale
    sx, sy, sw, sh = x0 + 0.05, y0 + 0.9, 2.4, 0.14
    steps = 48
    for i in range(steps):
        ax.add_patch(Rectangle((sx + i * sw / steps, sy), sw / steps + 0.002, sh, fc=entropy_rgb(i / (steps - 1)),
                               ec="none", zorder=2))
    ax.add_patch(Rectangle((sx, sy), sw, sh, fc="none", ec="#666666", lw=0.6, zorder=3))
    for v, s, ha in ((0.0, "0: goal known", "left"), (0.5, "0.5", "center"), (1.0, "1: uniform", "right")):
        ax.text(sx + v * sw, sy + sh + 0.11, s, ha=ha, va="center", fontsize=EDGE_PT - 1)
    ax.text(sx + sw + 0.15, sy + sh / 2, "fill: normalised goal entropy H_g of the belief",
            ha="left", va="center", fontsize=EDGE_PT)


def figure_size(scene: Scene) -> tuple[float, float]:
    lay = scene.layout
    return (max(lay.width, legend_width()) + 2 * MARGIN, TITLE_H + lay.height + LEGEND_H + 2 * MARGIN + 0.2)


def render_figure(scene: Scene, fmt: str) -> bytes:
    """The picture as PNG, SVG or PDF bytes."""
    if fmt not in FORMATS:
        raise ExportError(f"unknown figure format {fmt!r}")
    import matplotlib
    from matplotlib.figure import Figure
    from matplotlib.patches import PathPatch
    w, h = figure_size(scene)
    dpi = min(DPI, MAX_PIXELS / max(w, h))
    rc = {"svg.fonttype": "none", "svg.hashsalt": "agr-plan", "pdf.fonttype": 42,
          "font.family": "sans-serif", "font.sans-serif": [FONT, "Verdana", "Arial"]}  # fallbacks for SVG viewers
    with matplotlib.rc_context(rc):
        fig = Figure(figsize=(w, h), dpi=dpi)
        ax = fig.add_axes((0, 0, 1, 1))
        ax.set_xlim(0, w)
        ax.set_ylim(h, 0)
        ax.axis("off")
        ax.text(MARGIN, MARGIN + 0.12, scene.title, ha="left", va="center", fontsize=12, fontweight="bold")
        ax.text(MARGIN, MARGIN + 0.42, scene.subtitle, ha="left", va="center", fontsize=NODE_PT, color="#333333")
        ox, oy = MARGIN, MARGIN + TITLE_H
        lay = scene.layout

        def at(p):
            return (p[0] + ox, p[1] + oy)
        for e in scene.edges:
            pts = [at(p) for p in lay.routes[(e.source, e.target)]]
            colour = EDGE_COLOUR if e.lines else DETERMINISTIC_COLOUR
            ax.add_patch(PathPatch(_bezier_path(pts), fc="none", ec=colour, lw=0.9 if e.lines else 0.7, zorder=1))
            _arrowhead(ax, pts[-1], pts[-2] if pts[-2] != pts[-1] else pts[-3], colour, 1.5)
            if e.lines and (e.source, e.target) in lay.labels:
                lx, ly = at(lay.labels[(e.source, e.target)])
                ax.text(lx, ly, "\n".join(e.lines), ha="center", va="center", fontsize=EDGE_PT,
                        linespacing=LINE, color="#222222", zorder=2,
                        bbox=dict(boxstyle="square,pad=0.08", fc="white", ec="none", alpha=0.85))
        for n, sn in scene.nodes.items():
            x, y = at(lay.centres[n])
            nw, nh = sn.size
            _node_patch(ax, sn.label.kind, x, y, nw, nh, sn.label.fill)
            _node_text(ax, sn.label.lines, sn.label.kind, x, y, nh)
        _legend(ax, MARGIN, oy + lay.height + 0.25)
        buf = io.BytesIO()
        metadata = {"png": {"Software": None}, "svg": {"Date": None, "Creator": None},
                    "pdf": {"CreationDate": None, "Creator": None, "Producer": None}}[fmt]
        fig.savefig(buf, format=fmt, dpi=dpi, metadata=metadata)
    return buf.getvalue()

