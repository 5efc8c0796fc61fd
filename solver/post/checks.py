"""Code checks of a results document: EN 1990 Annex A2 and EN 1991-2 (high-speed dynamic analysis).

Units: SI (m, s, N, m/s²); speeds in m/s.

Every check is evaluated over the speeds of the sweep up to 1.2 × the design
speed v_d (EN 1991-2, 6.4.6.2(1)) and reports its limit, the value, the speed
(and monitor, and train of an envelope) where it governs, and pass/fail:

* ``deck_acceleration`` — peak vertical deck acceleration of every bridge
  monitor, from accelerations low-pass filtered at f_c = max(30 Hz, 1.5 f1, f3)
  of the monitor's bridge (EN 1990 A2.4.4.2.1(4)P, the frequency band there),
  against 3.5 m/s² on ballasted track or 5 m/s² with direct fastening
  (A2.4.4.2.1(4)P, γ_bt and γ_df).  The raw (unfiltered) peak is kept beside it.
* ``deck_deflection`` — peak vertical deflection of every bridge monitor against
  L/``deflection_span_ratio`` of the monitor's span (default L/600, the limit of
  EN 1990 A2.4.4.2.3(1), there under LM71; here applied to the case's trains).
* ``dynamic_enhancement_displacement`` / ``dynamic_enhancement_moment`` —
  φ′_dyn = max(y_dyn/y_stat) − 1 (EN 1991-2, 6.4.6.5(3)) over the bridge
  monitors, y_stat the static response to the same train.  The code uses it in
  a combination rather than against a limit: reported, or checked against
  ``dynamic_enhancement_limit`` where the case gives one.
* ``car_body_acceleration`` — peak vertical car-body acceleration of the vehicle
  monitors against the comfort level of EN 1990 A2.4.4.3.1, Table A2.9
  (very good 1.0, good 1.3, acceptable 2.0 m/s²).  Needs trains of real
  vehicles: not applicable to moving forces.
* ``wheel_unloading`` — the largest wheel unloading ratio ΔP/P = (P_h − R_h)/P_h over the bridges, R_h
  low-pass filtered at 20 Hz (:mod:`solver.post.safety`; the raw value beside it), against
  ``unloading_ratio_limit`` (default 0.6).  Not applicable to moving forces.
* ``contact_loss`` — the total time of lost contact (R_h ≤ 0) over the bridges at a speed, against
  ``contact_loss_time_limit`` (default 0 s: any loss fails).  Not applicable to moving forces.

The deck accelerations arrive filtered (:mod:`solver.post.signal`).
"""

from __future__ import annotations

import numpy as np

from solver.case import Case, Checks, train_cases
from solver.model.trains import train_layout

#: EN 1990 A2.4.4.2.1(4)P: maximum peak deck acceleration [m/s²] by track form.
DECK_ACCELERATION_LIMIT = {"ballasted": 3.5, "direct_fastening": 5.0}
#: EN 1990 A2.4.4.3.1, Table A2.9: vertical car-body acceleration b_v [m/s²] by level of comfort.
COMFORT_LIMIT = {"very_good": 1.0, "good": 1.3, "acceptable": 2.0}
#: Where the running-safety limits come from (the limits themselves are the case's ``checks``).
UNLOADING_CLAUSE = "running safety: wheel unloading ratio ΔP/P (default limit 0.6: set the one your code gives)"
CONTACT_LOSS_CLAUSE = "running safety: the wheels stay in contact with the rail over the bridges"
#: EN 1991-2, 6.4.6.2(1): speeds up to this factor × the design (maximum line) speed.
SPEED_FACTOR = 1.2


def _governing(rows: list[tuple[float, float, str, int]]):
    """The row (utilisation, value, monitor, speed index) of largest utilisation, or None."""
    rows = [r for r in rows if r[0] is not None and np.isfinite(r[0])]
    return max(rows, key=lambda r: r[0]) if rows else None


def _item(check_id: str, clause: str, quantity: str, unit: str, limit: float | None, best, speeds,
          trains: list | None, **extra) -> dict:
    out = {"id": check_id, "clause": clause, "quantity": quantity, "unit": unit, "limit": limit}
    if best is None:
        out.update(value=None, speed=None, monitor=None, passed=None, status="not_evaluated", **extra)
        return out
    _, value, monitor, i = best
    out.update(value=float(value), speed=float(speeds[i]), monitor=monitor)
    if trains is not None and trains[i] is not None:
        out["train"] = trains[i]
    if limit is None:
        out.update(passed=None, status="reported")
    else:
        out.update(passed=bool(value <= limit), status="pass" if value <= limit else "fail")
    out.update(extra)
    return out


