"""Fixtures of the dashboard tests: the real service and a real headless Chromium.

* ``service`` — uvicorn and one Celery worker as subprocesses (:class:`service.support.Service`, the
  service tests' helper), on a SQLite file in a temporary folder and the Redis on 127.0.0.1:6379 with
  a queue of their own; one speed per block, so results arrive speed by speed.
* ``browser`` — Debian's ``/usr/bin/chromium`` driven by Playwright (never ``playwright install``).
* ``page`` — a fresh browser context and page whose every request, console message and page error
  is recorded (``page.requests``, ``page.console``, ``page.errors``).
* ``artifacts`` — where the screenshots of a run go: ``$TTBI_TEST_ARTIFACTS``, or ``tmp/artifacts``
  under the pytest temporary folder.
"""

from __future__ import annotations

import os
import shutil
from pathlib import Path

import pytest
from service.support import SHARED_REDIS, Service

from .support import CHROMIUM, CHROMIUM_ARGS, TOKEN, VIEWPORT


def _service(tmp_path_factory, **settings: str) -> Service:
    folder = tmp_path_factory.mktemp("dashboard-service")
    return Service(f"sqlite:///{folder / 'ttbi.sqlite3'}", f"{SHARED_REDIS}/0", folder,
                   TTBI_BLOCK_SIZE="1", **settings)


@pytest.fixture(scope="session")
def service(tmp_path_factory):
    svc = _service(tmp_path_factory)
    try:
        svc.start_api()
        svc.start_worker("dash", concurrency=1)
        yield svc
    finally:
        svc.close()


@pytest.fixture(scope="session")
def locked_service(tmp_path_factory):
    """The API alone (no worker) with access control on: bearer token :data:`TOKEN`."""
    svc = _service(tmp_path_factory, TTBI_API_TOKENS=TOKEN)
    try:
        svc.start_api()
        yield svc
    finally:
        svc.close()


@pytest.fixture(scope="session")
def browser():
    if not Path(CHROMIUM).exists():
        pytest.fail(f"{CHROMIUM} is missing: apt-get install chromium (.ci/run does)")
    from playwright.sync_api import sync_playwright

    with sync_playwright() as pw:
        browser = pw.chromium.launch(executable_path=CHROMIUM, args=CHROMIUM_ARGS, headless=True)
        try:
            yield browser
        finally:
            browser.close()


@pytest.fixture
def page(browser):
    context = browser.new_context(viewport=VIEWPORT, accept_downloads=True, service_workers="block")
    page = context.new_page()
    page.requests, page.console, page.errors = [], [], []
    context.on("request", lambda request: page.requests.append(request.url))
    page.on("console", lambda message: page.console.append((message.type, message.text)))
    page.on("pageerror", lambda error: page.errors.append(str(error)))
    page.set_default_timeout(20_000)
    try:
        yield page
    finally:
        context.close()


@pytest.fixture(scope="session")
def artifacts(tmp_path_factory) -> Path:
    folder = Path(os.environ.get("TTBI_TEST_ARTIFACTS") or tmp_path_factory.getbasetemp() / "tmp" / "artifacts")
    if folder.exists() and not os.environ.get("TTBI_TEST_ARTIFACTS"):
        shutil.rmtree(folder)
    folder.mkdir(parents=True, exist_ok=True)
    return folder

