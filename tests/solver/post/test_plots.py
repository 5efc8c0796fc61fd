"""solver.post.plots on a small hand-made results document: labels with units, line data, files, no pyplot."""

import subprocess
import sys
import xml.etree.ElementTree as ET
from pathlib import Path

import matplotlib

matplotlib.use("Agg")

import numpy as np
import pytest
from matplotlib.figure import Figure

from solver.post import plots
from solver.post.results import results_schema

ROOT = Path(__file__).resolve().parents[3]

NAME = "Test <case> & 'quotes' -- costs $5"


def document(name: str = NAME, scale: float = 1.0) -> dict:
    """Three speeds, a bridge monitor with DMFs (and a hogging dmf_min with a null), a vehicle monitor."""
    return {
        "schema": "ttbi.results/1",
        "case_name": name,
        "bridge_modes": [{"bridge": 0, "omega": [25.6, 102.5], "frequency_hz": [4.07, 16.3]}],
        "speeds": [90.0, 95.0, 100.0],
        "monitors": {
            "bridge_mid": {
                "on": "bridge", "x": 16.0,
                "displacement": {"unit": "m", "max": [0.006 * scale, 0.0066 * scale, 0.0065 * scale],
                                 "min": [-0.001, -0.0012, -0.0009], "static_max": 0.004, "static_min": -0.0004,
                                 "dmf": [1.5 * scale, 1.65 * scale, 1.625 * scale], "dmf_min": [2.5, None, 2.25]},
                "acceleration": {"unit": "m/s^2", "max_abs": [1.4, 1.9, 2.2]},
                "moment": {"unit": "N m", "max": [5.1e6, 5.5e6, 5.2e6], "min": [-1.1e6, -0.9e6, -0.6e6],
                           "static_max": 3.5e6, "static_min": 0.0,
                           "dmf": [1.457, 1.571, 1.486], "dmf_min": [None, None, None]},
            },
            "car_last_cg": {
                "on": "vehicle", "vehicle": -1, "point": "cg",
                "displacement": {"unit": "m", "max": [0.0017, 0.0018, 0.0019], "min": [0.0, -0.0001, 0.0]},
                "acceleration": {"unit": "m/s^2", "max_abs": [0.31, 0.42, 0.38]},
            },
        },
        "contact": {"unit": "N", "min_force": [131e3, 130e3, 129e3], "max_force": [139e3, 141e3, 141e3]},
        "warnings": [],
        "solver": {"version": "0+test", "n_dof": 302},
    }


def test_the_test_document_is_a_results_document():
    jsonschema = pytest.importorskip("jsonschema")
    jsonschema.validate(document(), results_schema())


def test_dmf_lines_are_the_documents_values():
    doc = document()
    ax = plots.plot_dmf(doc, "bridge_mid", "displacement")
    assert isinstance(ax.figure, Figure)
    dmf, dmf_min = ax.get_lines()[:2]
    np.testing.assert_array_equal(dmf.get_xdata(), [90.0, 95.0, 100.0])
    np.testing.assert_array_equal(dmf.get_ydata(), [1.5, 1.65, 1.625])
    np.testing.assert_array_equal(dmf_min.get_ydata(), [2.5, np.nan, 2.25])  # null → a gap
    assert ax.get_xlabel() == "train speed v [m/s]"
    assert "DMF" in ax.get_ylabel() and "[-]" in ax.get_ylabel()
    assert "Test <case> & 'quotes'" in ax.get_title()


def test_dmf_min_left_out_when_all_null():
    ax = plots.plot_dmf(document(), "bridge_mid", "moment")
    data = [line.get_ydata() for line in ax.get_lines()]
    assert len(data) == 2  # the DMF and the reference line at 1
    np.testing.assert_array_equal(data[0], [1.457, 1.571, 1.486])
    np.testing.assert_array_equal(data[1], [1.0, 1.0])


