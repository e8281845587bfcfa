"""Tables of a dataset run: the text summary printed at the end, its JSON,
and the Markdown report of ``agr-plan recognize --dataset DIR --report
FILE`` (``docs/recognition.md``): the literature's metrics (ACC, SPR,
top-1, expected precision, AGR: :mod:`agr_plan.recognize.dataset`) and
wall and CPU seconds per problem of every method per domain and
observability level, with the speed-up of each method over rg2010 measured
on the same problems.  Over all problems the figures are given twice:
pooled over the problems, and as the mean of the domains' (each domain
counting once, as a table of domains is averaged).

Only names relative to the dataset folder appear (never the folder's own
path), so the report can live in the repository.
"""

from __future__ import annotations

from typing import Sequence

from agr_plan.recognize.dataset import DatasetResult, ProblemRecord, Summary, natural_key
from agr_plan.recognize.methods import RECOGNITION_METHODS, MethodConfig

FOOTNOTE = ("ACC: the true goal among the top-ranked goals (any tie containing it counts 1); "
            "SPR: the mean number of top-ranked goals; top-1: the goal ranked first, ties in file order, is the "
            "true goal; exp-prec: expected precision, a tie of k goals containing the true goal counting 1/k; "
            "AGR: the Jaccard index of the top-ranked goals and the goals with an optimal plan compatible with the "
            "observations (from rg2009/rg2010 with an optimal planner in the same run; -- without); "
            "s/problem, cpu s: wall and CPU seconds per solved problem (reading, grounding and the method)")


def _agr(s: Summary) -> str:
    return "--" if s.agreement is None else f"{s.agreement:.3f}"


def _cpu(s: Summary) -> str:
    return "--" if s.mean_cpu_seconds is None else f"{s.mean_cpu_seconds:.3f}"


def summary_rows(result: DatasetResult) -> list[tuple[str, str, Summary]]:
    """(group, method, summary) per group and method, then ``all`` per
    method when there are several groups, and ``mean of domains`` when
    there are several domains."""
    groups = result.groups()
    rows = [(g, m, Summary.of(recs, m)) for g, recs in groups.items() for m in result.methods]
    if len(groups) > 1:
        rows += [("all", m, result.summary(m)) for m in result.methods]
    records = [r for r in result.records if r.error is None]
    if len({r.domain for r in records}) > 1:
        rows += [("mean of domains", m, domain_mean(records, m)) for m in result.methods]
    return rows


def domain_mean(records: Sequence[ProblemRecord], method: str) -> Summary:
    """The mean of the domains' summaries, each domain counting once
    (:meth:`Summary.mean`)."""
    domains = sorted({r.domain for r in records}, key=natural_key)
    return Summary.mean([Summary.of([r for r in records if r.domain == d], method) for d in domains])


def summary_text(result: DatasetResult) -> list[str]:
    width = max([len(g) for g in result.groups()] + [len("mean of domains")])
    mw = max([len(m) for m in result.methods] + [6])
    lines = [f"  {'group':<{width}} {'method':<{mw}} {'problems':>8} {'failed':>6} {'ACC':>6} {'SPR':>6} "
             f"{'top-1':>6} {'exp-prec':>8} {'AGR':>6} {'s/problem':>9} {'cpu s':>7}"]
    for g, m, s in summary_rows(result):
        lines.append(f"  {g:<{width}} {m:<{mw}} {s.problems:>8} {s.failed:>6} {s.accuracy:>6.3f} "
                     f"{s.mean_spread:>6.2f} {s.top1_rate:>6.3f} {s.expected_precision:>8.3f} {_agr(s):>6} "
                     f"{s.mean_seconds:>9.3f} {_cpu(s):>7}")
    return lines


def summary_json(result: DatasetResult) -> dict:
    out: dict = {"methods": list(result.methods), "groups": {}, "all": {}, "mean_of_domains": {}}
    keys = {"all": "all", "mean of domains": "mean_of_domains"}
    for g, m, s in summary_rows(result):
        target = out[keys[g]] if g in keys else out["groups"].setdefault(g, {})
        target[m] = s.as_json()
    if not out["all"]:  # one group: the whole run is it
        out["all"] = {m: result.summary(m).as_json() for m in result.methods}
    if not out["mean_of_domains"]:  # one domain: its mean is its pool
        read = [r for r in result.records if r.error is None]
        out["mean_of_domains"] = {m: domain_mean(read, m).as_json() for m in result.methods}
    return out


def _failures(records: Sequence[ProblemRecord]) -> dict[str, tuple[int, str]]:
    """Per domain whose problems did not load: how many, and the first error."""
    out: dict[str, tuple[int, str]] = {}
    for r in records:
        if r.error is not None:
            n, first = out.get(r.domain, (0, r.error))
            out[r.domain] = (n + 1, first)
    return out


