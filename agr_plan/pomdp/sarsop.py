"""Run SARSOP's ``pomdpsol`` on an exported model and read its answer back.

``pomdpsol MODEL --output POLICY [--timeout S] [--precision P]`` (SARSOP's
``doc/Usage.txt``) prints a progress table::

     Time   |#Trial |#Backup |LBound    |UBound    |Precision  |#Alphas |#Beliefs
     0.09    27      603      247.733    247.733    -1.0767e-09 277      130

and, when it stops, ``SARSOP finishing ...`` with the reason (``target
precision reached`` / ``Preset timeout reached``).  The last table row gives
the bounds on the start belief's value and the solver time (SARSOP's own
clock, which excludes loading; the loading time is reported separately).
The policy is the alpha-vector file of :mod:`~agr_plan.pomdp.policy`.

SARSOP is optional: build it from its public source
(https://github.com/AdaCompNUS/sarsop, ``cd src && make``; with GCC >= 10
add ``-fcommon`` to ``CFLAGS``) and put ``pomdpsol`` on ``PATH``.
"""

from __future__ import annotations

import contextlib
import os
import re
import shutil
import signal
import time
from dataclasses import dataclass
from pathlib import Path

import agr_plan.procs as procs
from agr_plan.errors import ExportError, ToolError
from agr_plan.pomdp.policy import AlphaVectorPolicy

BINARY = "pomdpsol"
_FLOAT = r"[-+]?(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?|[-+]?inf|nan"
_ROW = re.compile(rf"^\s*({_FLOAT})\s+(\d+)\s+(\d+)\s+({_FLOAT})\s+({_FLOAT})\s+({_FLOAT})\s+(\d+)\s+(\d+)\s*$",
                  re.MULTILINE)
_LOADING = re.compile(rf"loading time\s*:\s*({_FLOAT})s")


@dataclass(frozen=True, slots=True)
class SarsopResult:
    """What one ``pomdpsol`` run reported."""

    lower: float
    upper: float
    seconds: float  # SARSOP's solver clock (the Time column)
    loading_seconds: float | None
    wall_seconds: float
    stopped_by: str  # "precision", "timeout", "memory" or "unknown"
    trials: int
    alphas: int
    policy: AlphaVectorPolicy
    policy_file: Path
    output: str


def find_pomdpsol(path: str | None = None) -> str:
    """The ``pomdpsol`` to run: ``path`` if given (it must be an executable
    file), else the one on ``PATH``; :class:`ExportError` otherwise."""
    if path is not None:
        p = Path(path).absolute()  # against the working directory now, before anything changes it
        if p.is_dir():
            p = p / BINARY
        if not (p.is_file() and os.access(p, os.X_OK)):
            raise ExportError(f"`pomdpsol` {path}: not an executable file")
        return str(p)
    found = shutil.which(BINARY)
    if found is None:
        raise ExportError("SARSOP's pomdpsol is not on PATH: build it from https://github.com/AdaCompNUS/sarsop "
                          "(cd src && make) and add it to PATH, or pass its path as `pomdpsol`")
    return found


def parse_output(text: str) -> dict:
    """The final bounds, time and stop reason from ``pomdpsol``'s stdout."""
    rows = _ROW.findall(text)
    if not rows:
        raise ToolError("pomdpsol printed no progress table; its output ends with:\n" + _tail(text))
    t, trials, _, lower, upper, _, alphas, _ = rows[-1]
    low = text.lower()
    if "target precision reached" in low:
        stopped = "precision"
    elif "timeout reached" in low:
        stopped = "timeout"
    elif "memory limit" in low:
        stopped = "memory"
    else:
        stopped = "unknown"
    m = _LOADING.search(text)
    return {"lower": float(lower), "upper": float(upper), "seconds": float(t), "trials": int(trials),
            "alphas": int(alphas), "stopped_by": stopped, "loading_seconds": float(m.group(1)) if m else None}


