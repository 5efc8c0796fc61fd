"""The engineering dashboard: ``GET /``, its static files under ``/static/`` and its configuration.

Everything the page runs is served from here, nothing from a CDN: the page's
own ES modules (``static/js/*.js``, loaded by the browser as they are: no
build step) and ``style.css``, and plotly.js from the installed PyPI
``plotly`` package (``plotly/package_data/plotly.min.js``), served as it is.

Every response carries a Content-Security-Policy that allows only the app's
own origin, with no inline script or style.  plotly.js adds its stylesheet at
load into the element of id ``plotly.js-style-global``, creating an inline
``<style>`` (refused by that policy) unless one exists: the page links an
empty stylesheet of its own under that id (``static/plotly-rules.css``), and
plotly.js inserts its rules into it through the CSS object model, which the
policy allows.  So the rules are always those of the plotly.js served, and
nothing is cut out of its bundle.  The bundle also carries the stylesheet of
its map library, which it injects at load unless an element of a given id
exists: the page gets an empty ``<meta>`` of each such id
(:func:`inline_style_ids`; the dashboard draws no maps).

``GET /dashboard/config.json`` (:func:`config`) is what the page takes from
the server rather than knowing it itself: the units it shows (app/display.py,
the same the plot routes draw in with ``?units=display``), the words for the
statistics of the results, the time-history panels, the trains of the
solver's train library, and the vehicle models of the case schema.  The figures of a job it takes from
``GET /v1/jobs/{id}/plots``; error paths from the API's 422 answers.
"""

from __future__ import annotations

import gzip
import re
from functools import lru_cache
from importlib import resources
from pathlib import Path

from fastapi import APIRouter, HTTPException, Request
from fastapi.responses import FileResponse, Response

from app import display
from app.service.figures import PANELS
from solver.case import HSLM_A, LIBRARY
from solver.case.vehicle import vehicle_models
from solver.post import plots

STATIC = Path(__file__).resolve().parent / "static"

#: Only the page's own origin; no inline script or style, no plugins, no framing.
CONTENT_SECURITY_POLICY = ("default-src 'self'; script-src 'self'; style-src 'self'; img-src 'self'; "
                           "font-src 'self'; connect-src 'self'; object-src 'none'; base-uri 'none'; "
                           "form-action 'self'; frame-ancestors 'none'")
SECURITY_HEADERS = {
    "Content-Security-Policy": CONTENT_SECURITY_POLICY,
    "X-Content-Type-Options": "nosniff",
    "Referrer-Policy": "no-referrer",
    "X-Frame-Options": "DENY",
}
#: The page's own files (served from ``static/``) and their media types.
OWN_FILES = {"style.css": "text/css; charset=utf-8", "plotly-rules.css": "text/css; charset=utf-8",
             "favicon.svg": "image/svg+xml"}
MODULES = STATIC / "js"
JAVASCRIPT = "text/javascript; charset=utf-8"

router = APIRouter(include_in_schema=False, tags=["dashboard"])


PLACEHOLDERS = "<!-- plotly-inline-style-placeholders -->"


@router.get("/")
def dashboard() -> Response:
    """The dashboard page (static but for the placeholders of plotly's inline styles; it talks to the
    API with fetch)."""
    path = STATIC / "index.html"
    return Response(_page(path.stat().st_mtime_ns), media_type="text/html; charset=utf-8",
                    headers={**SECURITY_HEADERS, "Cache-Control": "no-cache"})


@lru_cache(maxsize=2)
def _page(_mtime: int) -> str:
    metas = "".join(f'<meta name="plotly-inline-style" id="{i}">' for i in inline_style_ids())
    return (STATIC / "index.html").read_text(encoding="utf-8").replace(PLACEHOLDERS, metas)


@router.get("/static/{name}")
def static_file(name: str, request: Request) -> Response:
    if name in OWN_FILES:
        return _own(STATIC / name, OWN_FILES[name])
    if name == "plotly.min.js":
        return _compressible(request, plotly_js(), JAVASCRIPT)
    raise HTTPException(404, detail="Not found")


