"""Figures of a results document: DMF and peak responses against speed; and of a time history (one speed).

Object API only (``matplotlib.figure.Figure``, never pyplot), so the helpers
are safe in a server process and need no ``plt.close``.  Every ``plot_*``
helper takes ``ax=None`` (a new figure is made) and returns the axes; the
figure is ``ax.figure``.  None of them touches a file: a route renders with

    ax = plot_dmf(document, "bridge_mid", "displacement")
    png = figure_bytes(ax.figure, "png")

or, by the names ``write_figures`` uses, ``render_figure(document,
"bridge_mid-displacement-dmf", "svg")``.

Units: speeds in m/s, displacement m, acceleration m/s² (absolute values,
max |a|), bending moment N m (sagging positive), DMF dimensionless.

Figure names (:func:`figure_names`): ``<monitor>-<quantity>-dmf`` where the
monitor has a DMF of that quantity (a static reference), ``<monitor>-<quantity>-peak``
for every quantity of every monitor, ``contact-force-peak``, and ``running-safety-peak`` where the document
has running safety (trains of vehicles with DOFs).
"""

from __future__ import annotations

import io
import textwrap
from collections.abc import Sequence
from pathlib import Path

import numpy as np
from matplotlib import rc_context
from matplotlib.axes import Axes
from matplotlib.figure import Figure, FigureBase

from solver.case.base import KMH_PER_MS

#: Words for the quantities of a monitor, as axis labels.
QUANTITY_LABELS = {"displacement": "vertical displacement", "acceleration": "vertical acceleration |a|",
                   "moment": "bending moment"}
#: Words for the per-speed statistics of a quantity.
STAT_LABELS = {"max": "maximum", "min": "minimum", "max_abs": "maximum", "dmf": "DMF (max / static max)",
               "dmf_min": "DMF of the minimum (min / static min)"}
#: Units as written on the axes (the document writes m/s^2).
PRETTY_UNITS = {"m/s^2": "m/s²"}
SPEED_LABEL = "train speed v [m/s]"
FIGSIZE = (6.4, 4.0)
TITLE_WIDTH = 70
FORMATS = ("png", "svg")


def _values(values: Sequence[float | None]) -> np.ndarray:
    """A per-speed list as floats, NaN where the document has null (matplotlib leaves a gap)."""
    return np.array([np.nan if v is None else v for v in values], dtype=float)


def _axes(ax: Axes | None) -> Axes:
    if ax is not None:
        return ax
    fig = Figure(figsize=FIGSIZE, layout="constrained")
    return fig.add_subplot()


def _text(text: str) -> str:
    """Text shown literally: ``$`` would otherwise start mathtext."""
    return text.replace("$", r"\$")


def _block(document: dict, monitor: str, quantity: str) -> dict:
    monitors = document["monitors"]
    if monitor not in monitors:
        raise KeyError(f"no monitor {monitor!r} in the results (monitors: {', '.join(monitors)})")
    entry = monitors[monitor]
    if not isinstance(entry.get(quantity), dict):
        raise KeyError(f"monitor {monitor!r} has no {quantity!r}")
    return entry[quantity]


def unit(document: dict, monitor: str, quantity: str) -> str:
    block = _block(document, monitor, quantity)
    u = block.get("unit", "")
    return PRETTY_UNITS.get(u, u)


def monitor_label(document: dict, monitor: str) -> str:
    """``bridge_mid (bridge, x = 69 m)``, ``car_last_cg (vehicle -1, cg)``."""
    entry = document["monitors"][monitor]
    on = entry.get("on", "")
    if on == "vehicle":
        return f"{monitor} (vehicle {entry.get('vehicle')}, {entry.get('point')})"
    where = f"x = {entry['x']:g} m" if "x" in entry else ""
    if entry.get("bridge") is not None:
        where += f", bridge {entry['bridge']}"
    return f"{monitor} ({on}, {where})" if where else monitor


def _title(ax: Axes, *lines: str) -> None:
    wrapped = [textwrap.fill(line, TITLE_WIDTH) for line in lines if line]
    ax.set_title(_text("\n".join(wrapped)), fontsize=9)


def _finish(ax: Axes, ylabel: str) -> None:
    ax.set_xlabel(SPEED_LABEL)
    ax.set_ylabel(_text(ylabel))
    ax.grid(True, linewidth=0.4, alpha=0.6)


