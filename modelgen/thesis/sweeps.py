"""The actuator sweeps of section 5.2: percent of the ideal actuator's improvement against ``tau_h`` or ``omega_n``.

Vehicle 4 (the optimal observer of section 4.2) is given first-order
(eq 5.26) or second-order (eq 5.27 as corrected in
:func:`~modelgen.linear.actuators.second_order_actuator`) actuators whose states are
not measured and not fed back, and is run over the slanted bump of
:func:`~modelgen.thesis.roadfit.road_case`. Each quantity ``q`` (peak roll, pitch
and bounce; each cost integral J1-J4 and their sum) is reported as the
percent of the ideal actuator's improvement it keeps::

    percent(q) = 100 (q_passive - q_actuated) / (q_passive - q_ideal)

with vehicle 1 the passive car and vehicle 4 itself (no actuator dynamics)
the ideal one: 100 is the ideal actuator, 0 the passive car, below 0 worse
than passive, above 100 better than ideal in that one measure (a lagging
actuator applies less force, so J4, which weighs the actuator force,
can fall below the ideal car's).

How the runs are made
---------------------
The actuator is linear and not fed back, so it is folded into the
controller (:func:`~modelgen.linear.actuators.with_actuator`): controller state ``(x_hat,
xa)``, the applied force the actuator output. The observer is driven by
the *commanded* force ``-K_r x_hat``: its model of the plant input is what
the control law asks for, since the actuator states are not measured; the
closed loop is :func:`~modelgen.linear.system.closed_loop` with that controller,
as for every vehicle. Every run of a sweep -
vehicle 1, vehicle 4 and one per actuator - goes to the compiled
``vehicle7dof`` model in one :func:`~modelgen.simulation.simulate_batch` call
on all cores, with fixed-step RK4. The step is the study's 2 ms divided by
the smallest ``k`` that makes RK4 stable on every closed loop of the batch
(:func:`~modelgen.simulation.linear.stable_substeps`, as the linear study does): the
observer's poles near -2253 1/s make that ``k = 2``, ``dt = 1 ms``. The
compiled model has the exact kinematics of the 7-DOF model; on the 5 cm
bump its vehicle-4 entries differ from the linear study's by well under
1 %.
"""

from __future__ import annotations

import math
import numbers
import sys
from dataclasses import dataclass, field

import numpy as np

from ..linear.actuators import ActuatorDynamics, first_order_actuator, second_order_actuator, with_actuator
from ..errors import ParameterError
from ..linear.system import closed_loop
from ..simulation.linear import stable_substeps
from .names import DEFAULT_POINTS, SWEEPS
from .vehicles import DT
from .metrics import COST_GROUPS, response_peak, table_entries, total_cost

__all__ = [
    "SWEEPS",
    "DEFAULT_POINTS",
    "PEAK_QUANTITIES",
    "COST_QUANTITIES",
    "QUANTITIES",
    "SWEEP_FIGURES",
    "FREQUENCY_FIGURES",
    "SweepResult",
    "actuator",
    "sweep_values",
    "percent_of_ideal",
    "ride_measures",
    "run_sweep",
    "figure_loop",
]


#: The quantities of Figures 5.5 / 5.10 (peaks, from :func:`modelgen.thesis.metrics.response_peak`) ...
PEAK_QUANTITIES = ("peak roll", "peak pitch", "peak bounce")
#: ... and of Figures 5.6 / 5.11 (the cost integrals of :func:`modelgen.thesis.metrics.table_entries` and their sum).
COST_QUANTITIES = tuple(COST_GROUPS) + ("total",)
QUANTITIES = PEAK_QUANTITIES + COST_QUANTITIES

#: The sweep figures: their sweep and which quantities they plot.
SWEEP_FIGURES = {"5.5": ("tau", PEAK_QUANTITIES), "5.6": ("tau", COST_QUANTITIES),
                 "5.10": ("omega", PEAK_QUANTITIES), "5.11": ("omega", COST_QUANTITIES)}
#: The frequency-response figures of chapter 5: the actuator each shows (``tau_h`` in s, ``omega_n`` in Hz).
FREQUENCY_FIGURES = {"5.2": ("tau", 1.0), "5.3": ("tau", 0.1), "5.4": ("tau", 0.01),
                     "5.7": ("omega", 0.5), "5.8": ("omega", 2.0), "5.9": ("omega", 10.0)}



def _kind(kind):
    if kind not in SWEEPS:
        raise ParameterError(f"unknown sweep {kind!r}: sweeps are {', '.join(SWEEPS)}")
    return kind


def actuator(kind: str, value: float, zeta: float | None = None) -> ActuatorDynamics:
    """The four actuators of sweep ``kind`` at ``value``: ``tau_h`` in s, or ``omega_n`` in **Hz** (converted to rad/s).

    Raises
    ------
    ParameterError
        For an unknown kind, a non-positive time constant or natural
        frequency, or a negative damping ratio.
    """
    _kind(kind)
    if kind == "tau":
        return first_order_actuator(value)
    if isinstance(value, bool) or not isinstance(value, numbers.Real):
        raise ParameterError(f"actuator parameter `omega_n` must be a number of Hz (got {value!r})")
    return second_order_actuator(2.0 * math.pi * float(value), SWEEPS["omega"]["zeta"] if zeta is None else zeta)


