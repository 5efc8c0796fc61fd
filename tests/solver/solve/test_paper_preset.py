"""The paper preset (issue 9, item 3): the shipped paper cases carry ``"preset": "paper"`` and give the numbers
of the release before the default model (main at 23b1ee8) — stored here to 17 digits, compared to 1e-10 (a
kernel's summation order and the build of numpy, scipy and numba move the last bits: on the machine that stored
them 1e-13 in displacements and 2e-12 in the car body's largest |a|, a second difference in time read at one
step; on a fresh install of numpy 2.4.6, scipy 1.17.1 and numba 0.68.1 up to 7e-12 and 3.6e-11) —
and the preset means rigid contact, the rail meshed like the decks, no continuation and the case's steps."""

import copy

import pytest
from conftest import case_dict

from solver import build_model, parse_case, solve_speed
from solver.case import CaseError

#: (case, speed): (time steps, bridge_mid displacement max, moment max, rail_mid displacement max, car_last_rear
#: max |a|, contact max and min over the bridges, on the whole track) of main at 23b1ee8.
REFERENCE = {
    ("lou2007-ex1-full", 60.0): (2000, 0.0008553260184798172, 1416457.9054232612, 0.001538198977532552,
                                 0.08248572187675945, 148873.59999136522, 121563.43881035279, 165572.85832939984,
                                 74749.57876707694),
    ("lou2007-ex1-half", 150.0): (2000, 0.0010821255453245496, 1555167.290709655, 0.0017168421857056842,
                                  1.151096232136012, 175235.95357735653, 81343.06183623412, 122028177.83189198,
                                  -52097843.03005906),
    ("lou2007-ex2-simple-spans", 104.0): (2000, 0.006711808774236695, 6332730.372283532, 0.007354325446473312,
                                          0.31873678208257633, 155521.7916818319, 97812.7430470758,
                                          292897.2279564307, -304115.9085212917),
}


@pytest.mark.parametrize("name,speed", sorted(REFERENCE))
def test_the_paper_preset_reproduces_the_previous_numbers(name, speed):
    result = solve_speed(build_model(parse_case(case_dict(name))), speed)
    m = result["monitors"]
    got = (result["time_steps"], m["bridge_mid"]["displacement"]["max"], m["bridge_mid"]["moment"]["max"],
           m["rail_mid"]["displacement"]["max"], m["car_last_rear"]["acceleration"]["max_abs"],
           result["contact"]["max"], result["contact"]["min"], result["contact_track"]["max"],
           result["contact_track"]["min"])
    reference = REFERENCE[(name, speed)]
    assert got == pytest.approx(reference, rel=1e-10, abs=0)


def test_the_paper_preset_is_the_paper_model():
    case = parse_case(case_dict("lou2007-ex1-full"))
    model = build_model(case)
    assert case.paper and not case.hertz
    assert model.l_run == case.mesh.element_length and model.running_start == 0.0
    assert model.vehicles.block_size == 6
    default = copy.deepcopy(case_dict("lou2007-ex1-full"))
    default.pop("preset")
    assert parse_case(default).hertz and build_model(parse_case(default)).running_start < 0


@pytest.mark.parametrize("field,value,path", [
    (("contact",), {"model": "hertz"}, "$.contact.model"),
    (("mesh", "rail_element_length"), 0.75, "$.mesh.rail_element_length"),
    (("analysis", "force_time_steps"), True, "$.analysis.force_time_steps"),
])
def test_the_paper_preset_refuses_what_contradicts_it(field, value, path):
    d = copy.deepcopy(case_dict("lou2007-ex1-full"))
    target = d
    for key in field[:-1]:
        target = target[key]
    target[field[-1]] = value
    with pytest.raises(CaseError) as error:
        parse_case(d)
    assert path in [e["path"] for e in error.value.errors]


def test_a_rail_element_must_divide_the_deck_element():
    d = copy.deepcopy(case_dict("lou2007-ex1-full"))
    d.pop("preset")
    d["mesh"]["rail_element_length"] = 0.4
    with pytest.raises(CaseError) as error:
        parse_case(d)
    assert "$.mesh.rail_element_length" in [e["path"] for e in error.value.errors]
