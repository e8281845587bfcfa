"""Numbers in one place (issue #23, item 7).

A measured figure lives in a table under ``bench/results/`` (written by the
bench scripts, with date, CPU seconds and load) and is *quoted* by README.md
and docs/*.md with a marker around the value::

    within 1 % after <!-- figure: anytime/corridor-beta1/to-1pct -->38 -- 42 s<!-- /figure -->

and, where the figure comes from a results file, the file after the id::

    <!-- figure: anytime/corridor-beta1/to-1pct from bench/results/anytime.md -->38 -- 42 s<!-- /figure -->

(the markers are HTML comments: they do not show when the Markdown is
rendered).  The tests: every marker is well formed and closed; every
quotation of one figure id carries the same value (whitespace aside), in
whatever document; a cited results file exists and holds the value; the
figures README.md and docs/design.md both quote stay marked in both.  And
code comments and docstrings say why, not how fast: a scan of
``agr_plan/**/*.py`` (and pyproject.toml's comments) for measurement
phrasing.
"""

from __future__ import annotations

import ast
import io
import re
import tokenize
from collections import defaultdict
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]

#: the documents that quote figures
DOCUMENTS = ("README.md", "docs/*.md", "domains/*/README.md")

OPEN = re.compile(r"<!--\s*figure:\s*(?P<id>\S+)(?:\s+from\s+(?P<source>\S+))?\s*-->")
CLOSE = "<!-- /figure -->"
FIGURE_ID = re.compile(r"[a-z0-9][a-z0-9.+-]*(?:/[a-z0-9][a-z0-9.+-]*)+")

#: figures both README.md and docs/design.md quote: each must stay marked in both
SHARED = ("anytime/corridor-beta5/exact", "anytime/corridor-beta1/gap-30s", "anytime/corridor-beta1/to-1pct",
          "anytime/corridor-beta1-2proc/to-1pct", "auto/map-1e6/to-1pct", "auto/map-1e6/exact",
          "exact/map-2e5/seconds", "exact/map-2.8e5/seconds", "exact/map-6.2e5/seconds", "exact/map-7.4e5/seconds",
          "exact/map-1e6/gap-600s", "pomdp/corridor-boltzmann-time-indexed/load-before",
          "pomdp/corridor-boltzmann-time-indexed/load-after", "search/corridor-160/seconds")


def documents() -> list[Path]:
    return sorted({p for pattern in DOCUMENTS for p in ROOT.glob(pattern)})


def normalise(value: str) -> str:
    return " ".join(value.split())


def without_code(text: str) -> str:
    """``text`` with fenced blocks and code spans blanked (newlines kept):
    a marker shown as an example is not a quotation."""
    def blank(m: re.Match) -> str:
        return re.sub(r"[^\n]", " ", m.group(0))
    return re.sub(r"`[^`\n]*`", blank, re.sub(r"^```.*?^```", blank, text, flags=re.MULTILINE | re.DOTALL))


def quotations(path: Path, name: str | None = None) -> tuple[list[tuple[str, str, str | None, int]], list[str]]:
    """((id, value, source, line) per marker, problems) of one document
    (``name``: how messages name it, default its path in the repository)."""
    text = without_code(path.read_text(encoding="utf-8"))
    name = name or path.relative_to(ROOT).as_posix()
    found, problems = [], []
    for m in OPEN.finditer(text):
        line = text.count("\n", 0, m.start()) + 1
        end = text.find(CLOSE, m.end())
        nested = OPEN.search(text, m.end(), end if end >= 0 else len(text))
        if end < 0 or nested:
            problems.append(f"{name}:{line}: figure {m.group('id')} is not closed by {CLOSE!r} before the next one")
            continue
        if not FIGURE_ID.fullmatch(m.group("id")):
            problems.append(f"{name}:{line}: figure id {m.group('id')!r} is not lower-case words joined by '/'")
        value = normalise(text[m.end():end])
        if not value or not re.search(r"\d", value):
            problems.append(f"{name}:{line}: figure {m.group('id')} quotes no number: {value!r}")
        found.append((m.group("id"), value, m.group("source"), line))
    closes, opens = text.count(CLOSE), len(OPEN.findall(text))
    if closes != opens:
        problems.append(f"{name}: {opens} figure markers opened, {closes} closed")
    return found, problems


