"""The thesis's vehicles: 1-4 linear (passive, full-state, 14-state, observer), 5-8 semi-active (chapter 6)."""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property
from functools import lru_cache

import numpy as np

from ..linear.control import Design, design
from ..linear.controllers import LinearController
from ..linear.system import LinearSystem, closed_loop, linear_plant, output_jacobians
from ..errors import ParameterError
from ..parameters import APPENDIX_A, ParameterSet
from ..simulation.simulate import simulate
from ..symbolic.vehicle7dof import MEASUREMENTS, REGULATOR_STATES, VEHICLE_STATES, Vehicle7DOF, vehicle7dof
from .names import ALL_VEHICLES, GAIN_SOURCES, LINEAR_VEHICLES, SEMIACTIVE_DESCRIPTIONS, SEMIACTIVE_VEHICLES, VEHICLES

__all__ = ["VEHICLES", "SEMIACTIVE_DESCRIPTIONS", "ALL_VEHICLES", "C_LOW_STUDY", "LINEAR_VEHICLES", "SEMIACTIVE_VEHICLES", "GAIN_SOURCES", "DT", "SEMIACTIVE_DT",
           "ACTIVE_DAMPER_FEEDBACK", "OBSERVER_MEASUREMENTS", "OBSERVER_MEASUREMENT", "Vehicle", "SemiActiveVehicle",
           "vehicle", "semiactive_vehicle", "thesis_gains", "parse_vehicles", "check_gain_source",
           "check_measurement", "observer_measurement"]


#: Integration step of the chapter-6 vehicles, s: fixed-step RK4 with the switching laws evaluated
#: at every stage. A quarter of the text's 2 ms: halving it changes no entry of Tables 6.1-6.6 by
#: more than 0.2% with the peaks as simulated (measured; ``tests/test_semiactive.py`` holds it to 0.5%);
#: vehicle 7's step peak read from the printout (:data:`~modelgen.thesis.metrics.PRINT_INTERVAL`) sits on
#: a steep rise and moves by more, within the tables' tolerance (tested). At 2 ms the step's
#: J3 and J4 of vehicle 7 move by 1.6% and 2.1% against 0.125 ms, and vehicle 8's observer (eigenvalues
#: near -700 1/s) makes RK4 diverge. The adaptive Kutta-Merson cannot be used instead: at the
#: switching surface the law chatters (the trajectory slides along ``rate * corner_rate = 0``), the
#: error estimate never falls and the step collapses (it stops at ``max_steps``).
SEMIACTIVE_DT = 0.0005

#: The switched-off damping of vehicles 5 and 7, N s/m: the idealised limit of section 6.1's "very low
#: damping condition" (the model's own default, ``modelgen.symbolic.semiactive.C_LOW``, stays at the code
#: generator's 35 N s/m). Its effect is the ledger ``c_low_sensitivity`` (:mod:`modelgen.thesis.ledgers`).
C_LOW_STUDY = 0.0

#: Where vehicle 8's desired force comes from: the control law of this vehicle (see :func:`semiactive_vehicle`).
ACTIVE_DAMPER_FEEDBACK = 4

#: What the observer of vehicles 4 and 8 is fed: ``y = M x_tilde`` on the tracking state (issue 15, question 1).
#: Either way ``K_e`` is designed with the ``C`` of eq 4.34 and the observer is ``A - K_e C - B K_r``: the two
#: differ only in the road-height columns of ``M``, so the closed-loop poles are the same and what changes is
#: how the road heights reach the observer (eq 4.37's ``K_e C D2`` term).
OBSERVER_MEASUREMENTS = {
    "thesis": "y = C D x_tilde: eq 4.34's deflections built from the regulator variables (eqs 3.13-3.19), which "
              "carry road-height terms, eq 3.14's sign among them",
    "physical": "what a deflection sensor reads: body corner minus wheel and its rate (the model's defl_a..d and "
                "defl_rate_a..d outputs, linearised), no road height in it",
}
#: The measurement the study's observer vehicles use, chosen by the evidence of
#: :func:`modelgen.thesis.questions.measurement_question` (Tables 4.3, 4.4, 6.5 and 6.6).
OBSERVER_MEASUREMENT = "physical"