@pytest.mark.parametrize("quantity, unit", [("displacement", "[m]"), ("acceleration", "[m/s²]"), ("moment", "[N m]")])
def test_peak_axes_name_the_quantity_and_unit(quantity, unit):
    doc = document()
    ax = plots.plot_peaks(doc, "bridge_mid", quantity)
    assert ax.get_ylabel().endswith(unit)
    assert ax.get_xlabel().endswith("[m/s]")
    block = doc["monitors"]["bridge_mid"][quantity]
    data = [line.get_ydata() for line in ax.get_lines()]
    if quantity == "acceleration":
        np.testing.assert_array_equal(data[0], block["max_abs"])
    else:  # max, static max, min, static min
        np.testing.assert_array_equal(data[0], block["max"])
        np.testing.assert_array_equal(data[1], [block["static_max"]] * 2)
        np.testing.assert_array_equal(data[2], block["min"])


def test_vehicle_monitor_peaks():
    ax = plots.plot_peaks(document(), "car_last_cg", "acceleration")
    np.testing.assert_array_equal(ax.get_lines()[0].get_ydata(), [0.31, 0.42, 0.38])
    assert "vehicle -1, cg" in ax.get_title()


def test_compare_overlays_cases_with_a_legend():
    docs = [document("whole vehicle"), document("half vehicle", scale=0.5)]
    ax = plots.plot_compare(docs, "bridge_mid", "displacement", "max")
    assert [t.get_text() for t in ax.get_legend().get_texts()] == ["whole vehicle", "half vehicle"]
    np.testing.assert_array_equal(ax.get_lines()[1].get_ydata(), [0.003, 0.0033, 0.00325])
    assert ax.get_ylabel() == "maximum vertical displacement [m]"
    ax = plots.plot_compare(docs, "bridge_mid", "acceleration", "max_abs", labels=["A", "B"])
    assert [t.get_text() for t in ax.get_legend().get_texts()] == ["A", "B"]
    assert ax.get_ylabel().endswith("[m/s²]")


def test_drawing_on_given_axes():
    fig = Figure()
    left, right = fig.subplots(1, 2)
    assert plots.plot_dmf(document(), "bridge_mid", "displacement", ax=left) is left
    assert plots.plot_compare([document()], "bridge_mid", "moment", "dmf", ax=right) is right
    assert len(fig.axes) == 2


def test_missing_things_are_key_errors():
    with pytest.raises(KeyError, match="nowhere"):
        plots.plot_peaks(document(), "nowhere", "displacement")
    with pytest.raises(KeyError, match="moment"):
        plots.plot_peaks(document(), "car_last_cg", "moment")
    with pytest.raises(KeyError, match="DMF"):
        plots.plot_dmf(document(), "car_last_cg", "displacement")
    with pytest.raises(ValueError):
        plots.plot_compare([document()], "bridge_mid", "displacement", "median")
    with pytest.raises(KeyError):
        plots.render_figure(document(), "bridge_mid-velocity-peak", "png")


def test_png_and_svg_bytes():
    fig = plots.plot_dmf(document(), "bridge_mid", "displacement").figure
    png = plots.figure_bytes(fig, "png")
    assert png[:8] == b"\x89PNG\r\n\x1a\n"
    svg = plots.figure_bytes(fig, "svg")
    root = ET.fromstring(svg)  # the case name's <, &, ' and -- are escaped
    assert root.tag.endswith("svg")
    texts = "".join(root.itertext())
    assert "Test <case> & 'quotes' -- costs $5" in texts
    with pytest.raises(ValueError):
        plots.figure_bytes(fig, "gif")


