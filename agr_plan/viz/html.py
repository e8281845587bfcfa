"""The interactive plan explorer: one self-contained HTML file.

Inline SVG of the laid-out scene (:mod:`agr_plan.viz.scene`) plus a little
vanilla JavaScript; no network access, no external file, no CDN, so it opens
from disk anywhere.  What it does:

* click a node (or press Enter on it) to collapse / expand its branches;
  what stays visible is everything reachable from the root through expanded
  nodes, so a node shared by several branches stays while one of them
  shows it; a collapsed node carries a ``+`` badge;
* hover (or focus) a node for its full belief (every goal with its
  probability, full goal text), value, bounds, status and merged
  occurrences in the side panel (and the browser's tooltip);
* a time slider hides the steps after ``t``;
* a search box highlights the nodes whose action or goals contain the text;
* zoom buttons, expand all / collapse all.

The URL fragment sets the initial state, for links and for tests:
``#collapse=all`` or ``#depth=K`` (collapse the nodes at depth >= K),
``#t=K`` (the slider), ``#q=TEXT`` (the search), ``#click=ID`` (click state
ID once loaded), ``#hover=ID`` (hover it); e.g.
``plan.html#collapse=all&click=0``.  When the page has
applied them it sets ``data-ready`` on ``<html>``; each node's ``<g>``
carries ``data-visible`` and ``data-collapsed``.
"""

from __future__ import annotations

import json
from html import escape

from agr_plan.viz.labels import DETERMINISTIC_COLOUR, EDGE_COLOUR, LEGEND, entropy_colour, full_belief
from agr_plan.viz.scene import EDGE_PT, FONT, LINE, NODE_PT, Scene

PX = 96.0  # CSS pixels per inch
MARGIN = 12.0


def _f(v: float) -> str:
    return f"{v:.1f}"


def _node_svg(scene: Scene, n: int) -> str:
    sn = scene.nodes[n]
    x, y = scene.layout.centres[n]
    w, h = sn.size
    cx, cy, pw, ph = x * PX + MARGIN, y * PX + MARGIN, w * PX, h * PX
    kind = sn.label.kind
    s = sn.state
    parts = [f'<g class="node {kind}" id="n{n}" data-id="{n}" tabindex="0">']
    parts.append(f"<title>{escape(_tooltip(scene, n))}</title>")
    if kind == "horizon":
        parts.append(f'<ellipse cx="{_f(cx)}" cy="{_f(cy)}" rx="{_f(pw / 2)}" ry="{_f(ph / 2)}" '
                     f'fill="{sn.label.fill}"/>')
    else:
        if kind == "run":
            parts.append(f'<rect class="stack" x="{_f(cx - pw / 2 + 4)}" y="{_f(cy - ph / 2 + 4)}" '
                         f'width="{_f(pw)}" height="{_f(ph)}" rx="5" fill="{sn.label.fill}"/>')
        parts.append(f'<rect class="box" x="{_f(cx - pw / 2)}" y="{_f(cy - ph / 2)}" width="{_f(pw)}" '
                     f'height="{_f(ph)}" rx="5" fill="{sn.label.fill}"/>')
    lh = LINE * NODE_PT / 72.0 * PX
    top = cy - len(sn.label.lines) * lh / 2
    for k, line in enumerate(sn.label.lines):
        cls = ' class="head"' if k == 0 and kind in ("action", "run") else ""
        parts.append(f'<text{cls} x="{_f(cx)}" y="{_f(top + (k + 0.5) * lh)}">{escape(line)}</text>')
    if s.edges:
        parts.append(f'<text class="badge" x="{_f(cx + pw / 2 + 7)}" y="{_f(cy - ph / 2 + 6)}">+</text>')
    parts.append("</g>")
    return "".join(parts)


def _edge_svg(scene: Scene, k: int) -> str:
    """Edge ``k``'s path (its label is drawn apart, :func:`_label_svg`)."""
    e = scene.edges[k]
    pts = [(x * PX + MARGIN, y * PX + MARGIN) for x, y in scene.layout.routes[(e.source, e.target)]]
    d = f"M{_f(pts[0][0])},{_f(pts[0][1])}"
    for i in range(1, len(pts) - 2, 3):
        d += " C" + " ".join(f"{_f(px)},{_f(py)}" for px, py in pts[i:i + 3])
    colour = EDGE_COLOUR if e.lines else DETERMINISTIC_COLOUR
    marker = "arrow" if e.lines else "arrow-grey"
    return (f'<g class="edge" data-from="{e.source}" data-to="{e.target}">'
            f'<path d="{d}" stroke="{colour}" marker-end="url(#{marker})"/></g>')


