"""``agr-plan sweep``: the configuration's checks, the grid's cells, each
cell equal to a direct evaluate() run, results independent of the engine,
and the output files."""

from __future__ import annotations

import importlib.util

import pytest

from agr_plan.engine import ProcessEngine
from agr_plan.errors import InputError
from agr_plan.application import EvalOptions, SolveOptions, evaluate
from agr_plan.application.sweep import load_sweep, run_sweep, sweep_csv, write_sweep
from agr_plan.pddl.loader import load_agr_problem
from agr_plan.task.ground import ground
from tests.helpers import bundled_paths

CORRIDOR = """episodes = 30
seed = 5

[[domains]]
name = "corridor"
domain = "{d}"
observer = "{o}"
goals = "{g}"

[grid]
variants = ["agr", "lb-a"]
horizon = [10, 14]
goal_reward = [150, 200]
"""


@pytest.fixture
def config(tmp_path):
    d, o, g = bundled_paths("corridor")
    path = tmp_path / "sweep.toml"
    path.write_text(CORRIDOR.format(d=d, o=o, g=g))
    return path


def test_cells_in_grid_order(config):
    cfg = load_sweep(config)
    assert len(cfg.cells) == 8
    assert [(c.variant, c.horizon, c.goal_reward) for c in cfg.cells[:3]] == [("agr", 10, 150), ("agr", 10, 200),
                                                                             ("agr", 14, 150)]
    assert all(c.target_parameters == () and c.target_model == "optimal" for c in cfg.cells)


def test_a_cell_is_the_evaluate_pipeline(config):
    cfg = load_sweep(config)
    rows = run_sweep(cfg).rows
    d, o, g = bundled_paths("corridor")
    problem = load_agr_problem(d, o, g, goal_reward=200)
    res = evaluate(problem, EvalOptions(solve=SolveOptions(horizon=14, discount=0.95, target_model="optimal"),
                                        variants=("lb-a",), episodes=30, seed=5, workers=1), task=ground(problem))
    row = next(r for r in rows if (r["variant"], r["horizon"], r["goal_reward"]) == ("lb-a", 14, 200))
    [want] = res.rows
    assert (row["mean"], row["std"], row["exact_value"], row["episodes"]) == (want.mean, want.std, want.exact, 30)
    # a higher goal reward never pays less (AGR opens doors, so strictly more; LB-A never earns it),
    # a longer horizon neither (the same plan is still available), and LB-A <= AGR
    by = {(r["variant"], r["horizon"], r["goal_reward"]): r["exact_value"] for r in rows}
    for h in (10, 14):
        assert by[("agr", h, 200)] > by[("agr", h, 150)]
        assert by[("lb-a", h, 200)] == pytest.approx(by[("lb-a", h, 150)])
        for r in (150, 200):
            assert by[("lb-a", h, r)] <= by[("agr", h, r)] + 1e-9
    for v in ("agr", "lb-a"):
        assert by[(v, 14, 200)] >= by[(v, 10, 200)]


@pytest.mark.slow
def test_results_do_not_depend_on_the_engine(config, tmp_path):
    cfg = load_sweep(config)
    serial = sweep_csv(run_sweep(cfg))
    with ProcessEngine(2) as engine:
        assert sweep_csv(run_sweep(cfg, engine)) == serial
    paths = write_sweep(run_sweep(cfg), tmp_path / "out")
    names = {p.name for p in paths}
    assert {"sweep.csv", "sweep.md", "sweep-variants.png", "sweep-horizon.png", "sweep-goal_reward.png"} <= names
    assert (tmp_path / "out" / "sweep.csv").read_text() == serial
    assert serial.splitlines()[0].startswith("domain,variant,horizon,discount,target_model,beta,goal_reward")
    assert ("sweep.parquet" in names) == (importlib.util.find_spec("pyarrow") is not None)


def test_parquet_holds_the_same_table(config, tmp_path):
    pq = pytest.importorskip("pyarrow.parquet")
    cfg = load_sweep(config)
    result = run_sweep(cfg)
    write_sweep(result, tmp_path / "out")
    table = pq.read_table(tmp_path / "out" / "sweep.parquet").to_pylist()
    assert [r["mean"] for r in table] == [r["mean"] for r in result.rows]


def test_generated_domains_and_boltzmann_cells(tmp_path):
    path = tmp_path / "s.toml"
    path.write_text('episodes = 4\n[[domains]]\nname = "c"\ngenerate = "corridor"\nsize = 2\n'
                    '[grid]\nvariants = ["agr"]\nhorizon = [4]\ntarget_model = ["optimal", "boltzmann"]\n'
                    'beta = [0.5, 2.0]\n')
    cfg = load_sweep(path)
    assert [(c.target_model, dict(c.target_parameters).get("beta")) for c in cfg.cells] == [("optimal", None), ("boltzmann", 0.5),
                                                             ("boltzmann", 2.0)]
    rows = run_sweep(cfg).rows
    assert [r["beta"] for r in rows] == [None, 0.5, 2.0]
    assert sweep_csv(run_sweep(cfg)).splitlines()[1].split(",")[5] == ""  # no beta for the optimal cell


@pytest.mark.parametrize("text,message", [
    ("episodes = 10\nfoo = 1\n", "unknown key(s) foo"),
    ("[[domains]]\nname = \"x\"\ngenerate = \"maze\"\n", "generate must be one of corridor, map, paper-map"),
    ("[[domains]]\nname = \"x\"\ngenerate = \"corridor\"\nwidth = 3\n", "unknown key(s) width"),
    ("[[domains]]\nname = \"x\"\ndomain = \"d.pddl\"\n", "needs observer, goals"),
    ("[[domains]]\nname = \"x\"\ngenerate = \"corridor\"\n[grid]\nvariants = [\"best\"]\n", "unknown variant 'best'"),
    ("[[domains]]\nname = \"x\"\ngenerate = \"corridor\"\n[grid]\nbeta = [1.0]\n", "only boltzmann cells have a beta"),
    ("[[domains]]\nname = \"x\"\ngenerate = \"corridor\"\n[grid]\nhorizon = [-1]\n", "horizon"),
    ("[[domains]]\nname = \"x\"\ngenerate = \"corridor\"\n[grid]\ndiscount = [1.5]\n", "discount"),
    ("[[domains]]\nname = \"x\"\ngenerate = \"corridor\"\n[grid]\nhorizon = 30\n", "expected a non-empty list"),
    ("episodes = 1\n", "episodes must be an integer >= 2"),
    ("[grid\n", "not valid TOML"),
    ("episodes = 10\n", "needs at least one [[domains]]"),
])
def test_bad_configurations_name_file_and_key(tmp_path, text, message):
    path = tmp_path / "bad.toml"
    path.write_text(text)
    with pytest.raises(InputError) as info:
        load_sweep(path)
    assert str(info.value).startswith(f"{path}: ") and message in str(info.value)


def test_a_configuration_that_is_not_utf8_is_named_as_such(tmp_path):
    path = tmp_path / "latin1.toml"
    path.write_bytes('episodes = 10\n# caf\u00e9\n'.encode("latin-1"))
    with pytest.raises(InputError) as info:
        load_sweep(path)
    assert str(info.value).startswith(f"{path}:2:1: not UTF-8 text (byte 0xe9)")
