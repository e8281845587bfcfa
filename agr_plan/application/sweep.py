"""``agr-plan sweep CONFIG.toml``: experiments over a grid of settings.

The configuration (TOML)::

    episodes = 250            # per cell
    seed = 0                  # every cell's episodes use this seed (common random numbers)
    max_nodes = 200000        # optional search budget per cell
    time_limit = 60           # optional, seconds per cell's search
    # any other solve option (solver, gap, max_memory_mb, ...) likewise: the
    # same names, values and checks as SolveOptions; it overrides the base
    # options given on the command line (agr-plan sweep --gap 0.02 ...)

    [[domains]]               # files, relative to the configuration file ...
    name = "corridor"
    domain = "domains/corridor/domain.pddl"
    observer = "domains/corridor/observer.pddl"
    goals = "domains/corridor/goals.txt"
    # target_problem, observer_problem, prior: optional

    [[domains]]               # ... or a generated domain
    name = "map"
    generate = "map"          # a registered generator (agr-plan generate --help): corridor (size = N),
                              # map (width, height, stations, seed), paper-map; scaled = true as with --scaled

    [grid]                    # every combination is one cell; each key is optional
    variants = ["agr", "ub", "lb-a", "lb-t"]
    horizon = [30]
    discount = [0.95]
    target_model = ["optimal", "boltzmann"]
    beta = [0.5, 1.0, 2.0]    # a target model's parameter: multiplies the cells of the models that have it
    goal_reward = [100, 200]  # overrides (= (goal-reward) R); omitted: the file's value

A cell is domain × variant × horizon × discount × target model (× each
parameter the model declares, e.g. the Boltzmann model's) × goal reward, in
that order; every parameter of a registered target model is a grid key.
Each cell runs the library's own pipeline --
:func:`agr_plan.application.evaluate` with one variant, its
episodes in the worker -- as one task on an :mod:`agr_plan.engine`; the
task carries the domain's file contents and the seed, so results are
identical for any worker count and scheduler.  Output: ``sweep.csv`` (one
tidy row per cell, numbers printed with fixed precision),
``sweep.parquet`` when pyarrow is installed, ``sweep.md``, and figures of
the mean return ± standard error: ``sweep-variants.png`` per variant and
domain, and ``sweep-<axis>.png`` for each swept numeric axis (a line per
variant and target model); the other axes at their first value; and, unless
traces are off, ``traces/cell-<n>.jsonl`` per cell (:func:`write_cell_traces`).
"""

from __future__ import annotations

import csv
import dataclasses
import io
import json
import math
import tomllib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable, Mapping

from agr_plan.application.evaluate import evaluate, trace_line, trace_records
from agr_plan.application.options import EvalOptions, SolveOptions
from agr_plan.compile import TARGET_MODELS, VARIANTS
from agr_plan.compile.target_models import models_taking
from agr_plan.engine import Engine
from agr_plan.errors import ExportError, InputError, Location, OptionError, did_you_mean
from agr_plan.generators.registry import GENERATORS
from agr_plan.options import declaration, declarations
from agr_plan.outfiles import atomic_output, make_dir, write_bytes, write_text
from agr_plan.pddl.loader import load_agr_sources
from agr_plan.pddl.source import Source

#: the solve options a cell takes from its grid coordinates, not from the top level
CELL_FIELDS = ("variant", "horizon", "discount", "target_model", "target_parameters", "goal_reward")


def _top_keys() -> set[str]:
    """The configuration's top-level keys: its own and every solve option
    that is not a grid axis."""
    return {"episodes", "seed", "domains", "grid"} | {d.name for d in declarations(SolveOptions)
                                                      if d.name not in CELL_FIELDS}
DOMAIN_FILES = ("domain", "observer", "goals", "target_problem", "observer_problem", "prior")


def target_parameter_names() -> tuple[str, ...]:
    """The parameters of every registered target model, in registry order:
    the sweep's grid keys, axes and columns beyond the fixed ones."""
    return tuple(dict.fromkeys(p for m in TARGET_MODELS.values() for p in m.parameters))


