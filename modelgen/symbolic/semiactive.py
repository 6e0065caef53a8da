"""The semi-active dampers of chapter 6: the on/off damper (section 6.1) and the active damper (sections 2.3, 6.2)."""

from __future__ import annotations

from functools import lru_cache

import sympy as sp

from ..parameters import ParameterSpec
from .vehicle7dof import CORNERS, Vehicle7DOF

__all__ = [
    "C_LOW",
    "C_LOW_SENSITIVITY",
    "onoff_damper",
    "onoff_vehicle",
    "AD_PARALLEL",
    "AD_PASSIVE_TARGET",
    "ACTIVE_DAMPER_LAWS",
    "ActiveDamperVehicle",
    "active_damper_vehicle",
]

#: The damping of a switched-off damper. Section 6.1 says only "a very low damping condition" and
#: prints no value. The model's default (about a tenth of c_f) is the code generator's assumption,
#: kept for the generated code and its tests; the study's vehicles 5 and 7 use the idealised limit,
#: zero (:data:`modelgen.thesis.vehicles.C_LOW_STUDY`): the switched-off damper transmits no force. With
#: it, vehicle 5's ten entries of Tables 6.1-6.2 are all within 1.6% of the printed values; the
#: effect of the choice is :data:`C_LOW_SENSITIVITY`.
C_LOW = ParameterSpec("c_low", 35.0, "N s/m", "nonnegative",
                      "on/off damper: damping when switched off (not given in the thesis; assumed)")

#: The effect of ``c_low`` (N s/m) on the entries of Tables 6.1-6.4, simulated on the compiled path
#: (RK4, 1 ms, the fitted roads), as percent change from ``c_low = 0``. ``tests/test_semiactive.py``
#: re-runs the sweep and checks these within 0.5 points. The step's integrals move most: the
#: switched-off damper is what lets the wheel ride over the step without loading the body. A tenth
#: of c_f (35 N s/m, the earlier assumption) moves vehicle 5's step J2 by +12% and J3 by -6%, taking
#: both out of the 5% tolerance; the printed values are matched best at the low end of the range.
#: (key: (vehicle, road, quantity) -> {c_low: percent change})
C_LOW_SENSITIVITY = {
    (5, "bump", "J2"): {10.0: 0.5, 35.0: 1.9, 100.0: 5.2},
    (5, "step", "J2"): {10.0: 3.3, 35.0: 12.3, 100.0: 40.9},
    (5, "step", "J3"): {10.0: -1.7, 35.0: -6.2, 100.0: -15.7},
    (5, "step", "J4"): {10.0: -1.7, 35.0: -5.5, 100.0: -12.3},
    (7, "bump", "peak_force"): {10.0: 0.2, 35.0: 0.8, 100.0: 2.2},
    (7, "step", "J2"): {10.0: 2.6, 35.0: 9.2, 100.0: 27.5},
    (7, "step", "J4"): {10.0: -1.4, 35.0: -4.5, 100.0: -11.6},
}


def onoff_damper(corner, rate, corner_rate):
    """The force on the body of the on/off damper of eqs 6.1-6.3.

    Switched on, the damper gives its passive force ``c * rate``. It is on
    when the power that force would put into the chassis, ``c * rate *
    corner_rate`` (eq 6.1: force times the absolute velocity of the
    attachment point), is negative (eq 6.3): the damper then only removes
    energy. Otherwise it is switched to the low damping ``c_low``. With
    ``c >= 0`` the sign of the power is the sign of ``rate * corner_rate``,
    which is the condition written here, so that ``c = 0`` does not change
    which branch is taken.

    Parameters
    ----------
    corner : modelgen.symbolic.vehicle7dof.Corner
    rate : sympy.Expr
        Suspension rate, wheel rate minus body-corner rate.
    corner_rate : sympy.Expr
        Absolute vertical rate of the body corner.
    """
    c_low = C_LOW.symbol
    return sp.Piecewise((corner.c * rate, rate * corner_rate < 0), (c_low * rate, True))


@lru_cache(maxsize=None)
def onoff_vehicle() -> Vehicle7DOF:
    """The 7-DOF vehicle with an on/off damper at each corner (vehicles 5 and 7 of section 6.1).

    Vehicle 7 is this model with ``c_f`` and ``c_r`` doubled (a parameter change, not another model).
    """
    return Vehicle7DOF(damper=onoff_damper, extra_parameters=[C_LOW], name="vehicle7dof_onoff")


