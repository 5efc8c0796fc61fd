"""The calculation report: a PDF an engineer files with the results of one sweep.

Made from a results document alone (it carries the case as run, :mod:`solver.post.results`), so
``ttbi report results.json --out report.pdf`` and ``GET /v1/jobs/{id}/report.pdf`` give the same report:

1. the software version, the case name and the SHA-256 of the case;
2. the inputs: train(s), track, bridges, mesh, analysis (speeds in m/s and km/h), irregularity, checks;
3. the model: DOF, wheels, natural frequencies of each bridge, resonance speeds v = d·f/n;
4. the code checks: limit, value, where it governs (speed in m/s and km/h, monitor, train), PASS/FAIL;
5. per monitor its peaks and the DMF and peak-response figures against speed (km/h on the top axis);
6. the convergence block where one was run, and the warnings.

The PDF engine is fpdf2 (pure Python) with matplotlib's DejaVu fonts and figures as PNG: no system library.
Units: SI as in the results; speeds also in km/h (1 m/s = 3.6 km/h).
"""

from __future__ import annotations

import io
from pathlib import Path

import matplotlib
from fpdf import FPDF
from fpdf.fonts import FontFace

from solver.case import Case, parse_case, train_cases, upgrade_stored_case
from solver.case.base import KMH_PER_MS
from solver.model.trains import characteristic_length, resonance_speeds
from solver.post import plots
from solver.post.results import case_sha256

FONT = "DejaVu"
FONT_FILES = {"": "DejaVuSans.ttf", "B": "DejaVuSans-Bold.ttf", "I": "DejaVuSans-Oblique.ttf"}
MODES_SHOWN = 6
RESONANCES_SHOWN = 6
FIGURE_WIDTH = 88  # mm: two figures a row on A4
FIGURE_DPI = 120
HEADING = FontFace(emphasis="BOLD", fill_color=(225, 230, 238))


class ReportError(ValueError):
    """A results document that cannot be reported (it carries no case, or not a valid one)."""


def number(value: float | None, digits: int = 4) -> str:
    """``value`` to ``digits`` significant digits; an en dash for null."""
    if value is None:
        return "–"
    return f"{value:.{digits}g}"


def speed_text(v: float | None) -> str:
    """``83.33 m/s (300 km/h)``."""
    return "–" if v is None else f"{v:.4g} m/s ({v * KMH_PER_MS:.4g} km/h)"


class _Pdf(FPDF):
    def __init__(self, title: str, version: str, sha: str):
        super().__init__(format="A4", unit="mm")
        self.footer_text = f"ttbi {version} · case SHA-256 {sha[:16]}…"
        fonts = Path(matplotlib.get_data_path()) / "fonts" / "ttf"
        for style, name in FONT_FILES.items():
            self.add_font(FONT, style, str(fonts / name))
        self.set_title(title)
        self.set_creator(f"ttbi {version}")
        self.set_auto_page_break(True, margin=15)
        self.set_margins(15, 15, 15)

    def footer(self) -> None:
        self.set_y(-12)
        self.set_font(FONT, "", 7.5)
        self.cell(0, 5, f"{self.footer_text}   page {self.page_no()}/{{nb}}", align="C")

    def heading(self, text: str, level: int = 1) -> None:
        if level == 1 and self.get_y() > 230:
            self.add_page()
        self.set_font(FONT, "B", 13 if level == 1 else 10.5)
        self.ln(3 if level == 1 else 1.5)
        self.multi_cell(0, 7 if level == 1 else 5.5, text, new_x="LMARGIN", new_y="NEXT")
        self.set_font(FONT, "", 9)

    def paragraph(self, text: str, size: float = 9) -> None:
        self.set_font(FONT, "", size)
        self.multi_cell(0, 4.6, text, align="L", new_x="LMARGIN", new_y="NEXT")

    def rows(self, rows: list[list[str]], widths: tuple[float, ...] | None = None, align: str = "LEFT") -> None:
        """A table whose first row is the heading."""
        self.set_font(FONT, "", 8.5)
        with self.table(col_widths=widths, text_align=align, headings_style=HEADING, line_height=4.6,
                        padding=(0.6, 1.2)) as table:
            for row in rows:
                cells = table.row()
                for text in row:
                    cells.cell(text)
        self.ln(2)

    def key_values(self, pairs: list[tuple[str, str]]) -> None:
        self.rows([["quantity", "value"], *[[k, v] for k, v in pairs]], widths=(50, 130))