def _label_svg(scene: Scene, k: int) -> str:
    """Edge ``k``'s label, shown and hidden with its edge (the same
    ``data-from``/``data-to``), or nothing for an unlabelled edge.  Labels
    are drawn after every path, so that no edge is painted over a label."""
    e = scene.edges[k]
    if not e.lines or (e.source, e.target) not in scene.layout.labels:
        return ""
    lx, ly = scene.layout.labels[(e.source, e.target)]
    lx, ly = lx * PX + MARGIN, ly * PX + MARGIN
    lh = LINE * EDGE_PT / 72.0 * PX
    top = ly - len(e.lines) * lh / 2
    texts = "".join(f'<text class="elabel" x="{_f(lx)}" y="{_f(top + (i + 0.5) * lh)}">{escape(line)}</text>'
                    for i, line in enumerate(e.lines))
    return f'<g class="edge label" data-from="{e.source}" data-to="{e.target}">{texts}</g>'


def _tooltip(scene: Scene, n: int) -> str:
    s = scene.nodes[n].state
    f = s.first
    lines = [" ".join(scene.nodes[n].label.lines[:1])]
    lines += [f"{g}: {p:.3f}" for g, p in full_belief(f, scene.goal_names)[:12]]
    return "\n".join(lines)


def _node_data(scene: Scene, n: int) -> dict:
    s = scene.nodes[n].state
    f = s.first
    lo, hi = s.value_range
    return {
        "id": n, "t": s.t, "t_last": s.t_last, "steps": s.steps, "action": s.action, "status": s.status,
        "value": f.value, "lower": f.lower, "upper": f.upper, "entropy": f.entropy,
        "value_min": lo, "value_max": hi, "merged": len(s.nodes), "plan_nodes": [p.id for p in s.nodes],
        "children": sorted({e.child for e in s.edges}, key=[e.child for e in s.edges].index),
        "goals": [[g, p] for g, p in full_belief(f, scene.goal_names)],
        "head": scene.nodes[n].label.lines[0],
    }


_CSS = """
body { font-family: '%(font)s', Verdana, sans-serif; margin: 0; color: #222; }
header { padding: 8px 14px; border-bottom: 1px solid #ddd; background: #fafafa; }
h1 { font-size: 16px; margin: 0 0 2px 0; }
header p { margin: 0 0 6px 0; font-size: 12px; color: #444; }
.controls { font-size: 12px; display: flex; gap: 14px; align-items: center; flex-wrap: wrap; }
main { display: flex; height: calc(100vh - 150px); min-height: 300px; }
#canvas { flex: 1; overflow: auto; }
#details { width: 300px; border-left: 1px solid #ddd; padding: 8px 12px; font-size: 12px; overflow: auto; }
#details table { border-collapse: collapse; } #details td { padding: 1px 6px 1px 0; }
svg text { font-family: '%(font)s', Verdana, sans-serif; font-size: %(node_px).1fpx; text-anchor: middle;
  dominant-baseline: central; pointer-events: none; }
svg text.head { font-weight: bold; }
svg text.elabel { font-size: %(edge_px).1fpx; paint-order: stroke; stroke: #fff; stroke-width: 3px; }
svg text.badge { font-size: 14px; font-weight: bold; fill: #1a5fb4; display: none; }
.node { cursor: pointer; }
.node .box, .node .stack, .node ellipse { stroke: #333; stroke-width: 1; }
.node.frontier .box { stroke-dasharray: 4 3; }
.node:hover .box, .node:focus .box { stroke-width: 2.5; }
.node.match .box, .node.match ellipse { stroke: #c01c28; stroke-width: 3; }
.node[data-collapsed="1"] text.badge { display: inline; }
.node[data-visible="0"], .edge[data-visible="0"] { display: none; }
.edge path { fill: none; stroke-width: 1; }
footer { font-size: 11px; padding: 6px 14px; border-top: 1px solid #ddd; color: #444; }
.swatch { display: inline-block; width: 14px; height: 10px; border: 1px solid #666; vertical-align: middle; }
"""