def has_dmf(document: dict, monitor: str, quantity: str) -> bool:
    """True where the monitor's quantity has a DMF list with at least one number."""
    block = document["monitors"][monitor].get(quantity)
    return isinstance(block, dict) and any(v is not None for v in block.get("dmf") or [])


def plot_dmf(document: dict, monitor: str, quantity: str, ax: Axes | None = None) -> Axes:
    """DMF of ``quantity`` (``displacement`` or ``moment``) at ``monitor`` against speed.

    Draws ``dmf`` = max/static_max and, where it is not null, ``dmf_min`` =
    min/static_min (hogging), with a dotted line at DMF = 1.

    Parameters
    ----------
    document : dict
        A results document (:func:`solver.post.results.results_document`).
    monitor, quantity : str
        Monitor name and ``displacement`` or ``moment``.
    ax : matplotlib.axes.Axes, optional
        Axes to draw on; by default a new figure.

    Returns
    -------
    matplotlib.axes.Axes

    Raises
    ------
    KeyError
        If the monitor, the quantity or its DMF is missing.
    """
    block = _block(document, monitor, quantity)
    if "dmf" not in block:
        raise KeyError(f"monitor {monitor!r} has no DMF of {quantity!r} (no static reference)")
    ax = _axes(ax)
    speeds = _values(document["speeds"])
    ax.plot(speeds, _values(block["dmf"]), marker=".", markersize=3, linewidth=1.2, label="DMF = max / static max")
    if any(v is not None for v in block.get("dmf_min") or []):
        ax.plot(speeds, _values(block["dmf_min"]), marker=".", markersize=3, linewidth=1.0,
                label="DMF of the minimum = min / static min")
        ax.legend(fontsize=8)
    ax.axhline(1.0, color="0.5", linewidth=0.8, linestyle=":")
    _title(ax, document.get("case_name", ""), f"{monitor_label(document, monitor)}: DMF of {quantity}")
    _finish(ax, f"DMF of {QUANTITY_LABELS.get(quantity, quantity)} [-]")
    return ax


def plot_peaks(document: dict, monitor: str, quantity: str, ax: Axes | None = None) -> Axes:
    """Peak ``quantity`` at ``monitor`` against speed: max and min (dashed: the static extremes),
    or max |a| for ``acceleration``.

    Parameters and returns as :func:`plot_dmf`.
    """
    block = _block(document, monitor, quantity)
    ax = _axes(ax)
    speeds = _values(document["speeds"])
    if "max_abs" in block:
        ax.plot(speeds, _values(block["max_abs"]), marker=".", markersize=3, linewidth=1.2, label="max |a|")
    else:
        for key, word in (("max", "maximum"), ("min", "minimum")):
            line, = ax.plot(speeds, _values(block[key]), marker=".", markersize=3, linewidth=1.2, label=word)
            static = block.get(f"static_{key}")
            if static is not None:
                ax.axhline(static, color=line.get_color(), linewidth=0.8, linestyle="--", label=f"static {word}")
    ax.legend(fontsize=8)
    _title(ax, document.get("case_name", ""), f"{monitor_label(document, monitor)}: peak {quantity}")
    _finish(ax, f"{QUANTITY_LABELS.get(quantity, quantity)} [{unit(document, monitor, quantity)}]")
    return ax


def plot_compare(documents: Sequence[dict], monitor: str, quantity: str, stat: str, ax: Axes | None = None,
                 labels: Sequence[str] | None = None, title: str | None = None) -> Axes:
    """One statistic of ``quantity`` at ``monitor`` against speed for several cases (the paper's Figs. 6–27).

    Parameters
    ----------
    documents : sequence of dict
        Results documents; each has the monitor.
    monitor, quantity : str
        Monitor name; ``displacement``, ``acceleration`` or ``moment``.
    stat : str
        ``max``, ``min``, ``max_abs`` (accelerations), ``dmf`` or ``dmf_min``.
    ax : matplotlib.axes.Axes, optional
        Axes to draw on; by default a new figure.
    labels : sequence of str, optional
        Legend entries, one per document; by default the case names.
    title : str, optional
        By default "<statistic> <quantity> at <monitor>".

    Returns
    -------
    matplotlib.axes.Axes
    """
    if stat not in STAT_LABELS:
        raise ValueError(f"stat must be one of {', '.join(STAT_LABELS)}, not {stat!r}")
    labels = list(labels) if labels is not None else [d.get("case_name", f"case {i}") for i, d in enumerate(documents)]
    if len(labels) != len(documents):
        raise ValueError(f"{len(labels)} labels for {len(documents)} documents")
    ax = _axes(ax)
    for document, label in zip(documents, labels):
        block = _block(document, monitor, quantity)
        if stat not in block:
            raise KeyError(f"monitor {monitor!r} has no {quantity}.{stat} in {document.get('case_name')!r}")
        ax.plot(_values(document["speeds"]), _values(block[stat]), marker=".", markersize=2.5, linewidth=1.1,
                label=_text(textwrap.fill(label, 50)))
    ax.legend(fontsize=8)
    word = QUANTITY_LABELS.get(quantity, quantity)
    _title(ax, title if title is not None else f"{STAT_LABELS[stat]} {word} at {monitor_label(documents[0], monitor)}")
    if stat.startswith("dmf"):
        _finish(ax, f"DMF of {word} [-]")
    else:
        _finish(ax, f"{STAT_LABELS[stat]} {word} [{unit(documents[0], monitor, quantity)}]")
    return ax