def all_quotations() -> dict[str, list[tuple[str, str, str | None]]]:
    """id -> [(where, value, source)]."""
    out: dict[str, list[tuple[str, str, str | None]]] = defaultdict(list)
    for path in documents():
        for fid, value, source, line in quotations(path)[0]:
            out[fid].append((f"{path.relative_to(ROOT).as_posix()}:{line}", value, source))
    return out


def test_figure_markers_are_well_formed():
    problems = [p for path in documents() for p in quotations(path)[1]]
    assert not problems, "\n".join(problems)


def test_every_quotation_of_a_figure_has_the_same_value():
    differ = []
    for fid, quotes in sorted(all_quotations().items()):
        if len({value for _, value, _ in quotes}) > 1:
            differ.append(f"figure {fid} is quoted with different values:\n"
                          + "\n".join(f"  {where}: {value}" for where, value, _ in quotes))
    assert not differ, "\n".join(differ)


def test_a_cited_results_file_holds_the_value():
    bad = []
    for fid, quotes in sorted(all_quotations().items()):
        for where, value, source in quotes:
            if source is None:
                continue
            path = ROOT / source
            if not path.is_file():
                bad.append(f"{where}: figure {fid} cites {source}, which does not exist")
            elif value not in normalise(path.read_text(encoding="utf-8")):
                bad.append(f"{where}: figure {fid} = {value!r} does not appear in {source}")
    assert not bad, "\n".join(bad)


def test_the_shared_figures_stay_marked_in_both_documents():
    quotes = all_quotations()
    missing = [f"{fid}: not marked in {doc}" for fid in SHARED for doc in ("README.md", "docs/design.md")
               if not any(where.startswith(doc + ":") for where, _, _ in quotes.get(fid, []))]
    assert not missing, "\n".join(missing)


def test_the_marker_reader_finds_a_disagreement(tmp_path):
    """The reader sees a value, its line, an unclosed marker and a value without a number."""
    doc = tmp_path / "doc.md"
    doc.write_text("a <!-- figure: x/y -->1.5\n%<!-- /figure --> b\n<!-- figure: x/z -->fast<!-- /figure -->\n"
                   "`<!-- figure: x/v -->1 s` is an example\n<!-- figure: x/w from bench/results/a.md -->3 s\n")
    found, problems = quotations(doc, "doc.md")
    assert found == [("x/y", "1.5 %", None, 1), ("x/z", "fast", None, 3)]
    assert any("x/z quotes no number" in p for p in problems)
    assert any("x/w is not closed" in p for p in problems)


# ----------------------------------------------------------------------------- measurements in code

_NUM = r"(?<![\w.])\d[\d.,]*(?:\s*(?:-|–|--)\s*\d[\d.,]*)?"
#: a quantity with a unit of time, memory or share
QUANTITY = re.compile(_NUM + r"\s*(?:ms|µs|us|s|sec|seconds?|minutes?|MB|GB|KB|kB|%)(?![\w])")
#: "10-100x faster", "a speed-up of 3"
TIMES = re.compile(_NUM + r"\s*[x×]\s*(?:faster|slower|fewer|more|less|smaller|larger|speed-?up)\b"
                   r"|\bspeed-?up of\s*\d", re.IGNORECASE)
#: "took 1486 trials", "measured: 0.94", "0.9 of the time"
TOOK = re.compile(r"\b(?:took|measured|profiled?|profiler)\b[^.;]{0,80}?\d|\b\d[\d.,]*\s+of the time\b", re.IGNORECASE)
#: words that make a quantity a measurement ...
MEASURING = re.compile(r"\b(?:took|takes?|taking|measured|after|faster|slower|against|instead of|from|per|about|"
                       r"spent|spends?|needs?|needed|reach(?:es|ed)?|peak|loads?|loaded|died|grows?|gives?|gave|"
                       r"keeps?|within|closes?|costs?|saves?|fell|falls?)\b|~", re.IGNORECASE)
#: ... unless a limit or a setting is what it is (just before it)
LIMIT = re.compile(r"\b(?:at most|at least|default|limit|budget|every|tolerance|timeout|deadline|no more than|"
                   r"up to)\b", re.IGNORECASE)

