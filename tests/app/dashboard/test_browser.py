"""The dashboard in a real headless Chromium against the real service (API, Celery worker, Redis, SQLite).

What an engineer does, start to end: load the page, submit the verification case on a short speed
range from the form, watch the progress reach 100 %, read the DMF plot (one point per speed, the API's
numbers), watch a second job fill its plots in while it runs, overlay the two, look at a time history,
download results and plots, get a validation error shown at its field, cancel a job.  All along, no
request leaves 127.0.0.1 and the page's Content-Security-Policy is never violated.
"""

from __future__ import annotations

import json
import re
import time

from conftest import case_dict
from playwright.sync_api import expect

from .support import TOKEN, foreign_requests, hover_point

DMF = '[data-figure="bridge_mid-displacement-dmf"] .js-plotly-plot'
ESCAPE_ME = 'half vehicles <b>bold</b> & <img src=x id=injected>'


#: The traces of a plotly plot but the empty one that carries its km/h axis (on ``x2``).
TRACES = "(gd => (gd && gd.data || []).filter(t => t.xaxis !== 'x2'))"


def plot_data(page, selector: str) -> list[dict]:
    """plotly's traces of the plot at ``selector``: [{name, x, y}]."""
    return page.eval_on_selector(selector, f"gd => {TRACES}(gd).map(t => ({{name: t.name, x: t.x, y: t.y}}))")


def wait_for_traces(page, selector: str, n: int) -> None:
    page.wait_for_function(f"() => {TRACES}(document.querySelector({json.dumps(selector)})).length === {n}")


def assert_clean(page) -> None:
    """Nothing left this machine; no script error; no CSP violation."""
    assert page.requests, "no request recorded"
    assert foreign_requests(page.requests) == []
    assert page.errors == []
    csp = [text for kind, text in page.console if "Content Security Policy" in text or "Refused to" in text]
    assert csp == []


def fill_speeds(page, start: str, stop: str, step: str) -> None:
    page.fill("#f-analysis-speeds-start", start)
    page.fill("#f-analysis-speeds-stop", stop)
    page.fill("#f-analysis-speeds-step", step)


def selected_job(page) -> str:
    page.wait_for_function("() => window.ttbiDashboard.state.selected")
    return page.evaluate("() => window.ttbiDashboard.state.selected")


