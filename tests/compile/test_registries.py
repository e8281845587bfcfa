"""The variant and target-model registries (agr_plan.compile.variants,
agr_plan.compile.target_models): every consumer reads them, so a new entry
registered in one place is usable by the compiler, the option checks, the
command line and evaluate; the registered rules match their definitions."""

from __future__ import annotations

import math

import pytest

import agr_plan
from agr_plan.commands import build_parser
from agr_plan.compile import target_models, variants
from agr_plan.compile.target_models import TARGET_MODELS, register_target_model, unregister_target_model
from agr_plan.compile.variants import PENALTY, VARIANTS, Variant
from agr_plan.application import EvalOptions
from agr_plan.application.sweep import load_sweep
from agr_plan.generators.corridor import corridor_files
from tests.helpers import CorridorSpec


def corridor(n: int = 1):
    f = corridor_files(n)
    return agr_plan.load_text(f["domain.pddl"], f["observer.pddl"], f["goals.txt"])


def test_the_paper_variants_and_target_models_are_registered():
    assert list(VARIANTS) == ["agr", "ub", "lb-a", "lb-t"]
    assert list(TARGET_MODELS) == ["optimal", "boltzmann"]
    assert [v.bound for v in VARIANTS.values()] == [None, "upper", "lower", "lower"]
    assert [v.full_sensing for v in VARIANTS.values()] == [False, True, False, False]
    assert TARGET_MODELS["boltzmann"].defaults == {"beta": 1.0}
    assert TARGET_MODELS["boltzmann"].parameters["beta"].kind is float
    assert dict(TARGET_MODELS["optimal"].parameters) == {}
    assert target_models.models_taking("beta") == ("boltzmann",)
    assert TARGET_MODELS["boltzmann"].takes("beta") and not TARGET_MODELS["optimal"].takes("beta")
    assert all(v.description and m.description for v in VARIANTS.values() for m in TARGET_MODELS.values())


def test_the_command_line_offers_exactly_the_registered_names():
    parser = build_parser()
    solve = parser._subparsers._group_actions[0].choices["solve"]  # noqa: SLF001 - argparse has no public API
    choices = {a.dest: a.choices for a in solve._actions if a.choices}
    assert tuple(choices["variant"]) == tuple(VARIANTS)
    assert tuple(choices["target_model"]) == tuple(TARGET_MODELS)
    assert EvalOptions().variants == tuple(VARIANTS)


def test_penalty_rules():
    class Op:  # the rules read only the rewards of an operator
        def __init__(self, amounts):
            self.rewards = [type("R", (), {"amount": a})() for a in amounts]

    cases = {("D", ()): (0, 0, -PENALTY, 0), ("P", (10,)): (0, 0, 0, -PENALTY), ("P", (-1,)): (0, 0, 0, 0),
             ("O", (-2,)): (0, 0, 0, 0)}
    for (kind, amounts), want in cases.items():
        got = tuple(v.penalty_of(kind, Op(amounts)) for v in VARIANTS.values())
        assert got == want, (kind, amounts)


def test_target_rules_on_a_hand_computed_example():
    q = [(0, 3.0), (1, 2.0), (2, 2.0), (3, math.inf)]  # h = 2: actions 1 and 2 start optimal plans
    assert TARGET_MODELS["optimal"].distribution(q, 2.0) == ((0.5, 1), (0.5, 2))
    got = dict((i, p) for p, i in TARGET_MODELS["boltzmann"].distribution(q, 2.0, {"beta": math.log(2)}))
    # weights exp(-beta * (q - h)): 1/2, 1, 1, 0 -> 0.2, 0.4, 0.4
    assert got == pytest.approx({0: 0.2, 1: 0.4, 2: 0.4})


