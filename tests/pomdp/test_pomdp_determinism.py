"""Exports are byte-identical across runs and hash seeds (docs/design.md §6): two
interpreters with different ``PYTHONHASHSEED`` values write the same bytes,
and so does this process."""

from __future__ import annotations

import hashlib
import json
import os
import subprocess
import sys
from pathlib import Path

from agr_plan.compile import compile_agr
from agr_plan.generators.corridor import corridor_files
from agr_plan.pddl.loader import load_agr_problem
from agr_plan.pomdp.cassandra import write_cassandra
from agr_plan.pomdp.flat import flatten
from agr_plan.pomdp.pomdpx import write_pomdpx
from tests.helpers import REPO, bundled_paths, write_files


def export_all(out: Path) -> dict[str, str]:
    """Write a few exports (both formats, both modes) into ``out``; return
    their SHA-256 digests by file name."""
    out.mkdir(parents=True, exist_ok=True)
    corridor = load_agr_problem(*bundled_paths("corridor"))
    small = load_agr_problem(*write_files(out / "corridor3", corridor_files(3)))
    for label, problem, variant, time_indexed, options in (
            ("corridor-agr", corridor, "agr", False, {}),
            ("corridor-ub", corridor, "ub", False, {}),
            ("small-lbt-timed", small, "lb-t", True, {}),
            # rewards that depend on the next state: written as expectations
            ("small-boltzmann-timed", small, "agr", True, {"horizon": 8, "target_model": "boltzmann"})):
        flat = flatten(compile_agr(problem, variant, **options), time_indexed)
        write_cassandra(flat, out / f"{label}.pomdp")
        write_pomdpx(flat, out / f"{label}.pomdpx")
    return {p.name: hashlib.sha256(p.read_bytes()).hexdigest()
            for p in sorted(out.iterdir()) if p.suffix in (".pomdp", ".pomdpx")}


def export_with_seed(tmp_path: Path, seed: str) -> dict[str, str]:
    out = tmp_path / f"seed-{seed}"
    code = ("import sys, json; from pathlib import Path; "
            "from tests.pomdp.test_pomdp_determinism import export_all; "
            "print(json.dumps(export_all(Path(sys.argv[1]))))")
    env = dict(os.environ, PYTHONHASHSEED=seed,
               PYTHONPATH=os.pathsep.join([str(REPO)] + [p for p in [os.environ.get("PYTHONPATH")] if p]))
    proc = subprocess.run([sys.executable, "-c", code, str(out)], env=env, cwd=REPO, timeout=120,
                          capture_output=True, text=True)
    assert proc.returncode == 0, proc.stderr
    return json.loads(proc.stdout)


def test_exports_do_not_depend_on_the_hash_seed(tmp_path):
    a = export_with_seed(tmp_path, "0")
    b = export_with_seed(tmp_path, "4242")
    assert len(a) == 8
    assert a == b
    assert export_all(tmp_path / "here") == a  # this process, whatever its seed