#: (file, text on the line) of phrasing the scan flags that is a limit or a
#: setting, not a measurement; each entry must still match something
ALLOWED: frozenset[tuple[str, str]] = frozenset()


def text_blocks(source: str) -> list[tuple[int, str]]:
    """(first line, text) of every run of comment lines and every string
    statement (docstrings, attribute docstrings) of a Python source."""
    runs: list[list] = []
    for tok in tokenize.generate_tokens(io.StringIO(source).readline):
        if tok.type == tokenize.COMMENT:
            if runs and runs[-1][2] == tok.start[0] - 1:
                runs[-1][1] += "\n" + tok.string
                runs[-1][2] = tok.start[0]
            else:
                runs.append([tok.start[0], tok.string, tok.start[0]])
    blocks = [(first, text) for first, text, _ in runs]
    for node in ast.walk(ast.parse(source)):
        if isinstance(node, ast.Expr) and isinstance(node.value, ast.Constant) and isinstance(node.value.value, str):
            blocks.append((node.value.lineno, node.value.value))
    return blocks


def measurements(first: int, text: str) -> list[tuple[int, str]]:
    """(line, matched text) of the measurement phrasing in one block."""
    out = [(first + text.count("\n", 0, m.start()), m.group(0))
           for m in [*TIMES.finditer(text), *TOOK.finditer(text)]]
    for m in QUANTITY.finditer(text):
        window = text[max(0, m.start() - 60):m.end() + 40]
        if MEASURING.search(window) and not LIMIT.search(text[max(0, m.start() - 40):m.start()]):
            out.append((first + text.count("\n", 0, m.start()), m.group(0)))
    return out


def code_measurements() -> list[tuple[str, int, str, str]]:
    """(file, line, match, the line's text) over agr_plan/**/*.py and pyproject.toml's comments."""
    found = []
    for path in sorted((ROOT / "agr_plan").rglob("*.py")):
        source = path.read_text(encoding="utf-8")
        lines = source.splitlines()
        for first, text in text_blocks(source):
            for line, match in measurements(first, text):
                found.append((path.relative_to(ROOT).as_posix(), line, match, lines[line - 1].strip()))
    toml = (ROOT / "pyproject.toml").read_text(encoding="utf-8").splitlines()
    comment_lines = [(i + 1, line.split("#", 1)[1]) for i, line in enumerate(toml) if "#" in line]
    for i, comment in comment_lines:
        for _, match in measurements(i, comment):
            found.append(("pyproject.toml", i, match, toml[i - 1].strip()))
    return sorted(set(found))


def test_no_measurements_in_code_comments():
    by_line: dict[tuple[str, int], tuple[list[str], str]] = {}
    for f, line, match, text in code_measurements():
        if not any(f == af and at in text for af, at in ALLOWED):
            by_line.setdefault((f, line), ([], text))[0].append(normalise(match))
    bad = [f"{f}:{line}: {', '.join(repr(m) for m in sorted(set(matches)))} in: {text[:120]}"
           for (f, line), (matches, text) in sorted(by_line.items())]
    assert not bad, (f"{len(bad)} measurements in comments or docstrings (comments say why; a figure belongs in "
                     "bench/results/ and the docs, quoted with a figure marker):\n" + "\n".join(bad))


def test_every_allowed_phrase_is_still_there():
    found = code_measurements()
    stale = [f"{af}: {at!r}" for af, at in sorted(ALLOWED)
             if not any(f == af and at in text for f, _, _, text in found)]
    assert not stale, "ALLOWED entries that match nothing (remove them):\n" + "\n".join(stale)


@pytest.mark.parametrize("text, flagged", [
    ("# the corridor took 978 s to load", True),
    ("# grounding is 10-100x faster than theirs", True),
    ("# about 55 MB per 1000 steps", True),
    ("# to a certified 1 % after 38 -- 42 s of search", True),
    ("# the helper took 0.94 of the time", True),
    ("# at most 5000 plan nodes", False),
    ("# default 20 s", False),
    ("# a progress line every 10 s", False),
    ("# stop once the gap is below 1 % of the root's (the caller's limit)", False),
    ("# the recursion limit is raised by 2 frames per step", False),
])
def test_the_scan_tells_measurements_from_limits(text, flagged):
    assert bool(measurements(1, text)) == flagged, text