def sweep_values(kind: str, points: int = DEFAULT_POINTS) -> np.ndarray:
    """``points`` values spaced logarithmically over the thesis's range of sweep ``kind`` (s or Hz).

    Raises
    ------
    ParameterError
        For an unknown kind or fewer than 2 points.
    """
    _kind(kind)
    if isinstance(points, bool) or not isinstance(points, numbers.Integral) or points < 2:
        raise ParameterError(f"`points` must be an integer of at least 2 (got {points!r})")
    lo, hi = SWEEPS[kind]["range"]
    return np.geomspace(lo, hi, int(points))


def percent_of_ideal(passive: float, ideal: float, actuated) -> np.ndarray:
    """``100 (passive - actuated) / (passive - ideal)``: the share of the ideal actuator's improvement kept.

    Raises
    ------
    ParameterError
        If the ideal car does not differ from the passive one (no improvement to share).
    """
    gain = passive - ideal
    if gain == 0 or not math.isfinite(gain):
        raise ParameterError(f"the ideal actuator does not improve on the passive car ({passive!r} vs {ideal!r})")
    return 100.0 * (passive - np.asarray(actuated, dtype=float)) / gain


def ride_measures(result, road, params=None) -> dict:
    """The quantities of the sweep figures for one simulation: :data:`QUANTITIES` by name (m, rad, cost units)."""
    entries = table_entries(result, params)
    out = {f"peak {motion}": response_peak(result, motion, road) for motion in ("roll", "pitch", "bounce")}
    out.update({g: entries[g] for g in COST_GROUPS})
    out["total"] = total_cost(entries)
    out["peak_force"] = entries["peak_force"]
    return out


#: The compiled model's outputs the measures need (the rest are not recorded, to keep the batch light).
_OUTPUTS = ("phi'", "theta'", "z'", "z1'", "z2'", "z3'", "z4'", "F_a", "F_b", "F_c", "F_d") + tuple(
    f"F_{kind}_{c}" for c in "abcd" for kind in ("spring", "damp", "act"))


@dataclass(frozen=True, eq=False)
class SweepResult:
    """One sweep: the actuator values and, per quantity, the raw measure and its percent of the ideal improvement.

    Attributes
    ----------
    kind : {'tau', 'omega'}
    values : ndarray
        ``tau_h`` in s or ``omega_n`` in Hz.
    measures : dict of str to ndarray
        :data:`QUANTITIES` (and ``peak_force``) of the actuated vehicle at each value.
    passive, ideal : dict of str to float
        The same for vehicle 1 and vehicle 4 (ideal actuators).
    percent : dict of str to ndarray
        :func:`percent_of_ideal` of each quantity.
    dt : float
        The RK4 step of the compiled runs, s.
    gains, road : str
    zeta : float or None
        The damping ratio of the second-order sweep.
    info : dict
    """

    kind: str
    values: np.ndarray
    measures: dict
    passive: dict
    ideal: dict
    percent: dict
    dt: float
    gains: str
    road: str
    zeta: float | None = None
    info: dict = field(default_factory=dict)

    @property
    def unit(self) -> str:
        return SWEEPS[self.kind]["unit"]

    def at(self, value: float) -> dict:
        """The percentages at the sweep point nearest ``value`` (on a log scale)."""
        i = int(np.argmin(np.abs(np.log(self.values / float(value)))))
        return {"value": float(self.values[i]), **{q: float(self.percent[q][i]) for q in QUANTITIES}}

    def records(self) -> list:
        """One dict per sweep point: the value and each quantity's percent of the ideal improvement."""
        key = "tau_h_s" if self.kind == "tau" else "omega_n_hz"
        return [{key: float(v), **{q: float(self.percent[q][i]) for q in QUANTITIES}}
                for i, v in enumerate(self.values)]

    def as_dict(self) -> dict:
        """Everything, JSON-ready: definition, references, records and raw measures."""
        return {"sweep": self.kind, "description": SWEEPS[self.kind]["description"], "unit": self.unit,
                "zeta": self.zeta, "vehicle": 4, "gains": self.gains, "road": self.road, "dt": self.dt,
                "definition": "percent = 100 (passive - actuated) / (passive - ideal); passive = vehicle 1, "
                              "ideal = vehicle 4 without actuator dynamics",
                "passive": {q: self.passive[q] for q in QUANTITIES},
                "ideal": {q: self.ideal[q] for q in QUANTITIES},
                "records": self.records(),
                "measures": {q: [float(v) for v in self.measures[q]] for q in QUANTITIES},
                "info": dict(self.info)}


def _step(loops, base_dt=DT):
    """The largest ``base_dt / k`` with which RK4 is stable on every closed loop (road heights as inputs)."""
    k = max(stable_substeps(h.A, h.B, base_dt)[0] for h in (loop.height_input_form() for loop in loops))
    return base_dt / k


