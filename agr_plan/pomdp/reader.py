"""A reader of Cassandra's ``.pomdp`` format (the whole format, not only what
:mod:`~agr_plan.pomdp.cassandra` writes).

Supported, following SARSOP's ``doc/POMDP/PomdpFileFormat.html``:

* the preamble in any order: ``discount``, ``values: reward|cost`` (cost
  negates every reward), ``states`` / ``actions`` / ``observations`` as a
  count or a list of mnemonics;
* the start belief: ``start:`` followed by a distribution, ``uniform``, a
  state name or index; ``start include:`` / ``start exclude:`` (uniform over
  the listed / the other states); without ``start`` the belief is uniform;
* ``T:`` and ``O:`` entries, rows (``uniform`` or numbers) and matrices
  (``uniform``, ``identity`` or numbers), ``R:`` entries, rows and matrices;
  ``*`` wildcards everywhere, names or indices; a later specification
  overrides an earlier one entry by entry, unspecified entries are zero;
* ``#`` comments anywhere; newlines are ordinary white space.

The result is a :class:`FlatPomdp` whose rewards are the expectations over
observations of ``R(a, s, s', o)``; it is checked (every row sums to 1) unless
``check=False``.  Errors are :class:`PomdpFileError`, with file and line.

Files made of single entries -- ``T: a : s : s' p`` and ``O: a : s' : o p``
with names, and ``R: a : s : s' : * r`` where each of ``a``, ``s``, ``s'``
is a name or ``*`` (so ``R: a : * : * : * r``, an action's default, and
``R: a : s : * : * r``, which is all that :mod:`~agr_plan.pomdp.cassandra`
writes) -- take a vectorised path: the body is split into tokens once,
names are resolved per distinct token, numbers are converted by numpy, and
"a later entry overrides an earlier one" is a stable sort per wildcard
pattern, then, per transition, the latest of the matching entries of the
eight patterns.  Anything else (other wildcards, rows, matrices, indices for
names, a malformed line) is read by the general parser, which also reports
every error; both give the same model.
"""

from __future__ import annotations

import itertools
import re
from pathlib import Path

import numpy as np

from agr_plan.errors import AgrError, InputError, Location
from agr_plan.pomdp.flat import FlatPomdp

KEYWORDS = frozenset({"discount", "values", "states", "actions", "observations", "T", "O", "R", "uniform",
                      "identity", "reward", "cost", "start", "include", "exclude", "reset"})
PREAMBLE = ("discount", "values", "states", "actions", "observations")
_NUMBER = re.compile(r"[-+]?(\d+\.?\d*|\.\d+)([eE][-+]?\d+)?\Z")
_INT = re.compile(r"\d+\Z")


class PomdpFileError(InputError):
    """A malformed or inconsistent ``.pomdp`` file."""


class _Tokens:
    """The tokens of the file (``:`` is a token of its own) and their lines."""

    def __init__(self, text: str, name: str) -> None:
        self.name = name
        self.toks: list[str] = []
        self.lines: list[int] = []
        for n, raw in enumerate(text.split("\n"), 1):
            cut = raw.find("#")
            if cut >= 0:
                raw = raw[:cut]
            parts = raw.replace(":", " : ").split()
            if parts:
                self.toks.extend(parts)
                self.lines.extend([n] * len(parts))
        self.n = len(self.toks)
        self.pos = 0

    def error(self, message: str, line: int | None = None) -> PomdpFileError:
        if line is None:
            line = self.lines[min(self.pos, self.n - 1)] if self.n else 0
        return PomdpFileError(message, Location(self.name, line))

    def peek(self, k: int = 0) -> str | None:
        i = self.pos + k
        return self.toks[i] if i < self.n else None

    def next(self, what: str) -> str:
        pos = self.pos
        if pos >= self.n:
            raise self.error(f"unexpected end of file, expected {what}")
        self.pos = pos + 1
        return self.toks[pos]

    def expect(self, tok: str) -> None:
        pos = self.pos
        if pos < self.n and self.toks[pos] == tok:
            self.pos = pos + 1
            return
        got = self.next(repr(tok))
        self.pos -= 1
        raise self.error(f"expected {tok!r}, found {got!r}")

    def number(self) -> float:
        tok = self.next("a number")
        if not _NUMBER.match(tok):
            self.pos -= 1
            raise self.error(f"expected a number, found {tok!r}")
        return float(tok)

    def numbers(self, count: int) -> list[float]:
        return [self.number() for _ in range(count)]

    def is_number(self, k: int = 0) -> bool:
        tok = self.peek(k)
        return tok is not None and bool(_NUMBER.match(tok))


