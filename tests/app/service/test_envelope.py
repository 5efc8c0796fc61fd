"""Envelopes over trains end to end: a job of several trains over one structure, over real HTTP with real
workers and Redis (the service of test_e2e), on SQLite and PostgreSQL.

The job runs every train at every speed (speed index t·S + j is train t at speed j) and its results are the
document ``solver.run_sweep`` (``ttbi sweep``) gives for the same case: the envelope, ``per_train`` and
``governing_train``.
"""

from __future__ import annotations

import csv
import io

from .support import VERIFICATION, assert_same_results, reference
from .test_e2e import service  # noqa: F401  (the API and two workers, once per database)

SPEEDS = {"start": 90.0, "stop": 98.0, "step": 4.0}  # 3 speeds
TRAINS = [{"library": "lou2007-table1", "model": "full"}, {"library": "lou2007-table1", "model": "moving_force"}]
ENVELOPE = {**{k: v for k, v in VERIFICATION.items() if k not in ("vehicle", "train")},
            "name": "verification bridge, Table 1 train full and as moving forces", "trains": TRAINS}
NAMES = ["lou2007-table1", "lou2007-table1#1"]


def test_an_envelope_job_gives_what_run_sweep_gives(service):  # noqa: F811
    case = service.client.post("/v1/cases", json=ENVELOPE)
    assert case.status_code == 201, case.text
    job = service.post_job({"case_id": case.json()["id"], "speeds": SPEEDS})
    assert job["progress"] == {"done": 0, "total": 6} and job["speeds"] == [90.0, 94.0, 98.0]
    done = service.wait_job(job["id"], timeout=60)
    assert done["status"] == "succeeded", done
    assert done["progress"] == {"done": 6, "total": 6}

    results = service.results(job["id"])
    expected = reference(ENVELOPE, SPEEDS)
    assert_same_results(results, expected)
    assert results["envelope"]["trains"] == NAMES and list(results["per_train"]) == NAMES
    governing = results["monitors"]["bridge_mid"]["displacement"]["governing_train"]["max"]
    assert len(governing) == 3 and set(governing) <= set(NAMES)

    r = service.client.get(f"/v1/jobs/{job['id']}/results.csv")
    assert r.status_code == 200, r.text
    rows = list(csv.reader(io.StringIO(r.text)))
    assert rows[0][0] == "speed [m/s]" and [float(row[0]) for row in rows[1:]] == [90.0, 94.0, 98.0]
    png = service.client.get(f"/v1/jobs/{job['id']}/plots/bridge_mid-displacement-dmf.png")
    assert png.status_code == 200 and png.content.startswith(b"\x89PNG\r\n\x1a\n")


def test_an_envelope_case_given_inline_runs_and_its_history_needs_a_train(service):  # noqa: F811
    job = service.post_job({"case": ENVELOPE, "speeds": SPEEDS})
    url = f"/v1/jobs/{job['id']}/history"
    r = service.client.get(url, params={"speed": 94.0})
    assert r.status_code == 422 and r.json()["errors"][0]["path"] == "$.query.train", r.text
    assert "lou2007-table1#1" in r.json()["errors"][0]["msg"]
    assert service.client.get(url, params={"speed": 94.0, "train": "HSLM-A1"}).status_code == 422
    h = service.client.get(url, params={"speed": 94.0, "train": "lou2007-table1#1", "max_points": 100})
    assert h.status_code == 200, h.text
    assert h.json()["train"] == "lou2007-table1#1" and h.json()["speed"] == 94.0
    done = service.wait_job(job["id"], timeout=60)
    assert done["status"] == "succeeded", done
    assert_same_results(service.results(job["id"]), reference(ENVELOPE, SPEEDS))
