"""The on/off damper of section 6.1 (eqs 6.1-6.3) and the 7-DOF vehicle that carries one at each corner."""

from __future__ import annotations

from functools import lru_cache

import sympy as sp

from .parameters import ParameterSpec
from .vehicle import Vehicle7DOF

__all__ = ["C_LOW", "onoff_damper", "onoff_vehicle"]

#: The damping of a switched-off damper. Section 6.1 says only "a very low
#: damping condition"; the value is an assumption of this project (about a
#: tenth of the front damping c_f), to be settled with the semi-active study.
C_LOW = ParameterSpec("c_low", 35.0, "N s/m", "nonnegative",
                      "on/off damper: damping when switched off (not given in the thesis; assumed)")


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
    corner : modelgen.vehicle.Corner
    rate : sympy.Expr
        Suspension rate, wheel rate minus body-corner rate.
    corner_rate : sympy.Expr
        Absolute vertical rate of the body corner.
    """
    c_low = C_LOW.symbol
    return sp.Piecewise((corner.c * rate, rate * corner_rate < 0), (c_low * rate, True))


@lru_cache(maxsize=None)
def onoff_vehicle() -> Vehicle7DOF:
    """The 7-DOF vehicle with an on/off damper at each corner (vehicle 5 of section 6.1)."""
    return Vehicle7DOF(damper=onoff_damper, extra_parameters=[C_LOW], name="vehicle7dof_onoff")