def _parameter_kind(name: str) -> type:
    """The kind (``float``, ``int``, ...) the first registered model that
    declares ``name`` gives it (a number when undeclared)."""
    for m in TARGET_MODELS.values():
        d = m.parameters.get(name)
        if d is not None:
            return d.kind if d.kind in (int, float, str, bool) else float
    return float


def grid_keys() -> tuple[str, ...]:
    return ("variants", "horizon", "discount", "target_model", *target_parameter_names(), "goal_reward")


def plotted_axes() -> tuple[str, ...]:
    """The numeric axes plotted."""
    return ("horizon", "discount", *target_parameter_names(), "goal_reward")


def columns() -> tuple[str, ...]:
    return ("domain", "variant", "horizon", "discount", "target_model", *target_parameter_names(), "goal_reward",
            "episodes", "seed", "mean", "std", "stderr", "min", "max", "exact_value", "exact", "final_entropy")


def _free_format(key: str) -> bool:
    """Whether a float column is printed as given (%g), not to fixed precision."""
    return key in ("discount", "goal_reward", *target_parameter_names())


@dataclass(frozen=True, slots=True)
class DomainSpec:
    """A domain's name and file contents (role -> text), read or generated
    by the dispatcher so that workers need no shared file system."""

    name: str
    files: dict[str, str]


@dataclass(frozen=True, slots=True)
class Cell:
    domain: str
    variant: str
    horizon: int
    discount: float
    target_model: str
    #: the target model's parameters set by the grid, in declaration order
    target_parameters: tuple[tuple[str, float], ...]
    goal_reward: float | None


@dataclass(frozen=True, slots=True)
class SweepConfig:
    domains: tuple[DomainSpec, ...]
    cells: tuple[Cell, ...]
    episodes: int = 250
    seed: int = 0
    #: the options every cell starts from (its grid coordinates replace
    #: the fields of :data:`CELL_FIELDS`)
    base: SolveOptions = SolveOptions()


def _err(path: Path, message: str) -> InputError:
    return InputError(message, Location(str(path)))


def _typed_list(path: Path, grid: dict, key: str, kind: type, default: list) -> list:
    vals = grid.get(key, default)
    if not isinstance(vals, list) or not vals:
        raise _err(path, f"[grid] {key}: expected a non-empty list, got {vals!r}")
    out = []
    for v in vals:
        number = isinstance(v, (int, float)) and not isinstance(v, bool)
        ok = number if kind is float else (isinstance(v, kind) and not isinstance(v, bool))
        if not ok:
            raise _err(path, f"[grid] {key}: expected {kind.__name__} values, got {v!r}")
        if kind is float and not math.isfinite(v):
            raise _err(path, f"[grid] {key}: values must be finite, got {v!r}")
        out.append(kind(v))
    if len(set(out)) != len(out):
        raise _err(path, f"[grid] {key}: repeated values in {vals!r}")
    return out


def _domain(path: Path, d: Any, i: int) -> DomainSpec:
    where = f"[[domains]] #{i + 1}"
    if not isinstance(d, dict) or not isinstance(d.get("name"), str) or not d["name"]:
        raise _err(path, f"{where}: needs a name")
    name = d["name"]
    gen = d.get("generate")
    if gen is not None:
        if gen not in GENERATORS:
            raise _err(path, f"{where} ({name}): generate must be one of {', '.join(GENERATORS)}, got {gen!r}")
        spec = GENERATORS[gen]
        params = {k: v for k, v in d.items() if k not in ("name", "generate")}
        bad = sorted(set(params) - set(spec.parameters))
        if bad:
            raise _err(path, f"{where} ({name}): unknown key(s) {', '.join(bad)} for generate = {gen!r} "
                             f"(known: {', '.join(sorted(spec.parameters)) or 'none'})")
        try:
            files = spec.make(spec.check_parameters(params)).files
        except OptionError as e:
            raise _err(path, f"{where} ({name}): {e}") from None
        return DomainSpec(name, {"domain": files["domain.pddl"], "observer": files["observer.pddl"],
                                 "goals": files["goals.txt"]})
    bad = sorted(set(d) - {"name", *DOMAIN_FILES})
    if bad:
        raise _err(path, f"{where} ({name}): unknown key(s) {', '.join(bad)} (known: name, generate, "
                         f"{', '.join(DOMAIN_FILES)})")
    missing = [k for k in ("domain", "observer", "goals") if k not in d]
    if missing:
        raise _err(path, f"{where} ({name}): needs {', '.join(missing)} (or generate = ...)")
    files = {}
    for role in DOMAIN_FILES:
        if role in d:
            f = path.parent / str(d[role])
            try:
                files[role] = f.read_text(encoding="utf-8")
            except OSError as e:
                raise _err(path, f"{where} ({name}): cannot read {role} file {f}: {e.strerror}") from None
    return DomainSpec(name, files)


