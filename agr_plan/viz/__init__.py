"""Plan tree renderers: text, JSON and Graphviz DOT (and PNG via ``dot``)."""

from agr_plan.viz.render import FORMATS, render_dot, render_json, render_text, write_tree

__all__ = ["FORMATS", "render_dot", "render_json", "render_text", "write_tree"]
