"""The study of chapters 3 and 4: vehicles 1-4 on the two roads, Tables 3.1-4.4, chapter 7's percentages."""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import lru_cache

import numpy as np

from .errors import ParameterError
from .metrics import QUANTITIES, RESPONSES, improvement, response_peak, settling_time, table_entries, total_cost
from .parameters import APPENDIX_A, ParameterSet
from .roadfit import road_case
from .vehicles import GAIN_SOURCES, VEHICLES, parse_vehicles, vehicle

__all__ = [
    "STUDY_TABLES",
    "PRINTED_DECIMALS",
    "tolerance",
    "Record",
    "run_study",
    "table_records",
    "chapter7",
    "response_reductions",
    "SETTLING_BAND",
    "OUTSIDE_TOLERANCE",
]

#: The tables of chapters 3 and 4: their road and the vehicle each compares with vehicle 1.
STUDY_TABLES = {"3.1": ("bump", 2), "3.2": ("step", 2), "4.1": ("bump", 3), "4.2": ("step", 3),
                "4.3": ("bump", 4), "4.4": ("step", 4)}

#: Decimals the tables print (read off the printed tables; ``modelgen.thesis`` keeps floats, which
#: lose trailing zeros such as ``.2800`` or ``1830.0``): the integrals have four, the bump's peak
#: forces two, the step's one, the percentages two (87.3 of Table 3.1 has one; two is the stricter).
PRINTED_DECIMALS = {("bump", "peak_force"): 2, ("step", "peak_force"): 1, "J": 4, "improvement": 2}

#: Settling band, as a fraction of vehicle 1's peak deviation of the same motion on the same road.
SETTLING_BAND = 0.05


def tolerance(thesis_value: float, decimals: int) -> float:
    """The issue's tolerance: 5% of the printed value or 2 units of its last printed digit, whichever is larger."""
    return max(0.05 * abs(thesis_value), 2 * 10.0 ** (-decimals))


def _decimals(road, quantity, kind):
    if kind == "improvement":
        return PRINTED_DECIMALS["improvement"]
    if quantity == "peak_force":
        return PRINTED_DECIMALS[(road, "peak_force")]
    return PRINTED_DECIMALS["J"]


@dataclass(frozen=True)
class Record:
    """One entry of one table: the printed value, ours, and whether they agree within :func:`tolerance`."""

    table: str
    vehicle: int
    quantity: str
    kind: str          # "value" or "improvement" (% over vehicle 1)
    thesis: float | None
    ours: float
    tolerance: float | None

    @property
    def deviation(self):
        return None if self.thesis is None else self.ours - self.thesis

    @property
    def relative(self):
        return None if not self.thesis else self.ours / self.thesis - 1.0

    @property
    def within(self):
        return None if self.thesis is None else abs(self.ours - self.thesis) <= self.tolerance

    @property
    def key(self):
        return (self.table, self.vehicle, self.quantity if self.kind == "value" else f"improvement:{self.quantity}")

    def as_dict(self):
        return {"table": self.table, "vehicle": self.vehicle,
                "quantity": self.quantity if self.kind == "value" else f"% improvement {self.quantity}",
                "thesis": self.thesis, "ours": self.ours, "deviation": self.deviation,
                "tolerance": self.tolerance, "within_tolerance": self.within}


def _check_gains(gains):
    if gains not in GAIN_SOURCES:
        raise ParameterError(f"unknown gain source {gains!r}: use one of {', '.join(GAIN_SOURCES)}")


@lru_cache(maxsize=32)
def _simulate(number, gains, params, kind):
    case = road_case(kind)
    return case.simulate(vehicle(number, gains, params)), case


def run_study(vehicles=(1, 2, 3, 4), gains: str = "computed", params: ParameterSet | None = None) -> dict:
    """Table entries of every vehicle on both roads: ``{road: {vehicle: {quantity: value}}}``."""
    _check_gains(gains)
    numbers = parse_vehicles(vehicles)
    params = params or APPENDIX_A.defaults()
    out = {}
    for kind in ("bump", "step"):
        out[kind] = {}
        for n in sorted(set(numbers) | {1}):
            res, _ = _simulate(n, gains, params, kind)
            out[kind][n] = table_entries(res, params)
    return out