_JS = r"""
(function () {
  const data = JSON.parse(document.getElementById('plan-data').textContent);
  const byId = new Map(data.nodes.map(n => [n.id, n]));
  const nodeEl = new Map();
  document.querySelectorAll('g.node').forEach(g => nodeEl.set(+g.dataset.id, g));
  const edges = Array.from(document.querySelectorAll('g.edge'));
  const collapsed = new Set();
  let tmax = Infinity;
  const slider = document.getElementById('time'), tval = document.getElementById('time-value');
  const search = document.getElementById('search'), scount = document.getElementById('search-count');
  const shown = document.getElementById('shown');
  let zoom = 1;

  function visible() {
    const seen = new Set();
    const queue = [data.root];
    while (queue.length) {
      const id = queue.shift();
      if (seen.has(id) || byId.get(id).t > tmax) continue;
      seen.add(id);
      if (!collapsed.has(id)) byId.get(id).children.forEach(c => queue.push(c));
    }
    return seen;
  }

  function render() {
    const vis = visible();
    nodeEl.forEach((g, id) => {
      g.dataset.visible = vis.has(id) ? '1' : '0';
      g.dataset.collapsed = collapsed.has(id) && byId.get(id).children.length ? '1' : '0';
    });
    edges.forEach(e => {
      const a = +e.dataset.from, b = +e.dataset.to;
      e.dataset.visible = vis.has(a) && vis.has(b) && !collapsed.has(a) ? '1' : '0';
    });
    shown.textContent = vis.size + ' of ' + data.nodes.length + ' nodes shown';
    tval.textContent = tmax === Infinity ? 'all' : String(tmax);
  }

  function toggle(id) {
    if (!byId.get(id).children.length) return;
    if (collapsed.has(id)) collapsed.delete(id); else collapsed.add(id);
    render();
  }

  function fmt(x) { return Number(x).toFixed(3); }
  function details(id) {
    document.getElementById('details').dataset.node = String(id);
    const n = byId.get(id);
    const rows = n.goals.map(([g, p]) => '<tr><td>' + esc(g) + '</td><td>' + fmt(p) + '</td></tr>').join('');
    let html = '<b>' + esc(n.head) + '</b><br>';
    html += 'value ' + fmt(n.value) + (n.status === 'exact' || n.status === 'horizon' ? '' :
            ' in [' + fmt(n.lower) + ', ' + fmt(n.upper) + ']') + ' (' + n.status + ')<br>';
    html += 'goal entropy H_g ' + fmt(n.entropy) + '<br>';
    if (n.merged > 1) html += n.merged + ' merged plan nodes (#' + n.plan_nodes.join(', #') +
        '), value ' + fmt(n.value_min) + ' to ' + fmt(n.value_max) + '; the belief below is the first\'s<br>';
    html += '<br><b>goal belief</b><table>' + rows + '</table>';
    document.getElementById('details').innerHTML = html;
  }

  function esc(s) {
    return String(s).replace(/&/g, '&amp;').replace(/</g, '&lt;').replace(/>/g, '&gt;');
  }

  function find(q) {
    q = q.trim().toLowerCase();
    let k = 0;
    nodeEl.forEach((g, id) => {
      const n = byId.get(id);
      const hit = q !== '' && ((n.action || '').toLowerCase().includes(q) ||
                               n.goals.some(([goal]) => goal.toLowerCase().includes(q)));
      g.classList.toggle('match', hit);
      if (hit) k += 1;
    });
    scount.textContent = q ? k + ' match' + (k === 1 ? '' : 'es') : '';
  }

  nodeEl.forEach((g, id) => {
    g.addEventListener('click', () => toggle(id));
    g.addEventListener('keydown', ev => { if (ev.key === 'Enter' || ev.key === ' ') { ev.preventDefault(); toggle(id); } });
    g.addEventListener('mouseenter', () => details(id));
    g.addEventListener('focus', () => details(id));
  });
  slider.addEventListener('input', () => {
    tmax = +slider.value >= +slider.max ? Infinity : +slider.value; render();
  });
  search.addEventListener('input', () => find(search.value));
  document.getElementById('expand-all').addEventListener('click', () => { collapsed.clear(); render(); });
  document.getElementById('collapse-all').addEventListener('click', () => {
    data.nodes.forEach(n => { if (n.children.length) collapsed.add(n.id); }); render();
  });
  const svg = document.getElementById('plan');
  const w0 = +svg.getAttribute('width'), h0 = +svg.getAttribute('height');
  function setZoom(z) { zoom = Math.min(4, Math.max(0.2, z));
    svg.setAttribute('width', w0 * zoom); svg.setAttribute('height', h0 * zoom); }
  document.getElementById('zoom-in').addEventListener('click', () => setZoom(zoom * 1.25));
  document.getElementById('zoom-out').addEventListener('click', () => setZoom(zoom / 1.25));

  // initial state from the URL fragment: collapse=all | depth=K, t=K, q=TEXT, click=ID
  const params = new URLSearchParams(location.hash.replace(/^#/, ''));
  if (params.get('collapse') === 'all') data.nodes.forEach(n => { if (n.children.length) collapsed.add(n.id); });
  if (params.has('depth')) {
    const limit = +params.get('depth'), depth = new Map([[data.root, 0]]), queue = [data.root];
    while (queue.length) {
      const id = queue.shift();
      if (depth.get(id) >= limit && byId.get(id).children.length) collapsed.add(id);
      byId.get(id).children.forEach(c => { if (!depth.has(c)) { depth.set(c, depth.get(id) + 1); queue.push(c); } });
    }
  }
  if (params.has('t')) { slider.value = params.get('t'); tmax = +slider.value >= +slider.max ? Infinity : +slider.value; }
  render();
  if (params.has('q')) { search.value = params.get('q'); find(search.value); }
  if (params.has('click')) {
    const g = nodeEl.get(+params.get('click'));
    if (g) g.dispatchEvent(new MouseEvent('click', {bubbles: true}));
  }
  const hover = nodeEl.get(+params.get('hover'));
  if (params.has('hover') && hover) hover.dispatchEvent(new MouseEvent('mouseenter')); else details(data.root);
  document.documentElement.dataset.ready = '1';
})();
"""