def _read_policy(path: Path) -> AlphaVectorPolicy:
    try:
        return AlphaVectorPolicy.read(path)
    except ExportError as e:
        raise ToolError(f"pomdpsol wrote a policy that cannot be read: {e}") from None


def _signal_name(number: int) -> str:
    try:
        return signal.Signals(number).name
    except ValueError:
        return f"signal {number}"


def _discard(path: Path) -> None:
    with contextlib.suppress(OSError):
        path.unlink()


def _tail(text: str, lines: int = 8) -> str:
    return "\n".join(text.strip().splitlines()[-lines:])


def run_sarsop(model_file: str | Path, policy_file: str | Path | None = None, pomdpsol: str | None = None,
               timeout: float | None = None, precision: float | None = None,
               hard_limit: float | None = None) -> SarsopResult:
    """Solve ``model_file`` (``.pomdp`` or ``.pomdpx``) with ``pomdpsol``.

    ``timeout`` and ``precision`` are SARSOP's ``--timeout`` and
    ``--precision``.  The process is killed after ``hard_limit`` seconds
    (default: ``2 * timeout + 60`` when a timeout is set, else none) --
    SARSOP's own timeout does not count the time spent loading the model."""
    exe = find_pomdpsol(pomdpsol)
    model = Path(model_file)
    if not model.is_file():
        raise ExportError(f"no model file {model}")
    if model.suffix.lower() not in (".pomdp", ".pomdpx"):
        raise ExportError(f"pomdpsol reads .pomdp and .pomdpx files, not {model.name}")
    policy = Path(policy_file) if policy_file is not None else model.with_suffix(".policy")
    cmd = [exe, str(model.resolve()), "--output", str(policy.resolve())]
    if timeout is not None:
        if not timeout > 0:
            raise ExportError(f"the SARSOP timeout must be positive, got {timeout}")
        cmd += ["--timeout", repr(float(timeout))]
    if precision is not None:
        if not precision > 0:
            raise ExportError(f"the SARSOP precision must be positive, got {precision}")
        cmd += ["--precision", repr(float(precision))]
    if hard_limit is None and timeout is not None:
        hard_limit = 2 * timeout + 60
    if policy.exists():
        policy.unlink()
    start = time.perf_counter()
    try:  # in its own process group: a timeout or an interrupt leaves nothing running
        done = procs.run(cmd, cwd=str(policy.parent.resolve()), timeout=hard_limit)
    except OSError as e:
        raise ToolError(f"cannot run {exe}: {e.strerror}") from None
    wall = time.perf_counter() - start
    out = done.stdout + done.stderr
    if done.timed_out or done.returncode != 0:
        _discard(policy)  # whatever a failed run left of it
    if done.timed_out:
        given = f"--sarsop-timeout {timeout:g} s, which does not count loading the model" if timeout is not None \
            else "no --sarsop-timeout"
        raise ToolError(f"pomdpsol did not finish within {hard_limit:g} s ({given}); it was stopped")
    if done.returncode < 0:
        raise ToolError(f"pomdpsol crashed ({_signal_name(-done.returncode)}) on {model}; an error of the "
                          f"external tool, its output ends with:\n{_tail(out)}")
    if done.returncode != 0:
        raise ToolError(f"pomdpsol failed (exit code {done.returncode}) on {model}:\n{_tail(out)}")
    if "ERROR" in out and not policy.exists():
        raise ToolError(f"pomdpsol could not read {model}:\n{_tail(out)}")
    info = parse_output(out)
    if not policy.exists():
        raise ToolError(f"pomdpsol wrote no policy file {policy}:\n{_tail(out)}")
    return SarsopResult(lower=info["lower"], upper=info["upper"], seconds=info["seconds"],
                        loading_seconds=info["loading_seconds"], wall_seconds=wall, stopped_by=info["stopped_by"],
                        trials=info["trials"], alphas=info["alphas"], policy=_read_policy(policy),
                        policy_file=policy, output=out)