def evaluate_checks(case: Case, document: dict) -> dict:
    """The ``checks`` block of the results document ``document`` of ``case`` (whose ``checks`` is set).

    Per-speed values are read from the document's monitor blocks (of the envelope where the case runs
    several trains: its ``governing_train`` lists name the train at each speed)."""
    spec = case.checks
    if spec is None:
        raise ValueError("the case asks for no code checks (its checks field is not set)")
    v_max = SPEED_FACTOR * spec.design_speed
    speeds = document["speeds"]
    use = [i for i, v in enumerate(speeds) if v <= v_max * (1 + 1e-12)]
    notes = []
    if not speeds or speeds[-1] < v_max * (1 - 1e-12):
        top = f"{speeds[-1]:g}" if speeds else "nothing"
        notes.append(f"the sweep stops at {top} m/s, below 1.2 × v_d = {v_max:g} m/s: the checks do not cover "
                     "the whole range EN 1991-2 6.4.6.2(1) asks for")
    bridge = {n: e for n, e in document["monitors"].items() if e.get("on") == "bridge"}
    vehicle = {n: e for n, e in document["monitors"].items() if e.get("on") == "vehicle"}

    def trains_of(entry: dict, quantity: str, stat: str):
        return entry.get(quantity, {}).get("governing_train", {}).get(stat)

    # deck acceleration (filtered; raw kept)
    a_limit = spec.deck_acceleration_limit or DECK_ACCELERATION_LIMIT[spec.track]
    rows, raw_rows = [], []
    for name, e in bridge.items():
        if (acc := e.get("acceleration")) is None:  # no speed stored yet (partial results)
            continue
        filtered = acc.get("filtered_max_abs", acc["max_abs"])
        rows += [(filtered[i], filtered[i], name, i) for i in use]
        raw_rows += [(acc["max_abs"][i], acc["max_abs"][i], name, i) for i in use]
    best, raw = _governing(rows), _governing(raw_rows)
    acc_trains = trains_of(bridge[best[2]], "acceleration", "filtered_max_abs") if best else None
    items = [_item("deck_acceleration", "EN 1990 A2.4.4.2.1(4)P", "peak vertical deck acceleration, low-pass "
                   "filtered at max(30 Hz, 1.5 f1, f3)", "m/s^2", a_limit, best, speeds, acc_trains,
                   track=spec.track, raw_value=None if raw is None else float(raw[1]),
                   raw_speed=None if raw is None else float(speeds[raw[3]]),
                   filter=document.get("acceleration_filter"))]

    # deck deflection against L/ratio of the monitor's span
    rows = []
    for name, e in bridge.items():
        span = case.locate(e["x"], e.get("bridge")).span_length
        limit = span / spec.deflection_span_ratio
        if (d := e.get("displacement")) is None:
            continue
        rows += [(max(d["max"][i], -d["min"][i]) / limit, max(d["max"][i], -d["min"][i]), name, i) for i in use]
    best = _governing(rows)
    governing_limit = None if best is None else case.locate(bridge[best[2]]["x"], bridge[best[2]].get("bridge")) \
        .span_length / spec.deflection_span_ratio
    d_trains = trains_of(bridge[best[2]], "displacement", "max") if best else None
    items.append(_item("deck_deflection", "EN 1990 A2.4.4.2.3(1)", f"peak vertical deck deflection, limit "
                       f"L/{spec.deflection_span_ratio:g} of the monitor's span", "m", governing_limit, best, speeds,
                       d_trains,
                       **({} if best is None else {"span": case.locate(bridge[best[2]]["x"],
                                                                        bridge[best[2]].get("bridge")).span_length})))

    # dynamic enhancement φ'_dyn = max(y_dyn / y_stat) − 1
    for quantity in ("displacement", "moment"):
        rows = []
        for name, e in bridge.items():
            dmf = e.get(quantity, {}).get("dmf")
            if dmf:
                rows += [(dmf[i] - 1.0, dmf[i] - 1.0, name, i) for i in use if dmf[i] is not None]
        best = _governing(rows)
        q_trains = trains_of(bridge[best[2]], quantity, "dmf") if best else None
        items.append(_item(f"dynamic_enhancement_{quantity}", "EN 1991-2 6.4.6.5(3)",
                           f"φ'_dyn = max(y_dyn/y_stat) − 1 of the {quantity}", "-",
                           spec.dynamic_enhancement_limit, best, speeds, q_trains))

    # car-body comfort
    c_limit = spec.car_body_acceleration_limit or COMFORT_LIMIT[spec.comfort]
    clause = "EN 1990 A2.4.4.3.1 (Table A2.9)"
    rows = []
    for name, e in vehicle.items():
        rows += [(e["acceleration"]["max_abs"][i],) * 2 + (name, i) for i in use]
    best = _governing(rows)
    if best is None:
        if not any(car.has_dof for _, sub in train_cases(case) for car in train_layout(sub).cars):
            reason = ("the train is moving forces, which have no car body: the comfort check needs trains of real "
                      "vehicles (full or half model)")
        else:
            reason = "no speed in range" if vehicle else "the case has no vehicle monitor (on: vehicle) to check"
        items.append({"id": "car_body_acceleration", "clause": clause, "quantity": "peak vertical car-body "
                      "acceleration", "unit": "m/s^2", "limit": c_limit, "value": None, "speed": None,
                      "monitor": None, "passed": None, "status": "not_applicable", "reason": reason,
                      "comfort": spec.comfort})
    else:
        items.append(_item("car_body_acceleration", clause, "peak vertical car-body acceleration", "m/s^2", c_limit,
                           best, speeds, trains_of(vehicle[best[2]], "acceleration", "max_abs"), comfort=spec.comfort))
    items += _running_safety_items(spec, document, use)
    return {"design_speed": spec.design_speed, "max_speed": v_max, "speeds_checked": len(use),
            "notes": notes, "passed": all(it["passed"] is not False for it in items), "items": items}


