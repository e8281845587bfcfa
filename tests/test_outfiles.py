"""Atomic output files and up-front output path checks."""

from __future__ import annotations

import os

import pytest

from agr_plan.errors import ExportError, OptionError
from agr_plan.outfiles import atomic_output, check_output_path, write_bytes, write_text


def test_write_replaces_the_file_and_leaves_no_temporary(tmp_path):
    target = tmp_path / "plan.txt"
    target.write_text("old")
    write_text(target, "new contents\n")
    assert target.read_text() == "new contents\n"
    assert sorted(os.listdir(tmp_path)) == ["plan.txt"]
    write_bytes(tmp_path / "b.bin", b"\x00\x01")
    assert (tmp_path / "b.bin").read_bytes() == b"\x00\x01"


@pytest.mark.parametrize("failure", [RuntimeError("boom"), KeyboardInterrupt()])
def test_failure_mid_write_keeps_the_old_file(tmp_path, failure):
    target = tmp_path / "model.pomdp"
    target.write_text("the old export")
    with pytest.raises(type(failure)):
        with atomic_output(target) as f:
            f.write("half of a new export")
            raise failure
    assert target.read_text() == "the old export"
    assert sorted(os.listdir(tmp_path)) == ["model.pomdp"]


def test_new_file_gets_the_umask_permissions(tmp_path):
    write_text(tmp_path / "x.txt", "x")
    mask = os.umask(0)
    os.umask(mask)
    assert (tmp_path / "x.txt").stat().st_mode & 0o777 == 0o666 & ~mask


def test_unwritable_directory_is_an_export_error(tmp_path):
    with pytest.raises(ExportError, match="cannot write"):
        write_text(tmp_path / "missing" / "x.txt", "x")


def test_check_output_path(tmp_path):
    inp = tmp_path / "goals.txt"
    inp.write_text("(g)")
    assert check_output_path(tmp_path / "t.json", option="--tree", formats=(".json",)) == tmp_path / "t.json"
    with pytest.raises(OptionError, match=r"--tree .*unknown format '\.svgz'"):
        check_output_path(tmp_path / "t.svgz", option="--tree", formats=(".json", ".svg"))
    with pytest.raises(OptionError, match="does not exist"):
        check_output_path(tmp_path / "no" / "t.json", option="--tree")
    with pytest.raises(OptionError, match="is a directory"):
        check_output_path(tmp_path, option="--out-file")
    with pytest.raises(OptionError, match="would overwrite the input file"):
        check_output_path(inp, option="--tree", formats=(".txt",), inputs=[str(inp)])