def _sections_inputs(pdf: _Pdf, case: Case, document: dict) -> None:
    pdf.heading("1 Inputs")
    pdf.heading("Train" + ("s" if case.several_trains else ""), 2)
    trains = document.get("trains") or [dict(document.get("train", {}), name=train_cases(case)[0][0])]
    rows = [["train", "form", "models", "vehicles", "axles", "length [m]", "weight [kN]"]]
    for t in trains:
        rows.append([t.get("name", ""), t.get("kind", ""), ", ".join(t.get("models", [])),
                     str(t.get("n_vehicles", "")), str(t.get("n_axles", "")), number(t.get("length")),
                     number(t.get("weight", 0) / 1e3)])
    pdf.rows(rows)
    if case.vehicle is not None:
        v = case.vehicle
        pdf.paragraph(f"Vehicle ({v.model}): car body m_c = {number(v.car_body.mass)} kg, "
                      f"J_c = {number(v.car_body.pitch_inertia)} kg m²; bogie m_t = {number(v.bogie.mass)} kg, "
                      f"J_t = {number(v.bogie.pitch_inertia)} kg m²; wheelset m_w = {number(v.wheelset.mass)} kg; "
                      f"L1 = {v.geometry.L1:g} m, L2 = {v.geometry.L2:g} m, Lt = {v.geometry.Lt:g} m"
                      + "".join(f"; {stage} k = {number(s.stiffness)} N/m, c = {number(s.damping)} N s/m"
                                for stage, s in (("primary", v.primary), ("secondary", v.secondary)) if s))
    for name, sub in train_cases(case):
        train = sub.single_train
        if train.kind == "uniform":
            pdf.paragraph(f"{name}: {train.n_vehicles} vehicles, Ld = {train.Ld:g} m")
        elif train.kind == "axles":
            pdf.paragraph(f"{name}: {len(train.axles)} axles, x [m] behind the first axle / load [kN]: "
                          + ", ".join(f"{a.x:g}/{a.load / 1e3:g}" for a in train.axles), size=7.5)
    pdf.heading("Track", 2)
    if case.track is None:
        pdf.paragraph("None: the wheels run on the decks.")
    else:
        t = case.track
        pdf.key_values([("approaches (left, right)", f"{t.left_approach:g} m, {t.right_approach:g} m"),
                        ("rail E, I, m", f"{number(t.rail.E)} Pa, {number(t.rail.I)} m⁴, "
                                         f"{number(t.rail.mass_per_length)} kg/m"),
                        ("rail damping ratio, ends", f"{t.rail.damping_ratio:g}, {t.rail_ends}"),
                        ("rail bed k_rb, c_rb", f"{number(t.bed.stiffness)} N/m², {number(t.bed.damping)} N s/m²")])
    pdf.heading("Bridges", 2)
    rows = [["bridge", "spans [m]", "E [Pa]", "I [m⁴]", "m [kg/m]", "ζ [-]"]]
    for i, b in enumerate(case.bridges):
        rows.append([str(i), " + ".join(f"{s:g}" for s in b.spans), number(b.E), number(b.I),
                     number(b.mass_per_length), f"{b.damping_ratio:g}"])
    pdf.rows(rows)
    pdf.heading("Mesh and analysis", 2)
    a, speeds = case.analysis, document["speeds"]
    integrator = a.integrator.model_dump()
    run = (f"{len(speeds)} speeds from {speed_text(speeds[0])} to {speed_text(speeds[-1])}" if speeds
           else "no speed run")
    pdf.key_values([("element length l", f"{case.mesh.element_length:g} m"), ("speeds run", run),
                    ("train acceleration", f"{a.acceleration:g} m/s²"),
                    ("time steps over the passage", f"{a.time_steps}" + (f", Δt ≤ {a.dt_max:g} s" if a.dt_max else "")),
                    ("integrator", ", ".join(f"{k} = {v}" for k, v in integrator.items())),
                    ("free vibration after the passage", f"{a.free_vibration_time:g} s"),
                    ("solution", a.solution + (" (modal path used)" if document["solver"].get("solution") else ""))])
    if case.irregularity is not None:
        described = document.get("irregularity") or {}
        pdf.paragraph("Irregularity: " + ", ".join(f"{k} = {v}" for k, v in described.items()))
    if case.checks is not None:
        c = case.checks
        pdf.paragraph(f"Code checks: design speed v_d = {speed_text(c.design_speed)}, checked up to 1.2 v_d; "
                      f"track {c.track}, comfort {c.comfort}, deflection limit L/{c.deflection_span_ratio:g}.")


