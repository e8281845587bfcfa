"""Plan pictures and files: text, JSON, GraphML, DOT, PNG/SVG/PDF and an
interactive HTML explorer (:mod:`agr_plan.viz.render`)."""

from agr_plan.viz.labels import PlanMeta
from agr_plan.viz.render import FORMATS, PICTURES, render_json, render_text, write_tree

__all__ = ["FORMATS", "PICTURES", "PlanMeta", "render_json", "render_text", "write_tree"]
