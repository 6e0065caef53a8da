"""The two roads of section 3.4 (Figures 3.9 and 3.10, lost from the text), identified from vehicle 1 alone."""

from __future__ import annotations

import copy
import math
from dataclasses import dataclass

import numpy as np
from scipy.optimize import least_squares

from ..errors import ParameterError
from .metrics import J4_DEFINITION, PEAK_FORCE_DEFINITION, QUANTITIES, cost_integrands
from ..parameters import SPEED, ParameterSet
from ..simulation.problem import check_rise
from ..simulation.roads import SlantedBump, Step
from .names import ROADS
from .vehicles import DT

__all__ = [
    "ROADS",
    "FITTED",
    "BOUNDS",
    "GRID",
    "POLISHED",
    "RoadCase",
    "road_case",
    "FitResult",
    "fit_road",
    "vehicle1_targets",
    "check_case",
]

#: The fitted road parameters, the defaults of the study: :func:`fit_road` on vehicle 1's column of
#: Table 3.1 (bump) and Table 3.2 (step), nothing else. ``t_end`` is the simulation length over which
#: the tables' integrals run. The test suite checks that the fit, started away from them, returns here.
#:
#: Fit (relative residuals ours/printed - 1; J3 = .0028 is printed to two digits, +-1.8%):
#:
#: ======  =======================================  ========  ======  ======  ======  ======
#: road    parameters                               peak      J1      J2      J3      J4
#: ======  =======================================  ========  ======  ======  ======  ======
#: bump    h 0.04996 m, 9.438 m long, right side    +0.10%    +0.13%  -0.07%  -0.03%  -0.07%
#:         0.3740 s after the left, t_end 4.312 s
#: step    h 0.05021 m, ideal (rise 0), t_end       +0.08%    -0.30%  +0.12%  +0.03%  +0.11%
#:         4.534 s
#: ======  =======================================  ========  ======  ======  ======  ======
#:
#: Both features come out 5 cm high. The bump lasts 9.438 / 24.59 = 0.384 s at a tyre; the right
#: side meets it 0.374 s after the left, about half the 0.763 s roll period (1.31 Hz), which is how
#: it "excites the roll mode ... at the roll natural frequency". What is not determined: ``t_end``
#: only to within the time the integrals take to converge (any length from about 3.5 s gives the
#: same entries to 0.2%), and the fit is multimodal: the cost is sharply sensitive to the bump's
#: length and weakly to its delay, and other minima exist (about 14.1 m, 0.217 s, 5.3 cm with
#: cost 2e-5 against 4e-6 if runs as short as 1.6 s are allowed; 12.5 m, 0.28 s, cost 9e-4), which
#: is why the search starts from a grid that is fine in length. A ramped step fits worse than the
#: ideal one (its best ramp is the shortest allowed, one integration step).
#: Fitting with the other definitions of :mod:`modelgen.thesis.metrics` decides them: with J4 from the
#: eq 3.25 terms in regulator variables the step cannot be fitted (J4 +7%, J3 -4% at best), and
#: with the peak of the summed force neither road can (peak +50% for the step, +9% for the bump).
#: The fit reads vehicle 1's peak at every step; on the fitted roads it falls on a line of the 20 ms
#: printout the tables read their peaks from (:data:`modelgen.thesis.metrics.PRINT_INTERVAL`; tested), so
#: the tables' vehicle 1 has the fitted peak.
FITTED = {
    "bump": {"height": 0.04996, "length": 9.4378, "lr_delay": 0.37400, "t_end": 4.312},
    "step": {"height": 0.05021, "rise": 0.0, "t_end": 4.534},
}

#: What each fitted parameter may range over (the fit's bounds): heights of road features a car
#: crosses at 55 mph, bump lengths up to a few wheelbases, a left/right delay up to about the roll
#: period. Simulation lengths start at 3 s: the text reads the passive car's roll settling time on
#: the bump from the same runs ("roll response settles out 66.6% faster", not "more than"), and
#: vehicle 1's roll takes 3.1 s to settle into a 5% band; shorter runs give spurious minima
#: (about 1.6 s) in which the integrals are cut off while the car is still moving.
BOUNDS = {
    "bump": {"height": (0.001, 0.3), "length": (0.1, 20.0), "lr_delay": (0.0, 1.0), "t_end": (3.0, 6.0)},
    "step": {"height": (0.001, 0.3), "rise": (DT * SPEED, 2.0), "t_end": (3.0, 8.0)},  # or rise = 0
}

