"""Dataset runs as batch jobs: an output folder that survives being killed.

``--out DIR`` holds

* ``run.json`` -- what is being run: the dataset folder and every method's
  settings, written (atomically) before the first problem.  A later run into
  the same folder must have the same settings; the filters (``--limit``,
  ``--levels``, ``--domains``) may differ, so a run can be extended;
* ``results.jsonl`` -- one JSON object per problem
  (:meth:`~agr_plan.recognize.dataset.ProblemRecord.as_json`, keys sorted),
  appended as each problem finishes with one ``write`` of the whole line
  followed by ``fsync``: a killed run leaves only complete lines.  Should
  the machine itself go down mid-write, the partial last line is cut off
  when the folder is opened again;
* ``summary.md`` and ``summary.json`` -- the tables, written atomically
  (:mod:`agr_plan.outfiles`) at the end.

Resuming: the problems already in ``results.jsonl`` are not run again.
"""

from __future__ import annotations

import dataclasses
import json
import os
from pathlib import Path
from typing import Sequence

from agr_plan.errors import InputError, Location, OptionError
from agr_plan.outfiles import write_text
from agr_plan.recognize.dataset import ProblemRecord
from agr_plan.recognize.methods import MethodConfig

RESULTS = "results.jsonl"
SETTINGS = "run.json"
FORMAT = 1


def run_settings(dataset: str | Path, configs: Sequence[MethodConfig]) -> dict:
    return {"format": FORMAT, "dataset": str(Path(dataset).resolve()),
            "methods": [dataclasses.asdict(c) for c in configs]}


def _repair(path: Path) -> None:
    """Cut a partial last line off ``path``."""
    data = path.read_bytes()
    if data and not data.endswith(b"\n"):
        with open(path, "r+b") as f:
            f.truncate(data.rfind(b"\n") + 1)


def read_records(path: Path) -> list[ProblemRecord]:
    """The records of a results file (complete lines only)."""
    out = []
    with open(path, encoding="utf-8") as f:
        for i, line in enumerate(f, start=1):
            if not line.endswith("\n"):
                break  # a partial last line (the run was cut mid-write)
            if not line.strip():
                continue
            try:
                out.append(ProblemRecord.from_json(json.loads(line)))
            except (ValueError, KeyError, TypeError) as e:
                raise InputError(f"not a result record ({type(e).__name__}: {e}); remove the line or use a "
                                 "new `out`", Location(str(path), i)) from None
    return out


class ResultsLog:
    """An open ``--out`` folder (module docstring): ``records`` holds what
    earlier runs finished."""

    def __init__(self, out: str | Path, settings: dict) -> None:
        self.out = Path(out)
        if self.out.exists() and not self.out.is_dir():
            raise OptionError(f"{out}: exists and is not a directory", parameter="out")
        try:
            self.out.mkdir(parents=True, exist_ok=True)
        except OSError as e:
            raise OptionError(f"{out}: cannot create the directory: {e.strerror}", parameter="out") from None
        if not os.access(self.out, os.W_OK | os.X_OK):
            raise OptionError(f"{out}: directory is not writable", parameter="out")
        spath = self.out / SETTINGS
        if spath.exists():
            try:
                old = json.loads(spath.read_text(encoding="utf-8"))
            except (OSError, ValueError) as e:
                raise InputError(f"cannot read the run's settings: {e}", Location(str(spath))) from None
            if old != settings:
                diff = sorted(k for k in set(old) | set(settings) if old.get(k) != settings.get(k))
                raise OptionError(f"{out} holds a run with other settings ({', '.join(diff)} differ): give the "
                                  "same dataset and method options to resume it, or a new `out`", parameter="out")
        else:
            write_text(spath, json.dumps(settings, indent=1, sort_keys=True) + "\n")
        self.path = self.out / RESULTS
        if self.path.exists():
            _repair(self.path)
            self.records = read_records(self.path)
        else:
            self.records = []
        self._fd = os.open(self.path, os.O_WRONLY | os.O_APPEND | os.O_CREAT, 0o666)

    def append(self, record: ProblemRecord) -> None:
        line = (json.dumps(record.as_json(), sort_keys=True) + "\n").encode("utf-8")
        written = os.write(self._fd, line)
        if written != len(line):  # pragma: no cover - regular files take whole writes
            raise OSError(f"short write to {self.path}")
        os.fsync(self._fd)
        self.records.append(record)

    def close(self) -> None:
        if self._fd >= 0:
            os.close(self._fd)
            self._fd = -1

    def __enter__(self) -> "ResultsLog":
        return self

    def __exit__(self, *exc) -> None:
        self.close()