def render_html(scene: Scene) -> str:
    """The explorer page (module doc)."""
    lay = scene.layout
    width, height = lay.width * PX + 2 * MARGIN + 12, lay.height * PX + 2 * MARGIN + 8
    horizon = max(s.t_last for s in scene.graph.states)
    data = {"root": scene.graph.root.id, "nodes": [_node_data(scene, n) for n in sorted(scene.nodes)]}
    blob = json.dumps(data, sort_keys=True, separators=(",", ":")).replace("</", "<\\/")
    css = _CSS % {"font": FONT, "node_px": NODE_PT * PX / 72, "edge_px": EDGE_PT * PX / 72}
    defs = "".join(
        f'<marker id="{mid}" viewBox="0 0 10 10" refX="10" refY="5" markerWidth="7" markerHeight="7" '
        f'orient="auto-start-reverse"><path d="M0,1 L10,5 L0,9 z" fill="{c}"/></marker>'
        for mid, c in (("arrow", EDGE_COLOUR), ("arrow-grey", DETERMINISTIC_COLOUR)))
    svg = [f'<svg id="plan" width="{_f(width)}" height="{_f(height)}" '
           f'viewBox="0 0 {_f(width)} {_f(height)}" role="img"><defs>{defs}</defs>']
    svg += [_edge_svg(scene, k) for k in range(len(scene.edges))]
    svg += [_label_svg(scene, k) for k in range(len(scene.edges))]
    svg += [_node_svg(scene, n) for n in sorted(scene.nodes)]
    svg.append("</svg>")
    legend = " &nbsp; ".join(escape(text) for _, text in LEGEND)
    scale = "".join(f'<span class="swatch" style="background:{entropy_colour(h / 4)}"></span>' for h in range(5))
    return "\n".join([
        "<!DOCTYPE html>", '<html lang="en">', "<head>", '<meta charset="utf-8">',
        f"<title>{escape(scene.title)}</title>", f"<style>{css}</style>", "</head>", "<body>",
        f"<header><h1>{escape(scene.title)}</h1><p>{escape(scene.subtitle)}; "
        "click a node to collapse or expand it, hover it for its belief</p>",
        '<div class="controls">',
        f'<label>time &le; <input type="range" id="time" min="0" max="{horizon}" value="{horizon}"> '
        '<span id="time-value">all</span></label>',
        '<label>search <input type="search" id="search" placeholder="action or goal"></label> '
        '<span id="search-count"></span>',
        '<button id="expand-all">expand all</button><button id="collapse-all">collapse all</button>',
        '<span>zoom <button id="zoom-out">&minus;</button><button id="zoom-in">+</button></span>',
        '<span id="shown"></span>', "</div></header>",
        '<main><div id="canvas">', "".join(svg), '</div><aside id="details"></aside></main>',
        f"<footer>{legend} &nbsp; fill: goal entropy H_g 0 {scale} 1</footer>",
        f'<script type="application/json" id="plan-data">{blob}</script>',
        f"<script>{_JS}</script>", "</body>", "</html>", ""])
