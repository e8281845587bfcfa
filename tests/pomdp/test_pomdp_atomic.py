"""POMDP exports are written atomically: a failure in the middle of an
export (after whole chunks have gone to disk) leaves the old file intact
and no temporary behind."""

from __future__ import annotations

import os

import pytest

from agr_plan.compile import compile_agr
from agr_plan.errors import ExportError
from agr_plan.pomdp.cassandra import write_cassandra
from agr_plan.pomdp.flat import flatten, write_lines
from agr_plan.pomdp.pomdpx import write_pomdpx
from tests.helpers import corridor_problem


class Boom(Exception):
    pass


def lines_then_failure(n: int):
    for i in range(n):
        yield f"line {i}"
    raise Boom("the export failed half-way")


@pytest.mark.parametrize("failure", [Boom, KeyboardInterrupt])
def test_a_failed_export_keeps_the_old_file(tmp_path, failure):
    out = tmp_path / "model.pomdp"
    out.write_text("the old export\n")

    def lines():
        yield from (f"line {i}" for i in range(10_000))  # more than two 4096-line chunks reach the disk
        raise failure()
    with pytest.raises(failure):
        write_lines(lines(), out)
    assert out.read_text() == "the old export\n"
    assert os.listdir(tmp_path) == ["model.pomdp"]


def test_an_unencodable_export_keeps_the_old_file(tmp_path):
    out = tmp_path / "model.pomdpx"
    out.write_text("old")
    with pytest.raises(ExportError, match="not ISO-8859-1"):
        write_lines(["fine", "caf\u00e9 \u2603"], out, "ISO-8859-1")
    assert out.read_text() == "old" and os.listdir(tmp_path) == ["model.pomdpx"]


def test_a_complete_export_replaces_the_old_file(tmp_path):
    model = compile_agr(corridor_problem(tmp_path, 1), horizon=3)
    flat = flatten(model)
    for name, write in (("m.pomdp", write_cassandra), ("m.pomdpx", write_pomdpx)):
        out = tmp_path / name
        out.write_text("old")
        write(flat, out)
        text = out.read_text(encoding="utf-8" if name.endswith("pomdp") else "ISO-8859-1")
        assert text != "old" and text.endswith("\n")
    assert not [f for f in os.listdir(tmp_path) if f.endswith(".part")]