class _Reader:
    def __init__(self, text: str, name: str) -> None:
        self.t = _Tokens(text, name)
        self.discount: float | None = None
        self.sign = 1.0
        self.names: dict[str, tuple[str, ...]] = {}
        self.index: dict[str, dict[str, int]] = {}

    # -- elements -----------------------------------------------------------
    def _list(self, kind: str) -> tuple[str, ...]:
        t = self.t
        tok = t.peek()
        if tok is not None and _INT.match(tok):
            t.pos += 1
            n = int(tok)
            if n <= 0:
                raise t.error(f"{kind}: the count must be positive")
            return tuple(str(i) for i in range(n))
        names = []
        while (tok := t.peek()) is not None and tok != ":" and tok not in KEYWORDS:
            if t.is_number() or tok[0].isdigit() or tok == "*":
                raise t.error(f"{kind}: {tok!r} is not a mnemonic (they cannot begin with a digit)")
            names.append(t.next(kind))
        if not names:
            raise t.error(f"{kind}: expected a count or a list of names")
        if len(set(names)) != len(names):
            dup = next(n for n in names if names.count(n) > 1)
            raise t.error(f"{kind}: {dup!r} is listed twice")
        return tuple(names)

    def _ref(self, kind: str) -> int | None:
        """One element of ``kind``: None for ``*``."""
        tok = self.t.next(f"a{'n' if kind[0] in 'aeio' else ''} {kind}")
        if tok == "*":
            return None
        i = self.index[kind].get(tok)
        if i is None and _INT.match(tok):
            i = int(tok)
            if i >= len(self.names[kind]):
                self.t.pos -= 1
                raise self.t.error(f"{kind} index {i} out of range (there are {len(self.names[kind])})")
        if i is None:
            self.t.pos -= 1
            raise self.t.error(f"unknown {kind} {tok!r}")
        return i

    def _all(self, kind: str, ref: int | None) -> range | tuple[int]:
        return range(len(self.names[kind])) if ref is None else (ref,)

    # -- the file -------------------------------------------------------------
    def read(self, check: bool, body: str | None = None) -> FlatPomdp:
        """Parse the preamble and the start belief from the tokens, then the
        body: from the tokens (the general path), or -- when ``body`` is the
        text after the start belief -- by :func:`_explicit_body`, falling
        back to the general path (None) when it cannot."""
        t = self.t
        while t.peek() in PREAMBLE:
            key = t.next("a preamble line")
            t.expect(":")
            if key == "discount":
                self.discount = t.number()
            elif key == "values":
                v = t.next("reward or cost")
                if v not in ("reward", "cost"):
                    raise t.error(f"values: expected reward or cost, found {v!r}")
                self.sign = 1.0 if v == "reward" else -1.0
            else:
                kind = key[:-1]
                if kind in self.names:
                    raise t.error(f"{key} given twice")
                self.names[kind] = self._list(key)
                self.index[kind] = {n: i for i, n in enumerate(self.names[kind])}
        for kind in ("state", "action", "observation"):
            if kind not in self.names:
                raise t.error(f"the preamble has no '{kind}s:' line")
        if self.discount is None:
            raise t.error("the preamble has no 'discount' line")
        ns, no = len(self.names["state"]), len(self.names["observation"])
        na = len(self.names["action"])
        start = self._start(ns)
        if body is not None:
            if t.pos != t.n:
                return None  # type: ignore[return-value]
            tables = _explicit_body(body, self.index, ns, na, no, self.sign)
            if tables is None:
                return None  # type: ignore[return-value]
            pomdp = FlatPomdp(
                states=self.names["state"], actions=self.names["action"], observations=self.names["observation"],
                discount=float(self.discount), start=tuple(sorted(start.items())),
                transitions=tables[0], emissions=tables[1])
            return self._checked(pomdp, check)
        self.trans: list[list[dict[int, float] | None]] = [[None] * ns for _ in range(na)]
        self.emit: list[list[dict[int, float] | None]] = [[None] * ns for _ in range(na)]
        self.rules: dict[tuple[bool, ...], dict[tuple, tuple[int, float]]] = {}
        self.order = 0
        while (tok := t.peek()) is not None:
            line = t.lines[t.pos]
            if tok == "T":
                self._matrix_spec(self.trans, "state", ns)
            elif tok == "O":
                self._matrix_spec(self.emit, "observation", no)
            elif tok == "R":
                self._reward_spec(ns, no)
            elif tok in PREAMBLE or tok == "start":
                raise t.error(f"{tok!r} must come before the T:, O: and R: specifications", line)
            else:
                raise t.error(f"expected T:, O: or R:, found {tok!r}", line)
        return self._checked(self._build(start, ns, na, no), check)

    def _checked(self, pomdp: FlatPomdp, check: bool) -> FlatPomdp:
        if check:
            try:
                pomdp.check()
            except AgrError as e:
                raise PomdpFileError(e.message, Location(self.t.name)) from None
        return pomdp

    def _start(self, ns: int) -> dict[int, float]:
        t = self.t
        if t.peek() != "start":
            return {s: 1.0 / ns for s in range(ns)}
        t.next("start")
        mode = t.peek()
        if mode in ("include", "exclude"):
            t.next(mode)
            t.expect(":")
            listed = set()
            while (tok := t.peek()) is not None and tok not in KEYWORDS and tok != ":":
                ref = self._ref("state")
                if ref is None:
                    raise t.error("start include/exclude: '*' is not allowed here")
                listed.add(ref)
            chosen = sorted(listed) if mode == "include" else [s for s in range(ns) if s not in listed]
            if not chosen:
                raise t.error(f"start {mode}: leaves no state")
            return {s: 1.0 / len(chosen) for s in chosen}
        t.expect(":")
        tok = t.peek()
        if tok == "uniform":
            t.next("uniform")
            return {s: 1.0 / ns for s in range(ns)}
        if t.is_number():
            if _INT.match(tok or "") and ns == 1:  # "0" (the index) or "1" (the probability)
                if t.next("a state") not in ("0", "1"):
                    raise t.error("start: there is only one state")
                return {0: 1.0}
            if not _INT.match(tok or "") or t.is_number(1):  # a distribution
                values = t.numbers(ns)
                return {s: p for s, p in enumerate(values) if p != 0.0}
        ref = self._ref("state")
        if ref is None:
            raise t.error("start: '*' is not a state")
        return {ref: 1.0}

    def _matrix_spec(self, table: list[list[dict[int, float] | None]], col_kind: str, ncol: int) -> None:
        """``T:`` (columns: next states) or ``O:`` (columns: observations)."""
        t = self.t
        t.next("T or O")
        t.expect(":")
        ns = len(self.names["state"])
        actions = self._all("action", self._ref("action"))
        if t.peek() != ":":  # the whole matrix
            tok = t.peek()
            if tok == "identity":
                t.next(tok)
                if ncol != ns:
                    raise t.error(f"identity needs as many {col_kind}s as states")
                rows = [{s: 1.0} for s in range(ns)]
            elif tok == "uniform":
                t.next(tok)
                rows = [{c: 1.0 / ncol for c in range(ncol)} for _ in range(ns)]
            else:
                values = t.numbers(ns * ncol)
                rows = [{c: values[r * ncol + c] for c in range(ncol) if values[r * ncol + c] != 0.0}
                        for r in range(ns)]
            for a in actions:
                for s in range(ns):
                    table[a][s] = dict(rows[s])
            return
        t.expect(":")
        states = self._all("state", self._ref("state"))
        if t.peek() != ":":  # one row
            if t.peek() == "uniform":
                t.next("uniform")
                row = {c: 1.0 / ncol for c in range(ncol)}
            else:
                values = t.numbers(ncol)
                row = {c: v for c, v in enumerate(values) if v != 0.0}
            for a in actions:
                for s in states:
                    table[a][s] = dict(row)
            return
        t.expect(":")
        cols = self._all(col_kind, self._ref(col_kind))
        p = t.number()
        for a in actions:
            for s in states:
                row = table[a][s]
                if row is None:
                    row = table[a][s] = {}
                for c in cols:
                    if p != 0.0:
                        row[c] = p
                    else:
                        row.pop(c, None)

    def _rule(self, a: int | None, s: int | None, s2: int | None, o: int | None, value: float) -> None:
        pattern = (a is None, s is None, s2 is None, o is None)
        key = tuple(x for x in (a, s, s2, o) if x is not None)
        self.order += 1
        self.rules.setdefault(pattern, {})[key] = (self.order, self.sign * value)

    def _reward_spec(self, ns: int, no: int) -> None:
        t = self.t
        t.next("R")
        t.expect(":")
        a = self._ref("action")
        t.expect(":")
        s = self._ref("state")
        if t.peek() != ":":  # a matrix over (next state, observation)
            values = t.numbers(ns * no)
            for s2 in range(ns):
                for o in range(no):
                    self._rule(a, s, s2, o, values[s2 * no + o])
            return
        t.expect(":")
        s2 = self._ref("state")
        if t.peek() != ":":  # a row over observations
            for o, v in enumerate(t.numbers(no)):
                self._rule(a, s, s2, o, v)
            return
        t.expect(":")
        o = self._ref("observation")
        self._rule(a, s, s2, o, t.number())

    def _reward(self, a: int, s: int, s2: int, o: int) -> float:
        best = (0, 0.0)
        full = (a, s, s2, o)
        for pattern, rules in self.rules.items():
            hit = rules.get(tuple(x for x, wild in zip(full, pattern) if not wild))
            if hit is not None and hit[0] > best[0]:
                best = hit
        return best[1]

    def _build(self, start: dict[int, float], ns: int, na: int, no: int) -> FlatPomdp:
        transitions = []
        emissions = []
        for a in range(na):
            erows = tuple(tuple(sorted(row.items())) if row else () for row in self.emit[a])
            trows = []
            for s in range(ns):
                row = self.trans[a][s] or {}
                out = []
                for s2, p in sorted(row.items()):
                    if self.rules:
                        z = sum(q for _, q in erows[s2])
                        r = sum(q * self._reward(a, s, s2, o) for o, q in erows[s2])
                        r = r / z if z > 0 else self._reward(a, s, s2, 0)
                    else:
                        r = 0.0
                    out.append((s2, p, r))
                trows.append(tuple(out))
            transitions.append(tuple(trows))
            emissions.append(erows)
        return FlatPomdp(
            states=self.names["state"], actions=self.names["action"], observations=self.names["observation"],
            discount=float(self.discount), start=tuple(sorted(start.items())),
            transitions=tuple(transitions), emissions=tuple(emissions))


