"""The files of ``evaluate`` are written atomically: a failure while the
figure or a table is written keeps the old file, and the JSON table is
valid JSON even for a value that is not a number."""

from __future__ import annotations

import json
import os

import pytest

from agr_plan.errors import ExportError
from agr_plan.evaluate.plots import plot_entropy
from agr_plan.evaluate.report import ReturnsRow, write_returns
from agr_plan.evaluate.simulate import Episode


def episodes() -> dict[str, list[Episode]]:
    eps = [Episode(goal=g, discounted_return=float(g), entropy=(1.0, 0.5, 0.0), actions=())
           for g in range(3)]
    return {"agr": eps}


def test_a_failure_while_the_figure_is_saved_keeps_the_old_one(tmp_path, monkeypatch):
    import matplotlib.figure
    out = tmp_path / "entropy.png"
    out.write_bytes(b"old png")

    def half_then_fail(self, f, **kw):
        f.write(b"\x89PNG half of a picture")
        raise OSError(28, "No space left on device")
    monkeypatch.setattr(matplotlib.figure.Figure, "savefig", half_then_fail)
    with pytest.raises(ExportError, match="entropy.png: No space left"):
        plot_entropy(episodes(), out, "t")
    assert out.read_bytes() == b"old png" and os.listdir(tmp_path) == ["entropy.png"]


def test_the_figure_is_a_png(tmp_path):
    plot_entropy(episodes(), tmp_path / "entropy.png", "t")
    assert (tmp_path / "entropy.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_a_failure_mid_table_keeps_the_old_files(tmp_path):
    write_returns([ReturnsRow("agr", 3, 1.0, 1.0, 0.0, 2.0, 1.0)], tmp_path)
    before = {f: (tmp_path / f).read_text() for f in os.listdir(tmp_path)}
    # the second row cannot be formatted: the failure comes after the header and the first row
    bad = [ReturnsRow("agr", 3, 5.0, 1.0, 0.0, 9.0, 5.0), ReturnsRow("ub", 3, "n/a", 1.0, 0.0, 9.0, 5.0)]  # type: ignore[arg-type]
    with pytest.raises(ValueError):
        write_returns(bad, tmp_path)
    assert {f: (tmp_path / f).read_text() for f in os.listdir(tmp_path)} == before


def test_returns_json_is_valid_json_for_a_missing_value(tmp_path):
    write_returns([ReturnsRow("agr", 3, 1.0, 1.0, 0.0, 2.0, float("nan"))], tmp_path)
    rows = json.loads((tmp_path / "returns.json").read_text(), parse_constant=lambda c: pytest.fail(c))
    assert rows[0]["exact"] is None and rows[0]["mean"] == 1.0