#: How many of the best grid shapes are polished.
POLISHED = 8
GRID = {
    "bump": {"length": np.geomspace(2.0, 16.0, 36), "lr_delay": np.linspace(0.1, 0.6, 6)},
    "step": {"rise": np.geomspace(2 * DT * SPEED, 2.0, 8)},
}


@dataclass(frozen=True)
class RoadCase:
    """A road and the simulation length and step the tables were computed with."""

    kind: str
    road: object
    t_end: float
    dt: float = DT

    def simulate(self, vehicle, outputs=None):
        """``vehicle`` (1-4) on this road as its tables are computed: the linear method at this case's step."""
        return vehicle.simulate(self.road, self.t_end, dt=self.dt, outputs=outputs)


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
        classes and :func:`check_case` check them).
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
    check_case(case)
    return case


def check_case(case: RoadCase) -> RoadCase:
    """Refuse a road case whose tables would be wrong: a simulation that ends before the last tyre has left the feature.

    Raises
    ------
    ParameterError
        If ``dt`` is not positive and finite, a step rises faster than ``dt`` resolves, or ``t_end`` ends
        before the last tyre has passed the road feature.
    """
    if not (math.isfinite(case.dt) and case.dt > 0):
        raise ParameterError(f"simulation parameter `dt` must be positive and finite (got {case.dt!r})")
    if isinstance(case.road, Step):
        check_rise(case.road.rise_time, case.dt)
    feature = case.road.duration if isinstance(case.road, SlantedBump) else case.road.rise_time
    last = float(np.max(case.road.arrival)) + feature
    if case.t_end <= last:
        raise ParameterError(f"simulation parameter `t_end` = {case.t_end} s ends before the last tyre has "
                             f"passed the road feature (at {last:.4f} s)")
    return case


def vehicle1_targets(kind: str) -> dict:
    """Vehicle 1's printed column of Table 3.1 (bump) or 3.2 (step): the only numbers the fit uses."""
    from . import transcription
    return dict(transcription.TABLES[ROADS[kind]]["values"][1])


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


def _entries_over_time(kind, values, vehicle1, params, t_max, peak, j4):
    """Vehicle 1's table entries as functions of the simulation length, from one long run."""
    road = _make_road(kind, values)
    res = vehicle1.simulate(road, t_max, dt=DT)
    integrands = cost_integrands(res, params, j4)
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
             params: ParameterSet | None = None, peak: str = PEAK_FORCE_DEFINITION,
             j4: str = J4_DEFINITION, grid: dict | None = None) -> FitResult:
    """Identify the parameters of road ``kind`` from vehicle 1's five table entries.

    Parameters
    ----------
    kind : {'bump', 'step'}
    targets : dict, optional
        ``peak_force, J1 .. J4`` to fit (vehicle 1's printed column by default).
    start : dict, optional
        Starting values for a local fit. Without them the search is global:
        every shape of :data:`GRID` is tried (its height and simulation
        length fitted), and the best :data:`POLISHED` are polished.
    grid : dict, optional
        A grid of shapes to search instead of :data:`GRID` (a coarse one
        makes a quick check of the procedure).
    params : ParameterSet, optional
    peak, j4 : str
        The peak-force and J4 definitions to fit with.

    Notes
    -----
    Least squares on the relative residuals ``ours / printed - 1`` of the five
    entries, within :data:`BOUNDS`. What the text fixes is not fitted: the
    speed, 24.59 m/s; the rear tyres following the front ones by ``(a + b) /
    speed``; the integration step (:data:`DT`); for the step, the left/right
    delay, zero, because the step "excites wheel hop" and only bounce and
    pitch are plotted for it (Figures 3.14-3.15): it meets both sides at
    once. For the step two shapes are fitted, an ideal step (``rise = 0``)
    and a ramp of at least one integration step, and the better is kept
    (a ramp shorter than a step cannot be resolved). The response is linear
    in the height, so each shape is simulated once at unit height, to the
    longest length allowed, and the entries for any height and length are
    read off it.
    """
    if kind not in ROADS:
        raise ParameterError(f"unknown road {kind!r}: use one of {', '.join(ROADS)}")
    key = _fit_key(kind, targets, start, params, peak, j4, grid)
    if key is not None and _FITS.get(key) is not None:
        return copy.deepcopy(_FITS[key])
    fit = _fit_road(kind, targets, start, params, peak, j4, grid)
    if key is not None:
        _FITS[key] = copy.deepcopy(fit)
    return fit


#: Fits already made in this process, by their arguments (a fit is deterministic and takes seconds).
_FITS: dict = {}