def _section_model(pdf: _Pdf, case: Case, document: dict) -> None:
    pdf.heading("2 Model")
    solver = document["solver"]
    pdf.paragraph(f"{solver['n_dof']} degrees of freedom"
                  + (f", {solver['n_wheels']} wheels" if "n_wheels" in solver else "")
                  + f"; solved by ttbi {solver['version']}.")
    pdf.heading("Natural frequencies of the bridges", 2)
    n = min(MODES_SHOWN, min(len(m["frequency_hz"]) for m in document["bridge_modes"]))
    rows = [["bridge"] + [f"f{k + 1} [Hz]" for k in range(n)]]
    for m in document["bridge_modes"]:
        rows.append([str(m["bridge"])] + [number(f) for f in m["frequency_hz"][:n]])
    pdf.rows(rows)
    pdf.heading("Resonance speeds v = d·f1/n", 2)
    for name, sub in train_cases(case):
        d, how = characteristic_length(sub)
        if d is None:
            pdf.paragraph(f"{name}: none ({how}).")
            continue
        pdf.paragraph(f"{name}: {how}.")
        rows = [["bridge, f1", *[f"n = {k}" for k in range(1, RESONANCES_SHOWN + 1)]]]
        for m in document["bridge_modes"]:
            f1 = m["frequency_hz"][0]
            rows.append([f"{m['bridge']}, {f1:.4g} Hz"] + [f"{v:.4g} m/s\n{v * KMH_PER_MS:.4g} km/h"
                                                            for v in resonance_speeds(d, f1, RESONANCES_SHOWN)])
        pdf.rows(rows)


def _section_checks(pdf: _Pdf, document: dict) -> None:
    checks = document.get("checks")
    pdf.heading("3 Code checks")
    if checks is None:
        pdf.paragraph("The case asks for no code check (no checks block).")
        return
    verdict = "PASS" if checks["passed"] else "FAIL"
    pdf.paragraph(f"Design speed v_d = {speed_text(checks['design_speed'])}; speeds up to 1.2 v_d = "
                  f"{speed_text(checks['max_speed'])} checked ({checks['speeds_checked']} speeds). Overall: {verdict}.")
    rows = [["check", "clause", "limit", "value", "speed", "where", "result"]]
    for it in checks["items"]:
        unit = "" if it["unit"] == "-" else f" {plots.PRETTY_UNITS.get(it['unit'], it['unit'])}"
        where = ", ".join(str(w) for w in (it.get("monitor"), it.get("train")) if w) or it.get("reason", "")
        result = {"pass": "PASS", "fail": "FAIL"}.get(it["status"], it["status"].replace("_", " "))
        rows.append([it["id"].replace("_", " "), it["clause"],
                     "–" if it["limit"] is None else f"{number(it['limit'])}{unit}",
                     "–" if it["value"] is None else f"{number(it['value'])}{unit}",
                     "–" if it["speed"] is None else f"{it['speed']:.4g} m/s\n{it['speed'] * KMH_PER_MS:.4g} km/h",
                     where, result])
    pdf.rows(rows, widths=(30, 30, 20, 20, 22, 38, 20))
    for note in checks.get("notes", []):
        pdf.paragraph(f"Note: {note}")


