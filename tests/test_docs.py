"""The documentation's examples run: every ```python block of docs/api.md
(in order, in one namespace, from the repository root, as the page says)
and of the README.  A block that imports unified_planning is skipped when
that package is absent; nothing else may skip."""

from __future__ import annotations

import contextlib
import io
import importlib.util
import re
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
BLOCK = re.compile(r"^```python\n(.*?)^```", re.MULTILINE | re.DOTALL)


def blocks(page: str) -> list[str]:
    return BLOCK.findall((ROOT / page).read_text(encoding="utf-8"))


def expected_output(code: str) -> list[str]:
    """The ``# comment`` printed results, as the page shows them: the text
    before any ``...``."""
    out = []
    for line in code.splitlines():
        m = re.match(r"\s*print\(.*\)\s+#\s(.*)$", line)
        if m:
            out.append(m.group(1).split("...")[0].strip())
    return out


@pytest.fixture
def registries():
    """The target models and variants as they were: the examples register
    their own, which the tests of the registries must not see."""
    from agr_plan.compile import TARGET_MODELS, VARIANTS
    from agr_plan.compile.target_models import unregister_target_model
    from agr_plan.compile.variants import unregister_variant

    models, variants = set(TARGET_MODELS), set(VARIANTS)
    yield
    for name in set(TARGET_MODELS) - models:
        unregister_target_model(name)
    for name in set(VARIANTS) - variants:
        unregister_variant(name)


@pytest.mark.parametrize("page", ["docs/api.md", "README.md"])
def test_the_python_examples_run_and_print_what_they_say(page, monkeypatch, registries):
    monkeypatch.chdir(ROOT)
    namespace: dict = {"__name__": "__docs__"}
    ran = 0
    for code in blocks(page):
        if "unified_planning" in code and importlib.util.find_spec("unified_planning") is None:
            continue  # the optional package of that example
        buf = io.StringIO()
        with contextlib.redirect_stdout(buf):
            exec(compile(code, f"{page} example {ran + 1}", "exec"), namespace)
        printed = buf.getvalue().splitlines()
        want = expected_output(code)
        assert len(printed) == len(want), (printed, want)
        for got, shown in zip(printed, want):
            assert got.startswith(shown), (got, shown)
        ran += 1
    assert ran >= (5 if page == "docs/api.md" else 1)
