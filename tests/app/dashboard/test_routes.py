"""The dashboard's routes over real HTTP: the page and its files, the example cases, the time history
of one speed and the comparison plot (the service runs as real processes, see conftest)."""

from __future__ import annotations

import math
import re
import xml.etree.ElementTree as ET
from html.parser import HTMLParser

import pytest
from conftest import case_dict

from app import display
from app.dashboard.routes import STATIC
from app.service.figures import PANELS
from solver.case import LIBRARY
from solver.post import plots

from .support import submit_job

SPEEDS = {"start": 90.0, "stop": 100.0, "step": 2.0}


@pytest.fixture(scope="module")
def job(service):
    """A finished job of the verification case (6 speeds)."""
    done = submit_job(service, case_dict("lou2007-verification"), SPEEDS)
    assert done["status"] == "succeeded", done
    return done


class _Tags(HTMLParser):
    def __init__(self):
        super().__init__()
        self.tags: list[tuple[str, dict]] = []

    def handle_starttag(self, tag, attrs):
        self.tags.append((tag, dict(attrs)))


def test_page_allows_only_its_own_origin_and_has_no_inline_code(service):
    r = service.client.get("/")
    assert r.status_code == 200 and r.headers["content-type"].startswith("text/html")
    csp = r.headers["content-security-policy"]
    directives = dict(d.strip().split(" ", 1) for d in csp.split(";"))
    for name in ("default-src", "script-src", "style-src", "img-src", "connect-src", "font-src"):
        assert directives[name] == "'self'", (name, csp)
    assert directives["object-src"] == "'none'" and directives["frame-ancestors"] == "'none'"
    assert "unsafe" not in csp and "http" not in csp
    assert r.headers["x-content-type-options"] == "nosniff"

    parser = _Tags()
    parser.feed(r.text)
    scripts = [attrs for tag, attrs in parser.tags if tag == "script"]
    assert scripts and all(a.get("src", "").startswith("/static/") for a in scripts)
    assert {"src": "/static/js/main.js", "type": "module"} in scripts  # ES modules, loaded as they are
    assert scripts[0]["src"] == "/static/js/boot.js" and "type" not in scripts[0]  # first, and classic
    assert re.search(r"<script[^>]*>\s*[^<\s]", r.text) is None, "inline script"
    assert "<style" not in r.text and not any("style" in attrs for _, attrs in parser.tags)
    assert not any(k.startswith("on") for _, attrs in parser.tags for k in attrs), "inline event handler"
    links = [a["href"] for tag, a in parser.tags if tag == "link"]
    assert all(href.startswith("/static/") for href in links)
    # plotly's own stylesheet ids are taken, so plotly.js injects no inline <style>: its rules go into ours
    assert {"rel": "stylesheet", "id": "plotly.js-style-global", "href": "/static/plotly-rules.css"} in [
        a for tag, a in parser.tags if tag == "link"]
    assert any(tag == "meta" and a.get("name") == "plotly-inline-style" for tag, a in parser.tags)


@pytest.mark.parametrize("name, media", [("js/main.js", "text/javascript"), ("js/boot.js", "text/javascript"),
                                         ("style.css", "text/css"), ("plotly.min.js", "text/javascript"),
                                         ("plotly-rules.css", "text/css"), ("favicon.svg", "image/svg+xml")])
def test_static_files_are_served_by_the_app(service, name, media):
    r = service.client.get(f"/static/{name}")
    assert r.status_code == 200 and r.headers["content-type"].startswith(media)
    assert r.headers["x-content-type-options"] == "nosniff"
    assert "'self'" in r.headers["content-security-policy"]
    if name == "plotly.min.js":
        assert b"plotly.js v" in r.content[:400] and len(r.content) > 1_000_000
    assert service.client.get("/static/../app/main.py").status_code == 404
    assert service.client.get("/static/index.htm").status_code == 404
    assert service.client.get("/static/js/../routes.py").status_code == 404
    assert service.client.get("/static/js/missing.js").status_code == 404


def test_every_module_the_page_imports_is_served():
    """The import graph of static/js, from main.js: every module it names exists (no build step checks it)."""
    folder = STATIC / "js"
    seen, todo = set(), ["main.js"]
    while todo:
        name = todo.pop()
        seen.add(name)
        text = (folder / name).read_text(encoding="utf-8")
        for imported in re.findall(r'^import [^;]*? from "\./([\w-]+\.js)";', text, re.M):
            assert (folder / imported).is_file(), f"{name} imports {imported}, which is not there"
            if imported not in seen:
                todo.append(imported)
    assert seen == {p.name for p in folder.glob("*.js")} - {"boot.js"}, "a module main.js never imports"