#: the first line of the body: a T:, O: or R: specification
_BODY = re.compile(r"^[ \t]*[TOR][ \t]*:", re.MULTILINE)


def _last_wins(keys: np.ndarray) -> np.ndarray:
    """Indices of the last occurrence of each key, in key order."""
    order = np.argsort(keys, kind="stable")
    k = keys[order]
    last = np.append(k[1:] != k[:-1], True) if len(k) else np.zeros(0, dtype=bool)
    return order[last]


def _explicit_body(text: str, index: dict[str, dict[str, int]], ns: int, na: int, no: int,
                   sign: float) -> tuple[tuple, tuple] | None:
    """(transitions, emissions) of a body made only of single explicit
    entries (see the module docstring), or None."""
    toks = re.sub(r"#[^\n]*", "", text).replace(":", " : ").split()
    if not toks:
        return None
    ids: dict[str, int] = {}
    code = np.fromiter((ids.setdefault(w, len(ids)) for w in toks), dtype=np.int64, count=len(toks))
    words = list(ids)

    def lookup(kind: str) -> np.ndarray:
        table = index[kind]
        return np.array([table.get(w, -1) for w in words], dtype=np.int64)

    state, action, obs = lookup("state"), lookup("action"), lookup("observation")
    colon = np.array([w == ":" for w in words])[code]
    star = np.array([w == "*" for w in words])[code]
    heads = {w: ids.get(w, -1) for w in ("T", "O", "R")}
    head = np.flatnonzero(np.isin(code, list(heads.values())))
    if not len(head) or head[0] != 0:
        return None
    length = np.diff(np.append(head, len(toks)))
    kind = code[head]
    is_t, is_o, is_r = kind == heads["T"], kind == heads["O"], kind == heads["R"]
    if not ((length[is_t | is_o] == 8).all() and (length[is_r] == 10).all()):
        return None
    for off in (1, 3, 5):
        if not colon[head + off].all():
            return None
    rh = head[is_r]
    if not (colon[rh + 7].all() and star[rh + 8].all()):
        return None
    numbers = np.where(is_r, head + 9, head + 7)
    try:
        values = np.array([float(toks[i]) for i in numbers.tolist()])
    except ValueError:
        return None
    if not np.isfinite(values).all():
        return None
    th, oh = head[is_t], head[is_o]
    ta, ts, ts2 = action[code[th + 2]], state[code[th + 4]], state[code[th + 6]]
    oa, os2, oo = action[code[oh + 2]], state[code[oh + 4]], obs[code[oh + 6]]
    # a reward entry's action, state and next state: a name, or * (wild)
    wa, ws, ws2 = star[rh + 2], star[rh + 4], star[rh + 6]
    ra = np.where(wa, 0, action[code[rh + 2]])
    rs = np.where(ws, 0, state[code[rh + 4]])
    rs2 = np.where(ws2, 0, state[code[rh + 6]])
    if min(ta.min(initial=0), ts.min(initial=0), ts2.min(initial=0), oa.min(initial=0), os2.min(initial=0),
           oo.min(initial=0), ra.min(initial=0), rs.min(initial=0), rs2.min(initial=0)) < 0:
        return None  # an index for a name, or an unknown name: the general parser says which
    tp, op, rv = values[is_t], values[is_o], sign * values[is_r]
    # transitions: the last entry of each (a, s, s') wins; zeros are no entry
    tkey = (ta * ns + ts) * ns + ts2
    keep = _last_wins(tkey)
    keep = keep[tp[keep] != 0.0]
    ta, ts, ts2, tp, tkey = ta[keep], ts[keep], ts2[keep], tp[keep], tkey[keep]
    # rewards: per transition, the latest entry that matches it, over the
    # eight patterns of wildcards (a key made of the named fields only)
    order = np.arange(len(rv))
    reward = np.zeros(len(tkey))
    best = np.full(len(tkey), -1)
    for pattern in itertools.product((False, True), repeat=3):
        mask = (wa == pattern[0]) & (ws == pattern[1]) & (ws2 == pattern[2])
        if not mask.any():
            continue
        keys, probe = np.zeros(len(rv), dtype=np.int64), np.zeros(len(tkey), dtype=np.int64)
        for wild, size, field, of_t in zip(pattern, (na, ns, ns), (ra, rs, rs2), (ta, ts, ts2)):
            if not wild:
                keys, probe = keys * size + field, probe * size + of_t
        k, v, o = keys[mask], rv[mask], order[mask]
        last = _last_wins(k)
        k, v, o = k[last], v[last], o[last]
        if not len(k):
            continue
        i = np.minimum(np.searchsorted(k, probe), len(k) - 1)
        hit = (k[i] == probe) & (o[i] > best)
        reward[hit], best[hit] = v[i][hit], o[i][hit]
    okey = (oa * ns + os2) * no + oo
    keep = _last_wins(okey)
    keep = keep[op[keep] != 0.0]
    transitions = _rows(ta * ns + ts, na * ns, ns, (ts2, tp, reward))
    emissions = _rows(oa[keep] * ns + os2[keep], na * ns, ns, (oo[keep], op[keep]))
    return transitions, emissions


