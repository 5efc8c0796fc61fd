"""The default model's rules from the case alone (issue 9, items 4 and 5): rail mesh, continuation, time step."""

import copy
import math

import numpy as np
import pytest
from conftest import case_dict

from solver import build_model, parse_case
from solver.case import CaseError
from solver.case.size import (
    BETA_L_MAX,
    CROSSING_BETA_DX,
    PRE_ROLL,
    contact_time_step,
    continuation,
    passage_length,
    passage_time,
    rail_beta,
    rail_element_length,
    time_grid,
    time_step_warning,
)
from solver.sweep import solve_history


def example1(**analysis) -> dict:
    d = copy.deepcopy(case_dict("lou2007-ex1-full"))
    d.pop("preset")
    d["analysis"].update(analysis)
    return d


def test_the_default_rail_mesh_is_the_largest_division_with_beta_l_at_most_0_35():
    case = parse_case(example1())
    assert rail_beta(case) == pytest.approx(1.407, abs=1e-3)  # Table 2
    assert rail_element_length(case) == pytest.approx(1.5 / 7)
    assert rail_beta(case) * 1.5 / 6 > BETA_L_MAX >= rail_beta(case) * rail_element_length(case)
    assert rail_element_length(parse_case(case_dict("lou2007-ex1-full"))) == 1.5  # the paper preset


def test_the_rail_continues_by_the_train_a_run_out_and_the_pre_roll():
    case = parse_case(example1())
    before, after = (n * rail_element_length(case) for n in continuation(case))
    train = case.consist().length
    assert after == pytest.approx(train + 7 / rail_beta(case), abs=rail_element_length(case))
    assert before - after == pytest.approx(PRE_ROLL * case.analysis.speeds.stop, abs=2 * rail_element_length(case))
    assert continuation(parse_case(case_dict("lou2007-ex1-full"))) == (0, 0)


@pytest.mark.parametrize("speed", [10.0, 60.0, 200.0])
def test_the_time_step_resolves_the_rail_elements_and_the_wheelset_on_its_springs(speed):
    case = parse_case(example1())
    grid = time_grid(case, speed)
    rule = contact_time_step(case, speed)
    assert grid.dt <= rule * (1 + 1e-12)
    travel = min(rail_element_length(case) / 4, CROSSING_BETA_DX / rail_beta(case))  # [m] a step
    assert travel == pytest.approx(1.5 / 28)  # 4 steps per element (β_r Δx = 0.075 ≤ 0.1)
    assert rule == pytest.approx(min(travel / speed, rule))
    if speed >= 60:  # the rail governs: a wheel's travel a step
        assert rule == pytest.approx(travel / speed)
    else:  # the wheelset on its Hertz springs: a tenth of ≈ 20 ms
        assert rule == pytest.approx(2.0e-3, rel=0.05)
    assert grid.n_pre == math.ceil(PRE_ROLL / grid.dt - 1e-9)  # the whole pre-roll, at the top speed (200) too
    assert time_step_warning(case, speed)["code"] == "dt_refined"


def test_forced_steps_are_kept_with_a_warning_and_the_paper_keeps_its_own():
    forced = parse_case(example1(force_time_steps=True))
    assert time_grid(forced, 104.0).n_passage == 2000
    assert time_step_warning(forced, 104.0)["code"] == "coarse_dt_contact"
    paper = parse_case(case_dict("lou2007-ex1-full"))
    assert time_grid(paper, 104.0).n_passage == 2000 and time_grid(paper, 104.0).n_pre == 0
    assert time_step_warning(paper, 104.0) is None


def test_an_accelerating_train_gets_the_rule_s_steps_at_its_top_speed():
    """+3 m/s² from 30 m/s: the train leaves the model at 49.1 m/s, and Δt still gives 4 steps per rail element and
    β_r Δx ≤ 0.1 there (the rule at the initial speed gave 2.4 steps per element)."""
    case = parse_case(example1(acceleration=3.0))
    grid = time_grid(case, 30.0)
    top = 30.0 + 3.0 * passage_time(case, 30.0, passage_length(case))
    assert top == pytest.approx(49.1, abs=0.1)
    assert grid.dt <= rail_element_length(case) / (4 * top) * (1 + 1e-12)
    assert rail_beta(case) * top * grid.dt <= CROSSING_BETA_DX * (1 + 1e-12)


def test_a_coarse_rail_gets_steps_within_a_tenth_of_its_decay_length():
    """Rail elements of 0.375 m (β_r·l_r = 0.53): 4 steps per element would move a wheel β_r Δx = 0.13 a step,
    too far to read the rail moment where the wheels cross; the rule keeps it at 0.1 and says why."""
    d = example1()
    d["mesh"]["rail_element_length"] = 0.375
    case = parse_case(d)
    assert contact_time_step(case, 150.0) * 150.0 == pytest.approx(0.1 / rail_beta(case), rel=1e-12)
    assert "within 0.1/β_r" in time_step_warning(case, 150.0)["text"]