def test_plotly_bundle_is_sent_gzipped_and_revalidated(service):
    r = service.client.get("/static/plotly.min.js", headers={"Accept-Encoding": "gzip"})
    assert r.headers["content-encoding"] == "gzip" and int(r.headers["content-length"]) < 2_000_000
    again = service.client.get("/static/plotly.min.js", headers={"If-None-Match": r.headers["etag"]})
    assert again.status_code == 304


def test_examples_are_the_shipped_cases(service):
    r = service.client.get("/v1/examples")
    assert r.status_code == 200
    body = r.json()
    ids = [e["id"] for e in body["data"]]
    assert "lou2007-verification" in ids and body["count"] == len(ids) >= 7
    one = service.client.get("/v1/examples/lou2007-verification").json()
    assert one["case"] == case_dict("lou2007-verification") and one["name"] == one["case"]["name"]
    assert service.client.get("/v1/examples/nope").json()["detail"] == "Example not found"


def test_history_of_one_speed_matches_the_stored_peaks(service, job):
    results = service.results(job["id"])
    r = service.client.get(f"/v1/jobs/{job['id']}/history", params={"speed": 96})
    assert r.status_code == 200, r.text
    h = r.json()
    assert h["job_id"] == job["id"] and h["speed"] == 96.0 and h["schema"] == "ttbi.history/1"
    n = h["samples"]
    assert n == h["time_steps"] + 1 == len(h["time"]) and h["stride"] == 1
    assert h["time"][0] == 0.0 and math.isclose(h["time"][1], h["dt"], rel_tol=1e-6)
    deck = h["monitors"]["bridge_mid"]
    assert deck["on"] == "bridge" and deck["x"] == 16.0 and not deck["added"]
    assert all(len(deck[q]) == n for q in ("displacement", "acceleration", "moment"))
    i = results["speeds"].index(96.0)
    peaks = results["monitors"]["bridge_mid"]
    # the same solve as the worker's: the same peaks
    assert math.isclose(deck["extremes"]["displacement"]["max"], peaks["displacement"]["max"][i], rel_tol=1e-9)
    assert math.isclose(deck["extremes"]["moment"]["min"], peaks["moment"]["min"][i], rel_tol=1e-9)
    assert math.isclose(max(abs(deck["extremes"]["acceleration"]["max"]), abs(deck["extremes"]["acceleration"]["min"])),
                        peaks["acceleration"]["max_abs"][i], rel_tol=1e-9)
    assert math.isclose(max(deck["displacement"]), peaks["displacement"]["max"][i], rel_tol=1e-6)
    # the case monitors no car body: the leading and trailing ones are added for the history
    cars = {k: v for k, v in h["monitors"].items() if v["on"] == "vehicle"}
    assert set(cars) == {"car_first_cg", "car_last_cg"} and all(c["added"] for c in cars.values())
    assert all(len(c["acceleration"]) == n and "moment" not in c for c in cars.values())
    assert math.isclose(h["contact"]["extremes"]["min"], results["contact"]["min_force"][i], rel_tol=1e-9)
    assert h["units"]["displacement"] == "m" and h["units"]["acceleration"] == "m/s^2"


def test_history_is_thinned_to_max_points(service, job):
    h = service.client.get(f"/v1/jobs/{job['id']}/history", params={"speed": 90, "max_points": 500}).json()
    assert h["stride"] == 5 and h["samples"] == len(h["time"]) == 401 <= 500
    assert len(h["monitors"]["bridge_mid"]["displacement"]) == 401


def test_history_refuses_unknown_jobs_and_speeds(service, job):
    r = service.client.get("/v1/jobs/0123456789abcdef0123456789abcdef/history", params={"speed": 96})
    assert r.status_code == 404 and r.json()["detail"] == "Job not found"
    r = service.client.get(f"/v1/jobs/{job['id']}/history", params={"speed": 97})
    assert r.status_code == 422
    error = r.json()["errors"][0]
    assert error["path"] == "$.query.speed" and "97 m/s is not a speed of this job (90, 92, 94" in error["msg"]
    r = service.client.get(f"/v1/jobs/{job['id']}/history", params={"speed": "fast"})
    assert r.status_code == 422 and r.json()["errors"][0]["path"] == "$.query.speed"
    assert service.client.get(f"/v1/jobs/{job['id']}/history").status_code == 422