def test_figure_names_and_written_files(tmp_path):
    doc = document()
    expected = ["bridge_mid-displacement-dmf", "bridge_mid-displacement-peak", "bridge_mid-acceleration-peak",
                "bridge_mid-moment-dmf", "bridge_mid-moment-peak",
                "car_last_cg-displacement-peak", "car_last_cg-acceleration-peak", "contact-force-peak"]
    assert plots.figure_names(doc) == expected
    written = plots.write_figures(doc, tmp_path)
    assert sorted(p.name for p in written) == sorted(f"{n}.{f}" for n in expected for f in ("png", "svg"))
    for path in written:
        if path.suffix == ".png":
            assert path.read_bytes()[:4] == b"\x89PNG"
        else:
            ET.parse(path)
    svg = plots.render_figure(doc, "contact-force-peak", "svg")
    assert "contact force [N]" in "".join(ET.fromstring(svg).itertext())


def test_no_pyplot_is_imported():
    code = ("import sys, solver.post.plots as p; from tests.solver.post.test_plots import document; "
            "p.render_figure(document(), 'bridge_mid-displacement-dmf', 'png'); "
            "sys.exit('matplotlib.pyplot' in sys.modules)")
    root = Path(__file__).resolve().parents[3]
    subprocess.run([sys.executable, "-c", code], cwd=root, check=True, timeout=120)


def history(name: str = NAME) -> dict:
    """A time history of four samples (the shape of ``GET /v1/jobs/{id}/history``): a deck, a rail and a car-body
    monitor, a null where a wheel is off the track."""
    return {"schema": "ttbi.history/1", "case_name": name, "speed": 96.0,
            "units": {"time": "s", "displacement": "m", "acceleration": "m/s^2", "moment": "N m", "contact": "N"},
            "time": [0.0, 0.1, 0.2, 0.3],
            "monitors": {
                "bridge_mid": {"on": "bridge", "x": 16.0, "added": False, "displacement": [0.0, 0.002, 0.004, None],
                               "acceleration": [0.0, 0.5, -0.7, 0.2]},
                "rail_mid": {"on": "rail", "x": 16.0, "added": True, "displacement": [0.0, 0.0021, 0.0041, 0.001],
                             "acceleration": [0.0, 0.6, -0.8, 0.3]},
                "car_first_cg": {"on": "vehicle", "vehicle": 0, "point": "cg", "added": True,
                                 "displacement": [0.0, 0.001, 0.0015, 0.002], "acceleration": [0.0, 0.1, 0.2, 0.1]}},
            "contact": {"min": [None, 120e3, 110e3, 125e3], "max": [None, 150e3, 160e3, 140e3]}}


def test_history_lines_are_the_monitors_series_scaled_with_gaps_for_null():
    ax = plots.plot_history(history(), "displacement", ("bridge", "rail"), scale=1e3, ylabel="displacement [mm]",
                            title="Deck (and rail) displacement")
    lines = {line.get_label(): line for line in ax.get_lines()}
    assert list(lines) == ["bridge_mid", "rail_mid (added)"]
    np.testing.assert_array_equal(lines["bridge_mid"].get_xdata(), [0.0, 0.1, 0.2, 0.3])
    np.testing.assert_allclose(lines["bridge_mid"].get_ydata(), [0.0, 2.0, 4.0, np.nan])
    assert ax.get_ylabel() == "displacement [mm]" and ax.get_xlabel() == "time t [s]"
    title = ax.get_title()
    assert title.startswith("Deck (and rail) displacement at v = 96 m/s (345.6 km/h)\n") and r"costs \$5" in title


def test_history_contact_is_min_and_max_over_the_wheels_in_si_by_default():
    ax = plots.plot_history(history(), "contact")
    assert [line.get_label() for line in ax.get_lines()] == ["min over the wheels", "max over the wheels"]
    np.testing.assert_allclose(ax.get_lines()[1].get_ydata(), [np.nan, 150e3, 160e3, 140e3])
    assert ax.get_ylabel() == "contact [N]"
    empty = plots.plot_history(history(), "acceleration", ("nowhere",))
    assert not empty.get_lines() and empty.texts[0].get_text() == "no monitor of this kind"
