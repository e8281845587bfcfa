"""Layered left-to-right layouts of plan graphs (time flows to the right).

Two engines give the same :class:`Layout` (inches, origin top left, y
down): node centres, each edge as cubic Bezier control points from the
parent's right side to the child's left side, and its label's centre.

``python`` -- a Sugiyama-style layered drawing (Sugiyama, Tagawa & Toda
1981; Gansner et al. 1993 for the steps):

1. layers: the longest path from the root (a DAG, so well defined);
2. edges spanning several layers get a dummy node per layer crossed, as
   wide as the layer, so they pass between the nodes;
3. order within layers: depth-first discovery order (crossing-free for a
   tree), then barycentre sweeps, keeping the order with fewest crossings;
4. vertical positions: alternately pulled to the mean of the parents' and
   the children's positions, each layer solved exactly as an isotonic
   regression (pool adjacent violators) under the order and the minimum
   gaps, so nodes never overlap;
5. columns: each layer as wide as its widest node, the gap before it as
   wide as the widest edge label placed there: the layer's label lane.
   Every edge into the layer ends its curve where the lane starts and runs
   level from there to its box; a labelled edge carries its label at the
   start of that level run, the labelled edges into one node stacked, and
   a node is spaced by the taller of its box and its stack -- so no curve
   crosses a label and no two labels meet.

``graphviz`` -- the same graph with fixed node sizes through ``dot -Tplain``
(rankdir LR; edges without arrowheads so splines end on the boundary),
when ``dot`` is on PATH: its network-simplex ranking and spline routing are
nicer on dense graphs.  Drawing stays ours (matplotlib, HTML), so both
engines produce the same look, title and legend.
"""

from __future__ import annotations

import shlex
import shutil
import subprocess
from collections import deque
from dataclasses import dataclass

from agr_plan.errors import ExportError

Point = tuple[float, float]
ENGINES = ("auto", "python", "graphviz")

#: spacing in inches
NODE_GAP = 0.14     # between boxes of one layer
LAYER_GAP = 0.45    # between layers, besides the labels placed there
LABEL_PAD = 0.08    # between a label and the box it leads to


@dataclass(frozen=True, slots=True)
class LayoutEdge:
    source: int
    target: int
    label: tuple[float, float] | None  # label box (w, h) in inches, or None


@dataclass(frozen=True, slots=True)
class Layout:
    width: float
    height: float
    centres: dict[int, Point]
    sizes: dict[int, tuple[float, float]]
    routes: dict[tuple[int, int], tuple[Point, ...]]  # Bezier control points: P0 C C P1 C C P2 ...
    labels: dict[tuple[int, int], Point]
    engine: str


def layered_layout(sizes: dict[int, tuple[float, float]], edges: list[LayoutEdge], root: int,
                   engine: str = "auto") -> Layout:
    """Lay out a DAG rooted at ``root``: ``engine`` is ``python``,
    ``graphviz`` or ``auto`` (Graphviz when ``dot`` is on PATH)."""
    if engine not in ENGINES:
        raise ExportError(f"unknown layout engine {engine!r}; use one of {', '.join(ENGINES)}")
    if engine == "auto":
        engine = "graphviz" if shutil.which("dot") else "python"
    if engine == "graphviz":
        return _graphviz_layout(sizes, edges)
    return _python_layout(sizes, edges, root)


# ----------------------------------------------------------------------------- python


def _layers(nodes: list[int], edges: list[LayoutEdge]) -> dict[int, int]:
    succ: dict[int, list[int]] = {n: [] for n in nodes}
    indeg = {n: 0 for n in nodes}
    for e in edges:
        succ[e.source].append(e.target)
        indeg[e.target] += 1
    layer = {n: 0 for n in nodes}
    queue = deque(n for n in nodes if indeg[n] == 0)
    seen = 0
    while queue:
        u = queue.popleft()
        seen += 1
        for v in succ[u]:
            layer[v] = max(layer[v], layer[u] + 1)
            indeg[v] -= 1
            if indeg[v] == 0:
                queue.append(v)
    if seen != len(nodes):
        raise ExportError("internal: plan graph has a cycle")
    return layer