def load_sweep(path: str | Path, base: SolveOptions = SolveOptions()) -> SweepConfig:
    """Read and check a sweep configuration (module docstring); ``base``
    holds the solve options its top level does not set."""
    path = Path(path)
    try:
        data = tomllib.loads(path.read_text(encoding="utf-8"))
    except OSError as e:
        raise _err(path, f"cannot read the sweep configuration: {e.strerror}") from None
    except UnicodeDecodeError as e:
        line = path.read_bytes()[:e.start].count(b"\n") + 1
        raise InputError(f"not UTF-8 text (byte 0x{e.object[e.start]:02x}): a sweep configuration is TOML, "
                         "which is UTF-8", Location(str(path), line, 1)) from None
    except tomllib.TOMLDecodeError as e:
        raise _err(path, f"not valid TOML: {e}") from None
    top_keys = _top_keys()
    bad = sorted(set(data) - top_keys)
    if bad:
        raise _err(path, f"unknown key(s) {', '.join(bad)}{did_you_mean(bad[0], top_keys)} "
                         f"(known: {', '.join(sorted(top_keys))})")
    episodes, seed = data.get("episodes", 250), data.get("seed", 0)
    if not isinstance(episodes, int) or isinstance(episodes, bool) or episodes < 2:
        raise _err(path, f"episodes must be an integer >= 2, got {episodes!r}")
    if not isinstance(seed, int) or isinstance(seed, bool):
        raise _err(path, f"seed must be an integer, got {seed!r}")
    base = _base_options(path, data, base)
    raw_domains = data.get("domains")
    if not isinstance(raw_domains, list) or not raw_domains:
        raise _err(path, "needs at least one [[domains]] table")
    domains = tuple(_domain(path, d, i) for i, d in enumerate(raw_domains))
    names = [d.name for d in domains]
    if len(set(names)) != len(names):
        raise _err(path, f"[[domains]]: repeated names in {names}")
    grid = data.get("grid", {})
    if not isinstance(grid, dict):
        raise _err(path, "[grid] must be a table")
    known = grid_keys()
    bad = sorted(set(grid) - set(known))
    if bad:
        raise _err(path, f"[grid]: unknown key(s) {', '.join(bad)}{did_you_mean(bad[0], known)} "
                         f"(known: {', '.join(known)})")
    variants = _typed_list(path, grid, "variants", str, list(VARIANTS))
    horizons = _typed_list(path, grid, "horizon", int, [30])
    discounts = _typed_list(path, grid, "discount", float, [0.95])
    models = _typed_list(path, grid, "target_model", str, ["optimal"])
    kinds = {p: _parameter_kind(p) for p in target_parameter_names()}
    parameters = {p: _typed_list(path, grid, p, kinds[p], [0.0]) for p in kinds if p in grid}
    rewards: list = _typed_list(path, grid, "goal_reward", float, [0.0]) if "goal_reward" in grid else [None]
    for v in variants:
        if v not in VARIANTS:
            raise _err(path, f"[grid] variants: unknown variant {v!r}{did_you_mean(str(v), VARIANTS)} "
                             f"(known: {', '.join(VARIANTS)})")
    for m in models:
        if m not in TARGET_MODELS:
            raise _err(path, f"[grid] target_model: unknown model {m!r}{did_you_mean(str(m), TARGET_MODELS)} "
                             f"(known: {', '.join(TARGET_MODELS)})")
    for name in parameters:
        takers = models_taking(name)
        if not set(models) & set(takers):
            wanted = " or ".join(f'"{m}"' for m in takers)
            raise _err(path, f"[grid] {name}: only {', '.join(takers)} cells have a {name}; "
                             f"add {wanted} to target_model")
    cells = []
    for d in domains:
        for v in variants:
            for h in horizons:
                for g in discounts:
                    for m in models:
                        for ps in _parameter_cells(m, parameters):
                            for r in rewards:
                                try:
                                    dataclasses.replace(base, variant=v, horizon=h, discount=g, target_model=m,
                                                        target_parameters=dict(ps), goal_reward=r).check()
                                except OptionError as e:
                                    raise _err(path, f"[grid] {e}") from None
                                cells.append(Cell(d.name, v, h, g, m, ps, r))
    return SweepConfig(domains, tuple(cells), episodes, seed, base)