#: The study's integration step, s: "The actual step size needed in the simulation is .002 seconds"
#: (section 4.2). Taken from the text, not fitted: the smooth responses do not depend on it to the printed digits.
DT = 0.002


@dataclass(frozen=True, eq=False)
class Vehicle:
    """One vehicle of the study: the 7-DOF model and a :class:`LinearController` on its tracking state.

    The controller measures ``y = M x_tilde`` on the tracking state of eq 3.9
    (road heights included), which is the form the compiled simulator runs;
    for vehicle 4, ``M`` is :func:`observer_measurement`'s.

    Attributes
    ----------
    number : int
    description : str
    gains : {'computed', 'thesis'}
    model : Vehicle7DOF
    controller : LinearController
    design : Design
        The computed matrices for the parameters (A, B1, C, Q ...).
    K_r, K_e : ndarray or None
        The gains used (``u = -K_r x``, 4 x 18 or 4 x 14; ``K_e`` 14 x 8).
    measurement : str or None
        What the observer is fed (a key of :data:`OBSERVER_MEASUREMENTS`); ``None`` for the vehicles
        without an observer.
    """

    number: int
    description: str
    gains: str
    model: Vehicle7DOF
    controller: LinearController
    design: Design
    K_r: np.ndarray | None
    K_e: np.ndarray | None
    measurement: str | None = None

    @property
    def params(self) -> ParameterSet:
        return self.design.params

    @property
    def active(self) -> bool:
        return self.number != 1

    @cached_property
    def plant(self) -> LinearSystem:
        """The linear tracking plant of eq 3.8 at this vehicle's parameters (the design's matrices), outputs linearised."""
        d = self.design
        return linear_plant(self.model, d.params, matrices=(d.A_tilde, d.B1_tilde, d.B2_tilde),
                            name=f"vehicle {self.number}")

    def loop(self, outputs=None) -> LinearSystem:
        """The closed loop of this vehicle with its controller (:func:`modelgen.linear.system.closed_loop`).

        Notes
        -----
        The plant is the tracking system of eq 3.8, its road heights among
        the states, the controller seeing ``y = M x_tilde``; its
        :meth:`~modelgen.linear.system.LinearSystem.height_input_form` has the
        road heights as known inputs, the form the linear simulation steps.
        For vehicle 4 this is the true closed loop of eqs 4.17-4.19 with the
        plant written in tracking variables. Eq 4.20 writes the same loop in
        regulator variables with the road input removed. Eq 4.37 mixes the
        two: its plant row ``(A, -B1~ K_r)`` and input ``B2~ w`` are of the
        tracking system while the observer row uses the regulator ``A``, and
        its observer input ``K_e C D2 w`` applies to the road *rates* the
        matrix that maps road *heights* into the measurements. Here the
        observer is driven by ``Bc M x_tilde``: with the measurement
        ``"thesis"`` that holds the road heights (``K_e C D2 r``), what ``y = C D
        x_tilde`` gives; with ``"physical"`` (the study's, :data:`OBSERVER_MEASUREMENT`)
        it holds none, as a deflection sensor's reading does not.
        """
        return closed_loop(self.plant, self.controller, outputs=outputs)

    def simulate(self, road, t_end, *, dt=DT, **options):
        """This vehicle on ``road`` from rest by the ``"linear"`` method: its tables' simulation.

        The thesis used a fourth-order Kutta-Merson method with 0.002 s
        (section 4.2); this is classical RK4 with the same step, divided where
        it would be unstable (vehicle 4's observer). See
        :func:`modelgen.simulation.simulate` for ``options``.
        """
        return simulate(self.model, road, t_end, dt=dt, method="linear", controller=self.controller,
                        params=self.params, **options)

    def poles(self) -> np.ndarray:
        """Eigenvalues of the closed loop (vehicle and controller states; the road integrators left out)."""
        return self.loop(outputs=()).height_input_form().poles()

    def state_names(self) -> tuple:
        return self.model.state_names[VEHICLE_STATES] + self.controller.state_names