def _crossings(order: list[list[int]], down: dict[int, list[int]]) -> int:
    total = 0
    for k in range(len(order) - 1):
        pos = {v: i for i, v in enumerate(order[k + 1])}
        segs = [(i, pos[v]) for i, u in enumerate(order[k]) for v in down.get(u, ())]
        for a in range(len(segs)):
            for b in range(a + 1, len(segs)):
                if (segs[a][0] - segs[b][0]) * (segs[a][1] - segs[b][1]) < 0:
                    total += 1
    return total


def _isotonic(values: list[float], seps: list[float]) -> list[float]:
    """Positions closest (least squares) to ``values`` with
    ``y[i+1] - y[i] >= seps[i]`` (pool adjacent violators on the offsets)."""
    off = [0.0]
    for s in seps:
        off.append(off[-1] + s)
    z = [v - o for v, o in zip(values, off)]
    blocks: list[list[float]] = []  # [mean, count]
    for x in z:
        blocks.append([x, 1.0])
        while len(blocks) > 1 and blocks[-2][0] > blocks[-1][0]:
            m2, c2 = blocks.pop()
            m1, c1 = blocks.pop()
            blocks.append([(m1 * c1 + m2 * c2) / (c1 + c2), c1 + c2])
    out = []
    for m, c in blocks:
        out += [m] * int(c)
    return [a + o for a, o in zip(out, off)]


