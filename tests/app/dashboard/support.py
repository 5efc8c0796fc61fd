"""Helpers of the dashboard tests."""

from __future__ import annotations

import os
from urllib.parse import urlsplit

from service.support import Service

CHROMIUM = os.environ.get("TTBI_CHROMIUM", "/usr/bin/chromium")
CHROMIUM_ARGS = ["--headless", "--no-sandbox", "--disable-gpu", "--disable-background-networking",
                 "--disable-component-update", "--disable-sync", "--no-first-run",
                 "--disable-default-apps", "--disable-extensions", "--no-default-browser-check"]
VIEWPORT = {"width": 1440, "height": 900}  # a laptop screen
TOKEN = "dashboard-test-token-0123456789"
LOCAL_HOSTS = {"127.0.0.1", "localhost"}


def foreign_requests(urls: list[str]) -> list[str]:
    """The requests that went anywhere but this machine (blob: and data: URLs are the page's own)."""
    out = []
    for url in urls:
        if url.startswith("data:"):
            continue
        host = urlsplit(url[5:] if url.startswith("blob:") else url).hostname
        if host not in LOCAL_HOSTS:
            out.append(url)
    return out


def submit_job(svc: Service, case: dict, speeds: dict | None = None) -> dict:
    """A job posted through the API (not the page), finished."""
    job = svc.post_job({"case": case, **({"speeds": speeds} if speeds else {})})
    return svc.wait_job(job["id"], timeout=120)


def hover_point(page, plot: str, x: float, index: int) -> None:
    """Move the mouse onto point ``index`` (at abscissa ``x``) of the first trace of the plotly plot ``plot``."""
    page.locator(plot).scroll_into_view_if_needed()
    box = page.locator(plot).locator(".nsewdrag").first.bounding_box()
    px, py = page.eval_on_selector(
        plot, f"gd => [gd._fullLayout.xaxis.l2p({x}), gd._fullLayout.yaxis.l2p(gd.data[0].y[{index}])]")
    page.mouse.move(box["x"] + px - 5, box["y"] + py)
    page.mouse.move(box["x"] + px, box["y"] + py)