@pytest.mark.parametrize("panel", ["deck-displacement", "deck-acceleration", "car-acceleration", "contact"])
def test_history_panels_are_drawn_by_the_server(service, job, panel):
    svg = service.client.get(f"/v1/jobs/{job['id']}/history/{panel}.svg", params={"speed": 96})
    assert svg.status_code == 200 and svg.headers["content-type"] == "image/svg+xml"
    texts = "".join(t.text or "" for t in ET.fromstring(svg.content).iter())
    assert "time t [s]" in texts and "at v = 96 m/s (345.6 km/h)" in texts
    assert ("car_first_cg" in texts) == (panel == "car-acceleration")
    png = service.client.get(f"/v1/jobs/{job['id']}/history/{panel}.png", params={"speed": 96})
    assert png.status_code == 200 and png.content.startswith(b"\x89PNG\r\n\x1a\n")


def test_history_panels_refuse_unknown_panels_and_speeds(service, job):
    r = service.client.get(f"/v1/jobs/{job['id']}/history/rail-moment.png", params={"speed": 96})
    assert r.status_code == 404 and "deck-displacement" in r.json()["detail"]
    assert service.client.get(f"/v1/jobs/{job['id']}/history/contact.gif", params={"speed": 96}).status_code == 422
    assert service.client.get(f"/v1/jobs/{job['id']}/history/contact.png", params={"speed": 95}).status_code == 422


def test_compare_plot_names_each_case(service, job):
    other_case = case_dict("lou2007-verification")
    other_case["name"] = "verification, half vehicles"
    other_case["vehicle"]["model"] = "half"
    other = submit_job(service, other_case, SPEEDS)
    params = {"job": [job["id"], other["id"]], "monitor": "bridge_mid", "quantity": "displacement", "stat": "dmf"}
    svg = service.client.get("/v1/compare/plot.svg", params=params)
    assert svg.status_code == 200 and svg.headers["content-type"] == "image/svg+xml"
    texts = "".join(t.text or "" for t in ET.fromstring(svg.content).iter())
    assert "verification, half vehicles" in texts and "Lou 2007 Sect. 4 verification" in texts
    png = service.client.get("/v1/compare/plot.png", params=params)
    assert png.status_code == 200 and png.content.startswith(b"\x89PNG\r\n\x1a\n")
    shown = svg_texts(service.client.get("/v1/compare/plot.svg",
                                         params={**params, "stat": "max", "units": "display"}).content)
    assert "vertical displacement [mm]" in shown and "train speed v [km/h]" in shown
    r = service.client.get("/v1/compare/plot.svg", params={**params, "monitor": "rail_mid"})
    assert r.status_code == 422 and r.json()["errors"][0]["path"] == "$.query.monitor"
    r = service.client.get("/v1/compare/plot.svg", params={**params, "job": ["0" * 32]})
    assert r.status_code == 404


def svg_texts(content: bytes) -> str:
    return " ".join(t.text or "" for t in ET.fromstring(content).iter())


def numbers_in(texts: str) -> list[float]:
    return [float(t) for t in texts.split() if re.fullmatch(r"-?\d+(\.\d+)?", t)]


def test_dashboard_config_is_the_servers(service):
    """What the page takes from the server: the train library, the units (those of the plots drawn with
    ?units=display), the statistics' words, the time-history panels and the vehicle models."""
    r = service.client.get("/dashboard/config.json")
    assert r.status_code == 200, r.text
    cfg = r.json()
    names = [t["name"] for t in cfg["trains"]]
    assert names == list(LIBRARY) == [f"HSLM-A{i}" for i in range(1, 11)] + ["lou2007-table1"]
    assert cfg["trains"][0]["label"] == "HSLM-A1 (EN 1991-2: 18 coaches of 18 m, axle forces 170 kN)"
    units = {q: (u["unit"], u["scale"]) for q, u in cfg["quantities"].items()}
    assert units == {"displacement": ("mm", 1e3), "acceleration": ("m/s²", 1.0), "moment": ("kN·m", 1e-3),
                     "contact": ("kN", 1e-3), "running_safety": ("–", 1.0)}
    assert cfg["stats"] == plots.STAT_LABELS
    assert [p["name"] for p in cfg["history_panels"]] == list(PANELS)
    assert cfg["history_panels"][0]["y_label"] == "displacement [mm] (downward +)"
    # the vehicle models are the case schema's (GET /v1/schemas/case.json: vehicle.model's tags)
    schema = service.client.get("/v1/schemas/case.json").json()
    tags = schema["properties"]["vehicle"]["anyOf"][0]["discriminator"]["mapping"]
    assert [m["name"] for m in cfg["vehicle_models"]] == list(tags) == ["full", "half", "moving_force"]
    assert cfg["vehicle_models"][0]["label"] == ("full: Paper Fig. 2: car body (y_c, θ_c), two bogies (y_t, θ_t), "
                                                 "four wheelsets")