def plot_contact(document: dict, ax: Axes | None = None) -> Axes:
    """Smallest and largest wheel–rail contact force against speed [N], with a line at zero (separation)."""
    ax = _axes(ax)
    speeds = _values(document["speeds"])
    contact = document["contact"]
    ax.plot(speeds, _values(contact["min_force"]), marker=".", markersize=3, linewidth=1.2, label="minimum")
    ax.plot(speeds, _values(contact["max_force"]), marker=".", markersize=3, linewidth=1.2, label="maximum")
    ax.axhline(0.0, color="0.3", linewidth=0.8)
    ax.legend(fontsize=8)
    _title(ax, document.get("case_name", ""), "wheel–rail contact force (below zero: the wheel would lift)")
    _finish(ax, f"contact force [{PRETTY_UNITS.get(contact.get('unit', 'N'), contact.get('unit', 'N'))}]")
    return ax


def speed_text(v: float) -> str:
    """``96 m/s (345.6 km/h)``."""
    return f"{v:g} m/s ({v * KMH_PER_MS:.5g} km/h)"


def plot_history(history: dict, quantity: str, on: Sequence[str] = (), scale: float = 1.0,
                 ylabel: str | None = None, title: str | None = None, ax: Axes | None = None) -> Axes:
    """A time history (``GET /v1/jobs/{id}/history``: ``time`` [s], the series of each monitor, the contact
    force's min and max over the wheels on the track [N]) against time: ``quantity`` (displacement,
    acceleration, moment) of every monitor on one of ``on`` (bridge, rail, vehicle), or, for ``contact``, the
    smallest and largest contact force.  Values × ``scale`` (SI where 1; else into the unit ``ylabel`` names);
    a null sample leaves a gap.  Titled ``<title> at v = 96 m/s (345.6 km/h)`` over the case name."""
    ax = _axes(ax)
    if quantity == "contact":
        lines = [("min over the wheels", history["contact"]["min"]), ("max over the wheels", history["contact"]["max"])]
    else:
        lines = [(f"{monitor}{' (added)' if m['added'] else ''}", m[quantity])
                 for monitor, m in history["monitors"].items() if m["on"] in on]
    for label, values in lines:
        ax.plot(_values(history["time"]), _values(values) * scale, linewidth=1.0, label=_text(label))
    if lines:
        ax.legend(fontsize=8)
    else:
        ax.text(0.5, 0.5, "no monitor of this kind", transform=ax.transAxes, ha="center", va="center")
    heading = title or QUANTITY_LABELS.get(quantity, quantity)
    case_name = textwrap.fill(textwrap.shorten(history.get("case_name", ""), 140), TITLE_WIDTH)
    ax.set_title(_text(f"{heading} at v = {speed_text(history['speed'])}\n{case_name}"), fontsize=9)
    ax.set_xlabel("time t [s]")
    si = history["units"][quantity]
    ax.set_ylabel(_text(ylabel or f"{heading} [{PRETTY_UNITS.get(si, si)}]"))
    ax.grid(True, linewidth=0.4, alpha=0.6)
    return ax


#: The names of the figures that belong to no monitor.
CONTACT_FIGURE, SAFETY_FIGURE = "contact-force-peak", "running-safety-peak"