def test_a_variant_registered_in_one_place_works_everywhere(request):
    # "no-doors": like lb-a but with a penalty of 1000 instead of 10^6
    v = Variant(name="no-doors", description="deciding for the target costs 1000", rule=variants._penalise_decisions,
                bound="lower", penalty=1000.0)
    variants.register_variant(v)
    request.addfinalizer(lambda: variants.unregister_variant("no-doors"))
    sol = agr_plan.solve(corridor(), variant="no-doors", horizon=6)
    assert all(a.penalty == (-1000.0 if a.kind == "D" else 0.0) for a in sol.model.actions)
    lb_a = agr_plan.solve(corridor(), variant="lb-a", horizon=6).value
    assert lb_a <= sol.value <= agr_plan.solve(corridor(), horizon=6).value + 1e-9
    args = build_parser().parse_args(["solve", "d", "o", "--goals", "g", "--variant", "no-doors"])
    assert args.variant == "no-doors"
    EvalOptions(variants=("no-doors",)).check()


@pytest.fixture
def registered():
    """Names registered by a test, unregistered after it."""
    names: list[str] = []
    yield names
    for name in names:
        if name in TARGET_MODELS:
            unregister_target_model(name)


def test_a_target_model_registered_in_one_place_works_everywhere(registered):
    # the uniform random walk over the actions that can still reach the goal
    # is the Boltzmann model at beta = 0
    def uniform(q, h, params):
        live = [i for i, v in q if v < math.inf]
        return tuple((1.0 / len(live), i) for i in live)

    registered.append("uniform")
    register_target_model("uniform", uniform, description="a random walk", spreads=True)
    sol = agr_plan.solve(corridor(), target_model="uniform", horizon=5)
    assert sol.value == pytest.approx(CorridorSpec(1, "agr", "boltzmann", 0.0).value(5, 0.95), abs=1e-9)
    with pytest.raises(agr_plan.errors.OptionError, match="beta"):
        agr_plan.solve(corridor(), target_model="uniform", target_parameters={"beta": 1.0})
    assert target_models.target_model_spec("uniform").name == "uniform"


def test_the_sweep_reads_which_target_models_take_a_beta_from_the_registry(registered, tmp_path):
    # "soft": Boltzmann under another name; it has a beta, so the sweep's beta axis multiplies its cells
    registered.append("soft")
    register_target_model("soft", TARGET_MODELS["boltzmann"].rule, parameters={"beta": 1.0}, spreads=True,
                          description="Boltzmann by another name")
    path = tmp_path / "s.toml"
    path.write_text('episodes = 4\n[[domains]]\nname = "c"\ngenerate = "corridor"\nsize = 1\n'
                    '[grid]\nvariants = ["agr"]\nhorizon = [4]\ntarget_model = ["optimal", "soft"]\n'
                    'beta = [0.5, 2.0]\n')
    assert [(c.target_model, dict(c.target_parameters).get("beta")) for c in load_sweep(path).cells] == \
        [("optimal", None), ("soft", 0.5), ("soft", 2.0)]
    path.write_text(path.read_text().replace('"optimal", "soft"', '"optimal"'))
    with pytest.raises(agr_plan.errors.InputError, match='only boltzmann, soft cells have a beta; add "boltzmann" '
                                                         'or "soft" to target_model'):
        load_sweep(path)


def test_variant_registration_is_checked():
    agr = VARIANTS["agr"]
    with pytest.raises(agr_plan.errors.OptionError, match="'agr' is already registered") as e:
        variants.register_variant(agr, replace=True)
    assert e.value.parameter == "variant"
    with pytest.raises(agr_plan.errors.OptionError, match="built-in"):
        variants.unregister_variant("ub")
    with pytest.raises(agr_plan.errors.OptionError, match="variant must be one of agr, ub, lb-a, lb-t, got 'best'"):
        variants.variant_spec("best")
    with pytest.raises(agr_plan.errors.OptionError, match="variant must be one of"):
        agr_plan.compile.compile_agr(corridor(), variant="best")
