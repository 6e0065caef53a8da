"""Issue 15's three open questions of the thesis, each a hypothesis tested against every printed table entry.

1. What the observer of vehicles 4 and 8 measures (:func:`measurement_question`).
2. How the thesis read its peaks, and when its on/off dampers switched (:func:`peak_question`,
   :func:`print_interval_scan`, :func:`switching_question`).
3. Why vehicle 2's step J1 is .0021 in Table 3.2 (:func:`vehicle2_question`).

Each question compares readings (:mod:`modelgen.thesis.readings`): the list of table entries a
reading changes, with the printed value and ours before and after, so that a reading is judged by
every entry at once, not by the one it was proposed for.
"""

from __future__ import annotations

import dataclasses
from functools import lru_cache

import numpy as np
from scipy.optimize import minimize_scalar

from ..linear.controllers import LinearController
from ..parameters import APPENDIX_A
from ..simulation.methods import largest_stable_step
from ..simulation.simulate import simulate
from ..symbolic.vehicle7dof import CORNERS, ROAD_HEIGHT_STATES, VEHICLE_STATES
from . import transcription
from .metrics import PRINT_INTERVAL, QUANTITIES, printed_times, table_entries
from .readings import compare
from .roadfit import road_case
from .study import (PRINTED_DECIMALS, chapter7, records_from_entries, response_reductions, run_chapter6, run_study,
                    simulate_vehicle, table_records, tolerance)
from .switching import SWITCHED_VEHICLES, onoff_simulation
from .vehicles import (ALL_VEHICLES, DT, OBSERVER_MEASUREMENT, OBSERVER_MEASUREMENTS, check_gain_source,
                       semiactive_vehicle, thesis_gains, vehicle)

__all__ = [
    "measurement_question",
    "PEAK_COLUMNS",
    "print_interval_scan",
    "peak_question",
    "switching_question",
    "ROAD_MODES",
    "road_modes",
    "vehicle2_question",
]

_ALL = tuple(sorted(ALL_VEHICLES))


# --------------------------------------------------------------------------- 1: what the observer measures
#: The tables of the observer vehicles (4 and 8), on which the measurement is judged.
_OBSERVER_TABLES = ("4.3", "4.4", "6.5", "6.6")


def _observer_structure(gains, params):
    """What the measurement changes in vehicle 4's control law, and what it leaves alone.

    ``frequency_response_change`` is the largest change of ``|H|`` from a road height to bounce, pitch
    or roll over 0.1-20 Hz, relative to that response's peak.
    """
    v = {m: vehicle(4, gains, params, m) for m in OBSERVER_MEASUREMENTS}
    t, p = v["thesis"].controller, v["physical"].controller
    same = {k: bool(np.array_equal(getattr(t, k), getattr(p, k))) for k in ("Ac", "Bc", "Cc", "Dc")}
    poles = {m: np.sort_complex(x.poles()) for m, x in v.items()}
    road = (slice(None), ROAD_HEIGHT_STATES)
    f = np.geomspace(0.1, 20.0, 200)
    gain = {m: np.abs(x.loop(outputs=("z", "theta", "phi")).height_input_form().response(f)) for m, x in v.items()}
    scale = np.max(gain["thesis"], axis=2, keepdims=True)          # per output and road input: its largest response
    frequency = float(np.max(np.abs(gain["physical"] - gain["thesis"]) / scale))
    return {"observer_matrices_equal": same,
            "vehicle_columns_equal": bool(np.array_equal(t.M[:, VEHICLE_STATES], p.M[:, VEHICLE_STATES])),
            "road_columns_max": {m: float(np.max(np.abs(x.controller.M[road]))) for m, x in v.items()},
            "pole_difference": float(np.max(np.abs(poles["thesis"] - poles["physical"]))),
            "largest_pole": float(np.max(np.abs(poles["thesis"]))),
            "frequency_response_change": frequency}