def check_gain_source(gains: str) -> str:
    """``gains`` if it is one of :data:`GAIN_SOURCES`, else a ParameterError naming it."""
    if gains not in GAIN_SOURCES:
        raise ParameterError(f"unknown gain source {gains!r}: use one of {', '.join(GAIN_SOURCES)}")
    return gains


def check_measurement(measurement) -> str:
    """``measurement`` (``None``: :data:`OBSERVER_MEASUREMENT`) if it is a key of :data:`OBSERVER_MEASUREMENTS`, else a ParameterError."""
    if measurement is None:
        return OBSERVER_MEASUREMENT
    if not isinstance(measurement, str) or measurement not in OBSERVER_MEASUREMENTS:
        raise ParameterError(f"unknown `measurement` {measurement!r}: use one of {', '.join(OBSERVER_MEASUREMENTS)}")
    return measurement


def observer_measurement(design: Design, measurement: str, model: Vehicle7DOF | None = None) -> np.ndarray:
    """``M`` (8 x 18) of ``y = M x_tilde``: what the observer of eq 4.19 is fed, by :data:`OBSERVER_MEASUREMENTS`.

    ``"thesis"`` is ``C D[:14]`` (eq 4.34 applied to the regulator variables of eq 3.20);
    ``"physical"`` is the linearisation of the model's outputs ``defl_a, defl_rate_a, ...`` in the
    order of eq 4.34, which depend on the tracking state alone (checked). On the vehicle states the
    two are equal; they differ in the road-height columns only.

    Raises
    ------
    ParameterError
        For an unknown ``measurement``.
    """
    measurement = check_measurement(measurement)
    if measurement == "thesis":
        return design.C @ design.D[VEHICLE_STATES]
    model = model or vehicle7dof()
    names, Hx, Hu, Hw = output_jacobians(model, design.params)
    rows = [names.index(m) for m in MEASUREMENTS]
    if np.any(Hu[rows]) or np.any(Hw[rows]):
        raise AssertionError("the deflection outputs depend on the forces or the road rates")
    return Hx[rows]


def _appendix_a_params(params) -> ParameterSet:
    params = params or APPENDIX_A.defaults()
    if not isinstance(params, ParameterSet) or params.catalogue is not APPENDIX_A:
        raise ParameterError("`params` must be a ParameterSet of Appendix A")
    return params


def thesis_gains() -> dict:
    """Appendix B's gains in the ``u = -K x`` orientation: ``{'K_r': 4x18, 'K_r_14': 4x14, 'K_e': 14x8}``."""
    from . import transcription
    return {"K_r": np.asarray(transcription.K_R_18, dtype=float).T,
            "K_r_14": np.asarray(transcription.K_R_14, dtype=float).T,
            "K_e": np.asarray(transcription.K_E, dtype=float)}


def parse_vehicles(text) -> tuple:
    """``"1,2,4"`` (or an iterable of ints) as a tuple of known vehicle numbers (1-8); anything else is refused."""
    items = text.split(",") if isinstance(text, str) else list(text)
    out = []
    for item in items:
        try:
            number = int(str(item).strip())
        except ValueError:
            raise ParameterError(f"unknown vehicle {str(item).strip()!r}: vehicles are "
                                 f"{', '.join(map(str, ALL_VEHICLES))}") from None
        if number not in ALL_VEHICLES:
            raise ParameterError(f"unknown vehicle {number}: vehicles are {', '.join(map(str, ALL_VEHICLES))}")
        if number not in out:
            out.append(number)
    if not out:
        raise ParameterError("no vehicle given: vehicles are " + ", ".join(map(str, ALL_VEHICLES)))
    return tuple(out)