def _peak_rows(document: dict, monitor: str) -> list[list[str]]:
    """Per quantity and statistic of a monitor: the largest value and the speed where it occurs."""
    rows = [["quantity", "largest", "at speed", "static"]]
    entry = document["monitors"][monitor]
    for quantity in ("displacement", "acceleration", "moment"):
        block = entry.get(quantity)
        if not block:
            continue
        for stat in ("max", "max_abs", "filtered_max_abs", "dmf"):
            values = block.get(stat)
            if not values or all(v is None for v in values):
                continue
            i = max((k for k, v in enumerate(values) if v is not None), key=lambda k: values[k])
            unit = "" if stat == "dmf" else plots.PRETTY_UNITS.get(block["unit"], block["unit"])
            static = block.get("static_max") if stat == "max" else None
            label = "max |a| filtered" if stat == "filtered_max_abs" else plots.STAT_LABELS.get(stat, stat)
            rows.append([f"{quantity} {label}",
                         f"{number(values[i])} {unit}", speed_text(document["speeds"][i]),
                         "" if static is None else f"{number(static)} {unit}"])
    return rows


def _figure_png(document: dict, name: str) -> bytes:
    """A figure of :mod:`solver.post.plots` with km/h on a second speed axis at the top."""
    ax = plots.draw_figure(document, name)
    ax.set_title("")  # the report's headings say what it is
    plots.add_kmh_axis(ax)
    return plots.figure_bytes(ax.figure, "png", dpi=FIGURE_DPI)


def _section_monitors(pdf: _Pdf, document: dict) -> None:
    pdf.heading("4 Monitors")
    names = plots.figure_names(document)
    for monitor in document["monitors"]:
        pdf.heading(plots.monitor_label(document, monitor), 2)
        pdf.rows(_peak_rows(document, monitor), widths=(62, 36, 50, 32))
        figures = [n for n in names if n.startswith(f"{monitor}-")]
        for k, name in enumerate(figures):
            if k % 2 == 0:
                if pdf.get_y() > 297 - 15 - 58:
                    pdf.add_page()
                y = pdf.get_y()
            pdf.image(io.BytesIO(_figure_png(document, name)), x=15 + (k % 2) * (FIGURE_WIDTH + 4), y=y,
                      w=FIGURE_WIDTH)
            if k % 2 == 1 or k == len(figures) - 1:
                pdf.set_y(y + FIGURE_WIDTH * 4.0 / 6.4 + 2)
    for name, heading in ((plots.CONTACT_FIGURE, "Wheel–rail contact force"),
                          (plots.SAFETY_FIGURE, "Running safety: wheel unloading")):
        if name not in names:
            continue
        pdf.heading(heading, 2)
        if name == plots.SAFETY_FIGURE:
            pdf.rows(_safety_rows(document), widths=(62, 36, 50, 32))
        if pdf.get_y() > 297 - 15 - 58:
            pdf.add_page()
        pdf.image(io.BytesIO(_figure_png(document, name)), w=FIGURE_WIDTH)


def _safety_rows(document: dict) -> list[list[str]]:
    """The largest unloading ratio (filtered, raw), contact force and contact-loss time, and where."""
    safety = document["running_safety"]
    rows = [["quantity", "largest", "at speed", ""]]
    for key, label, unit in (("unloading_ratio", "unloading ratio ΔP/P, filtered", ""),
                             ("unloading_ratio_raw", "unloading ratio ΔP/P, raw", ""),
                             ("max_contact_force", "contact force", " N"),
                             ("contact_loss_time", "time without contact", " s")):
        values = safety[key]
        if all(v is None for v in values):
            continue
        i = max((k for k, v in enumerate(values) if v is not None), key=lambda k: values[k])
        rows.append([label, f"{number(values[i])}{unit}", speed_text(document["speeds"][i]), ""])
    rows.append(["contact losses over the bridges", str(safety.get("contact_loss_count", 0)), "", ""])
    return rows