def _python_layout(sizes: dict[int, tuple[float, float]], edges: list[LayoutEdge], root: int) -> Layout:
    nodes = sorted(sizes)
    layer = _layers(nodes, edges)
    n_layers = max(layer.values()) + 1
    # dummy chains for long edges; node ids of dummies are negative
    size = dict(sizes)
    lay = dict(layer)
    down: dict[int, list[int]] = {n: [] for n in nodes}
    up: dict[int, list[int]] = {n: [] for n in nodes}
    chains: dict[tuple[int, int], list[int]] = {}
    next_dummy = -1
    for e in edges:
        chain = [e.source]
        for k in range(layer[e.source] + 1, layer[e.target]):
            d = next_dummy
            next_dummy -= 1
            lay[d] = k
            size[d] = (0.0, 0.12)
            down[d], up[d] = [], []
            chain.append(d)
        chain.append(e.target)
        for a, b in zip(chain, chain[1:]):
            down[a].append(b)
            up[b].append(a)
        chains[(e.source, e.target)] = chain
    # order: depth-first discovery, then barycentre sweeps
    order: list[list[int]] = [[] for _ in range(n_layers)]
    seen: set[int] = set()
    stack = [root]
    while stack:
        u = stack.pop()
        if u in seen:
            continue
        seen.add(u)
        order[lay[u]].append(u)
        stack.extend(reversed(down[u]))
    for n in sorted(lay):  # anything unreachable from the root
        if n not in seen:
            order[lay[n]].append(n)
    best, best_c = [list(o) for o in order], _crossings(order, down)
    for sweep in range(8):
        rng = range(1, n_layers) if sweep % 2 == 0 else range(n_layers - 2, -1, -1)
        for k in rng:
            ref = order[k - 1] if sweep % 2 == 0 else order[k + 1]
            pos = {v: i for i, v in enumerate(ref)}
            nb = up if sweep % 2 == 0 else down
            cur = {v: i for i, v in enumerate(order[k])}

            def bary(v: int) -> tuple[float, int]:
                ps = [pos[w] for w in nb[v] if w in pos]
                return (sum(ps) / len(ps) if ps else cur[v], cur[v])
            order[k].sort(key=bary)
        c = _crossings(order, down)
        if c < best_c:
            best, best_c = [list(o) for o in order], c
        if best_c == 0:
            break
    order = best
    # columns: x of each layer from widths and the labels placed before it
    label_w = [0.0] * n_layers
    for e in edges:
        if e.label is not None:
            label_w[layer[e.target]] = max(label_w[layer[e.target]], e.label[0] + 2 * LABEL_PAD)
    col_w = [max((size[v][0] for v in order[k]), default=0.0) for k in range(n_layers)]
    xs, x = [], 0.0
    for k in range(n_layers):
        x += (LAYER_GAP + label_w[k] if k else 0.0) + col_w[k] / 2
        xs.append(x)
        x += col_w[k] / 2
    for d in size:
        if d < 0:
            size[d] = (col_w[lay[d]], size[d][1])
    # rows: alternate pulls towards parents and children, exact per layer;
    # a node takes the height of its box or of the stack of labels leading
    # into it, whichever is taller, so that stacks of neighbours never meet
    into: dict[int, list[LayoutEdge]] = {}  # the labelled edges into each node
    for e in edges:
        if e.label is not None:
            into.setdefault(e.target, []).append(e)
    stack = {v: sum(e.label[1] for e in es) for v, es in into.items()}  # type: ignore[index]
    tall = {v: max(size[v][1], stack.get(v, 0.0)) for v in size}
    y: dict[int, float] = {}
    for k in range(n_layers):
        acc = 0.0
        for v in order[k]:
            y[v] = acc + tall[v] / 2
            acc += tall[v] + NODE_GAP

    def settle(k: int, nbrs: dict[int, list[int]]) -> None:
        vs = order[k]
        want = []
        for v in vs:
            ps = [y[w] for w in nbrs[v]]
            want.append(sum(ps) / len(ps) if ps else y[v])
        seps = [(tall[a] + tall[b]) / 2 + NODE_GAP for a, b in zip(vs, vs[1:])]
        for v, yy in zip(vs, _isotonic(want, seps)):
            y[v] = yy

    for _ in range(6):
        for k in range(n_layers - 2, -1, -1):
            settle(k, down)
        for k in range(1, n_layers):
            settle(k, up)
    for k in range(n_layers - 2, -1, -1):
        settle(k, down)
    top = min(y[v] - tall[v] / 2 for v in y)
    bottom = max(y[v] + tall[v] / 2 for v in y)
    for v in y:
        y[v] -= top
    centres = {v: (xs[lay[v]], y[v]) for v in lay}
    routes: dict[tuple[int, int], tuple[Point, ...]] = {}
    labels: dict[tuple[int, int], Point] = {}
    # labelled edges into one node: lead-ins stacked by the height of their labels
    lead: dict[tuple[int, int], float] = {}
    for t, es in into.items():
        es.sort(key=lambda e: centres[chains[(e.source, e.target)][-2]][1])
        acc = centres[t][1] - stack[t] / 2
        for e in es:
            lead[(e.source, e.target)] = acc + e.label[1] / 2  # type: ignore[index]
            acc += e.label[1]  # type: ignore[index]
    # every edge into layer k ends its curve at the layer's label lane
    # (left of the widest label placed there) and runs level from there to
    # its box: in the lane and the column nothing but level lines and the
    # labels on them, so no curve crosses a label
    lane = [xs[k] - col_w[k] / 2 - label_w[k] for k in range(n_layers)]
    for e in edges:
        chain = chains[(e.source, e.target)]
        pts: list[Point] = []
        for a, b in zip(chain, chain[1:]):
            (xa, ya), (xb, yb) = centres[a], centres[b]
            p0 = (xa + size[a][0] / 2, ya)
            p1 = (xb - size[b][0] / 2, yb)
            if pts:  # straight through the dummy's column: a degenerate cubic
                pts.extend([pts[-1], p0, p0])
            else:
                pts.append(p0)
            labelled = b == e.target and e.label is not None
            if labelled:  # level on its own lead-in, stacked with the others into b
                p1 = (p1[0], lead[(e.source, e.target)])
            q = (min(lane[lay[b]], p1[0]), p1[1])
            dx = (q[0] - p0[0]) / 2
            pts.extend([(p0[0] + dx, p0[1]), (q[0] - dx, q[1]), q])
            if q != p1:
                pts.extend([q, p1, p1])
            if labelled:
                labels[(e.source, e.target)] = (q[0] + LABEL_PAD + e.label[0] / 2, p1[1])  # type: ignore[index]
        routes[(e.source, e.target)] = tuple(pts)
    width = xs[-1] + col_w[-1] / 2
    return Layout(width, bottom - top, {v: c for v, c in centres.items() if v >= 0},
                  dict(sizes), routes, labels, "python")


