"""The thesis's vehicles 1-4: the 7-DOF model with a passive, full-state, 14-state or observer-based controller."""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache

import numpy as np

from .control import Design, design
from .controllers import LinearController
from .errors import ParameterError
from .parameters import APPENDIX_A, ParameterSet
from .vehicle import REGULATOR_STATES, Vehicle7DOF, vehicle7dof

__all__ = ["VEHICLES", "GAIN_SOURCES", "Vehicle", "vehicle", "thesis_gains", "parse_vehicles"]

#: The vehicles of chapters 3 and 4, by number.
VEHICLES = {
    1: "passive suspension",
    2: "ideal active: full-state LQR tracking feedback, road heights included (18 states)",
    3: "active, road height removed from the state vector (14-state LQR)",
    4: "active with an optimal observer measuring suspension deflections and their rates",
}
#: Where the gains can come from.
GAIN_SOURCES = ("computed", "thesis")

_N = 14


@dataclass(frozen=True, eq=False)
class Vehicle:
    """One vehicle of the study: the 7-DOF model and a :class:`LinearController` on its tracking state.

    The controller measures ``y = M x_tilde`` on the tracking state of eq 3.9
    (road heights included), which is the form the compiled simulator runs.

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
    """

    number: int
    description: str
    gains: str
    model: Vehicle7DOF
    controller: LinearController
    design: Design
    K_r: np.ndarray | None
    K_e: np.ndarray | None

    @property
    def params(self) -> ParameterSet:
        return self.design.params

    @property
    def active(self) -> bool:
        return self.number != 1

    def closed_loop(self):
        """``(F, G)`` of the closed loop ``z' = F z + G r(t)``, ``z = (x_tilde[:14], xc)``, ``r`` the road heights.

        Notes
        -----
        The road heights are known functions of time, so the plant is the 14
        vehicle rows of eq 3.8, ``x' = A11~ x + A12~ r + B1~ u`` (``B2_tilde``
        only drives the road states), and the controller sees ``y = M (x, r)``.
        For vehicle 4 this is the true closed loop of eqs 4.17-4.19 with the
        plant written in tracking variables. Eq 4.20 writes the same loop in
        regulator variables with the road input removed. Eq 4.37 mixes the
        two: its plant row ``(A, -B1~ K_r)`` and input ``B2~ w`` are of the
        tracking system while the observer row uses the regulator ``A``, and
        its observer input ``K_e C D2 w`` applies to the road *rates* the
        matrix that maps road *heights* into the measurements. In this
        function the observer is driven by ``K_e C D2 r`` (heights), which is
        what ``y = C D x_tilde`` gives; for a frequency response in ``w``
        that is ``K_e C D2 / (j omega)``.
        """
        d = self.design
        c = self.controller
        A_t, B_t = d.A_tilde, d.B1_tilde
        M1, M2 = c.M[:, :_N], c.M[:, _N:]
        F = np.block([[A_t[:_N, :_N] - B_t[:_N] @ c.Dc @ M1, -B_t[:_N] @ c.Cc],
                      [c.Bc @ M1, c.Ac]])
        G = np.vstack([A_t[:_N, _N:] - B_t[:_N] @ c.Dc @ M2, c.Bc @ M2])
        return F, G

    def poles(self) -> np.ndarray:
        """Eigenvalues of the closed loop (vehicle and controller states)."""
        return np.linalg.eigvals(self.closed_loop()[0])

    def state_names(self) -> tuple:
        return self.model.state_names[:_N] + self.controller.state_names


def thesis_gains() -> dict:
    """Appendix B's gains in the ``u = -K x`` orientation: ``{'K_r': 4x18, 'K_r_14': 4x14, 'K_e': 14x8}``."""
    from . import thesis
    return {"K_r": np.asarray(thesis.K_R_18, dtype=float).T,
            "K_r_14": np.asarray(thesis.K_R_14, dtype=float).T,
            "K_e": np.asarray(thesis.K_E, dtype=float)}


def parse_vehicles(text) -> tuple:
    """``"1,2,4"`` (or an iterable of ints) as a tuple of known vehicle numbers; anything else is refused."""
    items = text.split(",") if isinstance(text, str) else list(text)
    out = []
    for item in items:
        try:
            number = int(str(item).strip())
        except ValueError:
            raise ParameterError(f"unknown vehicle {str(item).strip()!r}: vehicles are "
                                 f"{', '.join(map(str, VEHICLES))}") from None
        if number not in VEHICLES:
            raise ParameterError(f"unknown vehicle {number}: vehicles are {', '.join(map(str, VEHICLES))}")
        if number not in out:
            out.append(number)
    if not out:
        raise ParameterError("no vehicle given: vehicles are " + ", ".join(map(str, VEHICLES)))
    return tuple(out)


def vehicle(number: int, gains: str = "computed", params: ParameterSet | None = None) -> Vehicle:
    """Vehicle ``number`` (1-4) with gains from ``gains`` ('computed' or 'thesis').

    Raises
    ------
    ParameterError
        For an unknown vehicle or gain source, or ``params`` of another catalogue.
    """
    if isinstance(number, bool) or not isinstance(number, (int, np.integer)) or int(number) not in VEHICLES:
        raise ParameterError(f"unknown vehicle {number!r}: vehicles are {', '.join(map(str, VEHICLES))}")
    if gains not in GAIN_SOURCES:
        raise ParameterError(f"unknown gain source {gains!r}: use one of {', '.join(GAIN_SOURCES)}")
    params = params or APPENDIX_A.defaults()
    if not isinstance(params, ParameterSet) or params.catalogue is not APPENDIX_A:
        raise ParameterError("`params` must be a ParameterSet of Appendix A")
    return _vehicle(int(number), gains, params)


@lru_cache(maxsize=64)
def _vehicle(number, gains, params):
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
        ctrl = LinearController.state_feedback(K14, D[:_N])      # section 4.1: no road-height gains
        K_r, K_e = K14, None
    else:
        names = tuple(f"{s}_hat" for s in map(str, REGULATOR_STATES[:_N]))
        ctrl = LinearController.observer(d.A[:_N, :_N], d.B1[:_N], d.C, K_e, K14, d.C @ D[:_N], names)
        K_r = K14
    return Vehicle(number, VEHICLES[number], gains, model, ctrl, d, K_r, K_e)