def _percent(change: float | None) -> str:
    return "–" if change is None else f"{100 * change:.3g} %"


def _convergence_rows(block: dict) -> list[list[str]]:
    """Per reported peak: where it governs, its changes with Δt/2 and with the elements halved, the tolerance."""
    rows = [["peak", "at speed", "change Δt/2", "change l/2", "tolerance", "result"]]
    for it in block["items"]:
        what = " ".join(str(w) for w in (it.get("monitor") or "contact", it["quantity"], it["stat"], it.get("train"))
                        if w)
        of = " of P" if it["group"] == "contact" else ""
        rows.append([what, speed_text(it["speed"]), _percent(it["change_dt_half"]), _percent(it["change_l_half"]),
                     f"{100 * it['tolerance']:g} %{of}", "EXCEEDED" if it["exceeded"] else "within"])
    return rows


def _section_closing(pdf: _Pdf, document: dict) -> None:
    pdf.heading("5 Convergence")
    if "convergence" in document:
        block = document["convergence"]
        pdf.paragraph("The governing speeds solved again with " + " and with ".join(block["refinements"].values())
                      + ": the change of each reported peak (relative; the contact force's over the static wheel "
                      "load P).")
        pdf.rows(_convergence_rows(block), widths=(58, 34, 22, 22, 24, 20))
    else:
        pdf.paragraph("No convergence check was run for these results.")
    pdf.heading("6 Warnings")
    if document["warnings"]:
        for w in document["warnings"]:
            pdf.paragraph(f"• {w}")
    else:
        pdf.paragraph("None.")


def report_case(document: dict, case_document: dict | None = None) -> Case:
    """The case of a results document (or ``case_document`` where given), parsed as it was run
    (:func:`solver.case.upgrade_stored_case`: the case of results written before a change of the case schema
    keeps its meaning).

    Raises
    ------
    ReportError
        If there is no case or it is not valid.
    """
    data = case_document if case_document is not None else document.get("case")
    if data is None:
        raise ReportError("the results document carries no case (written by an older ttbi): give the case too")
    try:
        return parse_case(upgrade_stored_case(data))
    except ValueError as exc:
        raise ReportError(f"the case of the results is not valid: {exc}") from None


def report_pdf(document: dict, case_document: dict | None = None) -> bytes:
    """The calculation report of the results ``document`` as PDF bytes (the case: the document's own, or
    ``case_document``).

    Raises
    ------
    ReportError
        If the document carries no valid case.
    """
    case = report_case(document, case_document)
    run = case.model_dump(mode="json")
    sha = document.get("case_sha256") if case_document is None else None
    sha = sha or case_sha256(run)
    version = document["solver"]["version"]
    pdf = _Pdf(f"Calculation report: {document['case_name']}", version, sha)
    pdf.add_page()
    pdf.set_font(FONT, "B", 16)
    pdf.multi_cell(0, 8, "Calculation report", new_x="LMARGIN", new_y="NEXT")
    pdf.set_font(FONT, "B", 11)
    pdf.multi_cell(0, 6, document["case_name"], new_x="LMARGIN", new_y="NEXT")
    pdf.ln(1)
    pdf.key_values([("software", f"ttbi {version} (train–track–bridge interaction, Lou, Yu & Zeng 2007)"),
                    ("case SHA-256", sha), ("results", f"{len(document['speeds'])} speeds"
                                            + (", partial" if document.get("partial") else ""))])
    _sections_inputs(pdf, case, document)
    _section_model(pdf, case, document)
    _section_checks(pdf, document)
    _section_monitors(pdf, document)
    _section_closing(pdf, document)
    return bytes(pdf.output())
