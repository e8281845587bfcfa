"""The SARSOP bridge: parsing pomdpsol's output, finding the binary, the
subprocess plumbing (with a stand-in script), and -- when the real
``pomdpsol`` is on PATH -- SARSOP's bounds against our exact values."""

from __future__ import annotations

import io
import shutil

import pytest

from agr_plan.compile import compile_agr
from agr_plan.contingent.exact import AndOrSearch
from agr_plan.errors import ExportError
from agr_plan.pomdp.cassandra import write_cassandra
from agr_plan.pomdp.evaluate import optimal_value, policy_value
from agr_plan.pomdp.flat import flatten
from agr_plan.pomdp.pomdpx import write_pomdpx
from agr_plan.pomdp.reader import parse_pomdp
from agr_plan.pomdp.sarsop import find_pomdpsol, parse_output, run_sarsop
from tests.helpers import corridor_problem
from tests.pomdp.pomdp_cases import SARSOP_STDOUT, TIGER, fake_pomdpsol

needs_pomdpsol = pytest.mark.skipif(shutil.which("pomdpsol") is None, reason="SARSOP's pomdpsol is not on PATH")


def test_parse_output_takes_the_final_row():
    info = parse_output(SARSOP_STDOUT)
    assert info == {"lower": 204.805, "upper": 204.806, "seconds": 0.25, "trials": 37, "alphas": 245,
                    "stopped_by": "precision", "loading_seconds": 0.03}
    timeout = SARSOP_STDOUT.replace("target precision reached", "Preset timeout reached")
    assert parse_output(timeout)["stopped_by"] == "timeout"
    big = " 12.5   3   40   -1e+06   2.5e+02   1e+06   7   9\n"
    assert parse_output(big)["lower"] == -1e6 and parse_output(big)["upper"] == 250.0
    with pytest.raises(ExportError, match="no progress table"):
        parse_output("Loading the model ...\n  ERROR: line 3\n")


def test_missing_binary_is_a_clear_error(tmp_path, monkeypatch):
    monkeypatch.setenv("PATH", str(tmp_path))
    with pytest.raises(ExportError, match="not on PATH.*`pomdpsol`"):
        find_pomdpsol()
    (tmp_path / "not-executable").write_text("")
    with pytest.raises(ExportError, match="not an executable"):
        find_pomdpsol(str(tmp_path / "not-executable"))
    with pytest.raises(ExportError, match="not an executable"):
        find_pomdpsol(str(tmp_path / "nowhere" / "pomdpsol"))


def test_run_with_a_stand_in_binary(tmp_path):
    exe = fake_pomdpsol(tmp_path / "bin")
    assert find_pomdpsol(str(exe.parent)) == str(exe)  # a directory holding pomdpsol
    model = tmp_path / "tiger.pomdp"
    model.write_text(TIGER)
    res = run_sarsop(model, pomdpsol=str(exe), timeout=5, precision=0.01)
    assert (res.lower, res.upper, res.stopped_by) == (204.805, 204.806, "precision")
    assert res.policy_file == tmp_path / "tiger.policy" and res.policy.n_states == 2
    args = (tmp_path / "tiger.policy.args").read_text().split()
    assert args[args.index("--timeout") + 1] == "5.0" and args[args.index("--precision") + 1] == "0.01"
    with pytest.raises(ExportError, match="reads .pomdp and .pomdpx"):
        run_sarsop(tmp_path / "tiger.policy", pomdpsol=str(exe))
    with pytest.raises(ExportError, match="timeout must be positive"):
        run_sarsop(model, pomdpsol=str(exe), timeout=0)


def test_a_failing_binary_reports_its_output(tmp_path):
    exe = tmp_path / "pomdpsol"
    exe.write_text("#!/bin/sh\necho '  ERROR: line 6: No state with name zz found.'\nexit 1\n")
    exe.chmod(0o755)
    model = tmp_path / "m.pomdp"
    model.write_text(TIGER)
    with pytest.raises(ExportError, match="(?s)exit code 1.*No state with name zz"):
        run_sarsop(model, pomdpsol=str(exe))


def _script(path, body: str):
    path.write_text("#!/bin/sh\n" + body)
    path.chmod(0o755)
    return path


def test_a_crashing_binary_is_named_as_the_external_tool_s_crash(tmp_path):
    exe = _script(tmp_path / "pomdpsol", "echo 'Loading the model ...'\nkill -SEGV $$\n")
    model = tmp_path / "m.pomdp"
    model.write_text(TIGER)
    with pytest.raises(ExportError, match="(?s)pomdpsol crashed \\(SIGSEGV\\).*external tool.*Loading the model"):
        run_sarsop(model, pomdpsol=str(exe))
    assert sorted(p.name for p in tmp_path.iterdir()) == ["m.pomdp", "pomdpsol"]