def test_plot_list_is_the_solvers_figure_names(service, job):
    r = service.client.get(f"/v1/jobs/{job['id']}/plots")
    assert r.status_code == 200, r.text
    body = r.json()
    names = plots.figure_names(service.results(job["id"]))
    assert [p["name"] for p in body["data"]] == names and body["count"] == len(names) == 7
    first = f"/v1/jobs/{job['id']}/plots/bridge_mid-displacement-dmf"
    assert body["data"][0] == {"name": "bridge_mid-displacement-dmf", "monitor": "bridge_mid",
                               "quantity": "displacement", "kind": "dmf", "png": f"{first}.png", "svg": f"{first}.svg"}
    assert body["data"][-2]["name"] == "contact-force-peak" and body["data"][-2]["quantity"] == "contact"
    assert body["data"][-1]["name"] == "running-safety-peak" and body["data"][-1]["quantity"] == "running_safety"
    for entry in body["data"]:  # each one is drawn
        assert service.client.get(entry["svg"]).status_code == 200
    assert service.client.get("/v1/jobs/0123456789abcdef0123456789abcdef/plots").status_code == 404


def test_plots_in_display_units_read_as_the_screen(service, job):
    """?units=display: the dashboard's units on the axis (mm, kN·m, kN) and a km/h axis along the top."""
    base = f"/v1/jobs/{job['id']}/plots"
    peak = f"{base}/bridge_mid-displacement-peak.svg"
    si = svg_texts(service.client.get(peak).content)
    shown = svg_texts(service.client.get(peak, params={"units": "display"}).content)
    assert "vertical displacement [m]" in si and "km/h" not in si
    assert "vertical displacement [mm]" in shown and "train speed v [km/h]" in shown and "train speed v [m/s]" in shown
    kmh_ticks = [v for v in numbers_in(shown) if 300 < v < 400]  # m/s ticks 90 … 100, values a few mm
    assert len(kmh_ticks) >= 4 and 90 * 3.6 <= min(kmh_ticks) and max(kmh_ticks) <= 100 * 3.6
    moment = svg_texts(service.client.get(f"{base}/bridge_mid-moment-peak.svg", params={"units": "display"}).content)
    contact = svg_texts(service.client.get(f"{base}/contact-force-peak.svg", params={"units": "display"}).content)
    assert "bending moment [kN·m]" in moment and "contact force [kN]" in contact
    dmf = svg_texts(service.client.get(f"{base}/bridge_mid-displacement-dmf.svg", params={"units": "display"}).content)
    assert "[-]" in dmf and "km/h" in dmf
    assert service.client.get(f"{base}/contact-force-peak.svg", params={"units": "imperial"}).status_code == 422


def test_display_document_scales_values_not_ratios(service, job):
    doc = service.results(job["id"])
    shown = display.in_units(doc, "display")
    si, mm = doc["monitors"]["bridge_mid"]["displacement"], shown["monitors"]["bridge_mid"]["displacement"]
    assert mm["unit"] == "mm" and mm["max"] == [v * 1e3 for v in si["max"]]
    assert mm["static_max"] == si["static_max"] * 1e3
    assert mm["dmf"] == si["dmf"] and shown["speeds"] == doc["speeds"]
    assert shown["contact"]["min_force"] == [v * 1e-3 for v in doc["contact"]["min_force"]]
    assert doc["monitors"]["bridge_mid"]["displacement"]["unit"] == "m"  # the document itself is untouched
    assert display.in_units(doc, "si") is doc


def test_a_train_of_axles_from_csv_and_its_errors_by_line(service):
    """POST /v1/trains/axles (the dashboard's CSV upload): the train, ready for a case; problems name the line."""
    r = service.client.post("/v1/trains/axles", json={"csv": "x [m], load [N]\n0, 172100\n3, 1.5e5\n", "name": "two"})
    assert r.status_code == 200, r.text
    assert r.json() == {"name": "two", "axles": [{"x": 0.0, "load": 172100.0}, {"x": 3.0, "load": 150000.0}]}
    r = service.client.post("/v1/trains/axles", json={"csv": "0,172100\n0,172100\n"})
    assert r.status_code == 422
    assert [(e["path"], e["msg"]) for e in r.json()["errors"]] == [
        ("$.csv", "line 2: x: x must increase from axle to axle (towards the rear of the train): axle 1 at 0.0 m is "
                  "not behind axle 0 at 0.0 m")]
    r = service.client.post("/v1/trains/axles", json={"csv": 5, "trains": []})
    assert r.status_code == 422 and {e["path"] for e in r.json()["errors"]} == {"$.csv", "$.trains"}
    r = service.client.post("/v1/trains/axles", content="0,172100\n", headers={"Content-Type": "text/csv"})
    assert r.status_code == 415
