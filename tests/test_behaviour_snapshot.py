"""The behaviour snapshot's own rules (bench/behaviour_snapshot.py): its
cases are deterministic by construction, and its masks hide run-to-run
noise only -- a changed value, line or exit code still shows.  (Recording
and comparing two checkouts is the script's job, run by hand: its docstring
has the commands.)"""

from __future__ import annotations

import importlib.util
import json
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def _load():
    spec = importlib.util.spec_from_file_location("behaviour_snapshot", ROOT / "bench" / "behaviour_snapshot.py")
    module = importlib.util.module_from_spec(spec)
    sys.modules["behaviour_snapshot"] = module  # dataclasses look their module up
    spec.loader.exec_module(module)
    return module


snap = _load()


def test_cases_are_sorted_unique_and_deterministic():
    cases = snap.cases()
    names = [c.name for c in cases]
    assert names == sorted(names) and len(set(names)) == len(names)
    for c in cases:
        assert "--time-limit" not in c.args, c.name
        if "boltzmann" in c.args or "anytime" in c.args:
            assert "--max-nodes" in c.args or "--gap" in c.args, c.name
            assert c.args[0] == "evaluate" or c.args[c.args.index("--workers") + 1] == "1", c.name
        if c.args[:1] in (("evaluate",), ("sweep",), ("reproduce",)) and not c.name.startswith(("error-", "help-")):
            assert "--workers" in c.args and c.args[c.args.index("--workers") + 1] == "1", c.name


def test_cases_cover_every_domain_variant_and_target_model():
    names = {c.name for c in snap.cases()}
    for domain in snap.DOMAINS:
        for model in ("optimal", "boltzmann"):
            for variant in snap.VARIANTS:
                assert f"solve-json-{domain}-{model}-{variant}" in names


SOLVE_JSON = """{
 "exact_seconds": 0.0,
 "lower": 204.80549163571038,
 "nodes": 1105,
 "seconds": 0.20685647199999835,
 "stage_seconds": {
  "compile": 0.013085872999994308,
  "search": 0.17691834899997616
 },
 "value": 204.80549163571038
}"""


def test_the_masks_hide_timings_memory_and_temporary_paths():
    a = snap.mask(SOLVE_JSON, "")
    b = snap.mask(SOLVE_JSON.replace("0.20685647199999835", "3.5").replace("0.013085872999994308", "1e-05"), "")
    assert a == b and json.loads(a.replace("<t>", "0"))["lower"] == 204.80549163571038
    text = ("  stages   parse 0.003 s, search 0.287 s\n  searching (anytime): 863 nodes, 1.2 s, 76 MB\n"
            "wrote /tmp/agr-snapshot-x/c/out/returns.md\n")
    other = ("  stages   parse 0.104 s, search 2.5 s\n"
             "wrote /tmp/agr-snapshot-y/c/out/returns.md\n")
    assert snap.mask(text, "/tmp/agr-snapshot-x") == snap.mask(other, "/tmp/agr-snapshot-y")


def test_the_masks_keep_what_the_command_computes():
    assert snap.mask(SOLVE_JSON, "") != snap.mask(SOLVE_JSON.replace('"nodes": 1105', '"nodes": 1106'), "")
    assert snap.mask(SOLVE_JSON, "") != snap.mask(SOLVE_JSON.replace("204.80549163571038", "204.8", 1), "")
    line = "  value    in [169.1303, 183.5957] (gap 7.88 %) -- stopped by max-nodes"
    assert snap.mask(line, "") == line  # seconds are masked on timing lines only
    bars = "  agr   [###....] 7/30\n  agr   [#####..] 15/30\n  agr   [#######] 30/30\n"
    assert snap.mask(bars, "") == snap.mask("  agr   [###....] 7/30\n  agr   [#######] 30/30\n", "")
    assert snap.mask(bars, "") != snap.mask(bars.replace("30/30", "29/30"), "")


def test_compare_reports_a_difference_and_its_case(tmp_path, capsys):
    for name, value in (("a", "1"), ("b", "2")):
        d = tmp_path / name
        (d / "case-x").mkdir(parents=True)
        (d / "meta.json").write_text(json.dumps({"tmp": f"/tmp/{name}"}))
        (d / "case-x" / "exit_code.txt").write_text(value + "\n")
        (d / "case-x" / "stdout.txt").write_text(f"wrote /tmp/{name}/out.txt\n")
    assert snap.compare(tmp_path / "a", tmp_path / "b") == 1
    out = capsys.readouterr().out
    assert "case-x/exit_code.txt: differs" in out and "stdout.txt" not in out
    assert snap.compare(tmp_path / "a", tmp_path / "a") == 0