def _running_safety_items(spec: Checks, document: dict, use: list[int]) -> list[dict]:
    """The wheel-unloading and contact-loss checks of the document's ``running_safety`` (not applicable to
    moving forces, which have no wheel dynamics)."""
    safety = document.get("running_safety")
    speeds = document["speeds"]
    checks = (("wheel_unloading", UNLOADING_CLAUSE, "wheel unloading ratio ΔP/P over the bridges, contact force "
               "low-pass filtered", "-", spec.unloading_ratio_limit, "unloading_ratio"),
              ("contact_loss", CONTACT_LOSS_CLAUSE, "total time of lost wheel–rail contact over the bridges", "s",
               spec.contact_loss_time_limit, "contact_loss_time"))
    items = []
    for check_id, clause, quantity, unit, limit, key in checks:
        if safety is None:
            items.append({"id": check_id, "clause": clause, "quantity": quantity, "unit": unit, "limit": limit,
                          "value": None, "speed": None, "monitor": None, "passed": None, "status": "not_applicable",
                          "reason": "the train is moving forces, which have no wheel dynamics: running safety needs "
                                    "trains of real vehicles (full or half model)"})
            continue
        values = safety[key]
        best = _governing([(values[i], values[i], "wheels", i) for i in use if values[i] is not None])
        trains = safety.get("governing_train", {}).get(key)
        extra = {}
        if key == "unloading_ratio":
            raw = _governing([(v, v, "wheels", i) for i in use if (v := safety["unloading_ratio_raw"][i]) is not None])
            extra = {"raw_value": None if raw is None else float(raw[1]),
                     "raw_speed": None if raw is None else float(speeds[raw[3]]), "filter": safety.get("filter")}
        items.append(_item(check_id, clause, quantity, unit, limit, best, speeds, trains, **extra))
    return items


def summary_lines(checks: dict) -> list[str]:
    """One line per check, e.g. ``deck_acceleration: 2.31 m/s^2 at 97 m/s (bridge_mid) ≤ 3.5: pass``."""
    lines = []
    for it in checks["items"]:
        if it["value"] is None:
            lines.append(f"{it['id']}: {it['status'].replace('_', ' ')}"
                         + (f" ({it['reason']})" if it.get("reason") else ""))
            continue
        where = f" at {it['speed']:g} m/s ({it['monitor']}" + (f", {it['train']}" if it.get("train") else "") + ")"
        limit = "" if it["limit"] is None else f" vs limit {it['limit']:.4g}"
        lines.append(f"{it['id']}: {it['value']:.4g} {it['unit']}{where}{limit}: {it['status']} [{it['clause']}]")
    return lines