def vehicle(number: int, gains: str = "computed", params: ParameterSet | None = None,
            measurement: str | None = None) -> Vehicle:
    """Vehicle ``number`` (1-4) with gains from ``gains`` ('computed' or 'thesis').

    ``measurement`` says what vehicle 4's observer is fed (:data:`OBSERVER_MEASUREMENTS`;
    :data:`OBSERVER_MEASUREMENT` by default); vehicles 1-3 have no observer and ignore it.

    Raises
    ------
    ParameterError
        For an unknown vehicle, gain source or measurement, a semi-active vehicle (5-8: use
        :func:`semiactive_vehicle`), or ``params`` of another catalogue.
    """
    if (not isinstance(number, bool) and isinstance(number, (int, np.integer))
            and int(number) in SEMIACTIVE_DESCRIPTIONS):
        raise ParameterError(f"vehicle {int(number)} is semi-active (chapter 6): use semiactive_vehicle({int(number)}); "
                             f"vehicle() builds the linear vehicles {', '.join(map(str, LINEAR_VEHICLES))}")
    if isinstance(number, bool) or not isinstance(number, (int, np.integer)) or int(number) not in VEHICLES:
        raise ParameterError(f"unknown vehicle {number!r}: vehicles are {', '.join(map(str, VEHICLES))}")
    check_gain_source(gains)
    measurement = check_measurement(measurement)
    params = _appendix_a_params(params)
    return _vehicle(int(number), gains, params, measurement if int(number) == 4 else None)


@lru_cache(maxsize=64)
def _vehicle(number, gains, params, measurement):
    d = design(params)
    model = vehicle7dof()
    if gains == "computed":
        K18, K14, K_e = d.K_r, d.K_r_14, d.K_e
    else:
        g = thesis_gains()
        K18, K14, K_e = g["K_r"], g["K_r_14"], g["K_e"]
    D = d.D
    if number == 1:
        ctrl = LinearController(M=np.zeros((0, D.shape[1])), Dc=np.zeros((4, 0)))
        K_r = K_e = None
    elif number == 2:
        ctrl = LinearController.state_feedback(K18, D)           # u = -K_r D x_tilde (eq 3.24)
        K_r, K_e = K18, None
    elif number == 3:
        ctrl = LinearController.state_feedback(K14, D[VEHICLE_STATES])      # section 4.1: no road-height gains
        K_r, K_e = K14, None
    else:
        names = tuple(f"{s}_hat" for s in map(str, REGULATOR_STATES[VEHICLE_STATES]))
        ctrl = LinearController.observer(d.A[VEHICLE_STATES, VEHICLE_STATES], d.B1[VEHICLE_STATES], d.C, K_e, K14,
                                         observer_measurement(d, measurement, model), names)
        K_r = K14
    return Vehicle(number, VEHICLES[number], gains, model, ctrl, d, K_r, K_e, measurement)


@dataclass(frozen=True, eq=False)
class SemiActiveVehicle:
    """One vehicle of chapter 6: a compiled model, its parameters and (vehicle 8) a controller.

    Attributes
    ----------
    number : int
    description : str
    model : str
        The registered model name (``modelgen.symbolic.registry.MODELS``) it simulates on.
    params : ParameterSet
        The model's parameters (its own catalogue: Appendix A and the damper's extras), with the
        damping doubled for vehicles 6 and 7.
    study_params : ParameterSet
        The Appendix A parameters the vehicle was made from (the cost weights of the tables).
    controller : LinearController or None
        The control law whose force vehicle 8's dampers follow.
    gains : str or None
    measurement : str or None
        What vehicle 8's observer is fed (:data:`OBSERVER_MEASUREMENTS`); ``None`` for vehicles 5-7.
    """

    number: int
    description: str
    model: str
    params: ParameterSet
    study_params: ParameterSet
    controller: LinearController | None
    gains: str | None
    measurement: str | None = None

    def simulate(self, road, t_end, *, dt=SEMIACTIVE_DT, backend="c", method="rk4", **options):
        """Simulate on ``road`` (see :func:`modelgen.simulation.simulate`); compiled C, RK4 by default."""
        return simulate(self.model, road, t_end, dt=dt, backend=backend, method=method,
                        controller=self.controller, params=self.params, **options)