def test_engineer_submits_watches_compares_and_downloads(service, page, artifacts, tmp_path):
    page.goto(f"{service.url}/")
    # the shipped examples are offered; the verification case is loaded into the form and the JSON
    page.wait_for_function("() => document.querySelectorAll('#example option').length > 5")
    expect(page.locator("#example")).to_have_value("lou2007-verification")
    expect(page.locator("#f-bridges-0-spans")).to_have_value("32")

    # form -> JSON
    fill_speeds(page, "90", "100", "2")
    case = json.loads(page.input_value("#case-json"))
    assert case["analysis"]["speeds"] == {"start": 90, "stop": 100, "step": 2}
    assert case["bridges"] == case_dict("lou2007-verification")["bridges"]

    # submit; the job's progress reaches 100 % in the results view and in the job list
    page.click("#submit")
    job_a = selected_job(page)
    expect(page.locator("#r-progress-text")).to_have_text("6 / 6 speeds (100 %)", timeout=60_000)
    assert page.eval_on_selector("#r-progress", "p => p.value / p.max") == 1
    row_a = page.locator(f'#jobs li[data-job-id="{job_a}"]')
    expect(row_a.locator(".status")).to_have_text("succeeded")
    assert row_a.locator("progress").evaluate("p => p.value / p.max") == 1

    # the DMF plot: one point per speed, the API's numbers; resonance speeds and frequencies shown
    page.wait_for_function(f"() => document.querySelector('{DMF}')?.data?.[0]?.x?.length === 6")
    results = service.results(job_a)
    (trace, *_) = plot_data(page, DMF)
    assert trace["x"] == results["speeds"] == [90.0, 92.0, 94.0, 96.0, 98.0, 100.0]
    assert trace["y"] == results["monitors"]["bridge_mid"]["displacement"]["dmf"]
    f1 = results["bridge_modes"][0]["frequency_hz"][0]
    expect(page.locator("#modes")).to_contain_text(f"{f1:.4g}")
    expect(page.locator("#resonance td.in-range").first).to_have_text(f"{23.5 * f1:.4g}")  # d·f1, d = 8.75 + 8.75 + 6
    for name in ("bridge_mid-acceleration-peak", "bridge_mid-moment-dmf", "bridge_mid-moment-peak",
                 "contact-force-peak"):
        assert len(plot_data(page, f'[data-figure="{name}"] .js-plotly-plot')[0]["x"]) == 6
    # hover shows the value
    hover_point(page, DMF, 96, 3)
    hover = page.locator(f"{DMF} .hoverlayer")
    expect(hover).to_contain_text("v = 96 m/s (346 km/h)")
    expect(hover).to_contain_text(f"DMF = {trace['y'][3]:.5g}")
    # no mode-bar button sends the chart anywhere (plotly.js offers a "share" upload to its cloud)
    titles = page.eval_on_selector_all(".modebar-btn", "bs => bs.map(b => b.getAttribute('data-title'))")
    assert titles and not [t for t in titles if "hare" in t or "loud" in t or "Chart Studio" in t]
    assert page.eval_on_selector(DMF, "gd => gd._context.plotlyServerURL") == ""
    page.locator(".main").screenshot(path=str(artifacts / "dashboard-results.png"))
    page.screenshot(path=str(artifacts / "dashboard.png"))

    # downloads: results JSON and CSV, PNG and SVG of a plot
    with page.expect_download() as download:
        page.click("#dl-json")
    assert json.loads(open(download.value.path()).read())["speeds"] == results["speeds"]
    with page.expect_download() as download:
        page.click("#dl-csv")
    assert open(download.value.path()).read().splitlines()[0].startswith("speed [m/s]")
    card = page.locator('[data-figure="bridge_mid-displacement-dmf"]')
    with page.expect_download() as download:
        card.get_by_role("button", name="PNG").click()
    assert open(download.value.path(), "rb").read(8) == b"\x89PNG\r\n\x1a\n"
    with page.expect_download() as download:
        card.get_by_role("button", name="SVG").click()
    assert b"<svg" in open(download.value.path(), "rb").read()

    # a second job (half vehicles, more time steps so that it takes a few seconds) fills its plot in while it runs
    page.select_option("#f-vehicle-model", "half")
    page.fill("#f-name", ESCAPE_ME)
    page.fill("#f-analysis-time_steps", "60000")
    page.click("#submit")
    page.wait_for_function(f"() => window.ttbiDashboard.state.selected !== '{job_a}'")
    job_b = selected_job(page)
    seen, deadline = set(), time.monotonic() + 90
    while time.monotonic() < deadline:
        n = page.evaluate(f"() => document.querySelector('{DMF}')?.data?.[0]?.x?.length ?? 0")
        seen.add(n)
        if n == 6:
            break
        page.wait_for_timeout(100)
    assert 6 in seen and seen & {1, 2, 3, 4, 5}, f"points seen while the job ran: {sorted(seen)}"
    expect(page.locator("#r-progress-text")).to_have_text("6 / 6 speeds (100 %)", timeout=30_000)

    # the case name is shown as text, never as HTML
    expect(page.locator(f'#jobs li[data-job-id="{job_b}"] .job-title')).to_have_text(ESCAPE_ME)
    expect(page.locator("#r-name")).to_have_text(ESCAPE_ME)
    assert page.locator("#injected").count() == 0 and page.locator("#jobs b, .main b").count() == 0

    # compare: both jobs on one plot, the legend naming each case
    row_a.get_by_label("compare this job").check()
    page.locator(f'#jobs li[data-job-id="{job_b}"]').get_by_label("compare this job").check()
    expect(page.locator("#view-compare")).to_be_visible()
    wait_for_traces(page, "#compare-plot", 2)
    traces = plot_data(page, "#compare-plot")
    assert [len(t["x"]) for t in traces] == [6, 6]
    legend = page.locator("#compare-plot .legendtext").all_text_contents()
    assert legend == [case["name"], ESCAPE_ME]
    assert traces[0]["y"] == results["monitors"]["bridge_mid"]["displacement"]["dmf"]
    assert traces[1]["y"] == service.results(job_b)["monitors"]["bridge_mid"]["displacement"]["dmf"]
    page.select_option("#compare-quantity", "acceleration:max_abs")
    page.wait_for_function("() => document.getElementById('compare-plot').layout.yaxis.title.text.includes('m/s²')")
    page.select_option("#compare-quantity", "displacement:dmf")
    with page.expect_download() as download:
        page.click("#compare-svg")
    svg = open(download.value.path(), "rb").read().decode()
    assert "half vehicles &lt;b&gt;bold&lt;/b&gt;" in svg and "Lou 2007 Sect. 4 verification" in svg
    with page.expect_download() as download:
        page.click("#compare-png")
    assert open(download.value.path(), "rb").read(8) == b"\x89PNG\r\n\x1a\n"
    page.locator(".main").screenshot(path=str(artifacts / "dashboard-compare.png"))

    # the time history at one speed: deck displacement and acceleration, car-body acceleration
    row_a.click()
    page.click("#tab-history")
    page.select_option("#history-speed", "96")
    page.click("#history-run")
    page.wait_for_function("() => document.querySelectorAll('#history-plots .js-plotly-plot').length === 4")
    deck = plot_data(page, '[data-history="deck-displacement"] .js-plotly-plot')
    cars = plot_data(page, '[data-history="car-acceleration"] .js-plotly-plot')
    assert [t["name"].split(" ")[0] for t in deck] == ["bridge_mid"] and len(deck[0]["x"]) == 2001
    assert sorted(t["name"].split(" ")[0] for t in cars) == ["car_first_cg", "car_last_cg"]
    history = service.client.get(f"/v1/jobs/{job_a}/history", params={"speed": 96}).json()
    assert max(deck[0]["y"]) == max(history["monitors"]["bridge_mid"]["displacement"]) * 1e3  # shown in mm
    with page.expect_download() as download:
        page.locator('[data-history="car-acceleration"]').get_by_role("button", name="PNG").click()
    assert open(download.value.path(), "rb").read(8) == b"\x89PNG\r\n\x1a\n"
    page.locator(".main").screenshot(path=str(artifacts / "dashboard-history.png"))
    assert_clean(page)