def table_records(vehicles=(1, 2, 3, 4), gains: str = "computed", params: ParameterSet | None = None) -> list:
    """Every entry of Tables 3.1-4.4 for the chosen vehicles, with the printed value beside ours.

    A table is included when its active vehicle is among ``vehicles`` (vehicle 1's column is in
    every table; with ``vehicles = (1,)`` only the passive columns are given).
    """
    from . import thesis
    numbers = parse_vehicles(vehicles)
    entries = run_study(numbers, gains, params)
    records = []
    for table, (road, active) in STUDY_TABLES.items():
        printed = thesis.TABLES[table]
        shown = [v for v in (1, active) if v in numbers]
        if active not in numbers and numbers != (1,):
            continue
        for v in shown:
            for q in QUANTITIES:
                t = printed["values"].get(v, {}).get(q)
                records.append(Record(table, v, q, "value", t, entries[road][v][q],
                                      None if t is None else tolerance(t, _decimals(road, q, "value"))))
        if active in numbers:
            for q in QUANTITIES:
                ours = improvement(entries[road][1][q], entries[road][active][q])
                t = printed["improvement"].get(active, {}).get(q)
                records.append(Record(table, active, q, "improvement", t, ours,
                                      None if t is None else tolerance(t, _decimals(road, q, "improvement"))))
    return records


def chapter7(gains: str = "computed", params: ParameterSet | None = None, vehicles=(2, 3, 4)) -> dict:
    """Percent improvement of the sum of the four cost integrals on the bump over vehicle 1 (chapter 7).

    Returns ``{vehicle: {"thesis": stated, "ours": value}}``.
    """
    from . import thesis
    numbers = tuple(v for v in parse_vehicles(vehicles) if v != 1)
    entries = run_study((1,) + numbers, gains, params)["bump"]
    stated = thesis.STATED["cost_integral_improvement_percent"]["value"]
    base = total_cost(entries[1])
    return {v: {"thesis": stated.get(v), "ours": improvement(base, total_cost(entries[v]))} for v in numbers}


#: How the text words the step's bounce peak: "peak bounce overshoot is reduced by 90.3%" for
#: vehicle 2 (section 3.4) but "peak bounce is reduced" for vehicles 3 and 4 (sections 4.1, 4.2).
STEP_BOUNCE_WORDING = {2: "overshoot", 3: "peak", 4: "peak"}


