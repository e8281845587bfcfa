"""The HTML explorer in a real browser: headless Chromium loads the file
from disk (no network), its screenshot is not blank, and clicks (scripted
through the URL fragment, run by the page's own handlers) collapse and
expand branches, the time slider hides later steps and the search marks
matching nodes -- checked on the DOM Chromium dumps.  Skipped when
``chromium`` is not installed (Debian: ``apt-get install chromium``)."""

from __future__ import annotations

import re
import shutil
import subprocess
from pathlib import Path

import pytest

from agr_plan.contingent.compact import compact_policy
from agr_plan.viz import PlanMeta, write_tree
from tests.helpers import load_bundled, solve_plan

CHROMIUM = shutil.which("chromium") or shutil.which("chromium-browser")
pytestmark = pytest.mark.skipif(CHROMIUM is None, reason="chromium not on PATH")
FLAGS = ["--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
         "--disable-background-networking", "--disable-component-update", "--disable-sync"]


@pytest.fixture(scope="module")
def page(tmp_path_factory):
    model, _, root = solve_plan(load_bundled("corridor"))
    d = tmp_path_factory.mktemp("html")
    path = d / "plan.html"
    write_tree(root, model.task.goal_names, path, meta=PlanMeta("corridor", "agr", 30, 0.95))
    return path, compact_policy(root), d


