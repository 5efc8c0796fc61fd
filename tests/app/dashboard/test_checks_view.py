"""The "Code checks" panel of the Results view, in a real headless Chromium against the real service.

A case with a ``checks`` block (typed into the Case JSON) is run from the page: the table shows the
results document's ``checks`` (solver/checks.py) — limit, value, governing speed in m/s and km/h,
monitor, PASS/FAIL/not applicable — and the deck-acceleration filter's cut-off; a limit set below the
value gives a FAIL; a case without checks shows no panel.  An envelope over trains (solver/envelope.py,
which the service does not run yet) is played to the page by answering its results request: the peak
plots' hover and the table name the governing train.  No request leaves 127.0.0.1, no CSP violation.
"""

from __future__ import annotations

import copy
import json
import re

from conftest import case_dict
from playwright.sync_api import expect

from .support import hover_point, submit_job
from .test_browser import DMF, assert_clean, selected_job

SPEEDS = {"start": 88, "stop": 100, "step": 4}
CHECKS = {"design_speed": 90}


def js_fmt(value: float) -> str:
    """The page's ``fmt`` for values in [1e-3, 1e6): 4 significant digits, no trailing zeros."""
    return f"{float(f'{value:.4g}'):g}" if value else "0"


def set_case_json(page, case: dict) -> None:
    if not page.locator("#case-json").is_visible():
        page.click("#json-view summary")
    page.fill("#case-json", json.dumps(case, indent=2))
    expect(page.locator("#f-name")).to_have_value(case["name"])  # JSON -> form


def run_from_page(page, case: dict) -> str:
    before = page.evaluate("() => window.ttbiDashboard.state.selected")
    set_case_json(page, case)
    page.click("#submit")
    page.wait_for_function(f"() => (s => s && s !== {json.dumps(before)})(window.ttbiDashboard.state.selected)")
    job = selected_job(page)
    expect(page.locator("#r-progress-text")).to_have_text("4 / 4 speeds (100 %)", timeout=60_000)
    return job


def check_cells(page, check_id: str):
    return page.locator(f'#checks-table tr[data-check="{check_id}"] td')


def assert_table_is(page, checks: dict) -> None:
    expect(page.locator("#checks-table tr[data-check]")).to_have_count(len(checks["items"]))
    for it in checks["items"]:
        cells = check_cells(page, it["id"])
        scale = 1e3 if it["unit"] == "m" else 1.0
        for k, key in ((2, "limit"), (3, "value")):
            if it[key] is None:
                expect(cells.nth(k)).to_have_text("–")
            else:
                assert float(cells.nth(k).get_attribute("data-value")) == it[key]
                expect(cells.nth(k)).to_contain_text(js_fmt(it[key] * scale))
        expect(cells.nth(1)).to_have_text(it["clause"])
        if it["speed"] is None:
            expect(cells.nth(4)).to_have_text("–")
        else:
            expect(cells.nth(4)).to_have_text(js_fmt(it["speed"]))
            expect(cells.nth(5)).to_have_text(js_fmt(it["speed"] * 3.6))
            expect(cells.nth(6)).to_contain_text(it["monitor"])
        if it.get("train"):
            expect(cells.nth(6)).to_contain_text(it["train"])
        badge = {"pass": "PASS", "fail": "FAIL", "not_applicable": "not applicable",
                 "reported": "reported"}[it["status"]]
        expect(cells.nth(7).locator(".badge")).to_have_text(badge)