@lru_cache(maxsize=4)
def measurement_question(gains: str = "thesis", params=None) -> dict:
    """Question 1: the observer fed ``y = C D x_tilde`` (as built) or the physical deflections.

    Every entry of Tables 3.1-4.4 and 6.1-6.6 for vehicles 1-8 with each measurement
    (:data:`~modelgen.thesis.vehicles.OBSERVER_MEASUREMENTS`), the peaks read as the study reads them.

    Returns
    -------
    dict
        ``reading`` (:class:`~modelgen.thesis.readings.Reading` from "thesis" to "physical");
        ``tables``: for each observer table, the sum of ``|ours / printed - 1|`` over its vehicle-4 or vehicle-8 values, per
        measurement; ``chapter7``: ``{vehicle: {"stated": percent, measurement: ours}}`` for 4 and 8;
        ``stated_peaks``: the text's peak reductions of vehicles 4 and 8 (``{(vehicle, road, measure,
        motion): {"stated": percent, measurement: ours}}``; not table entries, not in ``adopt``);
        ``structure``: what the measurement changes in the control law (:func:`_observer_structure`);
        ``adopt``: "physical" when it misses no more entries, takes none outside tolerance and lowers
        the summed deviation of every observer table, else "thesis".
    """
    check_gain_source(gains)
    params = params or APPENDIX_A.defaults()
    records = {m: table_records(_ALL, gains, params, measurement=m) for m in OBSERVER_MEASUREMENTS}
    reading = compare("physical measurement", OBSERVER_MEASUREMENTS["physical"], records["thesis"],
                      records["physical"])
    tables = {}
    for table in _OBSERVER_TABLES:
        tables[table] = {m: float(sum(abs(r.relative) for r in recs if r.table == table and r.kind == "value"
                                      and r.vehicle in (4, 8) and r.thesis))
                         for m, recs in records.items()}
    ch7 = {}
    for m in OBSERVER_MEASUREMENTS:
        for v, c in chapter7(gains, params, (4, 8), measurement=m).items():
            ch7.setdefault(v, {"stated": c["thesis"]})[m] = c["ours"]
    stated = {}
    for m in OBSERVER_MEASUREMENTS:
        for r in response_reductions(gains, params, (4, 8), measurement=m):
            if r["thesis"] is not None and r["measure"] != "settling":
                key = (r["vehicle"], r["road"], r["measure"], r["motion"])
                stated.setdefault(key, {"stated": r["thesis"]})[m] = r["ours"]
    better = all(t["physical"] < t["thesis"] for t in tables.values())
    adopt = "physical" if (reading.misses_after <= reading.misses_before and not reading.moved_out and better) \
        else "thesis"
    return {"reading": reading, "tables": tables, "chapter7": ch7, "stated_peaks": stated,
            "structure": _observer_structure(gains, params), "adopt": adopt, "default": OBSERVER_MEASUREMENT}


# --------------------------------------------------------------------------- 2: how the peaks were read
def _peak_columns():
    out = {}
    for road, tables in (("bump", ("3.1", "4.1", "4.3", "6.1", "6.3", "6.5")),
                         ("step", ("3.2", "4.2", "4.4", "6.2", "6.4", "6.6"))):
        for table in tables:
            for v in transcription.TABLES[table]["values"]:
                out.setdefault((road, v), table)
    return out


#: The columns of printed peaks: (road, vehicle) -> the first table that prints the vehicle's value (the
#: others repeat vehicle 1's).
PEAK_COLUMNS = _peak_columns()


def _peak_tolerance(road, printed):
    return tolerance(printed, PRINTED_DECIMALS[(road, "peak_force")])


@lru_cache(maxsize=4)
def _peak_signals(gains, params):
    out = {}
    for (road, v), table in sorted(PEAK_COLUMNS.items()):
        res = simulate_vehicle(v, road, gains, params)
        forces = np.max(np.abs(np.array([res[f"F_{c.label}"] for c in CORNERS])), axis=0)
        out[(road, v)] = (res.t, forces, transcription.TABLES[table]["values"][v]["peak_force"])
    return out


