"""Bridges to the field's libraries at agr-plan's edges: problems built
with unified-planning (:mod:`agr_plan.interop.unified_planning`).  Each
bridge imports its library only when called."""