def test_rigid_contact_takes_the_track_s_rules_and_none_without_track():
    rigid = example1()
    rigid["contact"] = {"model": "rigid"}
    case = parse_case(rigid)
    assert contact_time_step(case, 150.0) == pytest.approx(rail_element_length(case) / (4 * 150.0), rel=1e-12)
    warning = time_step_warning(case, 150.0)
    assert warning["code"] == "dt_refined" and "Hertz" not in warning["text"]
    start = rigid["track"]["left_approach"]
    rigid["track"] = None
    rigid["monitors"] = [dict(m, x=m["x"] - start) for m in rigid["monitors"] if m["on"] == "bridge"]
    assert contact_time_step(parse_case(rigid), 150.0) is None


def test_an_accelerating_train_s_free_vibration_tail_keeps_the_rail_moment_readable():
    """+1 m/s² with a 0.5 s tail after the passage, on 0.375 m rail elements (where 0.1/β_r governs the step): the
    train keeps speeding up in the tail, and the rule takes that speed, so the rail moment is still read at the
    crossings (it was not, and no warning said so: the moment's peak 3.8 % low)."""
    d = example1(acceleration=1.0, free_vibration_time=0.5, time_steps=10)
    d["mesh"]["rail_element_length"] = 0.375
    d["monitors"] = [m for m in d["monitors"] if m["name"] == "rail_mid"]
    case = parse_case(d)
    grid = time_grid(case, 60.0)
    end = passage_time(case, 60.0, passage_length(case)) + 0.5
    assert rail_beta(case) * (60.0 + end) * grid.dt <= CROSSING_BETA_DX * (1 + 1e-9)
    history = solve_history(build_model(case), 60.0)
    assert history.crossings["rail_mid"].size > 0


def test_the_rail_continues_past_the_free_vibration_tail():
    """A 0.3 s tail after a passage at 150 m/s: the rail continues past the modelled track by the train, the run-out
    and the 45 m the leading axle travels in the tail, so no wheel runs off its end (it did: the car body's peak
    acceleration rose tenfold when the wheels left the rail), and the car body's peak acceleration is the one
    without the tail."""
    d = example1(free_vibration_time=0.3, speeds={"start": 150.0, "stop": 150.0, "step": 1.0})
    d["train"]["n_vehicles"] = 1
    d["track"]["left_approach"] = d["track"]["right_approach"] = 3.0
    d["bridges"] = [dict(d["bridges"][0], spans=[15.0])]
    d["monitors"] = [{"name": "bridge_mid", "on": "bridge", "x": 10.5},
                     {"name": "car", "on": "vehicle", "vehicle": 0, "point": "cg"}]
    case = parse_case(d)
    after = continuation(case)[1] * rail_element_length(case)
    assert after == pytest.approx(case.consist().length + 7 / rail_beta(case) + 45.0, abs=2 * rail_element_length(case))
    peaks = []
    for tail in (0.3, 0.0):
        d["analysis"]["free_vibration_time"] = tail
        history = solve_history(build_model(parse_case(d)), 150.0)
        peaks.append(float(np.abs(history.monitors["car"]["acceleration"]).max()))
    assert peaks[0] == pytest.approx(peaks[1], rel=1e-6)


def test_a_braking_train_may_not_stand_still_within_the_record():
    """Braking at 0.5 m/s² from 20 m/s over Example 1 (252 m of passage, 15.7 s), the train stands still 24.3 s
    after it has left: a longer free-vibration tail is refused at its field (the train would run back over the
    bridge); a shorter one is not."""
    speeds = {"start": 20.0, "stop": 20.0, "step": 1.0}
    with pytest.raises(CaseError) as refused:
        parse_case(example1(acceleration=-0.5, free_vibration_time=30.0, speeds=speeds))
    assert [e["path"] for e in refused.value.errors] == ["$.analysis.free_vibration_time"]
    assert "24.3 s after it has left the model" in refused.value.errors[0]["msg"]
    parse_case(example1(acceleration=-0.5, free_vibration_time=20.0, speeds=speeds))


def test_the_refinement_warning_counts_the_steps_run():
    case = parse_case(example1(time_step_refinement=4))
    text = time_step_warning(case, 104.0)["text"]
    assert f"{time_grid(case, 104.0).n_passage} steps run" in text and "time_step_refinement 4" in text


def test_a_speed_s_result_does_not_depend_on_the_sweep_s_other_speeds():
    """60 m/s as the sweep's top speed and inside a sweep to 150 m/s: the same pre-roll (its whole steps: the rail
    before x = 0 has an element to spare), so the same car-body peak (it was 1.9 % apart: the top speed's pre-roll
    a step short and the car body's start-up not died out)."""
    d = example1(time_steps=100)
    d["train"]["n_vehicles"] = 1
    d["track"]["left_approach"] = d["track"]["right_approach"] = 3.0
    d["bridges"] = [dict(d["bridges"][0], spans=[15.0])]
    d["monitors"] = [{"name": "bridge_mid", "on": "bridge", "x": 10.5},
                     {"name": "car", "on": "vehicle", "vehicle": 0, "point": "cg"}]
    peaks = []
    for stop in (60.0, 150.0):
        d["analysis"]["speeds"] = {"start": 60.0, "stop": stop, "step": 90.0}
        case = parse_case(d)
        assert time_grid(case, 60.0).n_pre == math.ceil(PRE_ROLL / time_grid(case, 60.0).dt - 1e-9)
        history = solve_history(build_model(case), 60.0)
        peaks.append(float(np.abs(history.monitors["car"]["acceleration"]).max()))
    assert peaks[0] == pytest.approx(peaks[1], rel=1e-4)