@lru_cache(maxsize=4)
def print_interval_scan(gains: str = "thesis", params=None, longest: float = 0.05) -> tuple:
    """The sixteen printed peaks read at every print interval that is a multiple of the 2 ms step, at every offset.

    Intervals ``k DT`` up to ``longest`` s, offsets ``j DT`` (``j < k``) from t = 0, the moment the
    first tyre meets the feature. Each vehicle's dense simulation (the tables') is sampled at the
    printed times.

    Returns
    -------
    dict
        ``rows``: ``{interval, offset, misses, rms, worst, misses_by_road}`` for each interval and
        offset, best first (fewest printed peaks outside tolerance, then the smallest RMS of
        ``ours / printed - 1``); ``dense``: ``{misses, rms, worst}`` of the dense peaks.
    """
    check_gain_source(gains)
    params = params or APPENDIX_A.defaults()
    signals = _peak_signals(gains, params)
    grids, grid_of = {}, {}     # the signals' time grids, each once: most vehicles share a road's grid
    for key, (t, _, _) in signals.items():
        grid_of[key] = t.tobytes()
        grids.setdefault(grid_of[key], t)
    rows = []
    for k in range(1, int(round(longest / DT)) + 1):
        interval = k * DT
        for j in range(k):
            offset = j * DT
            shown = {g: printed_times(t, interval, offset) for g, t in grids.items()}
            rel, miss = [], {"bump": 0, "step": 0}
            for (road, v), (t, f, printed) in signals.items():
                peak = float(np.max(f[shown[grid_of[(road, v)]]]))
                rel.append(peak / printed - 1)
                miss[road] += abs(peak - printed) > _peak_tolerance(road, printed)
            rel = np.array(rel)
            rows.append({"interval": interval, "offset": offset, "misses": miss["bump"] + miss["step"],
                         "rms": float(np.sqrt(np.mean(rel ** 2))), "worst": float(np.max(np.abs(rel))),
                         "misses_by_road": miss})
    dense = np.array([np.max(f) / p - 1 for (_, f, p) in signals.values()])
    rows.sort(key=lambda r: (r["misses"], r["rms"]))
    misses = int(sum(abs(np.max(f) - p) > _peak_tolerance(road, p) for (road, _), (_, f, p) in signals.items()))
    return {"rows": tuple(rows),
            "dense": {"misses": misses, "rms": float(np.sqrt(np.mean(dense ** 2))), "worst": float(np.max(np.abs(dense)))}}


def _spike(gains, params):
    """Vehicle 7's step peak: when it comes, how long the force stays above the printed peak, what the printout shows."""
    t, f, printed = _peak_signals(gains, params)[("step", 7)]
    i = int(np.argmax(f))
    above = f > printed
    lo = i
    while lo > 0 and above[lo - 1]:
        lo -= 1
    hi = i
    while hi + 1 < f.size and above[hi + 1]:
        hi += 1
    shown = printed_times(t, PRINT_INTERVAL)
    near = shown[np.argsort(np.abs(t[shown] - t[i]))[:2]]
    return {"time": float(t[i]), "peak": float(f[i]), "printed": printed, "above_from": float(t[lo]),
            "above_to": float(t[hi]), "printed_lines": [(float(t[n]), float(f[n])) for n in sorted(near)],
            "printout_peak": float(np.max(f[shown]))}


@lru_cache(maxsize=4)
def peak_question(gains: str = "thesis", params=None) -> dict:
    """Question 2a: peaks read from every step (dense) or from a printout every :data:`PRINT_INTERVAL` s from t = 0.

    Returns
    -------
    dict
        ``reading`` (:class:`~modelgen.thesis.readings.Reading` from the dense peak to the printout,
        every entry of the tables);
        ``scan`` and ``dense`` (:func:`print_interval_scan`); ``chosen``, the scan's row for
        :data:`PRINT_INTERVAL` at offset 0; ``columns``: each printed peak with our dense and printed-out
        peaks and when they come; ``bump_offsets``, ``step_offsets``: the offsets at that
        interval that keep each road's eight printed peaks within tolerance; ``spike``: vehicle 7's
        step peak (:func:`_spike`); ``adopt``: True when the printout puts every printed peak within
        tolerance and misses no more entries than the dense peak.
    """
    check_gain_source(gains)
    params = params or APPENDIX_A.defaults()
    dense = table_records(_ALL, gains, params, print_interval=None)
    printout = table_records(_ALL, gains, params, print_interval=PRINT_INTERVAL)
    reading = compare(f"printout every {PRINT_INTERVAL:g} s", f"the peak force read at t = 0, {PRINT_INTERVAL:g}, "
                      f"{2 * PRINT_INTERVAL:g} s, ... instead of at every step", dense, printout)
    scan = print_interval_scan(gains, params)
    at = [r for r in scan["rows"] if abs(r["interval"] - PRINT_INTERVAL) < 1e-12]
    chosen = next(r for r in at if r["offset"] == 0)
    offsets = {road: [r["offset"] for r in sorted(at, key=lambda r: r["offset"]) if r["misses_by_road"][road] == 0]
               for road in ("bump", "step")}
    adopt = chosen["misses"] == 0 and reading.misses_after <= reading.misses_before
    columns = []
    for (road, v), (t, f, printed) in _peak_signals(gains, params).items():
        shown = printed_times(t, PRINT_INTERVAL)
        columns.append({"road": road, "vehicle": v, "table": PEAK_COLUMNS[(road, v)], "printed": printed,
                        "dense": float(np.max(f)), "dense_time": float(t[np.argmax(f)]),
                        "printout": float(np.max(f[shown])), "printout_time": float(t[shown][np.argmax(f[shown])]),
                        "tolerance": _peak_tolerance(road, printed)})
    return {"reading": reading, "scan": scan["rows"], "dense": scan["dense"], "chosen": chosen, "columns": columns,
            "bump_offsets": offsets["bump"],
            "step_offsets": offsets["step"], "spike": _spike(gains, params), "adopt": adopt}