@router.get("/static/js/{name}")
def module_file(name: str) -> Response:
    """One of the page's ES modules (``static/js/<name>``: only the files there)."""
    if name not in page_modules():
        raise HTTPException(404, detail="Not found")
    return _own(MODULES / name, JAVASCRIPT)


@lru_cache(maxsize=1)
def page_modules() -> frozenset[str]:
    return frozenset(p.name for p in MODULES.glob("*.js"))


def _own(path: Path, media_type: str) -> Response:
    return FileResponse(path, media_type=media_type, headers={**SECURITY_HEADERS, "Cache-Control": "no-cache"})


@router.get("/dashboard/config.json")
def config() -> dict:
    """What the page shows as the server defines it: units, statistics, time-history panels, trains, vehicle
    models."""
    return {
        "quantities": {q: {"label": u.label, "unit": u.symbol, "scale": u.scale} for q, u in display.UNITS.items()},
        "stats": plots.STAT_LABELS,
        "history_panels": [{"name": name, "title": p.title, "on": list(p.on), "quantity": p.quantity,
                            "y_label": p.y_label} for name, p in PANELS.items()],
        "trains": [{"name": name, "label": train_label(name)} for name in LIBRARY],
        "vehicle_models": [{"name": name, "label": f"{name}: {what}"} for name, what in vehicle_models().items()],
    }


def train_label(name: str) -> str:
    """``HSLM-A1 (EN 1991-2: 18 coaches of 18 m, axle forces 170 kN)``; the paper's train by its name."""
    if name not in HSLM_A:
        return f"{name} (the paper's Table 1 vehicle)"
    n, length, _, force = HSLM_A[name]
    return f"{name} (EN 1991-2: {n} coaches of {length:g} m, axle forces {force / 1e3:g} kN)"


def _compressible(request: Request, body: bytes, media_type: str) -> Response:
    """``body`` gzipped when the browser accepts it (plotly.min.js: 4.8 MB, 1.4 MB gzipped)."""
    headers = {**SECURITY_HEADERS, "Cache-Control": "public, max-age=86400", "Vary": "Accept-Encoding",
               "ETag": f'"{plotly_version()}-{len(body)}"'}
    if request.headers.get("if-none-match") == headers["ETag"]:
        return Response(status_code=304, headers=headers)
    if "gzip" in request.headers.get("accept-encoding", ""):
        return Response(_gzipped(body), media_type=media_type, headers={**headers, "Content-Encoding": "gzip"})
    return Response(body, media_type=media_type, headers=headers)


@lru_cache(maxsize=4)
def _gzipped(body: bytes) -> bytes:
    return gzip.compress(body, compresslevel=6, mtime=0)


def _bundle():
    return resources.files("plotly") / "package_data" / "plotly.min.js"


@lru_cache(maxsize=1)
def plotly_js() -> bytes:
    """The plotly.js bundle shipped inside the installed ``plotly`` Python package."""
    try:
        return _bundle().read_bytes()
    except (ModuleNotFoundError, FileNotFoundError) as exc:  # the service extras are not installed
        raise HTTPException(503, detail="plotly.js is not installed (pip install 'ttbi[service]')") from exc


@lru_cache(maxsize=1)
def plotly_version() -> str:
    match = re.search(rb"plotly\.js v([0-9][0-9A-Za-z.\-]*)", plotly_js()[:400])
    return match.group(1).decode() if match else "unknown"


_GUARDED_STYLE = re.compile(rb'if\(!document\.getElementById\("([0-9A-Za-z_\-]{8,})"\)\)\{'
                            rb'var \w+=document\.createElement\("style"\)')


@lru_cache(maxsize=1)
def inline_style_ids() -> tuple[str, ...]:
    """Ids of the ``<style>`` elements plotly.js adds at load unless an element of that id exists."""
    try:
        return tuple(dict.fromkeys(m.decode() for m in _GUARDED_STYLE.findall(plotly_js())))
    except HTTPException:
        return ()
