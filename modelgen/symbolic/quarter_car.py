"""A two-degree-of-freedom quarter car through the same machinery, to keep the generator generic."""

from __future__ import annotations

from functools import lru_cache

import numpy as np
import sympy as sp

from .model import Model
from ..parameters import Catalogue, ParameterSpec

__all__ = ["QUARTER_CAR", "QuarterCar", "quarter_car", "natural_frequencies_closed_form"]

#: Parameters of a quarter car: the left front corner of Appendix A.
QUARTER_CAR = Catalogue(
    "quarter car",
    [
        ParameterSpec("m_s", 876 * 1.718 / (0.945 + 1.718) / 2, "kg", "positive", "sprung mass on the corner"),
        ParameterSpec("m_u", 153.0, "kg", "positive", "unsprung mass"),
        ParameterSpec("k_s", 12480.0, "N/m", "positive", "suspension spring stiffness"),
        ParameterSpec("c_s", 348.0, "N s/m", "nonnegative", "suspension damping coefficient"),
        ParameterSpec("k_t", 240000.0, "N/m", "positive", "tyre stiffness"),
    ],
)


class QuarterCar(Model):
    """Sprung mass on a spring, damper and actuator over a wheel on a tyre spring.

    States ``z_s, z_sd, z_u, z_ud, z_r`` (body height and rate, wheel height
    and rate, road height), input the actuator force ``F`` (pushing the body
    up and the wheel down), road input the road rate ``zd_r``; all measured
    from static equilibrium.
    """

    def __init__(self):
        p = {name: QUARTER_CAR.symbol(name) for name in QUARTER_CAR}
        z_s, z_sd, z_u, z_ud, z_r, F, zd_r = sp.symbols("z_s z_sd z_u z_ud z_r F zd_r", real=True)
        suspension = F + p["k_s"] * (z_u - z_s) + p["c_s"] * (z_ud - z_sd)
        tyre = p["k_t"] * (z_r - z_u)
        rhs = [z_sd, suspension / p["m_s"], z_ud, (tyre - suspension) / p["m_u"], zd_r]
        super().__init__("quarter_car", (z_s, z_sd, z_u, z_ud, z_r), (F,), (zd_r,), rhs, QUARTER_CAR,
                         outputs={"F_susp": suspension, "F_tyre": tyre, "defl": z_s - z_u},
                         description="2-DOF quarter car")


def natural_frequencies_closed_form(params=None) -> np.ndarray:
    """Undamped natural frequencies of the quarter car, in Hz, from the closed form.

    ``omega^2 = (p -+ sqrt(p^2 - 4 k_s k_t / (m_s m_u))) / 2`` with
    ``p = k_s/m_s + (k_s + k_t)/m_u``: the roots of
    ``det(K - omega^2 M) = 0`` for the two-mass chain.
    """
    v = params or QUARTER_CAR.defaults()
    p = v["k_s"] / v["m_s"] + (v["k_s"] + v["k_t"]) / v["m_u"]
    disc = np.sqrt(p * p - 4 * v["k_s"] * v["k_t"] / (v["m_s"] * v["m_u"]))
    return np.sqrt(np.array([(p - disc) / 2, (p + disc) / 2])) / (2 * np.pi)


@lru_cache(maxsize=None)
def quarter_car() -> QuarterCar:
    """The canonical quarter car (built once, then shared)."""
    return QuarterCar()