def _rows(row: np.ndarray, n_rows: int, ns: int, columns: tuple[np.ndarray, ...]) -> tuple:
    """Per action, per state: the tuple of entries (sorted by row, then by
    the first column) of the stacked rows ``row``."""
    counts = np.bincount(row, minlength=n_rows).tolist()
    entries = list(zip(*(c.tolist() for c in columns)))
    out, pos = [], 0
    for a in range(n_rows // ns):
        rows = []
        for s in range(a * ns, (a + 1) * ns):
            c = counts[s]
            rows.append(tuple(entries[pos:pos + c]))
            pos += c
        out.append(tuple(rows))
    return tuple(out)


def parse_pomdp(text: str, name: str = "<string>", check: bool = True, vectorised: bool = True) -> FlatPomdp:
    """Parse the text of a ``.pomdp`` file (``name`` is used in errors);
    ``vectorised=False`` forces the general parser."""
    m = _BODY.search(text) if vectorised else None
    if m is not None:
        fast = _Reader(text[:m.start()], name).read(check, body=text[m.start():])
        if fast is not None:
            return fast
    return _Reader(text, name).read(check)


def read_pomdp(path: str | Path, check: bool = True) -> FlatPomdp:
    """Read a ``.pomdp`` file (raises :class:`PomdpFileError`)."""
    try:
        text = Path(path).read_text(encoding="utf-8")
    except OSError as e:
        raise PomdpFileError(f"cannot read the file: {e.strerror}", Location(str(path))) from None
    except UnicodeDecodeError:
        raise PomdpFileError("not a text file", Location(str(path))) from None
    return parse_pomdp(text, str(path), check)