def plot_running_safety(document: dict, ax: Axes | None = None) -> Axes:
    """The wheel unloading ratio ΔP/P over the bridges against speed, from the contact force low-pass filtered
    (as the check reads it) and raw, with the check's limit where the document has the check."""
    ax = _axes(ax)
    speeds = _values(document["speeds"])
    safety = document["running_safety"]
    cutoff = (safety.get("filter") or {}).get("cutoff_hz")
    ax.plot(speeds, _values(safety["unloading_ratio"]), marker=".", markersize=3, linewidth=1.2,
            label="filtered" + (f" at {cutoff:g} Hz" if cutoff else ""))
    ax.plot(speeds, _values(safety["unloading_ratio_raw"]), marker=".", markersize=2, linewidth=0.8, label="raw")
    check = next((it for it in (document.get("checks") or {}).get("items", []) if it["id"] == "wheel_unloading"),
                 None)
    if check and check.get("limit") is not None:
        ax.axhline(check["limit"], color="0.3", linewidth=0.8, linestyle="--", label=f"limit {check['limit']:g}")
    ax.legend(fontsize=8)
    _title(ax, document.get("case_name", ""), "wheel unloading ratio ΔP/P over the bridges")
    _finish(ax, "ΔP/P [-]")
    return ax


def _to_kmh(v):
    return v * KMH_PER_MS


def _from_kmh(k):
    return k / KMH_PER_MS


def add_kmh_axis(ax: Axes) -> None:
    """A second speed axis along the top of ``ax`` (whose x axis is the speed in m/s), in km/h."""
    top = ax.secondary_xaxis("top", functions=(_to_kmh, _from_kmh))
    top.set_xlabel("train speed v [km/h]", fontsize=8)
    top.tick_params(labelsize=8)


def figure_bytes(fig: FigureBase, fmt: str, dpi: float = 100) -> bytes:
    """The figure ``fig`` (or the figure that holds it, ``ax.figure`` of any axes) as ``png`` or ``svg`` bytes
    (SVG text kept as searchable ``<text>``, no date stamp)."""
    if fmt not in FORMATS:
        raise ValueError(f"format must be one of {', '.join(FORMATS)}, not {fmt!r}")
    buffer = io.BytesIO()
    metadata = {"Date": None} if fmt == "svg" else {"Software": None}
    with rc_context({"svg.fonttype": "none", "svg.hashsalt": "ttbi"}):
        fig.get_figure(root=True).savefig(buffer, format=fmt, dpi=dpi, metadata=metadata)
    return buffer.getvalue()


def figure_names(document: dict) -> list[str]:
    """Names of the figures of a document, in a stable order (see the module docstring)."""
    names = []
    for monitor, entry in document["monitors"].items():
        for quantity in ("displacement", "acceleration", "moment"):
            if not isinstance(entry.get(quantity), dict):
                continue
            if has_dmf(document, monitor, quantity):
                names.append(f"{monitor}-{quantity}-dmf")
            names.append(f"{monitor}-{quantity}-peak")
    if document.get("contact"):
        names.append(CONTACT_FIGURE)
    if document.get("running_safety"):
        names.append(SAFETY_FIGURE)
    return names


def draw_figure(document: dict, name: str) -> Axes:
    """Draw the figure called ``name`` (one of :func:`figure_names`) on a new figure.

    Raises
    ------
    KeyError
        If the document has no figure of that name.
    """
    if name not in figure_names(document):
        raise KeyError(f"no figure {name!r} for these results")
    if name == CONTACT_FIGURE:
        return plot_contact(document)
    if name == SAFETY_FIGURE:
        return plot_running_safety(document)
    monitor, quantity, kind = name.rsplit("-", 2)
    return (plot_dmf if kind == "dmf" else plot_peaks)(document, monitor, quantity)


def render_figure(document: dict, name: str, fmt: str, dpi: float = 100) -> bytes:
    """The figure called ``name`` as ``png`` or ``svg`` bytes."""
    return figure_bytes(draw_figure(document, name).figure, fmt, dpi)


def write_figures(document: dict, out_dir: str | Path, formats: Sequence[str] = FORMATS,
                  dpi: float = 100) -> list[Path]:
    """Write every figure of :func:`figure_names` as ``<out_dir>/<name>.<fmt>``; returns the paths."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    written = []
    for name in figure_names(document):
        fig = draw_figure(document, name).figure
        for fmt in formats:
            path = out / f"{name}.{fmt}"
            path.write_bytes(figure_bytes(fig, fmt, dpi))
            written.append(path)
    return written