def _fit_key(kind, targets, start, params, peak, j4, grid):
    """A hashable key of a fit's arguments, or ``None`` where one of them is not plain data."""
    def items(d):
        return None if d is None else tuple(sorted((k, float(v)) for k, v in dict(d).items()))
    try:
        grid_key = None if grid is None else tuple(sorted((k, tuple(map(float, np.ravel(v)))) for k, v in grid.items()))
        key = (kind, items(targets), items(start), items(params), peak, j4, grid_key)
        hash(key)
        return key
    except (TypeError, ValueError):
        return None


def _fit_road(kind, targets, start, params, peak, j4, grid) -> FitResult:
    if kind == "step":
        ideal_start = None if start is None else {k: v for k, v in start.items() if k != "rise"}
        ideal = _fit(kind, targets, ideal_start or _guess(kind), params, peak, j4, fixed={"rise": 0.0})
        ramp_start = None if start is None else dict(start, rise=max(start.get("rise", 0.0), 2 * DT * SPEED))
        ramp = _fit(kind, targets, ramp_start, params, peak, j4, fixed={}, grid=grid)
        return ideal if ideal.cost <= ramp.cost else ramp
    return _fit(kind, targets, start, params, peak, j4, fixed={}, grid=grid)


def _fit(kind, targets, start, params, peak, j4, fixed, grid=None) -> FitResult:
    from .vehicles import vehicle
    if kind not in ROADS:
        raise ParameterError(f"unknown road {kind!r}: use one of {', '.join(ROADS)}")
    targets = dict(targets or vehicle1_targets(kind))
    missing = [q for q in QUANTITIES if q not in targets]
    if missing:
        raise ParameterError(f"`targets` lacks {', '.join(missing)}")
    v1 = vehicle(1, params=params)
    names = [n for n in BOUNDS[kind] if n not in fixed]
    lo = np.array([BOUNDS[kind][n][0] for n in names])
    hi = np.array([BOUNDS[kind][n][1] for n in names])
    t_max = BOUNDS[kind]["t_end"][1]
    shape_names = [n for n in names if n not in ("height", "t_end")]
    if not shape_names and not fixed:
        raise ParameterError(f"nothing to fit for the {kind} road")
    cache = {}

    def entries(x):
        values = dict(zip(names, x), **fixed)
        key = tuple(round(values[n], 12) for n in shape_names)
        if key not in cache:
            shape = {n: values[n] for n in shape_names + list(fixed)}
            shape["height"] = 1.0                     # the response is linear in the height
            cache[key] = _entries_over_time(kind, shape, v1, v1.params, t_max, peak, j4)
        unit = cache[key](values["t_end"])
        h = values["height"]
        return {q: unit[q] * (h if q == "peak_force" else h * h) for q in QUANTITIES}

    def residual(x):
        e = entries(x)
        return np.array([e[q] / targets[q] - 1.0 for q in QUANTITIES])

    def polish(x0):
        x0 = np.clip(np.asarray(x0, dtype=float), lo, hi)
        return least_squares(residual, x0, bounds=(lo, hi), x_scale=np.maximum(np.abs(x0), 1e-2),
                             diff_step=1e-4, xtol=1e-10, ftol=1e-12)

    if start is not None:
        sol = polish([start[n] for n in names])
    else:
        inner = [names.index("height"), names.index("t_end")]
        candidates = []
        grid = grid or GRID[kind]
        for shape in np.array(np.meshgrid(*(grid[n] for n in shape_names), indexing="ij")).reshape(len(shape_names), -1).T:
            base = dict(zip(shape_names, shape), height=0.05, t_end=float(np.mean(BOUNDS[kind]["t_end"])))
            x = np.array([base[n] for n in names])

            def sub(y, x=x):
                x = x.copy()
                x[inner] = y
                return residual(x)
            r = least_squares(sub, x[inner], bounds=(lo[inner], hi[inner]), diff_step=1e-4)
            x[inner] = r.x
            candidates.append((2 * r.cost, x))
        candidates.sort(key=lambda c: c[0])
        sol = min((polish(x) for _, x in candidates[:POLISHED]), key=lambda r: r.cost)
    values = dict(zip(names, map(float, sol.x)), **fixed)
    values["t_end"] = round(values["t_end"] / DT) * DT
    ours = entries(np.array([values[n] for n in names]))
    values = {n: values[n] for n in BOUNDS[kind]}
    res = {q: ours[q] / targets[q] - 1.0 for q in QUANTITIES}
    return FitResult(kind, values, ours, targets, res, float(sum(r * r for r in res.values())))


def _guess(kind):
    if kind == "bump":
        return {"height": 0.05, "length": 3.0, "lr_delay": 0.2, "t_end": 3.0}
    return {"height": 0.05, "rise": 0.0, "t_end": 3.0}