def run_sweep(kind: str, values=None, *, points: int = DEFAULT_POINTS, gains: str = "thesis", road: str = "bump",
              zeta: float | None = None, dt: float | None = None, progress: bool = False,
              workers: int | None = None, backend: str | None = None) -> SweepResult:
    """Sweep the actuator of vehicle 4 over ``values`` and measure each run (Figures 5.5, 5.6, 5.10, 5.11).

    Parameters
    ----------
    kind : {'tau', 'omega'}
        First-order ``tau_h`` (s) or second-order ``omega_n`` (Hz) sweep.
    values : sequence of float, optional
        The sweep points; :func:`sweep_values` with ``points`` by default.
    points : int
        Number of log-spaced points when ``values`` is not given (>= 2).
    gains : {'thesis', 'computed'}
        Vehicle 4's gains (Appendix B's printed ones by default, as the study).
    road : {'bump', 'step'}
        The road case of :func:`~modelgen.thesis.roadfit.road_case` (the thesis sweeps on the bump).
    zeta : float, optional
        Damping ratio of the second-order actuator (1 by default).
    dt : float, optional
        The RK4 step, s; by default the study's 2 ms divided until RK4 is
        stable on every loop of the batch (1 ms for vehicle 4's observer).
    progress : bool
        Show a tqdm progress bar on stderr, one tick per finished run.
    workers : int, optional
        Threads of the batch (all cores by default).
    backend : {None, 'c', 'numpy'}
        The simulator (compiled C by default).

    Raises
    ------
    ParameterError
        For an unknown sweep, road or gain source, bad values or points.
    SimulationError
        If a run fails.
    """
    import time

    from tqdm import tqdm

    from .roadfit import road_case
    from ..simulation.simulate import simulate_batch
    from .vehicles import vehicle

    _kind(kind)
    if values is None:
        values = sweep_values(kind, points)
    try:
        values = np.asarray(values, dtype=float).ravel()
    except (TypeError, ValueError):
        raise ParameterError(f"sweep `values` must be numbers (got {values!r})") from None
    if values.size == 0:
        raise ParameterError("sweep `values` is empty")
    if zeta is not None and kind != "omega":
        raise ParameterError("`zeta` is a parameter of the second-order ('omega') sweep only")
    acts = [actuator(kind, float(v), zeta) for v in values]       # validates every value
    case = road_case(road)
    v4 = vehicle(4, gains)
    ctrls = [with_actuator(v4.controller, a) for a in acts]
    loops = [v4.loop(outputs=())] + [closed_loop(v4.plant, c, outputs=()) for c in ctrls]
    if dt is None:
        dt = _step(loops)
    runs = [None, v4.controller] + ctrls
    bar = tqdm(total=len(runs), desc=f"sweep {kind}", unit="run", file=sys.stderr, disable=not progress,
               leave=False)

    def reduce(result):
        out = ride_measures(result, case.road, v4.params)
        bar.update(1)
        return out

    start = time.perf_counter()
    try:
        measured = simulate_batch("vehicle7dof", case.road, case.t_end, dt=dt, params=v4.params, controllers=runs,
                                  reduce=reduce, workers=workers, backend=backend, outputs=_OUTPUTS)
    finally:
        bar.close()
    elapsed = time.perf_counter() - start
    passive, ideal = measured[0], measured[1]
    names = QUANTITIES + ("peak_force",)
    measures = {q: np.array([m[q] for m in measured[2:]]) for q in names}
    percent = {q: percent_of_ideal(passive[q], ideal[q], measures[q]) for q in names}
    return SweepResult(kind, values, measures, passive, ideal, percent, dt, gains, road,
                       (SWEEPS["omega"]["zeta"] if zeta is None else float(zeta)) if kind == "omega" else None,
                       {"runs": len(runs), "seconds": elapsed, "t_end": case.t_end,
                        "backend": backend or "c", "method": "rk4"})


def figure_loop(number: str, gains: str = "thesis", outputs=None):
    """The closed loop of frequency-response Figure 5.2-5.4 or 5.7-5.9, for ``figures.thesis_figure(number, path, loop=...)``.

    Vehicle 4 with the figure's actuator (``tau_h`` = 1, 0.1, 0.01 s;
    ``omega_n`` = 0.5, 2, 10 Hz with ``zeta`` = 1) folded into its controller.

    Raises
    ------
    ParameterError
        For a figure that is not one of these.
    """
    from ..linear import frequency as fr
    from .vehicles import vehicle

    key = str(number).strip()
    if key not in FREQUENCY_FIGURES:
        raise ParameterError(f"figure {number!r} has no actuator loop: figures are {', '.join(FREQUENCY_FIGURES)}")
    kind, value = FREQUENCY_FIGURES[key]
    v4 = vehicle(4, gains)
    ctrl = with_actuator(v4.controller, actuator(kind, value))
    return closed_loop(v4.plant, ctrl, outputs=fr.BODY_OUTPUTS if outputs is None else outputs)
