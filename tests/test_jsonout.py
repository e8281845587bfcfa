"""agr_plan.jsonout: non-finite numbers become null with the reason beside
them, so the output parses as strict JSON."""

from __future__ import annotations

import json
import math

from agr_plan.jsonout import dumps


def strict(text: str):
    def refuse(name: str):
        raise AssertionError(f"non-standard JSON constant {name}")
    return json.loads(text, parse_constant=refuse)


def test_non_finite_values_become_null_with_a_reason():
    out = strict(dumps({"value": 1.5, "lower": -math.inf, "upper": math.inf, "gap": math.nan, "n": 3}))
    assert out["value"] == 1.5 and out["n"] == 3
    assert out["lower"] is None and out["upper"] is None and out["gap"] is None
    assert out["non_finite"] == {"gap": "nan", "lower": "-inf", "upper": "inf"}


def test_reasons_stay_with_the_object_that_held_the_value():
    rows = [{"variant": "agr", "exact": math.nan, "entropy": [0.5, math.inf]}, {"variant": "ub", "exact": 2.0}]
    out = strict(dumps(rows))
    assert out[0] == {"variant": "agr", "exact": None, "entropy": [0.5, None],
                      "non_finite": {"entropy[1]": "inf", "exact": "nan"}}
    assert out[1] == {"variant": "ub", "exact": 2.0}
    nested = strict(dumps({"sarsop": {"lower": -math.inf}}))
    assert nested == {"sarsop": {"lower": None, "non_finite": {"lower": "-inf"}}}


def test_finite_output_is_plain_sorted_json():
    text = dumps({"b": 1, "a": [1.0, 2]})
    assert strict(text) == {"a": [1.0, 2], "b": 1}
    assert text.index('"a"') < text.index('"b"')
    assert strict(dumps(math.inf)) == {"value": None, "non_finite": {"": "inf"}}