def _base_options(path: Path, data: dict, base: SolveOptions) -> SolveOptions:
    """``base`` with the solve options the configuration's top level sets,
    each checked by its declaration (the same rules as its flag)."""
    changes = {d.name: data[d.name] for d in declarations(SolveOptions) if d.name in data}
    for name, value in changes.items():
        d = declaration(SolveOptions, name)
        if d.kind is float and isinstance(value, int) and not isinstance(value, bool):
            changes[name] = float(value)
        try:
            if d.kind is str and not isinstance(value, str):
                raise OptionError(f"must be a string, got {value!r}", parameter=name)
            d.validate(changes[name])
        except OptionError as e:
            raise _err(path, str(e)) from None
    return dataclasses.replace(base, **changes)


def _parameter_cells(model: str, grid: dict[str, list[float]]) -> list[tuple[tuple[str, float], ...]]:
    """Every combination of the grid's values of the parameters ``model``
    declares (in declaration order); a parameter the grid does not set
    takes its declared default."""
    combos: list[tuple[tuple[str, float], ...]] = [()]
    for name, declared in TARGET_MODELS[model].parameters.items():
        values = grid.get(name, [declared.default])
        combos = [c + ((name, value),) for c in combos for value in values]
    return combos


@dataclass(frozen=True, slots=True)
class CellTask:
    domain: DomainSpec
    cell: Cell
    episodes: int
    seed: int
    base: SolveOptions
    #: the cell's number (from 1, the row of sweep.csv), and whether its
    #: episodes keep their traces
    number: int = 0
    traces: bool = False


def run_cell(shared: None, t: CellTask) -> dict:
    """One cell through the library pipeline (an engine task): load the
    domain's texts (:func:`agr_plan.pddl.loader.load_agr_sources`) and :func:`evaluate`
    with one variant (the cell's goal reward through its options), episodes
    in this worker.  With ``t.traces`` the row carries the episodes' trace
    lines under ``"traces"`` (:func:`trace_records`, each with ``"cell"``:
    the cell's number)."""
    c, f = t.cell, t.domain.files
    def src(role: str, name: str) -> Source | None:
        return Source(name, f[role]) if role in f else None

    problem = load_agr_sources(src("domain", "<domain>"), src("observer", "<observer>"), src("goals", "<goals>"),
                               target_problem=src("target_problem", "<target-problem>"),
                               observer_problem=src("observer_problem", "<observer-problem>"),
                               prior=src("prior", "<prior>"))
    solve = dataclasses.replace(t.base, variant=c.variant, horizon=c.horizon, discount=c.discount,
                                target_model=c.target_model, target_parameters=dict(c.target_parameters),
                                goal_reward=c.goal_reward)
    res = evaluate(problem, EvalOptions(solve=solve, variants=(c.variant,), episodes=t.episodes, seed=t.seed,
                                        workers=1, no_traces=not t.traces))
    [row] = res.rows
    eps = res.episodes[c.variant]
    final = sum(e.entropy[-1] for e in eps) / len(eps)
    set_params = dict(c.target_parameters)
    return {"domain": c.domain, "variant": c.variant, "horizon": c.horizon, "discount": c.discount,
            "target_model": c.target_model, **{p: set_params.get(p) for p in target_parameter_names()},
            "goal_reward": c.goal_reward, "episodes": row.episodes,
            "seed": t.seed, "mean": row.mean, "std": row.std, "stderr": row.stderr, "min": row.min, "max": row.max,
            "exact_value": row.exact, "exact": res.exact[c.variant], "solved": res.solved[c.variant],
            "final_entropy": final,
            **({"traces": [trace_line({"cell": t.number, **r}) for r in trace_records(res)]} if t.traces else {})}