def speedup(records: Sequence[ProblemRecord], method: str, base: str = "rg2010", own: bool = False) -> float | None:
    """Mean seconds of ``base`` over mean seconds of ``method`` on the
    problems both solved (``own``: the methods alone, without reading and
    grounding); None without such problems."""
    both = [(r.result(base), r.result(method)) for r in records]
    both = [(a, b) for a, b in both if a is not None and b is not None and a.error is None and b.error is None]
    if not both:
        return None
    ta = sum(a.own_seconds if own else a.seconds for a, _ in both)
    tb = sum(b.own_seconds if own else b.seconds for _, b in both)
    return ta / tb if tb > 0 else None


def _speedup(records: Sequence[ProblemRecord], method: str, own: bool = False) -> str:
    x = speedup(records, method, own=own) if method != "rg2010" else None
    return "--" if x is None else (f"{x:,.0f}x" if x >= 10 else f"{x:.1f}x")


def report_markdown(result: DatasetResult, configs: Sequence[MethodConfig], command: str,
                    machine: str = "") -> str:
    """The report (module docstring)."""
    methods = result.methods
    labels = {c.method: c.label for c in configs}
    md = ["# Goal recognition on the benchmark problems", "",
          f"Generated by `{command}`.", ""]
    if machine:
        md += [machine, ""]
    described = [f"- `{m}`: {RECOGNITION_METHODS[m].description}" if m in RECOGNITION_METHODS else f"- `{m}`"
                 for m in methods]
    md += ["Methods:", "", *(line + ";" for line in described[:-1]), *(line + "." for line in described[-1:]), "",
           "Settings: " + "; ".join(f"{labels[m]}" + (f", time limit {c.time_limit:g} s per planner call"
                                                        if c.uses_planner and c.time_limit else "")
                                    for m, c in zip(methods, configs)) + ".",
           "", FOOTNOTE + ".  *method s*: the method alone, without reading and grounding the problem (the "
           "same for every method).  *speed-up*: seconds of rg2010 over the method's, on the problems both "
           "solved, per problem (and for the methods alone).", ""]
    records = [r for r in result.records if r.error is None]
    md += ["## All problems", "",
           "| method | problems | failed | ACC | SPR | top-1 | exp-prec | AGR | s/problem | cpu s | method s | "
           "speed-up vs rg2010 (method alone) |",
           "|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|"]
    for m in methods:
        s = Summary.of(records, m)
        md.append(f"| {labels[m]} | {s.problems} | {s.failed} | {s.accuracy:.3f} | {s.mean_spread:.2f} | "
                  f"{s.top1_rate:.3f} | {s.expected_precision:.3f} | {_agr(s)} | {s.mean_seconds:.3f} | "
                  f"{_cpu(s)} | {s.mean_own_seconds:.4f} | {_speedup(records, m)} ({_speedup(records, m, own=True)}) |")
    domains = sorted({r.domain for r in records}, key=natural_key)
    if len(domains) > 1:
        for m in methods:
            s = domain_mean(records, m)
            md.append(f"| {labels[m]}, mean of domains | {s.problems} | {s.failed} | {s.accuracy:.3f} | "
                      f"{s.mean_spread:.2f} | {s.top1_rate:.3f} | {s.expected_precision:.3f} | {_agr(s)} | "
                      f"{s.mean_seconds:.3f} | {_cpu(s)} | {s.mean_own_seconds:.4f} | -- |")
    md.append("")
    for d in domains:
        drecs = [r for r in records if r.domain == d]
        levels = sorted({r.level for r in drecs}, key=natural_key)
        md += [f"## {d}", "",
               "ACC / SPR / AGR / seconds per problem, by observability level (% of the plan observed):", "",
               "| level | problems | " + " | ".join(labels[m] for m in methods) + " |",
               "|---|---:|" + "---:|" * len(methods)]
        for lv in levels + ["all"]:
            recs = drecs if lv == "all" else [r for r in drecs if r.level == lv]
            cells = []
            for m in methods:
                s = Summary.of(recs, m)
                fail = f" ({s.failed} failed)" if s.failed else ""
                cells.append(f"{s.accuracy:.2f} / {s.mean_spread:.2f} / {_agr(s)} / {s.mean_seconds:.3f}{fail}"
                             if s.solved else f"-- ({s.failed} failed)")
            name = "**all**" if lv == "all" else f"{lv} %"
            md.append(f"| {name} | {len(recs)} | " + " | ".join(cells) + " |")
        md += ["", "Speed-up over rg2010 per problem (methods alone): "
               + ", ".join(f"{labels[m]} {_speedup(drecs, m)} ({_speedup(drecs, m, own=True)})"
                           for m in methods if m != "rg2010") + ".", ""]
    fails = _failures(result.records)
    if fails:
        md += ["## Not loaded", ""]
        for d, (n, first) in sorted(fails.items()):
            md.append(f"- {d}: {n} problem{'s' * (n != 1)} refused, e.g. `{_relative(first)}`")
        md.append("")
    return "\n".join(md)


def _relative(message: str) -> str:
    """An error message with the dataset folder cut off its file name
    (``<domain>/<level>/<problem>/<file>:line:col: ...`` is kept)."""
    head, sep, rest = message.partition(": ")
    if "/" in head:
        head = "/".join(head.split("/")[-4:])
    return head + sep + rest
