"""The page takes from the server what the server defines, and says so when it cannot start, in a real
headless Chromium against the real service.

* The figures it offers are the API's (``GET /v1/jobs/{id}/plots``, in that order), the load models its
  form offers are the solver's train library (``GET /dashboard/config.json``).
* Speeds are shown in km/h beside m/s: the form's speed fields, the job's speed range, the resonance
  table, the km/h axis along the top of every plot against speed, the time history's speeds.
* A PNG or SVG downloaded from a plot carries the units on screen (mm, kN·m; the km/h axis).
* plotly.js's style rules land in the page's own stylesheet (no inline style, nothing cut from its bundle).
* A module that does not load (missing, or a syntax error) is shown in the page, never a blank page.
"""

from __future__ import annotations

import json
import re
import xml.etree.ElementTree as ET

import pytest
from conftest import case_dict
from playwright.sync_api import expect

from .support import submit_job
from .test_browser import assert_clean, plot_data

SPEEDS = {"start": 90.0, "stop": 100.0, "step": 2.0}
MOMENT = '[data-figure="bridge_mid-moment-peak"]'


@pytest.fixture(scope="module")
def job(service):
    done = submit_job(service, case_dict("lou2007-verification"), SPEEDS)
    assert done["status"] == "succeeded", done
    return done


def open_job(page, service, job_id: str) -> None:
    page.goto(f"{service.url}/")
    page.locator(f'#jobs li[data-job-id="{job_id}"]').click()
    page.wait_for_function(f"() => document.querySelector('{MOMENT} .js-plotly-plot')?.data?.[0]?.x?.length === 6")


def svg_texts(path) -> str:
    return " ".join(t.text or "" for t in ET.parse(path).getroot().iter())


def test_the_figures_and_trains_offered_are_the_servers(service, job, page):
    open_job(page, service, job["id"])
    served = [p["name"] for p in service.client.get(f"/v1/jobs/{job['id']}/plots").json()["data"]]
    offered = page.eval_on_selector_all("#plots [data-figure]", "cards => cards.map(c => c.dataset.figure)")
    assert offered == served and len(served) == 7 and served[-1] == "running-safety-peak"

    config = service.client.get("/dashboard/config.json").json()
    models = page.eval_on_selector_all("#f-vehicle-model option", "os => os.map(o => [o.value, o.textContent])")
    assert models == [[m["name"], m["label"]] for m in config["vehicle_models"]]
    trains = [t["name"] for t in config["trains"]]
    case = json.loads(page.input_value("#case-json"))
    case["train"] = {"library": "HSLM-A10"}
    page.click("#json-view summary")
    page.fill("#case-json", json.dumps(case))
    expect(page.locator("#f-train-library")).to_have_value("HSLM-A10")
    options = page.eval_on_selector_all("#f-train-library option", "os => os.map(o => o.value)")
    assert options == trains and "HSLM-A1" in options and "lou2007-table1" in options

    # a list of trains, as the API gives a case back: one is edited in the form, several in the JSON
    del case["train"]
    case["trains"] = [{"library": "HSLM-A3"}]
    page.fill("#case-json", json.dumps(case))
    expect(page.locator("#f-trains-0-library")).to_have_value("HSLM-A3")
    page.select_option("#f-trains-0-library", "HSLM-A4")
    assert json.loads(page.input_value("#case-json"))["trains"] == [{"library": "HSLM-A4"}]
    case["trains"] = [{"library": "HSLM-A3"}, {"library": "HSLM-A5"}]
    page.fill("#case-json", json.dumps(case))
    expect(page.locator("#form-fields fieldset").nth(1)).to_contain_text("2 trains")
    assert_clean(page)