@lru_cache(maxsize=16)
def _switched_entries(number, road, decide, dt, gains, params):
    v = semiactive_vehicle(number, gains, params)
    if decide == "stage":
        case = road_case(road)
        res = simulate(v.model, case.road, case.t_end, dt=dt, backend="c", method="rk4", params=v.params)
    else:
        res = onoff_simulation(number, road, decide=decide, dt=dt, gains=gains, params=params)
    return table_entries(res, v.study_params)


@lru_cache(maxsize=4)
def switching_question(gains: str = "thesis", params=None) -> dict:
    """Question 2b: vehicles 5 and 7 at the thesis's 2 ms, the on/off law decided at every stage or once per step.

    Two readings of Tables 6.1-6.4 against the study's (RK4 at :data:`SEMIACTIVE_DT`, decided at every
    stage): ``"2 ms"`` (the thesis's step, decided at every stage, compiled) and ``"2 ms, once per
    step"`` (numpy, :func:`onoff_simulation`); ``"switching"`` isolates the decision (2 ms at every
    stage to 2 ms once per step). Vehicles 1, 2 and 6 stay as the study simulates them.

    Returns
    -------
    dict
        ``{"2 ms": Reading, "2 ms, once per step": Reading, "switching": Reading, "adopt": bool,
        "targets": {key: Record}, "observer_stable_step": s}``; ``adopt`` is True when deciding once
        per step brings vehicle 7's step J2 and J3 (``targets``) within tolerance without taking any
        entry out; ``observer_stable_step`` is the largest step at which RK4 is stable on the control
        law of vehicles 4 and 8 (the 2 ms step cannot be every vehicle's when it is below 2 ms).
    """
    check_gain_source(gains)
    params = params or APPENDIX_A.defaults()
    numbers = (1, 2) + SWITCHED_VEHICLES + (6,)
    linear = run_study(numbers, gains, params)
    base = run_chapter6(numbers, gains, params)

    def records(decide, dt):
        entries = {road: dict(base[road]) for road in base}
        if decide is not None:
            for road in entries:
                for n in SWITCHED_VEHICLES:
                    entries[road][n] = _switched_entries(n, road, decide, dt, gains, params)
        return [r for r in records_from_entries(numbers, linear, entries) if r.table in ("6.1", "6.2", "6.3", "6.4")]

    now, stage, step = records(None, None), records("stage", DT), records("step", DT)
    out = {"2 ms": compare("2 ms", "vehicles 5 and 7 at the 2 ms step of section 4.2, the law decided at every "
                                   "RK4 stage", now, stage),
           "2 ms, once per step": compare("2 ms, once per step", "vehicles 5 and 7 at 2 ms, the law decided once "
                                          "per step from the state at its start", now, step),
           "switching": compare("once per step", "the decision alone: 2 ms at every stage to 2 ms once per step",
                                stage, step)}
    after = {r.key: r for r in step}
    targets = [("6.4", 7, "J2"), ("6.4", 7, "J3")]
    out["adopt"] = all(after[k].within for k in targets) and not out["2 ms, once per step"].moved_out
    out["targets"] = {k: after[k] for k in targets}
    poles = vehicle(4, gains, params).poles()
    out["observer_stable_step"] = largest_stable_step("rk4", poles, DT)
    return out


# --------------------------------------------------------------------------- 3: vehicle 2's step J1
#: The four ways the road under a car can move, as weights of the heights (lf, lr, rf, rr): a road-height
#: column's response to each is its gain on that motion.
ROAD_MODES = {"heave": (1, 1, 1, 1), "pitch": (1, -1, 1, -1), "roll": (1, 1, -1, -1), "warp": (1, -1, -1, 1)}


