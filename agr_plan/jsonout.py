"""JSON output that is always valid JSON.

Python's ``json`` writes ``Infinity`` and ``NaN`` for non-finite floats,
which no JSON parser accepts.  :func:`dumps` writes such a value as ``null``
and says why next to it: every object that held one gains a key
``"non_finite"`` mapping the key (``"lower"``, ``"entropy[3]"``) to what the
value was (``"-inf"``, ``"inf"``, ``"nan"``).  Output is sorted by key, so
it is deterministic.
"""

from __future__ import annotations

import json
import math
from typing import Any

REASONS_KEY = "non_finite"


def _reason(x: float) -> str:
    return "nan" if math.isnan(x) else ("inf" if x > 0 else "-inf")


def _clean(value: Any) -> tuple[Any, dict[str, str]]:
    """(the value with non-finite floats replaced by None, reasons that
    belong to the enclosing object: relative key -> what it was)."""
    if isinstance(value, float) and not math.isfinite(value):
        return None, {"": _reason(value)}
    if isinstance(value, dict):
        out: dict = {}
        reasons: dict[str, str] = {}
        for k, v in value.items():
            c, r = _clean(v)
            out[k] = c
            for path, why in r.items():
                reasons[f"{k}{path}"] = why
        if reasons:
            out[REASONS_KEY] = dict(sorted(reasons.items()))
        return out, {}
    if isinstance(value, (list, tuple)):
        items = []
        reasons = {}
        for i, v in enumerate(value):
            c, r = _clean(v)
            items.append(c)
            for path, why in r.items():
                reasons[f"[{i}]{path}"] = why
        return items, reasons
    return value, {}


def clean(value: Any) -> Any:
    """``value`` with every non-finite float replaced by None (and the
    reasons recorded as described in the module docstring)."""
    out, reasons = _clean(value)
    if reasons:  # a bare non-finite number or list at the top
        return {"value": out, REASONS_KEY: reasons}
    return out


def dumps(value: Any, indent: int | None = 1) -> str:
    """Valid, sorted JSON for ``value`` (see the module docstring)."""
    return json.dumps(clean(value), indent=indent, sort_keys=True, allow_nan=False)
