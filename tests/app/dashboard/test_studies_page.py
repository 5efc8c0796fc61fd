"""The Studies view in a real headless Chromium against the real service: the example studies are offered,
a study (the verification case, three damping ratios, three speeds) is submitted from the page, its variant
jobs are shown, and the overlay has one trace per variant named by its label, with the API's numbers."""

from __future__ import annotations

import json

from conftest import case_dict
from playwright.sync_api import expect

from .test_browser import assert_clean, plot_data, wait_for_traces

LABELS = ["ζ = 0", "ζ = 0.02", "ζ = 0.04"]
STUDY = {"name": "verification <b>damping</b>", "base": case_dict("lou2007-verification"),
         "speeds": {"start": 90.0, "stop": 92.0, "step": 1.0},
         "variations": [{"label": label, "set": {"bridges[0].damping_ratio": z}}
                        for label, z in zip(LABELS, (0.0, 0.02, 0.04))]}


def test_studies_view_submits_a_study_and_overlays_its_variants(service, page, artifacts):
    page.goto(f"{service.url}/")
    page.click("#tab-studies")
    expect(page.locator("#view-studies")).to_be_visible()
    page.wait_for_function("() => document.querySelectorAll('#study-example option').length === 4")
    page.select_option("#study-example", "lou2007-ex3-damping")
    shown = json.loads(page.input_value("#study-json"))
    assert [v["label"] for v in shown["variations"]] == LABELS and shown["base_example"] == "lou2007-ex1-full"

    # a bad variant is refused with its path, and nothing runs
    bad = {**STUDY, "variations": [{"label": "bad", "set": {"bridges[0].damping_ratio": -1}}]}
    page.fill("#study-json", json.dumps(bad))
    page.click("#study-submit")
    expect(page.locator("#study-errors")).to_contain_text("$.variations[0].case.bridges[0].damping_ratio")

    # the small study runs: three variant jobs, then one trace per variant
    page.fill("#study-json", json.dumps(STUDY))
    page.click("#study-submit")
    page.wait_for_function("() => window.ttbiDashboard.study.id")
    study_id = page.evaluate("() => window.ttbiDashboard.study.id")
    expect(page.locator("#s-status")).to_have_text("succeeded", timeout=90_000)
    expect(page.locator("#study-variants li")).to_have_count(3)
    expect(page.locator("#study-variants .status")).to_have_text(["succeeded"] * 3)
    expect(page.locator("#s-name")).to_have_text(STUDY["name"])  # as text, never HTML
    assert page.locator("#view-studies b").count() == 0
    expect(page.locator(f'#study-pick option[value="{study_id}"]')).to_contain_text("succeeded")
    wait_for_traces(page, "#study-plot", 3)
    expect(page.locator("#study-figure")).to_have_value("bridge_mid-displacement-dmf")
    comparison = service.client.get(f"/v1/studies/{study_id}/comparison").json()
    traces = plot_data(page, "#study-plot")
    assert [t["name"] for t in traces] == LABELS
    for trace, variant in zip(traces, comparison["variants"]):
        assert trace["x"] == variant["results"]["speeds"] == [90.0, 91.0, 92.0]
        assert trace["y"] == variant["results"]["monitors"]["bridge_mid"]["displacement"]["dmf"]
    expect(page.locator("#study-plot .legend .traces")).to_have_count(3)
    page.locator("#view-studies").screenshot(path=str(artifacts / "dashboard-studies.png"))

    # another overlay, and the server's SVG of it
    page.select_option("#study-figure", "bridge_mid-acceleration-max_abs")
    page.wait_for_function("() => document.querySelector('#study-plot').data[0].y[0] === "
                           f"{comparison['variants'][0]['results']['monitors']['bridge_mid']['acceleration']['max_abs'][0]!r}")
    with page.expect_download() as download:
        page.click("#study-svg")
    svg = open(download.value.path(), encoding="utf-8").read()
    assert "<svg" in svg and all(label in svg for label in LABELS)
    assert "train speed v [km/h]" in svg and "[m/s²]" in svg  # the units on screen
    assert_clean(page)