@dataclass
class SweepResult:
    rows: list[dict] = field(default_factory=list)  # in cell order
    #: per cell: solved exactly or within the requested gap (not stopped by a budget)
    solved: list[bool] = field(default_factory=list)


def cell_key(cell: Cell) -> str:
    """A cell's coordinates as one string: what a resumed sweep matches the
    finished cells by."""
    return json.dumps(dataclasses.asdict(cell), sort_keys=True)


def run_sweep(config: SweepConfig, engine: Engine | None = None,
              progress: Callable[[int, int], None] | None = None, *,
              done: Mapping[str, dict] | None = None,
              record: Callable[[str, dict], None] | None = None,
              traces: Callable[[int, list[str]], None] | None = None) -> SweepResult:
    """Every cell of ``config`` on ``engine`` (default: this process).
    ``done``: rows of cells finished by an earlier run, by :func:`cell_key`
    (not run again); ``record(key, row)`` is called as each cell finishes,
    before the next is awaited (a log that keeps the finished cells);
    ``traces(i, lines)``, when given, receives cell ``i``'s episode traces
    (:func:`run_cell`) just before its record."""
    engine = engine if engine is not None else Engine(1)
    done = {} if done is None else done
    by_name = {d.name: d for d in config.domains}
    keys = [cell_key(c) for c in config.cells]
    rows: dict[int, dict] = {i: dict(done[k]) for i, k in enumerate(keys) if k in done}
    todo = [i for i in range(len(keys)) if i not in rows]
    tasks = [CellTask(by_name[config.cells[i].domain], config.cells[i], config.episodes, config.seed, config.base,
                      i + 1, traces is not None) for i in todo]
    if progress is not None and rows:
        progress(len(rows), len(keys))
    for j, row in engine.map(run_cell, None, tasks):
        i = todo[j]
        lines = row.pop("traces", None)
        if traces is not None and lines is not None:
            traces(i, lines)
        rows[i] = row
        if record is not None:
            record(keys[i], row)
        if progress is not None:
            progress(len(rows), len(keys))
    ordered = [rows[i] for i in range(len(keys))]
    solved = [r.pop("solved") for r in ordered]
    return SweepResult(ordered, solved)


# ----------------------------------------------------------------------------- output

def _fmt(key: str, v: Any) -> str:
    if v is None:
        return ""
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, float) and not _free_format(key):
        return f"{v:.6f}"
    if isinstance(v, float):
        return f"{v:g}"
    return str(v)


def sweep_csv(result: SweepResult) -> str:
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    cols = columns()
    w.writerow(cols)
    for r in result.rows:
        w.writerow([_fmt(k, r[k]) for k in cols])
    return buf.getvalue()


def sweep_markdown(result: SweepResult) -> str:
    shown = [k for k in columns() if k not in ("seed", "min", "max")]
    lines = ["| " + " | ".join(shown) + " |", "|" + "---|" * len(shown)]
    for r in result.rows:
        lines.append("| " + " | ".join(_fmt(k, r[k]) if not isinstance(r[k], float) or _free_format(k)
                                       else f"{r[k]:.2f}" for k in shown) + " |")
    return "\n".join(lines) + "\n"


def _write_parquet(result: SweepResult, path: Path) -> bool:
    try:
        import pyarrow as pa
        import pyarrow.parquet as pq
    except ImportError:
        return False
    table = pa.Table.from_pylist([{k: r[k] for k in columns()} for r in result.rows])
    with atomic_output(path, "wb", encoding=None) as f:
        pq.write_table(table, f)
    return True


def _save(fig, path: Path) -> None:
    import matplotlib.pyplot as plt
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=110, metadata={"Software": None})
    plt.close(fig)
    write_bytes(path, buf.getvalue())


def _pyplot():
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    return plt


