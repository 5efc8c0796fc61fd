"""Shared fixtures and markers. BLAS threads are capped so parallel workers do not oversubscribe the 2 cores.

Markers (``pytest -m``; ``make test-fast`` runs ``-m "not service and not browser and not install"``):

* ``service`` — starts real processes (uvicorn, Celery workers, Redis) or talks to them: every test under
  tests/app/ (the service and the dashboard) and every test that uses a ``service``/``database_url`` fixture;
* ``postgres`` — runs on a PostgreSQL database (the ``postgresql`` parameter of ``database_url``);
* ``browser`` — drives headless Chromium (the ``browser``/``page`` fixtures);
* ``install`` — builds a fresh virtual environment or clone (slow).
"""

import os

os.environ.setdefault("OMP_NUM_THREADS", "1")
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
os.environ.setdefault("MKL_NUM_THREADS", "1")

import json
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
CASES = ROOT / "examples" / "cases"


def case_dict(name: str) -> dict:
    """A shipped example case (``examples/cases/<name>.json``) as a dict."""
    return json.loads((CASES / f"{name}.json").read_text())


@pytest.fixture
def verification_case() -> dict:
    return case_dict("lou2007-verification")


#: Fixtures whose use makes a test a service test (real processes).
SERVICE_FIXTURES = {"service", "locked_service", "database_url", "redis_server"}
BROWSER_FIXTURES = {"browser", "page"}


def pytest_collection_modifyitems(config, items):
    """Mark tests by what they need (see the module docstring), so that ``-m`` selects them."""
    for item in items:
        fixtures = set(getattr(item, "fixturenames", ()))
        parts = Path(str(item.fspath)).relative_to(ROOT).parts
        if parts[:2] in (("tests", "app"), ("tests", "worker")) or fixtures & SERVICE_FIXTURES:
            item.add_marker(pytest.mark.service)
        if fixtures & BROWSER_FIXTURES:
            item.add_marker(pytest.mark.browser)
        callspec = getattr(item, "callspec", None)
        if callspec is not None and "postgresql" in str(callspec.params.get("database_url", "")):
            item.add_marker(pytest.mark.postgres)