def semiactive_vehicle(number: int, gains: str = "thesis", params: ParameterSet | None = None,
                       measurement: str | None = None) -> SemiActiveVehicle:
    """Vehicle ``number`` (5-8) of chapter 6.

    ``measurement`` is what vehicle 8's observer is fed (as for vehicle 4, :func:`vehicle`); the on/off
    and passive vehicles 5-7 ignore it.

    5 and 7 carry the on/off damper of :mod:`modelgen.symbolic.semiactive` with the baseline and the doubled
    damping, 6 the passive damper doubled (Appendix A's ``c_f``, ``c_r`` times two, section 6.1).
    8 carries the active damper, following the force of vehicle 4's control law (Appendix B's
    14-state gains and observer by default: the recommended source, ``gains``), with the passive
    damper kept in parallel.

    Notes
    -----
    Why vehicle 4's control law for vehicle 8: chapter 7 closes with "the optimal observer system
    with either hydraulic or active damping actuators", and Appendix B heads both the 14-state gain
    and the observer gain matrices "types-3, 4 and 9": a ninth simulation type beyond vehicles 1-4's
    shares them, and of the chapter-6 vehicles only vehicle 8 has a control law. An active damper
    also measures what the observer measures (suspension deflections and their rates), where
    vehicle 2 needs the road heights. Why the passive damper stays: the control laws of vehicles
    2-4 were designed for the car with its passive dampers (``c_f``, ``c_r`` are in ``A``), so the
    force they ask for is the force on top of the passive damper's. The feedback source was chosen
    from the text first and Tables 6.5-6.6 confirm it (every damper law with vehicle 2's or 3's
    gains misses 6-10 of the 10 entries). The parallel damper was not: the first reading of
    section 6.2 ("the damping force must be zero", the active damper replacing the passive one)
    misses all ten; with the passive damper kept none is missed. See
    the ledger ``active_damper_alternatives`` (:mod:`modelgen.thesis.ledgers`).

    Raises
    ------
    ParameterError
        For a vehicle that is not 5-8, an unknown gain source or measurement, or ``params`` not of Appendix A.
    """
    if isinstance(number, bool) or not isinstance(number, (int, np.integer)) or int(number) not in SEMIACTIVE_VEHICLES:
        raise ParameterError(f"unknown semi-active vehicle {number!r}: they are "
                             f"{', '.join(map(str, SEMIACTIVE_VEHICLES))}")
    check_gain_source(gains)
    measurement = check_measurement(measurement)
    params = _appendix_a_params(params)
    return _semiactive(int(number), gains, params, measurement if int(number) == 8 else None)


@lru_cache(maxsize=64)
def _semiactive(number, gains, params, measurement):
    from ..symbolic.semiactive import active_damper_vehicle, onoff_vehicle
    base = {name: params[name] for name in APPENDIX_A}
    if number in (6, 7):
        base.update(c_f=2 * params["c_f"], c_r=2 * params["c_r"])
    controller = None
    if number == 6:
        model, model_params = "vehicle7dof", ParameterSet(APPENDIX_A, base)
    elif number in (5, 7):
        model, model_params = "vehicle7dof_onoff", onoff_vehicle().catalogue.defaults().replace(c_low=C_LOW_STUDY, **base)
    else:
        model, model_params = "vehicle7dof_active_damper", active_damper_vehicle().catalogue.defaults().replace(**base)
        controller = vehicle(ACTIVE_DAMPER_FEEDBACK, gains, params, measurement).controller
    return SemiActiveVehicle(number, SEMIACTIVE_DESCRIPTIONS[number], model, model_params, params, controller,
                             gains if controller is not None else None, measurement)
