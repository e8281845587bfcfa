"""The generator registry (agr_plan.generators.registry): the declared
parameters with their defaults and checks, and the files each generator
returns -- the same as the generator functions' own."""

from __future__ import annotations

import pytest

from agr_plan.errors import OptionError
from agr_plan.generators import scale
from agr_plan.generators.corridor import corridor_files
from agr_plan.generators.map import map_files, paper_map_files
from agr_plan.generators.registry import GENERATORS, generate, generator_names, generator_spec


def test_the_generators_and_their_parameters_are_declared():
    assert generator_names() == ("corridor", "map", "paper-map")
    assert generator_spec("corridor").check_parameters() == {"size": 10, "scaled": False}
    assert generator_spec("map").check_parameters() == {"width": 5, "height": 5, "stations": 4, "seed": 0,
                                                        "scaled": False}
    assert all(g.description and all(d.help for d in g.parameters.values()) for g in GENERATORS.values())


def test_the_files_are_the_generator_functions_own():
    assert generate("corridor", {"size": 3}).files == corridor_files(3)
    assert generate("corridor").files == corridor_files(10)
    assert generate("map", {"width": 4, "height": 3, "stations": 2, "seed": 7}).files == map_files(4, 3, 2, 7)
    assert generate("paper-map").files == paper_map_files()
    g = generate("corridor", {"size": 2, "scaled": True})
    assert g.scaled == scale.scaled_corridor(2) and g.files == g.scaled.files
    m = generate("map", {"width": 4, "height": 4, "stations": 2, "scaled": True})
    assert m.scaled == scale.scaled_map(4, 4, 2, 0) and "README.md" in m.files
    assert generate("corridor", {"size": 2}).scaled is None


@pytest.mark.parametrize("name,values,parameter,detail", [
    ("corridor", {"size": -1}, "size", "must be an integer from 0 to 10000"),
    ("corridor", {"size": 2.5}, "size", "must be an integer"),
    ("corridor", {"size": "3"}, "size", "must be a number"),
    ("corridor", {"sizes": 3}, "sizes", "(its parameters: scaled, size)"),
    ("corridor", {"scaled": 1}, "scaled", "must be true or false"),
    ("map", {"width": 0}, "width", "must be an integer from 1 to 40"),
    ("map", {"height": 41}, "height", "must be an integer from 1 to 40"),
    ("map", {"width": 2, "height": 2, "stations": 2}, "stations", "do not fit a 2x2 grid"),
    ("map", {"stations": 0}, "stations", "must be a positive integer"),
    ("paper-map", {"seed": 1}, "seed", "(its parameters: none)"),
    ("maze", {}, "generator", "must be one of corridor, map, paper-map"),
])
def test_bad_values_name_the_parameter_never_a_flag(name, values, parameter, detail):
    with pytest.raises(OptionError) as e:
        generate(name, values)
    assert e.value.parameter == parameter and detail in str(e.value) and "--" not in str(e.value)
