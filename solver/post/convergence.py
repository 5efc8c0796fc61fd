"""The convergence block of the results: the reported peaks solved again with Δt/2 and with the elements halved.

Units: SI; changes are fractions (0.005 = 0.5 %).

The reported peaks (:func:`reported_peaks`), each with the tolerance of its group (:data:`TOLERANCE`):

* bridge monitors — displacement max, moment max, deck acceleration max |a| (filtered as reported): 0.5 %;
* rail monitors — displacement max: 1 %;
* car bodies (vehicle monitors) — acceleration max |a|: 3 %;
* contact over the bridges — the smallest and the largest force, changes over the largest static wheel
  load P of the train: 3 % of P (trains of vehicles with DOFs only: a moving force carries P exactly).

The governing run of a peak is the (train, speed) where the sweep's value is largest (smallest for the
smallest contact force); the governing runs, deduplicated (:func:`governing_runs`), are solved again in the
cases of :func:`convergence_cases` and :func:`convergence_block` compares their peaks with the sweep's.  A
peak's change is |v′ − v|/|v| (contact: |v′ − v|/P) for each refinement; it is ``exceeded`` where either
is above the tolerance.  Everything here reads per-speed results (:func:`solver.sweep.solve_speed`), so the
command line and the service build the same block.
"""

from __future__ import annotations

from dataclasses import dataclass

from solver.case import Case, train_cases
from solver.case.refine import refined_case
from solver.model import monitor_specs
from solver.model.vehicles import build_vehicles

#: Largest change of a reported peak under refinement, per group [-].
TOLERANCE = {"bridge": 0.005, "rail": 0.01, "car_body": 0.03, "contact": 0.03}
#: The refinements: name → (time, space) factors of :func:`solver.case.refine.refined_case`.
REFINEMENTS = {"dt_half": (2, 1), "l_half": (1, 2)}
REFINEMENT_TEXT = {"dt_half": "Δt/2 (analysis.time_step_refinement × 2)",
                   "l_half": "elements halved (mesh.element_length and the rail's / 2)"}

Run = tuple[int, int]  # (train t, speed position j): speed index t·S + j of the job


@dataclass(frozen=True)
class Peak:
    """A reported peak: its group (a key of :data:`TOLERANCE`), monitor (None for contact), quantity, stat and
    unit; ``largest``: the sweep's governing value is its largest (else its smallest)."""

    group: str
    monitor: str | None
    quantity: str
    stat: str
    unit: str
    largest: bool = True

    def value(self, result: dict) -> float | None:
        """The peak in a per-speed result, or None where the result has none."""
        if self.monitor is None:
            return (result.get("contact") or {}).get(self.stat) if result.get("running_safety") is not None else None
        return result["monitors"].get(self.monitor, {}).get(self.quantity, {}).get(self.stat)


def reported_peaks(case: Case) -> list[Peak]:
    """The peaks the convergence block checks (module docstring), over the monitors of every train."""
    peaks: dict[tuple, Peak] = {}
    for _, sub in train_cases(case):
        for spec in monitor_specs(sub):
            if spec.on == "bridge":
                rows = [("displacement", "max", "m"), ("moment", "max", "N m"),
                        ("acceleration", "filtered_max_abs", "m/s^2")]
            elif spec.on == "rail":
                rows = [("displacement", "max", "m")]
            else:
                rows = [("acceleration", "max_abs", "m/s^2")]
            group = {"bridge": "bridge", "rail": "rail", "vehicle": "car_body"}[spec.on]
            for quantity, stat, unit in rows:
                peaks.setdefault((spec.name, quantity, stat), Peak(group, spec.name, quantity, stat, unit))
    peaks[("contact", "min")] = Peak("contact", None, "contact_force", "min", "N", largest=False)
    peaks[("contact", "max")] = Peak("contact", None, "contact_force", "max", "N")
    return list(peaks.values())


