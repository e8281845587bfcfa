"""Benchmark the plan pictures: node counts, image sizes and seconds.

For the bundled corridor and map and a size-40 corridor, prints per style
(compact, full) and layout engine (python; graphviz when `dot` is on PATH):
plan nodes, drawn nodes, PNG pixels, PNG/SVG/HTML bytes and the seconds to
lay out and draw.  Machines are shared and noisy: compare within one run.

    python bench/bench_viz.py [--quick]
"""

from __future__ import annotations

import argparse
import shutil
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from tables import Results  # noqa: E402

from agr_plan import application, load_text  # noqa: E402
from agr_plan.application import SolveOptions  # noqa: E402
from agr_plan.contingent.compact import policy_graph  # noqa: E402
from agr_plan.generators.corridor import corridor_files  # noqa: E402
from agr_plan.generators.map import paper_map_files  # noqa: E402
from agr_plan.viz.draw import figure_size, render_figure  # noqa: E402
from agr_plan.viz.html import render_html  # noqa: E402
from agr_plan.viz.labels import PlanMeta  # noqa: E402
from agr_plan.viz.scene import build_scene  # noqa: E402


def plan(files: dict[str, str]):
    """The exact plan at the paper's horizon 30 and discount 0.95, through the application layer."""
    problem = load_text(files["domain.pddl"], files["observer.pddl"], files["goals.txt"])
    sol = application.solve(problem, SolveOptions(horizon=30, discount=0.95, solver="exact"))
    return sol.model, sol.plan


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--quick", action="store_true", help="bundled corridor only")
    args = ap.parse_args()
    results = Results("viz", quick=args.quick)
    rows = []
    cases = [("corridor", corridor_files(10))]
    if not args.quick:
        cases += [("map", paper_map_files()), ("corridor-40", corridor_files(40))]
    engines = ["python"] + (["graphviz"] if shutil.which("dot") else [])
    print(f"{'domain':12s} {'style':8s} {'engine':9s} {'plan':>5s} {'drawn':>5s} {'png px':>12s} "
          f"{'png KB':>7s} {'svg KB':>7s} {'html KB':>8s} {'layout s':>8s} {'draw s':>7s}")
    for name, files in cases:
        model, root = plan(files)
        results.mark()  # the solve is not a drawing row's time
        for style in ("compact", "full"):
            g = policy_graph(root, style)
            for engine in engines:
                t0 = time.perf_counter()
                scene = build_scene(g, model.task.goal_names, PlanMeta(name, "agr", 30, 0.95), engine)
                t1 = time.perf_counter()
                png = render_figure(scene, "png")
                t2 = time.perf_counter()
                svg = render_figure(scene, "svg")
                html = render_html(scene)
                w, h = figure_size(scene)
                dpi = min(100, 20000 / max(w, h))
                px = f"{round(w * dpi)}x{round(h * dpi)}"
                print(f"{name:12s} {style:8s} {engine:9s} {g.plan_nodes:5d} {len(g.states):5d} {px:>12s} "
                      f"{len(png) / 1024:7.0f} {len(svg) / 1024:7.0f} {len(html) / 1024:8.0f} "
                      f"{t1 - t0:8.2f} {t2 - t1:7.2f}")
                rows.append(results.timed([name, style, engine, str(g.plan_nodes), str(len(g.states)), px,
                                           f"{len(png) / 1024:.0f}", f"{len(svg) / 1024:.0f}",
                                           f"{len(html) / 1024:.0f}", f"{t1 - t0:.2f}", f"{t2 - t1:.2f}"]))
    results.write(["domain", "style", "engine", "plan", "drawn", "png px", "png KB", "svg KB", "html KB",
                   "layout s", "draw s"], rows)


if __name__ == "__main__":
    main()