# The active damper -----------------------------------------------------------------------------

#: How much of the passive damper stays in parallel with the active damper (0 or 1 times c_f, c_r).
AD_PARALLEL = ParameterSpec("ad_parallel", 1.0, "1", "nonnegative",
                            "active damper: fraction of the passive damper kept in parallel (adopted: 1)")
#: How much of the passive damping force the active damper adds to the control law's desired force.
AD_PASSIVE_TARGET = ParameterSpec("ad_passive_target", 0.0, "1", "nonnegative",
                                  "active damper: fraction of c * rate added to the desired force (adopted: 0)")

#: The readings of section 6.2 the model can take, as ``(ad_parallel, ad_passive_target)``.
#: ``"parallel"`` is the one adopted (the defaults; see :func:`modelgen.thesis.vehicles.semiactive_vehicle`
#: for why); the others are kept so that the tables can test the reading
#: (:data:`modelgen.thesis.study.ACTIVE_DAMPER_ALTERNATIVES`).
ACTIVE_DAMPER_LAWS = {
    "parallel": (1.0, 0.0),          # the passive damper stays; the active damper adds u when it can
    "replacing": (0.0, 0.0),         # the active damper is the only damper and follows u when it can
    "replacing-total": (0.0, 1.0),   # the only damper, following u + c * rate (the active car's whole force)
}


class ActiveDamperVehicle(Vehicle7DOF):
    """The 7-DOF vehicle with an active (continuously variable) damper at each corner: vehicle 8.

    The inputs ``F_1 .. F_4`` are the *desired* forces of the active control
    law. Each corner's damper produces the force

    ``F_act = T  if T * rate > 0  else 0``,  ``T = F_des + ad_passive_target * c * rate``

    (sections 2.3 and 6.2: "the damping force must be zero when the force
    desired is in a direction opposite to the force available. If, however,
    the force desired is in the same direction as the force available, then
    the output force is equal to the force desired"; the force available from
    a damper on the body is along ``rate = wheel rate - corner rate``). The
    damping rate ranges over zero to infinity, so the damper never locks up.
    ``ad_parallel * c * rate`` is a passive damper beside it.

    Notes
    -----
    The adopted reading (the defaults, law ``"parallel"`` of
    :data:`ACTIVE_DAMPER_LAWS`): the control law's force ``u`` was designed
    for the car with its passive dampers, so the active damper supplies ``u``
    beside them when it can; "the damping force must be zero" is read as the
    controlled damper's force. The other readings (the active damper
    replacing the passive one) are kept to test this against the tables.

    Outputs: ``F_damp_*`` is the parallel passive damper's force (zero by
    default), ``F_act_*`` the active damper's force and ``F_des_*`` the
    desired force. J4's weights ``q5`` and ``q6`` are equal, so J4 does not
    depend on whether the damper's force is booked as damping or actuation.
    """

    def __init__(self, name="vehicle7dof_active_damper"):
        parallel, target = AD_PARALLEL.symbol, AD_PASSIVE_TARGET.symbol
        applied = {}

        def damper(corner, rate, corner_rate):
            desired = corner.force + target * corner.c * rate
            force = sp.Piecewise((desired, desired * rate > 0), (0, True))
            applied[corner.label] = (force, parallel * corner.c * rate)
            # Vehicle7DOF adds the input force itself; cancel it, so that what acts is the damper's.
            return parallel * corner.c * rate + force - corner.force

        super().__init__(damper=damper, extra_parameters=[AD_PARALLEL, AD_PASSIVE_TARGET], name=name)
        for corner in CORNERS:
            force, passive = applied[corner.label]
            self._outputs[f"F_damp_{corner.label}"] = passive
            self._outputs[f"F_act_{corner.label}"] = force
            self._outputs[f"F_des_{corner.label}"] = corner.force
        for key, expr in self._outputs.items():
            self._check_coverage(f"output {key!r}", [expr])


@lru_cache(maxsize=None)
def active_damper_vehicle() -> ActiveDamperVehicle:
    """The 7-DOF vehicle with an active damper at each corner (vehicle 8 of section 6.2)."""
    return ActiveDamperVehicle()
