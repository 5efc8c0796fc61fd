"""A train given by its axles, uploaded as CSV in the dashboard's case form (real Chromium, real service): an
error names its line and changes nothing; a good file becomes the case's train (the vehicle left out), and the
job's stored case carries those axles."""

from __future__ import annotations

import json

from playwright.sync_api import expect

from .test_browser import assert_clean, fill_speeds, selected_job

#: The AVE's first two cars (examples/cases/ave-20m-simple-span.json): x [m] behind the first axle, load [N].
AXLES = [(0.0, 172100.0), (3.0, 172100.0), (14.0, 170700.0), (17.0, 170700.0),
         (20.28, 131600.0), (23.28, 131600.0), (38.98, 161900.0), (41.98, 161900.0)]


def csv_file(name: str, text: str) -> dict:
    return {"name": name, "mimeType": "text/csv", "buffer": text.encode()}


def test_a_csv_of_axles_becomes_the_train_of_the_job(service, page):
    page.goto(f"{service.url}/")
    expect(page.locator("#example")).to_have_value("lou2007-verification")
    before = json.loads(page.input_value("#case-json"))

    page.set_input_files("#axles-csv", files=[csv_file("bad.csv", "x,load\n0,172100\n3,heavy\n\n5;1;2\n")])
    expect(page.locator("#errors")).to_contain_text("bad.csv is not a train of axles: 2 problems")
    expect(page.locator("#errors")).to_contain_text("line 3: load 'heavy' is not a number")
    expect(page.locator("#errors")).to_contain_text("line 5: 3 fields, expected 2: x [m] and load [N]")
    assert json.loads(page.input_value("#case-json")) == before

    rows = "\n".join(f"{x};{load}" for x, load in AXLES)  # a spreadsheet's export: semicolons, a header
    page.set_input_files("#axles-csv", files=[csv_file("ave-front.csv", f"x [m];load [N]\n{rows}\n")])
    expect(page.locator("#source-note")).to_have_text(
        "ave-front.csv: 8 axles loaded as the train (the case's vehicle left out: the axles carry their own loads).")
    expect(page.locator("#errors")).to_be_hidden()
    axles = [{"x": x, "load": load} for x, load in AXLES]
    case = json.loads(page.input_value("#case-json"))
    assert case["train"] == {"name": "ave-front", "axles": axles} and "vehicle" not in case
    expect(page.locator("#form-fields")).to_contain_text("8 axles by position and load")

    fill_speeds(page, "80", "80", "1")
    page.click("#submit")
    job = service.wait_job(selected_job(page), timeout=60)
    assert job["status"] == "succeeded", job
    stored = service.client.get(f"/v1/cases/{job['case_id']}").json()["case"]
    assert stored["trains"] == [{"name": "ave-front", "axles": axles}]
    assert service.results(job["id"])["train"]["n_axles"] == 8
    assert_clean(page)
