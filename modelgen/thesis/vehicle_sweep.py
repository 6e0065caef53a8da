"""Parameter sweeps of the thesis's vehicles on its roads, simulated as their tables are (``sweep params``).

Vehicles 1-4 run by the ``"linear"`` method of :meth:`Vehicle.simulate
<modelgen.thesis.vehicles.Vehicle.simulate>` (each run linearised at its own
parameters), 5-8 on the compiled nonlinear models with RK4 at
:data:`~modelgen.thesis.vehicles.SEMIACTIVE_DT`, as
:func:`~modelgen.thesis.study.run_chapter6` runs them.

The controller is held fixed: the control laws of vehicles 2-4 (and the
one vehicle 8's dampers follow) are designed once, at the base parameters,
and every run of the sweep applies that same law to the varied car. This
is the question a sweep over a built car asks (how does a given controller
fare when the springs, dampers or masses differ from the design values?),
and it keeps a run's cost to one simulation. Redesigning per parameter set
is a different study: call :func:`~modelgen.thesis.vehicles.vehicle` with
the parameters and simulate each.
"""

from __future__ import annotations

from dataclasses import dataclass

from ..errors import ParameterError
from ..linear.controllers import LinearController
from ..parameters import ParameterSet
from ..simulation.sweep import sweep
from . import sweep_metrics  # noqa: F401  (registers the five default metrics)
from .roadfit import road_case
from .vehicles import (ALL_VEHICLES, DT, LINEAR_VEHICLES, SEMIACTIVE_DT, check_gain_source, semiactive_vehicle,
                       vehicle)

__all__ = ["VehicleCase", "vehicle_case"]


@dataclass(frozen=True, eq=False)
class VehicleCase:
    """One vehicle on one road, ready to sweep: the model, the base parameters, the fixed controller, the method.

    Attributes
    ----------
    number : int
    road : {'bump', 'step'}
    gains : str or None
        Where the controller's gains come from (``None`` for a vehicle without one).
    model : Model or str
        The sympy model (vehicles 1-4) or the registered compiled model's name (5-8).
    base : ParameterSet
        The vehicle's parameters: what a sweep does not vary.
    controller : LinearController or None
        Held fixed over the sweep (vehicle 1's measures nothing and applies no force).
    method : str
    dt, t_end : float
        s.
    disturbance : road
        The road object of :func:`~modelgen.thesis.roadfit.road_case`.
    """

    number: int
    road: str
    gains: str | None
    model: object
    base: ParameterSet
    controller: LinearController | None
    method: str
    dt: float
    t_end: float
    disturbance: object

    @property
    def description(self) -> str:
        return ALL_VEHICLES[self.number]

    def value(self, name: str) -> float:
        """The base value of parameter ``name``."""
        if name not in self.base:
            raise ParameterError(f"unknown parameter {name!r} of vehicle {self.number} "
                                 f"(known: {', '.join(self.base)})")
        return float(self.base[name])

    def sweep(self, params, **options):
        """:func:`modelgen.simulation.sweep.sweep` of this vehicle over ``params``; ``attrs`` name the vehicle and road."""
        frame = sweep(self.model, self.disturbance, self.t_end, dt=self.dt, params=params, base=self.base,
                      controller=self.controller, method=self.method, **options)
        frame.attrs.update({"vehicle": self.number, "road_case": self.road, "gains": self.gains,
                            "controller": "held fixed, designed at the base parameters" if self.gains else None})
        return frame


def vehicle_case(number: int, road: str = "bump", gains: str | None = None) -> VehicleCase:
    """Vehicle ``number`` (1-8) on the study's ``road``, simulated as its tables are.

    ``gains`` is ``'computed'`` or ``'thesis'``; by default each vehicle's
    own default (computed for 1-4, Appendix B's for 5-8, as
    :func:`~modelgen.thesis.vehicles.vehicle` and
    :func:`~modelgen.thesis.vehicles.semiactive_vehicle`).

    Raises
    ------
    ParameterError
        For an unknown vehicle, road or gain source.
    """
    if isinstance(number, bool) or not isinstance(number, int) or number not in ALL_VEHICLES:
        raise ParameterError(f"unknown vehicle {number!r}: vehicles are {', '.join(map(str, ALL_VEHICLES))}")
    if gains is not None:
        check_gain_source(gains)
    case = road_case(road)
    if number in LINEAR_VEHICLES:
        v = vehicle(number, gains or "computed")
        return VehicleCase(number, road, v.gains if v.active else None, v.model, v.params, v.controller,
                           "linear", DT, case.t_end, case.road)
    s = semiactive_vehicle(number, gains or "thesis")
    return VehicleCase(number, road, s.gains, s.model, s.params, s.controller, "rk4", SEMIACTIVE_DT,
                       case.t_end, case.road)