def governing(case: Case, results: dict[Run, dict]) -> list[tuple[Peak, Run]]:
    """Each reported peak that the results have, with the run where the sweep's value governs."""
    out = []
    for peak in reported_peaks(case):
        values = [(v, run) for run, r in sorted(results.items()) if (v := peak.value(r)) is not None]
        if values:
            pick = max if peak.largest else min
            out.append((peak, pick(values, key=lambda item: item[0])[1]))
    return out


def governing_runs(case: Case, results: dict[Run, dict]) -> list[Run]:
    """The governing runs of the reported peaks, deduplicated, in order: the runs a convergence check solves."""
    return sorted({run for _, run in governing(case, results)})


def convergence_cases(case: Case) -> dict[str, list[Case]]:
    """Per refinement (:data:`REFINEMENTS`) the refined one-train case of each train
    (:func:`solver.case.train_cases`), its monitors pinned to the train's (the default monitors sit at the
    node nearest midspan, which may move with the mesh)."""
    pinned = [sub.model_copy(update={"monitors": monitor_specs(sub)}) for _, sub in train_cases(case)]
    return {name: [refined_case(sub, time, space) for sub in pinned] for name, (time, space) in REFINEMENTS.items()}


def _change(peak: Peak, value: float | None, refined: float | None, wheel_load: float) -> float | None:
    if value is None or refined is None:
        return None
    scale = wheel_load if peak.group == "contact" else abs(value)
    return abs(refined - value) / scale if scale > 0 else None


def convergence_block(case: Case, speeds: list[float], results: dict[Run, dict],
                      refined: dict[str, dict[Run, dict]]) -> dict:
    """The ``convergence`` block: ``results`` are the sweep's per-speed results by run (train, speed position),
    ``refined[name][run]`` those of the refinement ``name`` at the governing runs."""
    subs = train_cases(case)
    loads = [float(build_vehicles(sub).load.max()) for _, sub in subs]
    named = case.several_trains
    items = []
    for peak, run in governing(case, results):
        t, j = run
        value = peak.value(results[run])
        item = {"group": peak.group, "monitor": peak.monitor, "quantity": peak.quantity, "stat": peak.stat,
                "unit": peak.unit, "speed": speeds[j], "value": value}
        if named:
            item["train"] = subs[t][0]
        exceeded = False
        for name in REFINEMENTS:
            other = refined.get(name, {}).get(run)
            v = None if other is None else peak.value(other)
            change = _change(peak, value, v, loads[t])
            item[f"value_{name}"], item[f"change_{name}"] = v, change
            exceeded |= change is not None and change > TOLERANCE[peak.group]
        item.update(tolerance=TOLERANCE[peak.group], exceeded=exceeded)
        items.append(item)
    runs = []
    for run in governing_runs(case, results):
        entry = {"speed": speeds[run[1]], "dt": results[run]["dt"], "element_length": case.mesh.element_length,
                 "element_length_half": case.mesh.element_length / REFINEMENTS["l_half"][1]}
        if named:
            entry["train"] = subs[run[0]][0]
        if (fine := refined.get("dt_half", {}).get(run)) is not None:
            entry["dt_half"] = fine["dt"]
        runs.append(entry)
    return {"tolerance": dict(TOLERANCE), "refinements": dict(REFINEMENT_TEXT), "runs": runs, "items": items,
            "passed": not any(it["exceeded"] for it in items)}


def convergence_warnings(block: dict) -> list[str]:
    """One warning per peak whose change exceeds its tolerance."""
    out = []
    for it in block["items"]:
        if not it["exceeded"]:
            continue
        what = it["monitor"] or "contact"
        changes = ", ".join(f"{100 * it[f'change_{name}']:.3g} % with {REFINEMENT_TEXT[name].split(' (')[0]}"
                            for name in REFINEMENTS if it[f"change_{name}"] is not None)
        of = " of P" if it["group"] == "contact" else ""
        train = f", {it['train']}" if it.get("train") else ""
        out.append(f"not converged: {what} {it['quantity']} {it['stat']} at {it['speed']:g} m/s{train} changes by "
                   f"{changes}, above the tolerance of {100 * it['tolerance']:g} %{of} (refine the mesh or the time "
                   f"step)")
    return out
