"""The registry of recognition methods (agr_plan.recognize.methods): every
method's declared settings drive the option checks, and a method registered
from a user's code runs through run_methods and RecognizeOptions like a
built-in one."""

from __future__ import annotations

import pytest

from agr_plan.errors import OptionError
from agr_plan.recognize.run import RecognizeOptions
from agr_plan.recognize.methods import (METHODS, PARAMETERS, RECOGNITION_METHODS, MethodConfig, Outcome,
                                        check_applicable, method_names, method_spec, methods_taking, parse_methods,
                                        ramirez_geffner, register_recognition_method, run_methods,
                                        unregister_recognition_method)
from tests.recognize.builders import line_instance

GOALS = ["(at c0)", "(at c3)", "(at c4)", "(visited c4), (visited c0)"]


@pytest.fixture
def registry():
    before = set(RECOGNITION_METHODS)
    yield register_recognition_method
    for name in set(RECOGNITION_METHODS) - before:
        unregister_recognition_method(name)


@pytest.fixture
def line(tmp_path):
    return line_instance(tmp_path, 5, 2, GOALS)


def test_the_builtin_methods_declare_what_they_read():
    assert method_names() == METHODS == ("rg2010", "rg2009", "landmarks-gc", "landmarks-uniq", "lp", "rg2010-lama")
    assert methods_taking("beta") == ("rg2010", "rg2010-lama")
    assert methods_taking("planner") == ("rg2010", "rg2009")
    assert methods_taking("threshold") == ("landmarks-gc", "landmarks-uniq")
    assert [m.name for m in RECOGNITION_METHODS.values() if m.needs_planner] == ["rg2010", "rg2009", "rg2010-lama"]
    assert tuple(PARAMETERS) == ("planner", "threshold", "beta", "margin", "constraints", "score", "tolerance",
                                 "penalty")
    assert methods_taking("margin") == ("rg2010",)
    assert all(methods_taking(p) == ("lp",) for p in ("constraints", "score", "tolerance", "penalty"))
    assert all(m.description for m in RECOGNITION_METHODS.values())
    assert method_spec("rg2010").declarations["beta"].default == 1.0
    with pytest.raises(OptionError, match="method must be one of rg2010, rg2009") as e:
        method_spec("bayes")
    assert e.value.parameter == "method"


@pytest.mark.parametrize("methods,given,parameter,message", [
    (("rg2009",), ("beta",), "beta", "applies to rg2010 and rg2010-lama only"),
    (("landmarks-gc",), ("planner",), "planner", "applies to rg2010 and rg2009 only (the landmark methods run no "
                                                 "planner)"),
    (("rg2010-lama", "landmarks-uniq"), ("planner",), "planner",
     "(rg2010-lama always runs Fast Downward; the landmark methods run no planner)"),
    (("rg2010",), ("threshold",), "threshold", "applies to landmarks-gc and landmarks-uniq only"),
])
def test_a_setting_no_chosen_method_reads_is_refused(methods, given, parameter, message):
    with pytest.raises(OptionError) as e:
        check_applicable(methods, given)
    assert e.value.parameter == parameter and message in str(e.value)
    check_applicable(methods + (methods_taking(parameter)[0],), given)  # one method reading it is enough


def test_a_user_method_runs_like_a_builtin_one(registry, line):
    # rg2010 with a very rational observed agent, under its own name
    rg = ramirez_geffner("rg2010")
    spec = registry("rg2010-sharp", rg, parameters=("planner", "beta"), needs_planner=True,
                    description="rg2010 under another name")
    assert spec.planner_note == "" and "rg2010-sharp" in parse_methods("all")
    rp = line.load(line.write_obs([("move", "c2", "c3")]))
    mine, builtin = run_methods(rp, [MethodConfig(method="rg2010-sharp", beta=5.0), MethodConfig(method="rg2010", beta=5.0)])
    assert isinstance(mine, Outcome) and mine.method == "rg2010-sharp"
    assert mine.scores == builtin.scores and mine.top == builtin.top
    assert mine.detail.costs == builtin.detail.costs  # the same planner key: planned once
    assert methods_taking("beta") == ("rg2010", "rg2010-lama", "rg2010-sharp")
    # the option checks read the registry: beta applies to the new method, and the message lists it
    RecognizeOptions(dataset=".", method="rg2010-sharp", beta=2.0).configs()
    with pytest.raises(OptionError, match="applies to rg2010 and rg2010-lama and rg2010-sharp only"):
        RecognizeOptions(dataset=".", method="rg2009", beta=2.0).configs()
    assert MethodConfig(method="rg2010-sharp").label == "rg2010-sharp (builtin)"


def test_registration_is_checked(registry):
    rg = ramirez_geffner("rg2010")
    for args, kw, match in [(("rg2010", rg), {"replace": True}, "a built-in method"),
                            (("two words", rg), {}, "must be a name"),
                            (("x", None), {}, "must be callable"),
                            (("x", rg), {"parameters": ("epsilon",)}, "unknown setting")]:
        with pytest.raises(OptionError, match=match):
            registry(*args, **kw)
    registry("mine", rg, parameters=("beta",), needs_planner=True)
    with pytest.raises(OptionError, match="'mine' is already registered"):
        registry("mine", rg)
    registry("mine", rg, parameters=("beta",), needs_planner=True, replace=True)
    with pytest.raises(OptionError, match="built-in"):
        unregister_recognition_method("rg2010")