def test_code_checks_table_pass_fail_and_none(service, page, artifacts):
    page.goto(f"{service.url}/")
    page.wait_for_function("() => document.querySelectorAll('#example option').length > 5")
    case = json.loads(page.input_value("#case-json"))
    case["name"] = "checks: verification case, design speed 90 m/s"
    case["analysis"]["speeds"] = SPEEDS
    case["checks"] = CHECKS
    set_case_json(page, case)
    # the form keeps the checks block (a key it has no field for) when a field is edited
    page.fill("#f-analysis-time_steps", "2000")
    assert json.loads(page.input_value("#case-json"))["checks"] == CHECKS

    job = run_from_page(page, json.loads(page.input_value("#case-json")))
    checks = service.results(job)["checks"]
    expect(page.locator("#checks")).to_be_visible()
    assert_table_is(page, checks)
    deck = next(it for it in checks["items"] if it["id"] == "deck_acceleration")
    assert deck["status"] == "pass"
    for f in deck["filter"]["cutoff_hz"]:
        expect(page.locator("#checks-filter")).to_contain_text(f"{js_fmt(f)} Hz")
    expect(page.locator("#checks-summary")).to_contain_text("design speed v_d = 90 m/s (324 km/h)")
    expect(page.locator("#checks-summary")).to_contain_text("1.2 v_d = 108 m/s")
    expect(page.locator("#checks-notes")).to_contain_text("below 1.2 × v_d")  # the sweep stops at 100 m/s
    expect(check_cells(page, "car_body_acceleration").nth(7)).to_have_text("not applicable")
    page.locator("#checks").screenshot(path=str(artifacts / "dashboard-checks.png"))

    # a deck acceleration limit below the value: FAIL
    failing = dict(case, name="checks: deck acceleration limit below the value",
                   checks=dict(CHECKS, deck_acceleration_limit=round(deck["value"] / 2, 3)))
    job_fail = run_from_page(page, failing)
    checks_fail = service.results(job_fail)["checks"]
    assert next(it for it in checks_fail["items"] if it["id"] == "deck_acceleration")["status"] == "fail"
    expect(check_cells(page, "deck_acceleration").nth(7).locator(".badge.fail")).to_have_text("FAIL")
    assert_table_is(page, checks_fail)
    expect(page.locator("#checks-summary")).to_contain_text("1 failing")

    # no checks in the case: no panel
    plain_case = {k: v for k, v in case.items() if k != "checks"}
    plain_case["name"] = "no checks"
    run_from_page(page, plain_case)
    page.wait_for_function("() => document.querySelector('#plots .js-plotly-plot')")
    expect(page.locator("#checks")).to_be_hidden()
    expect(page.locator("#checks-table tr")).to_have_count(0)
    assert_clean(page)


def envelope_of(doc: dict, trains: list[str]) -> dict:
    """``doc`` dressed as an envelope over ``trains`` (solver/envelope.py): per_train, governing_train."""
    env = copy.deepcopy(doc)
    n = len(env["speeds"])
    env["per_train"] = {t: copy.deepcopy(doc) for t in trains}
    env["envelope"] = {"trains": trains, "rule": "test"}
    env["resonance"] = [dict(r, train=t) for t in trains for r in doc["resonance"]]  # as envelope_document
    for mon in env["monitors"].values():
        for q in ("displacement", "acceleration", "moment"):
            block = mon.get(q)
            if block:
                block["governing_train"] = {s: [trains[i % len(trains)] for i in range(n)]
                                            for s in ("max", "min", "max_abs", "filtered_max_abs", "dmf", "dmf_min")
                                            if s in block}
    for it in env["checks"]["items"]:
        if it["speed"] is not None:
            it["train"] = trains[env["speeds"].index(it["speed"]) % len(trains)]
    return env


def test_envelope_hover_and_checks_name_the_governing_train(service, page):
    case = case_dict("lou2007-verification")
    case["name"] = "checks: an envelope played to the page"
    case["checks"] = CHECKS
    job = submit_job(service, case, speeds=SPEEDS)
    assert job["status"] == "succeeded", job
    trains = ["HSLM-A1", "HSLM-A<b>7</b>"]  # a name with markup stays text in the hover
    env = envelope_of(service.results(job["id"]), trains)
    page.route(re.compile(rf"/v1/jobs/{job['id']}/results(\?.*)?$"),
               lambda route: route.fulfill(status=200, content_type="application/json", body=json.dumps(env)))
    page.goto(f"{service.url}/")
    row = page.locator(f'#jobs li[data-job-id="{job["id"]}"]')
    row.click()
    page.wait_for_function(f"() => document.querySelector('{DMF}')?.data?.[0]?.x?.length === 4")
    texts = page.eval_on_selector(DMF, "gd => gd.data[0].text")
    assert texts == [f"<br>governing train: {t.replace('<', '&lt;').replace('>', '&gt;')}"
                     for t in env["monitors"]["bridge_mid"]["displacement"]["governing_train"]["dmf"]]
    hover_point(page, DMF, 96, 2)  # below the checks panel: scrolled to
    hover = page.locator(f"{DMF} .hoverlayer")
    expect(hover).to_contain_text("v = 96 m/s (346 km/h)")
    expect(hover).to_contain_text("governing train: HSLM-A1")  # 96 m/s is the third speed: trains[0]
    peak = '[data-figure="bridge_mid-acceleration-peak"] .js-plotly-plot'
    assert page.eval_on_selector(peak, "gd => gd.data[0].text.length") == 4
    assert_table_is(page, env["checks"])
    expect(page.locator("#checks-table")).to_contain_text("HSLM-A<b>7</b>")
    # the resonance speeds, a row per train (its name as text)
    heads = page.eval_on_selector_all("#resonance th", "ths => ths.map(th => th.textContent)")
    assert [h for h in heads if h.startswith("v [m/s]")] == [f"v [m/s] ({t})" for t in trains]
    marks = page.eval_on_selector(DMF, "gd => gd.layout.annotations.map(a => a.text)")
    assert marks == ["n=1 (HSLM-A1)", "n=1 (HSLM-A&lt;b&gt;7&lt;/b&gt;)"]  # v1 = d·f1 = 95.8 m/s, within 88–100
    assert page.locator(".main b").count() == 0
    assert_clean(page)


