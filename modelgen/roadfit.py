"""The two roads of section 3.4 (Figures 3.9 and 3.10, lost from the text), identified from vehicle 1 alone."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.optimize import least_squares

from .errors import ParameterError
from .linsim import simulate_linear
from .metrics import PEAK_FORCE_DEFINITION, QUANTITIES, cost_integrands, peak_force
from .parameters import ParameterSet
from .roads import SPEED, SlantedBump, Step

__all__ = [
    "ROADS",
    "DT",
    "FITTED",
    "RoadCase",
    "road_case",
    "FitResult",
    "fit_road",
    "vehicle1_targets",
]

#: The roads of the study and the table that gives vehicle 1's response to each.
ROADS = {"bump": "3.1", "step": "3.2"}
#: Integration step, s: "The actual step size needed in the simulation is .002 seconds" (section 4.2).
#: Taken from the text, not fitted: the smooth responses do not depend on it to the printed digits.
DT = 0.002

#: The fitted road parameters (the defaults of the study), from :func:`fit_road` on vehicle 1's
#: column of Table 3.1 (bump) and Table 3.2 (step). ``t_end`` is the simulation length over which
#: the tables' integrals run. Filled in from the fit; the test suite checks that the fit recovers them.
FITTED = {
    "bump": {"height": None, "length": None, "lr_delay": None, "t_end": None},
    "step": {"height": None, "rise": None, "t_end": None},
}

#: What each fitted parameter may range over (the fit's bounds): heights of road features a car
#: crosses at 55 mph, bump lengths of a few wheelbases at most, a left/right delay shorter than
#: the time to travel the wheelbase twice, simulation lengths the figures could show.
BOUNDS = {
    "bump": {"height": (0.001, 0.3), "length": (0.1, 20.0), "lr_delay": (0.0, 1.0), "t_end": (0.5, 10.0)},
    "step": {"height": (0.001, 0.3), "rise": (DT * SPEED, 2.0), "t_end": (0.5, 10.0)},
}


@dataclass(frozen=True)
class RoadCase:
    """A road and the simulation length and step the tables were computed with."""

    kind: str
    road: object
    t_end: float
    dt: float = DT

    def simulate(self, vehicle, outputs=True):
        return simulate_linear(vehicle, self.road, self.t_end, self.dt, outputs=outputs)


def _make_road(kind, values):
    if kind == "bump":
        return SlantedBump(height=values["height"], length=values["length"], lr_delay=values["lr_delay"],
                           speed=SPEED)
    return Step(height=values["height"], rise=values["rise"], speed=SPEED)


def road_case(kind: str, **overrides) -> RoadCase:
    """The road ``kind`` ('bump' or 'step') with the fitted defaults, any of them overridden.

    Raises
    ------
    ParameterError
        For an unknown road or parameter, or a value out of range (the road
        classes and :func:`~modelgen.linsim.check_simulation_grid` check them).
    """
    if kind not in ROADS:
        raise ParameterError(f"unknown road {kind!r}: use one of {', '.join(ROADS)}")
    values = dict(FITTED[kind])
    dt = overrides.pop("dt", DT)
    for name in overrides:
        if name not in values:
            raise ParameterError(f"unknown parameter {name!r} of the {kind} road (known: {', '.join(values)}, dt)")
    values.update(overrides)
    t_end = float(values.pop("t_end"))
    t_end = round(t_end / dt) * dt if dt > 0 else t_end
    case = RoadCase(kind, _make_road(kind, values), t_end, dt)
    from .linsim import check_simulation_grid
    check_simulation_grid(case.road, case.t_end, case.dt)
    return case


def vehicle1_targets(kind: str) -> dict:
    """Vehicle 1's printed column of Table 3.1 (bump) or 3.2 (step): the only numbers the fit uses."""
    from . import thesis
    return dict(thesis.TABLES[ROADS[kind]]["values"][1])


@dataclass(frozen=True)
class FitResult:
    """The outcome of :func:`fit_road`.

    Attributes
    ----------
    kind : str
    values : dict
        Fitted parameters (``t_end`` on the ``dt`` grid).
    ours, targets : dict
        Vehicle 1's five table entries with the fitted road, and the printed ones.
    residuals : dict
        Relative differences ``ours / target - 1``.
    cost : float
        Sum of squared relative residuals.
    """

    kind: str
    values: dict
    ours: dict
    targets: dict
    residuals: dict
    cost: float