def chromium(tmp: Path, *args: str) -> subprocess.CompletedProcess:
    profile = tmp / f"profile-{len(list(tmp.glob('profile-*')))}"
    proc = subprocess.run([CHROMIUM, *FLAGS, f"--user-data-dir={profile}", *args],
                          capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, proc.stderr[-2000:]
    return proc


def dom(page, fragment: str) -> str:
    """The DOM after the page applied ``fragment``."""
    path, _, tmp = page
    text = chromium(tmp, "--dump-dom", path.as_uri() + "#" + fragment).stdout
    assert re.search(r'<html[^>]*data-ready="1"', text), "the page script did not finish"
    return text


def dump(page, fragment: str) -> dict[int, dict[str, str]]:
    """The nodes' data attributes after the page applied ``fragment``."""
    dom_text = dom(page, fragment)
    nodes = {}
    for tag in re.findall(r'<g class="node[^"]*"[^>]*>', dom_text):
        attrs = dict(re.findall(r'([\w-]+)="([^"]*)"', tag))
        nodes[int(attrs["data-id"])] = attrs
    return nodes


def reachable(graph, collapsed: set[int], tmax: float = float("inf")) -> set[int]:
    """States shown: reachable from the root through expanded ones (and t <= tmax)."""
    seen, stack = set(), [graph.root.id]
    while stack:
        s = stack.pop()
        if s in seen or graph.states[s].t > tmax:
            continue
        seen.add(s)
        if s not in collapsed:
            stack.extend(e.child for e in graph.states[s].edges)
    return seen


def shown(nodes) -> set[int]:
    return {i for i, a in nodes.items() if a["data-visible"] == "1"}


def test_screenshot_is_not_blank(page):
    path, _, tmp = page
    shot = tmp / "shot.png"
    chromium(tmp, "--window-size=1200,900", f"--screenshot={shot}", path.as_uri())
    from matplotlib.image import imread
    img = imread(shot)
    assert img.shape[0] >= 800 and img.shape[1] >= 1100
    rgb = (img[..., :3] * 255).round().astype(int)
    colours = {tuple(c) for c in rgb.reshape(-1, 3)[::7]}
    non_white = (rgb.sum(axis=2) < 720).mean()
    assert len(colours) > 50 and non_white > 0.05  # text, boxes in entropy colours, edges


def test_click_expands_a_collapsed_branch(page):
    _, graph, _ = page
    everything = {s.id for s in graph.states if s.edges}
    before = dump(page, "collapse=all")
    assert shown(before) == {0} and before[0]["data-collapsed"] == "1"
    after = dump(page, "collapse=all&click=0")
    assert after[0]["data-collapsed"] == "0"
    assert shown(after) == reachable(graph, everything - {0}) == {0} | {e.child for e in graph.root.edges}
    # clicking an expanded node collapses its branches
    again = dump(page, "click=1")
    assert shown(again) == reachable(graph, {1}) and len(shown(again)) == 2


@pytest.mark.slow
def test_time_slider_and_search(page):
    _, graph, _ = page
    nodes = dump(page, "t=7&q=open-door m7")
    assert shown(nodes) == reachable(graph, set(), 7) == {s.id for s in graph.states if s.t <= 7}
    matches = {i for i, a in nodes.items() if " match" in " " + a["class"]}
    assert matches == {s.id for s in graph.states if s.action == "(open-door m7)"} and len(matches) == 1


@pytest.mark.slow
def test_hover_shows_the_full_belief(page):
    """The shared work tail merges 21 plan nodes; hovering it lists the
    first occurrence's belief and the merged ids."""
    _, graph, _ = page
    tail = next(s for s in graph.states if s.action == "(work)" and s.t_last == 29)
    text = dom(page, f"hover={tail.id}")
    panel = re.search(r'<aside id="details" data-node="(\d+)">(.*?)</aside>', text, re.S)
    assert panel and int(panel.group(1)) == tail.id
    rows = re.findall(r"<tr><td>(.*?)</td><td>([\d.]+)</td></tr>", panel.group(2))
    expected = sorted(tail.first.goals().items(), key=lambda kv: -kv[1])
    assert [(g, round(p, 3)) for g, p in expected] == [(g, float(p)) for g, p in rows]
    assert f"{len(tail.nodes)} merged plan nodes" in panel.group(2)
    root = dom(page, "")
    rows = re.findall(r"<tr><td>(.*?)</td><td>", re.search(r'<aside id="details".*?</aside>', root, re.S).group(0))
    assert len(rows) == 21  # the root's belief: every goal


#: run in the page after its own script: every edge label's text box as the
#: browser lays it out (its fonts, not our estimate) against every other
#: edge's path (sampled every 2 px), every other label and every node box
_OVERLAPS = r"""<script>
(function () {
  const shrink = 0.5, found = [];
  const inside = (p, b) => p.x > b.x + shrink && p.x < b.x + b.width - shrink &&
                           p.y > b.y + shrink && p.y < b.y + b.height - shrink;
  const meets = (a, b) => a.x + shrink < b.x + b.width && b.x + shrink < a.x + a.width &&
                          a.y + shrink < b.y + b.height && b.y + shrink < a.y + a.height;
  const key = g => g.dataset.from + '>' + g.dataset.to;
  const labels = Array.from(document.querySelectorAll('g.edge.label')).map(g => [key(g), g.getBBox()]);
  const paths = Array.from(document.querySelectorAll('g.edge:not(.label) path')).map(p => [key(p.parentNode), p]);
  const boxes = Array.from(document.querySelectorAll('g.node')).map(g => [g.dataset.id, g.getBBox()]);
  labels.forEach(([k, b], i) => {
    paths.forEach(([k2, p]) => {
      if (k2 === k) return;
      const n = p.getTotalLength();
      for (let s = 0; s <= n; s += 2) if (inside(p.getPointAtLength(s), b)) { found.push('edge ' + k2 + ' over label ' + k); break; }
    });
    labels.forEach(([k2, b2], j) => { if (j > i && meets(b, b2)) found.push('label ' + k2 + ' over label ' + k); });
    boxes.forEach(([id, b2]) => { if (meets(b, b2)) found.push('node ' + id + ' over label ' + k); });
  });
  document.documentElement.dataset.labels = String(labels.length);
  document.documentElement.dataset.overlaps = JSON.stringify(found);
})();
</script>"""


@pytest.mark.parametrize("domain,horizon", [("corridor", 30), ("kitchen", 10)])
def test_no_label_is_overlapped_in_the_browser(tmp_path, domain, horizon):
    model, _, root = solve_plan(load_bundled(domain), horizon=horizon)
    path = tmp_path / "plan.html"
    write_tree(root, model.task.goal_names, path, meta=PlanMeta(domain, "agr", horizon, 0.95))
    html = path.read_text()
    probe = tmp_path / "probe.html"
    probe.write_text(html.replace("</body>", _OVERLAPS + "</body>"))
    text = chromium(tmp_path, "--dump-dom", probe.as_uri()).stdout
    labels = int(re.search(r'data-labels="(\d+)"', text).group(1))
    overlaps = re.search(r"data-overlaps=\"([^\"]*)\"", text).group(1).replace("&quot;", '"')
    assert labels == html.count('class="edge label"') > 0
    assert overlaps == "[]"