def test_convergence_panel_shows_changes_against_tolerances_and_flags_the_exceeded(service, page):
    """A job whose case asks for a convergence check (run by the service: the sweep, then the governing speed
    at Δt/2 and l/2); its results as the service gives them with one change raised above its tolerance, played
    to the page: a row per reported peak with its speed and changes, the raised one flagged."""
    case = case_dict("lou2007-verification")
    case["name"] = "convergence: verification case"
    case["analysis"]["convergence_check"] = True
    job = submit_job(service, case, speeds={"start": 90.0, "stop": 96.0, "step": 3.0})
    assert job["status"] == "succeeded", job
    doc = service.results(job["id"])
    assert doc["convergence"]["passed"]
    raised = copy.deepcopy(doc)
    item = raised["convergence"]["items"][0]
    item["change_l_half"], item["exceeded"] = 2.5 * item["tolerance"], True
    page.route(re.compile(rf"/v1/jobs/{job['id']}/results(\?.*)?$"),
               lambda route: route.fulfill(status=200, content_type="application/json", body=json.dumps(raised)))
    page.goto(f"{service.url}/")
    page.wait_for_function("() => document.querySelectorAll('#example option').length > 5")
    page.select_option("#f-analysis-convergence_check", "true")  # the form asks for it, the JSON says so
    assert json.loads(page.input_value("#case-json"))["analysis"]["convergence_check"] is True
    page.select_option("#f-analysis-convergence_check", "")
    assert "convergence_check" not in json.loads(page.input_value("#case-json"))["analysis"]
    page.locator(f'#jobs li[data-job-id="{job["id"]}"]').click()
    expect(page.locator("#convergence")).to_be_visible()
    rows = page.locator("#convergence-table tr[data-group]")
    expect(rows).to_have_count(len(doc["convergence"]["items"]))
    expect(page.locator("#convergence-summary")).to_contain_text("1 beyond the tolerance")
    expect(page.locator("#convergence-summary")).to_contain_text("governing speeds 96 m/s (345.6 km/h)")
    first = rows.nth(0).locator("td")
    expect(first.nth(0)).to_contain_text(f"{item['monitor']} · {item['quantity']} {item['stat']}")
    expect(first.nth(3)).to_have_text(f"{js_fmt(100 * item['change_l_half'])} %")
    assert "exceeded" in first.nth(3).get_attribute("class")
    expect(first.nth(5).locator(".badge.fail")).to_have_text("EXCEEDED")
    for k, it in enumerate(doc["convergence"]["items"][1:], start=1):
        cells = rows.nth(k).locator("td")
        assert float(cells.nth(2).get_attribute("data-value")) == it["change_dt_half"]
        expect(cells.nth(5).locator(".badge.pass")).to_have_text("within")
    expect(page.locator('[data-check="wheel_unloading"]')).to_have_count(0)  # the case has no checks
    expect(page.locator('[data-figure="running-safety-peak"] .js-plotly-plot')).to_have_count(1)
    assert_clean(page)