def _plot_variants(result: SweepResult, path: Path) -> None:
    """Mean return ± standard error per variant and domain (the other axes
    at their first value)."""
    plt = _pyplot()
    rows = result.rows
    first = {k: rows[0][k] for k in (*plotted_axes(), "target_model")}
    keep = [r for r in rows if all(r[k] == first[k] for k in first)]
    domains = list(dict.fromkeys(r["domain"] for r in keep))
    fig, axes = plt.subplots(1, len(domains), figsize=(4.2 * len(domains), 3.4), squeeze=False)
    for ax, d in zip(axes[0], domains):
        rs = [r for r in keep if r["domain"] == d]
        ax.bar([r["variant"].upper() for r in rs], [r["mean"] for r in rs], yerr=[r["stderr"] for r in rs],
               capsize=4, color="tab:blue", alpha=0.8)
        ax.set_title(d)
        ax.set_ylabel("mean discounted return")
        ax.grid(alpha=0.2, axis="y")
    fig.tight_layout()
    _save(fig, path)


def _plot(result: SweepResult, axis: str, path: Path) -> None:
    plt = _pyplot()
    rows = result.rows
    first = {k: rows[0][k] for k in plotted_axes()}
    others = [k for k in plotted_axes() if k != axis]
    keep = [r for r in rows if r[axis] is not None and all(r[k] == first[k] or first[k] is None for k in others)]
    domains = list(dict.fromkeys(r["domain"] for r in keep))
    fig, axes = plt.subplots(1, len(domains), figsize=(5.2 * len(domains), 3.6), squeeze=False)
    for ax, d in zip(axes[0], domains):
        for line in dict.fromkeys((r["variant"], r["target_model"]) for r in keep if r["domain"] == d):
            pts = sorted((r[axis], r["mean"], r["stderr"]) for r in keep if r["domain"] == d
                         and (r["variant"], r["target_model"]) == line)
            ax.errorbar([p[0] for p in pts], [p[1] for p in pts], yerr=[p[2] for p in pts], marker="o", ms=3.5,
                        capsize=3, label=f"{line[0].upper()} ({line[1]})")
        ax.set_title(d)
        ax.set_xlabel(axis.replace("_", " "))
        ax.set_ylabel("mean discounted return")
        ax.grid(alpha=0.2)
        ax.legend(fontsize=7)
    held = ", ".join(f"{k} {first[k]:g}" for k in others if first[k] is not None)
    if held:
        fig.suptitle(f"other axes at {held}", fontsize=9)
    fig.tight_layout()
    _save(fig, path)


#: the folder of a sweep's traces: one JSON-lines file per cell
TRACES_DIR = "traces"


def trace_path(out: Path, i: int, cells: int) -> Path:
    """Where cell ``i`` (from 0) of ``cells`` keeps its traces:
    ``traces/cell-<number>.jsonl``, numbered from 1 as the rows of
    sweep.csv, zero-padded so that the names sort in cell order."""
    return out / TRACES_DIR / f"cell-{i + 1:0{len(str(cells))}d}.jsonl"


def write_cell_traces(out: Path, i: int, cells: int, lines: list[str]) -> Path:
    """Cell ``i``'s traces (its episodes' lines of :func:`run_cell`), in
    the format of evaluate's episodes.jsonl with ``"cell"`` added, written
    atomically: an interrupted sweep leaves no partial file."""
    path = trace_path(out, i, cells)
    make_dir(path.parent, "`out`")
    with atomic_output(path, "w") as f:
        f.writelines(lines)
    return path


def write_sweep(result: SweepResult, out: Path) -> list[Path]:
    """sweep.csv, sweep.md, sweep.parquet (with pyarrow) and the figures."""
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as e:
        raise ExportError(f"cannot create {out}: {e.strerror}") from None
    paths = [out / "sweep.csv", out / "sweep.md"]
    write_text(paths[0], sweep_csv(result))
    write_text(paths[1], sweep_markdown(result))
    if _write_parquet(result, out / "sweep.parquet"):
        paths.append(out / "sweep.parquet")
    paths.append(out / "sweep-variants.png")
    _plot_variants(result, paths[-1])
    for axis in plotted_axes():
        values = {r[axis] for r in result.rows if r[axis] is not None}
        if len(values) > 1:
            paths.append(out / f"sweep-{axis}.png")
            _plot(result, axis, paths[-1])
    return paths