def road_modes(K_road) -> dict:
    """The road-height columns ``K_road`` (4 x 4, ``u = -K x``) as gains on :data:`ROAD_MODES`: ``{mode: (4,) per force}``."""
    K_road = np.asarray(K_road, dtype=float)
    return {m: K_road @ np.asarray(w, dtype=float) for m, w in ROAD_MODES.items()}


def _integral(y, t):
    return float(np.sum((y[1:] + y[:-1]) * np.diff(t)) / 2)        # the trapezoid rule, as the tables' integrals


def _vehicle2_with(gains, params, K=None, D=None):
    v = vehicle(2, gains, params)
    K = v.K_r if K is None else K
    D = v.design.D if D is None else D
    return dataclasses.replace(v, controller=LinearController.state_feedback(K, D), K_r=K)


@lru_cache(maxsize=4)
def vehicle2_question(gains: str = "thesis", params=None) -> dict:
    """Question 3: what in vehicle 2's road-height feedback could make its step J1 .0021 (ours .0025).

    Returns
    -------
    dict
        ``modes``: :func:`road_modes` of the printed and the computed road-height columns;
        ``rear_arrival``: when the rear tyres meet the step, s; ``parts``: vehicles 1-3's step J1
        split into the ``z'``, ``theta'`` and ``phi'`` terms before and after it;
        ``variants``: vehicle 2's five step entries with the printed K_r, without its road-height
        columns, with the computed ones, with eq 3.14's sign flipped in D, and with the whole
        computed K_r; ``scale``: the smallest J1 over every scaling of the printed road-height
        columns and where it is; ``differences``: vehicle 2 minus vehicle 3 on the step, printed and ours.
    """
    check_gain_source(gains)
    params = params or APPENDIX_A.defaults()
    case = road_case("step")
    printed = transcription.TABLES["3.2"]["values"][2]
    K = vehicle(2, gains, params).K_r
    Kc = vehicle(2, "computed", params).K_r
    road = slice(ROAD_HEIGHT_STATES.start, ROAD_HEIGHT_STATES.stop)
    modes = {"printed": road_modes(thesis_gains()["K_r"][:, road]), "computed": road_modes(Kc[:, road])}

    def with_road(Kroad):
        return np.hstack([K[:, VEHICLE_STATES], Kroad])

    D = vehicle(2, gains, params).design.D
    flipped = D.copy()
    flipped[3, road] *= -1                        # eq 3.14's road terms, theta' the fourth regulator state
    variants = {"as built (Appendix B's K_r)": _vehicle2_with(gains, params, K),
                "no road-height columns (vehicle 3's law)": _vehicle2_with(gains, params, with_road(0 * K[:, road])),
                "computed road-height columns": _vehicle2_with(gains, params, with_road(Kc[:, road])),
                "eq 3.14's sign flipped in D": _vehicle2_with(gains, params, K, flipped),
                "the computed K_r": _vehicle2_with(gains, params, Kc)}
    entries = {name: table_entries(case.simulate(v), params) for name, v in variants.items()}

    def j1(scale):
        return table_entries(case.simulate(_vehicle2_with(gains, params, with_road(scale * K[:, road]))),
                             params)["J1"]

    best = minimize_scalar(j1, bounds=(-3.0, 3.0), method="bounded", options={"xatol": 1e-3})
    rear = float(np.max(case.road.arrival))
    parts = {}
    for n in (1, 2, 3):
        res = simulate_vehicle(n, "step", gains, params)
        t = res.t
        i = int(np.searchsorted(t, rear, side="right")) - 1      # the last sample before the rear tyres meet it
        parts[n] = {}
        for name in ("z'", "theta'", "phi'"):
            y = params["q_1"] * np.asarray(res[name]) ** 2        # J1's integrand, one term of it
            parts[n][name] = {"before": _integral(y[:i + 1], t[:i + 1]), "after": _integral(y[i:], t[i:])}
    ours = {n: table_entries(simulate_vehicle(n, "step", gains, params), params) for n in (2, 3)}
    v3 = transcription.TABLES["4.2"]["values"][3]
    differences = {q: {"printed": printed[q] - v3[q], "ours": ours[2][q] - ours[3][q]} for q in QUANTITIES}
    return {"printed": dict(printed), "modes": modes, "rear_arrival": rear, "parts": parts, "variants": entries,
            "scale": {"argmin": float(best.x), "J1": float(best.fun), "J1_at_1": entries["as built (Appendix B's K_r)"]["J1"],
                      "tolerance": tolerance(printed["J1"], 4)},
            "differences": differences}
