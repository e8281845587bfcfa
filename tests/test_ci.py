"""The CI script and the README agree: `.ci/run` runs the README's exact
test command, then the slow tests."""

from __future__ import annotations

import re
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def readme_test_command() -> str:
    text = (ROOT / "README.md").read_text(encoding="utf-8")
    block = re.search(r"Run the tests:\s*```sh\n(.*?)\n```", text, re.S)
    assert block, "README has no 'Run the tests:' code block"
    return block.group(1).strip().splitlines()[0]


def test_ci_runs_the_readme_test_command_then_the_slow_tests():
    lines = [ln.strip() for ln in (ROOT / ".ci/run").read_text().splitlines()]
    command = readme_test_command()
    assert command in lines
    slow = next(i for i, ln in enumerate(lines) if ln.startswith("python -m pytest -q -m slow"))
    assert lines.index(command) < slow
    assert "5" in lines[slow]  # pytest's "no tests selected" exit is not a failure


def test_slow_tests_are_deselected_by_default():
    text = (ROOT / "pyproject.toml").read_text()
    assert re.search(r"""addopts\s*=\s*"-m 'not slow'\"""", text)