def test_a_hanging_binary_is_stopped_with_everything_it_started(tmp_path):
    """Past the hard limit the whole process group goes, a child the tool
    started included (its pid is written where the test can find it)."""
    import os
    import time

    exe = _script(tmp_path / "pomdpsol", f"sleep 300 &\necho $! > {tmp_path}/child.pid\nwait\n")
    model = tmp_path / "m.pomdp"
    model.write_text(TIGER)
    t0 = time.perf_counter()
    with pytest.raises(ExportError, match="did not finish within 1 s \\(--sarsop-timeout 0.5 s.*it was stopped"):
        run_sarsop(model, pomdpsol=str(exe), timeout=0.5, hard_limit=1.0)
    assert time.perf_counter() - t0 < 30
    child = int((tmp_path / "child.pid").read_text())
    for _ in range(50):  # the kill is delivered at once; give the kernel a moment to reap
        try:
            os.kill(child, 0)
        except ProcessLookupError:
            break
        time.sleep(0.1)
    else:
        pytest.fail(f"the tool's child {child} is still running")
    assert not (tmp_path / "m.policy").exists()


def test_an_unreadable_policy_is_named(tmp_path):
    exe = _script(tmp_path / "pomdpsol", "echo '  Time   |#Trial |#Backup |LBound    |UBound    |Precision  |#Alphas |#Beliefs'\n"
                  "echo '  0.09    27      603      247.733    247.733    -1.0767e-09 277      130'\n"
                  'while [ "$1" != "--output" ]; do shift; done\necho "not a policy" > "$2"\n')
    model = tmp_path / "m.pomdp"
    model.write_text(TIGER)
    with pytest.raises(ExportError, match="m.policy: not a SARSOP policy file"):
        run_sarsop(model, pomdpsol=str(exe))


# --------------------------------------------------------------------------- the real solver


@needs_pomdpsol
@pytest.mark.parametrize("suffix", [".pomdp", ".pomdpx"])
def test_sarsop_brackets_the_exact_time_indexed_value(tmp_path, suffix):
    model = compile_agr(corridor_problem(tmp_path, 2), "agr", horizon=30)
    exact = AndOrSearch(model).solve().value
    flat = flatten(model, time_indexed=True)
    path = tmp_path / f"corridor2{suffix}"
    (write_cassandra if suffix == ".pomdp" else write_pomdpx)(flat, path)
    res = run_sarsop(path, timeout=60)
    # pomdpsol prints 6 significant digits
    tol = 1e-5 * abs(exact) + 1e-3
    assert res.lower - tol <= exact <= res.upper + tol
    assert res.policy.n_states == len(flat.states)
    # its policy, evaluated exactly, is worth at most the optimum and at
    # least (about) SARSOP's lower bound
    value = policy_value(flat, 30, res.policy)
    assert res.lower - tol <= value <= exact + 1e-9


@needs_pomdpsol
@pytest.mark.parametrize("variant", ["agr", "lb-t"])
def test_sarsop_policy_of_the_stationary_export(tmp_path, variant):
    model = compile_agr(corridor_problem(tmp_path, 2), variant, horizon=30)
    flat = flatten(model)
    path = tmp_path / "corridor2.pomdp"
    write_cassandra(flat, path)
    res = run_sarsop(path, timeout=60)
    # the infinite-horizon value: at least the 30-step one (rewards past step
    # 30 are never negative here) -- and the policy's 30-step value is at most
    # the exact optimum
    exact = optimal_value(flat, 30)
    assert res.upper + 1e-3 >= exact
    assert policy_value(flat, 30, res.policy) <= exact + 1e-9


@needs_pomdpsol
def test_sarsop_on_the_tiger(tmp_path):
    path = tmp_path / "tiger.pomdp"
    write_cassandra(parse_pomdp(TIGER), path)  # our writer's text, solved by SARSOP
    res = run_sarsop(path, timeout=30)
    # the tiger's infinite-horizon value at even odds is about 19.37
    assert res.lower == pytest.approx(19.37, abs=0.05) and res.upper - res.lower <= 1e-2
    assert res.policy.action({0: 0.5, 1: 0.5}) == 0  # listen
    buf = io.StringIO()
    write_cassandra(parse_pomdp(TIGER), buf)
    assert buf.getvalue() == path.read_text()