def test_speeds_are_shown_in_kmh_beside_ms(service, job, page):
    open_job(page, service, job["id"])
    expect(page.locator("#boot")).to_be_hidden()  # started
    expect(page.locator("#r-meta")).to_contain_text("6 speeds, 90–100 m/s (324–360 km/h)")
    rows = page.eval_on_selector_all("#resonance tr", "trs => trs.map(r => [...r.children].map(c => c.textContent))")
    ms = next(r for r in rows if r[0] == "v [m/s]")
    kmh = next(r for r in rows if r[0] == "v [km/h]")
    for v, k in zip(ms[1:], kmh[1:]):
        assert float(k) == pytest.approx(float(v) * 3.6, rel=2e-3)
    # the resonance speeds are the server's (the results' resonance: v_n = d·f1/n), not the page's own
    [served] = service.results(job["id"])["resonance"]
    assert [float(v) for v in ms[1:]] == pytest.approx(served["bridges"][0]["speeds"][:8], rel=1e-3)
    expect(page.locator("#resonance-note")).to_contain_text(served["how"])

    # every plot against speed: m/s along the bottom, km/h along the top, the same speeds
    for card in page.locator("#plots [data-figure]").all():
        plot = card.locator(".js-plotly-plot")
        top = plot.evaluate("gd => ({title: gd._fullLayout.xaxis2.title.text, range: gd._fullLayout.xaxis2.range, "
                            "bottom: gd._fullLayout.xaxis.range, vals: gd._fullLayout.xaxis2.tickvals, "
                            "text: gd._fullLayout.xaxis2.ticktext, y: gd._fullLayout.yaxis.title.text, "
                            "x: gd._fullLayout.xaxis.title.text})")
        assert top["x"] == "train speed v [m/s]" and top["title"] == "train speed v [km/h]"
        assert top["range"] == top["bottom"]
        assert len(top["text"]) >= 3
        assert all(float(t) == pytest.approx(v * 3.6) for v, t in zip(top["vals"], top["text"]))
        assert re.search(r"\[(mm|m/s²|kN·m|kN|–)\]$", top["y"]), top["y"]  # a unit on every axis
        shown = plot.locator(".x2tick text").all_text_contents()
        assert shown and all(324 <= float(t) <= 360 for t in shown)

    # the form's speed fields, the time history's speeds
    expect(page.locator(".field:has(#f-analysis-speeds-stop) .kmh")).to_have_text(
        f"= {float(page.input_value('#f-analysis-speeds-stop')) * 3.6:g} km/h")
    page.fill("#f-analysis-speeds-start", "25")
    expect(page.locator(".field:has(#f-analysis-speeds-start) .kmh")).to_have_text("= 90 km/h")
    page.click("#tab-history")
    expect(page.locator('#history-speed option[value="96"]')).to_have_text("96 m/s (345.6 km/h)")
    assert_clean(page)


def test_downloaded_plots_carry_the_units_on_screen(service, job, page):
    open_job(page, service, job["id"])
    card = page.locator(MOMENT)
    axis = card.locator(".js-plotly-plot").evaluate("gd => gd._fullLayout.yaxis.title.text")
    assert axis == "bending moment [kN·m]"
    with page.expect_download() as download:
        card.get_by_role("button", name="SVG").click()
    texts = svg_texts(download.value.path())
    assert axis in texts and "train speed v [m/s]" in texts and "train speed v [km/h]" in texts
    (trace, *_) = plot_data(page, f"{MOMENT} .js-plotly-plot")
    results = service.results(job["id"])
    assert trace["y"] == [v * 1e-3 for v in results["monitors"]["bridge_mid"]["moment"]["max"]]  # kN·m on screen too

    # the compare view's download: the same
    page.locator(f'#jobs li[data-job-id="{job["id"]}"]').get_by_label("compare this job").check()
    page.select_option("#compare-quantity", "displacement:max")
    page.wait_for_function("() => document.getElementById('compare-plot').layout?.yaxis.title.text.includes('[mm]')")
    with page.expect_download() as download:
        page.click("#compare-svg")
    texts = svg_texts(download.value.path())
    assert "maximum vertical displacement [mm]" in texts and "train speed v [km/h]" in texts
    assert_clean(page)


def test_plotly_styles_land_in_the_pages_own_stylesheet(service, job, page):
    open_job(page, service, job["id"])
    rules = page.evaluate("() => [...document.getElementById('plotly.js-style-global').sheet.cssRules]"
                          ".map(r => r.selectorText)")
    assert len(rules) > 30 and any(".js-plotly-plot .plotly .modebar" in r for r in rules)
    assert page.evaluate("() => document.querySelectorAll('style').length") == 0
    card = page.locator(MOMENT)
    card.hover()
    assert card.locator(".modebar").evaluate("m => getComputedStyle(m).position") == "absolute"
    assert_clean(page)


@pytest.mark.parametrize("module, body, shown", [
    ("format.js", None, "/static/js/format.js (HTTP 404)"),
    ("studies.js", "export const study = ;", "SyntaxError"),
])
def test_a_module_that_does_not_load_is_shown(service, page, module, body, shown):
    page.route(f"**/static/js/{module}", lambda route: route.fulfill(
        status=404 if body is None else 200, content_type="text/javascript", body=body or "not found"))
    page.goto(f"{service.url}/")
    boot = page.locator("#boot")
    expect(boot).to_have_class(re.compile(r"\bfailed\b"))
    expect(boot).to_be_visible()
    expect(boot).to_contain_text("The dashboard did not start.")
    expect(boot).to_contain_text(shown)
    page.wait_for_timeout(500)
    expect(boot).to_be_visible()  # and it stays