# ----------------------------------------------------------------------------- graphviz


def layout_dot(sizes: dict[int, tuple[float, float]], edges: list[LayoutEdge]) -> str:
    """The graph for ``dot -Tplain``: fixed-size boxes, label boxes as
    fixed-size edge labels (a blank label of the right size)."""
    out = ["digraph layout {", "  rankdir=LR; ordering=out; nodesep=0.14; ranksep=0.45; splines=true;",
           '  node [shape=box, fixedsize=true, label=""];', "  edge [arrowhead=none];"]
    for n in sorted(sizes):
        w, h = sizes[n]
        out.append(f"  n{n} [width={w:.4f}, height={h:.4f}];")
    for e in edges:
        if e.label is None:
            out.append(f"  n{e.source} -> n{e.target};")
        else:
            # an HTML-like label: a table cell of exactly the label's size
            w, h = (round(72 * e.label[0]), round(72 * e.label[1]))
            out.append(f'  n{e.source} -> n{e.target} [label=<<TABLE BORDER="0" CELLPADDING="0" '
                       f'CELLSPACING="0"><TR><TD WIDTH="{w}" HEIGHT="{h}" FIXEDSIZE="TRUE"> </TD></TR>'
                       f'</TABLE>>];')
    out.append("}")
    return "\n".join(out) + "\n"


def _graphviz_layout(sizes: dict[int, tuple[float, float]], edges: list[LayoutEdge]) -> Layout:
    dot = shutil.which("dot")
    if dot is None:
        raise ExportError("the graphviz layout needs Graphviz's `dot` on PATH")
    try:
        proc = subprocess.run([dot, "-Tplain"], input=layout_dot(sizes, edges), text=True,
                              capture_output=True, timeout=300)
    except (OSError, subprocess.TimeoutExpired) as e:
        raise ExportError(f"dot failed: {e}") from None
    if proc.returncode != 0:
        raise ExportError(f"dot failed: {(proc.stderr.strip().splitlines() or [proc.returncode])[-1]}")
    height = 0.0
    centres: dict[int, Point] = {}
    raw_edges: list[tuple[int, int, list[Point], Point | None]] = []
    width = 0.0
    for line in proc.stdout.splitlines():
        f = shlex.split(line)
        if not f:
            continue
        if f[0] == "graph":
            width, height = float(f[2]), float(f[3])
        elif f[0] == "node":
            centres[int(f[1][1:])] = (float(f[2]), float(f[3]))
        elif f[0] == "edge":
            n = int(f[3])
            pts = [(float(f[4 + 2 * i]), float(f[5 + 2 * i])) for i in range(n)]
            rest = f[4 + 2 * n:]
            lab = (float(rest[1]), float(rest[2])) if len(rest) >= 5 else None
            raw_edges.append((int(f[1][1:]), int(f[2][1:]), pts, lab))
    flip = lambda p: (p[0], height - p[1])  # noqa: E731 -- plain's y points up
    routes = {}
    labels = {}
    for u, v, pts, lab in raw_edges:
        routes[(u, v)] = tuple(flip(p) for p in pts)
        if lab is not None:
            labels[(u, v)] = flip(lab)
    return Layout(width, height, {n: flip(c) for n, c in centres.items()}, dict(sizes), routes, labels,
                  "graphviz")