def test_validation_errors_are_shown_at_their_field(service, page):
    page.goto(f"{service.url}/")
    page.wait_for_function("() => document.querySelectorAll('#example option').length > 5")
    jobs_before = service.client.get("/v1/jobs").json()["count"]
    page.fill("#f-bridges-0-spans", "-32")
    page.fill("#f-analysis-time_steps", "2.5")
    page.click("#submit")
    spans = page.locator(".field:has(#f-bridges-0-spans)")
    expect(spans.locator(".field-error")).to_contain_text("greater than 0")
    expect(spans).to_have_class(re.compile(r"\binvalid\b"))
    expect(page.locator(".field:has(#f-analysis-time_steps) .field-error")).to_be_visible()
    expect(page.locator("#errors")).to_contain_text("$.case.bridges[0].spans[0]")  # the API's path
    assert service.client.get("/v1/jobs").json()["count"] == jobs_before  # nothing stored or queued

    # a problem away from the form's fields is listed with its path, for the JSON view
    case = json.loads(page.input_value("#case-json"))
    case["bridges"][0]["spans"] = [32.0]
    case["analysis"]["time_steps"] = 2000
    case["monitors"][0]["x"] = 99.0
    page.click("#json-view summary")
    page.fill("#case-json", json.dumps(case, indent=2))
    expect(page.locator("#f-bridges-0-spans")).to_have_value("32")  # JSON -> form
    page.click("#submit")
    expect(page.locator("#errors")).to_contain_text("$.case.monitors[0]")
    expect(page.locator(".field.invalid")).to_have_count(0)

    # the form follows the form of the train: a named load model, a consist (edited in the JSON)
    case["train"] = {"library": "HSLM-A3"}
    page.fill("#case-json", json.dumps(case, indent=2))
    expect(page.locator("#f-train-library")).to_have_value("HSLM-A3")
    expect(page.locator("#f-train-Ld")).to_have_count(0)
    case["train"] = {"vehicles": [{**case["vehicle"], "Ld": 6.0, "count": 3}, case["vehicle"]]}
    page.fill("#case-json", json.dumps(case, indent=2))
    expect(page.locator("#form-fields fieldset").nth(1)).to_contain_text("4 vehicles in running order")

    # JSON that does not parse is shown at the JSON view, and nothing is sent
    page.fill("#case-json", "{ not json")
    expect(page.locator("#json-error")).to_contain_text("Not valid JSON")
    page.click("#submit")
    assert service.client.get("/v1/jobs").json()["count"] == jobs_before
    assert_clean(page)


def test_upload_a_case_and_cancel_its_job(service, page, tmp_path):
    page.goto(f"{service.url}/")
    page.wait_for_function("() => document.querySelectorAll('#example option').length > 5")
    case = case_dict("lou2007-verification")
    case["name"] = "uploaded: 101 speeds, fine steps"
    case["analysis"]["time_steps"] = 60000
    page.set_input_files("#upload", files=[{"name": "mine.json", "mimeType": "application/json",
                                            "buffer": json.dumps(case).encode()}])
    expect(page.locator("#f-name")).to_have_value(case["name"])
    expect(page.locator("#source-note")).to_contain_text("mine.json")
    page.click("#submit")
    job = selected_job(page)
    row = page.locator(f'#jobs li[data-job-id="{job}"]')
    expect(row.locator(".status")).to_have_text("running", timeout=30_000)
    row.get_by_role("button", name="Cancel").click()
    expect(row.locator(".status")).to_have_text("cancelled", timeout=30_000)
    expect(row.get_by_role("button", name="Cancel")).to_be_hidden()
    assert service.job(job)["status"] == "cancelled"
    assert_clean(page)


def test_token_is_asked_for_kept_for_the_session_and_sent(locked_service, page):
    page.goto(f"{locked_service.url}/")
    dialog = page.locator("#token-dialog")
    expect(dialog).to_be_visible()
    page.fill("#token-input", "not-the-right-token-at-all")
    page.click("#token-ok")
    expect(page.locator("#token-error")).to_contain_text("not accepted")
    page.fill("#token-input", TOKEN)
    page.click("#token-ok")
    expect(dialog).to_be_hidden()
    page.wait_for_function("() => document.querySelectorAll('#example option').length > 5")
    assert page.evaluate("() => sessionStorage.getItem('ttbi.token')") == TOKEN
    sent = []
    page.on("request", lambda r: sent.append((r.url, r.headers.get("authorization"))))
    page.reload()
    page.wait_for_function("() => document.querySelectorAll('#example option').length > 5")
    expect(dialog).to_be_hidden()
    api_calls = [(url, auth) for url, auth in sent if "/v1/" in url]
    assert api_calls and all(auth == f"Bearer {TOKEN}" for _, auth in api_calls)
    assert_clean(page)