def _entries_over_time(kind, values, vehicle1, params, t_max, peak):
    """Vehicle 1's table entries as functions of the simulation length, from one long run."""
    road = _make_road(kind, values)
    res = simulate_linear(vehicle1, road, t_max, DT)
    integrands = cost_integrands(res, params)
    t = res.t
    cumulative = {g: np.concatenate([[0.0], np.cumsum((v[1:] + v[:-1]) / 2 * np.diff(t))])
                  for g, v in integrands.items()}
    forces = np.abs(np.array([res[f"F_{c}"] for c in "abcd"]))
    running = np.maximum.accumulate(forces.max(axis=0) if peak == "corner" else
                                    np.abs(np.array([res[f"F_{c}"] for c in "abcd"]).sum(axis=0)))

    def at(t_end):
        out = {"peak_force": float(np.interp(t_end, t, running))}
        out.update({g: float(np.interp(t_end, t, c)) for g, c in cumulative.items()})
        return out
    return at


def fit_road(kind: str, targets: dict | None = None, start: dict | None = None,
             params: ParameterSet | None = None, peak: str = PEAK_FORCE_DEFINITION) -> FitResult:
    """Identify the parameters of road ``kind`` from vehicle 1's five table entries.

    Parameters
    ----------
    kind : {'bump', 'step'}
    targets : dict, optional
        ``peak_force, J1 .. J4`` to fit (vehicle 1's printed column by default).
    start : dict, optional
        Starting values (the recorded :data:`FITTED` values by default).
    params : ParameterSet, optional
    peak : str
        The peak-force definition to fit with.

    Notes
    -----
    Least squares on the relative residuals ``ours / printed - 1`` of the five
    entries, over the bounds of :data:`BOUNDS` (log scale for the positive
    parameters). What the text fixes is not fitted: the speed, 24.59 m/s;
    the rear tyres following the front ones by ``(a + b) / speed``; the
    integration step (:data:`DT`); for the step, the left/right delay, zero,
    because the step "excites wheel hop" and only bounce and pitch are
    plotted for it (Figures 3.14-3.15), i.e. it meets both sides at once.
    """
    from .vehicles import vehicle
    if kind not in ROADS:
        raise ParameterError(f"unknown road {kind!r}: use one of {', '.join(ROADS)}")
    targets = dict(targets or vehicle1_targets(kind))
    missing = [q for q in QUANTITIES if q not in targets]
    if missing:
        raise ParameterError(f"`targets` lacks {', '.join(missing)}")
    v1 = vehicle(1, params=params)
    names = list(BOUNDS[kind])
    start = dict(start or {k: v for k, v in FITTED[kind].items() if v is not None} or _guess(kind))
    lo = np.array([BOUNDS[kind][n][0] for n in names])
    hi = np.array([BOUNDS[kind][n][1] for n in names])
    x0 = np.clip(np.array([start[n] for n in names], dtype=float), lo, hi)
    t_max = BOUNDS[kind]["t_end"][1]
    shape_names = [n for n in names if n not in ("height", "t_end")]
    cache = {}

    def entries(x):
        values = dict(zip(names, x))
        key = tuple(round(values[n], 12) for n in shape_names)
        if key not in cache:
            shape = {n: values[n] for n in shape_names}
            shape["height"] = 1.0                     # the response is linear in the height
            cache[key] = _entries_over_time(kind, shape, v1, v1.params, t_max, peak)
        unit = cache[key](values["t_end"])
        h = values["height"]
        return {q: unit[q] * (h if q == "peak_force" else h * h) for q in QUANTITIES}

    def residual(x):
        e = entries(x)
        return np.array([e[q] / targets[q] - 1.0 for q in QUANTITIES])

    sol = least_squares(residual, x0, bounds=(lo, hi), x_scale=np.maximum(np.abs(x0), 1e-2),
                        diff_step=1e-4, xtol=1e-10, ftol=1e-12)
    values = dict(zip(names, map(float, sol.x)))
    values["t_end"] = round(values["t_end"] / DT) * DT
    ours = entries(np.array([values[n] for n in names]))
    res = {q: ours[q] / targets[q] - 1.0 for q in QUANTITIES}
    return FitResult(kind, values, ours, targets, res, float(sum(r * r for r in res.values())))


def _guess(kind):
    if kind == "bump":
        return {"height": 0.05, "length": 3.0, "lr_delay": 0.2, "t_end": 3.0}
    return {"height": 0.05, "rise": 0.0, "t_end": 3.0}