def response_reductions(gains: str = "computed", params: ParameterSet | None = None, vehicles=(2, 3, 4)) -> list:
    """Peak and settling-time reductions of bounce, pitch and roll over vehicle 1, beside the text's.

    Peaks are of the absolute body motion; the step's bounce peak is read
    the way the text words it for each vehicle (:data:`STEP_BOUNCE_WORDING`:
    the overshoot beyond the final height, or the peak height), and both
    readings are returned. Settling times use a band of
    :data:`SETTLING_BAND` times vehicle 1's peak deviation, the same for
    every vehicle (:func:`~modelgen.metrics.settling_time`), within the
    simulation of the tables. When vehicle 1 has not settled by its end the
    reduction is a lower bound, ``100 (1 - t_v / window)``, flagged
    ``more_than`` as the text flags its own ("more than 77.8% faster").

    Returns records ``{vehicle, road, measure, motion, thesis, thesis_more_than, ours, more_than}``.
    """
    from . import thesis
    params = params or APPENDIX_A.defaults()
    stated = thesis.STATED["response_reductions_percent"]
    out = []
    for kind in ("bump", "step"):
        res1, case = _simulate(1, gains, params, kind)
        window = float(res1.t[-1] - np.min(case.road.arrival))
        for v in parse_vehicles(vehicles):
            if v == 1:
                continue
            res, _ = _simulate(v, gains, params, kind)
            st = stated.get(v, {}).get(kind, {})
            flagged = tuple(tuple(x) for x in stated.get(v, {}).get("more_than", ()))
            for motion in RESPONSES:
                if kind == "step" and motion == "roll":
                    continue                       # the step meets both sides at once: no roll
                readings = {"peak": False}
                if kind == "step" and motion == "bounce":
                    readings = {"peak": False, "overshoot": True}
                for name, over in readings.items():
                    p1 = response_peak(res1, motion, case.road, overshoot=over)
                    pv = response_peak(res, motion, case.road, overshoot=over)
                    compared = name == "peak" if len(readings) == 1 else name == STEP_BOUNCE_WORDING.get(v)
                    out.append({"vehicle": v, "road": kind, "measure": name, "motion": motion,
                                "thesis": st.get("peak", {}).get(motion) if compared else None,
                                "thesis_more_than": False,
                                "ours": improvement(p1, pv) if p1 > 0 else math.nan, "more_than": False})
                dev1 = case.road.height if (kind == "step" and motion == "bounce") else \
                    response_peak(res1, motion, case.road)
                band = SETTLING_BAND * dev1
                s1 = settling_time(res1, motion, case.road, band)
                sv = settling_time(res, motion, case.road, band)
                more = False
                if not math.isfinite(sv):
                    ours = math.nan
                elif math.isfinite(s1):
                    ours = improvement(s1, sv)
                else:
                    ours, more = improvement(window, sv), True
                out.append({"vehicle": v, "road": kind, "measure": "settling", "motion": motion,
                            "thesis": st.get("settling", {}).get(motion),
                            "thesis_more_than": (kind, "settling", motion) in flagged,
                            "ours": ours, "more_than": more, "seconds": (s1, sv)})
    return out


#: The entries of Tables 3.1-4.4 outside tolerance with the recommended gains (Appendix B's), each
#: with its reason. ``tests/test_tables.py`` pins this list: a change in the model, the roads or the
#: metrics that moves an entry in or out of tolerance fails the suite until the list is updated.
OUTSIDE_TOLERANCE = {
    ("3.2", 2, "J1"): "vehicle 2's step J1 is .0025 against .0021 (+17%) while vehicle 3, the same gains "
                      "without the road-height columns, matches to 1%: the difference enters through "
                      "vehicle 2's road-height feedback. With the printed -0.25 of D's z' row instead of "
                      "eq 3.15's b/(2(a+b)) (roads refitted) this entry comes in, but vehicle 1's step can "
                      "then be fitted only to J1 -3.6% and vehicle 3's step J1 goes out (-11%): 7 misses "
                      "against 8, no better overall. Not resolved",
    ("3.2", 2, "improvement:J1"): "follows from vehicle 2's step J1 (above)",
    ("3.2", 2, "improvement:peak_force"): "vehicle 2's step peak force is 1.2% low (1808 N against 1830 N, "
                                          "within tolerance); an improvement of 17.7% magnifies that 4.6 times",
    ("4.3", 4, "improvement:peak_force"): "vehicle 4's bump peak force is 1.3% high (763.3 N against 753.14 N, "
                                          "within tolerance); an improvement of 18.9% magnifies that 4.3 times",
    ("4.4", 4, "J1"): "printed .0038, two significant digits; ours .00403 is 0.00023 off against a "
                      "tolerance of 0.0002 (2 units of the last digit)",
    ("4.4", 4, "improvement:J1"): "follows from vehicle 4's step J1 (above)",
    ("4.4", 4, "improvement:peak_force"): "a 1.96% improvement is the difference of two nearly equal peaks: "
                                          "vehicle 4's step peak is 0.23% high (2184.4 N against 2179.4 N), "
                                          "which moves the percentage by 0.15 points: 50 times magnified",
    ("4.4", 4, "improvement:J4"): "vehicle 4's step J4 is 1.7% high (.5482 against .5392, within tolerance); "
                                  "an improvement of 19.8% magnifies that 4 times",
}
