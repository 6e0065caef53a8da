"""The seven-degree-of-freedom ride model of the thesis (section 3.1, Appendix C), written once as physics."""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property, lru_cache

import sympy as sp

from .model import LabelledMatrix, Model
from ..parameters import APPENDIX_A, Catalogue

__all__ = [
    "Corner",
    "CORNERS",
    "TRACKING_STATES",
    "N_VEHICLE_STATES",
    "N_TRACKING_STATES",
    "VEHICLE_STATES",
    "ROAD_HEIGHT_STATES",
    "REGULATOR_STATES",
    "INPUTS",
    "ROAD_INPUTS",
    "MEASUREMENTS",
    "Vehicle7DOF",
    "vehicle7dof",
]

P = {name: APPENDIX_A.symbol(name) for name in APPENDIX_A}
_R = dict(real=True)

# State of eq 3.9: body roll and pitch rates, roll, pitch, bounce and its rate,
# then each wheel's height and rate, then the four road heights under the tyres.
phid, thd, phi, theta, z, zd = sp.symbols("phid thd phi theta z zd", **_R)
wheel_heights = sp.symbols("z1 z2 z3 z4", **_R)
wheel_rates = sp.symbols("z1d z2d z3d z4d", **_R)
road_heights = sp.symbols("z_lf z_lr z_rf z_rr", **_R)
forces = sp.symbols("F_1 F_2 F_3 F_4", **_R)        # eq 3.10
road_rates = sp.symbols("zd_lf zd_lr zd_rf zd_rr", **_R)  # eq 3.11

TRACKING_STATES = (phid, thd, phi, theta, z, zd,
                   *[s for pair in zip(wheel_heights, wheel_rates) for s in pair],
                   *road_heights)
INPUTS = forces
ROAD_INPUTS = road_rates

#: How many leading states of the tracking (and regulator) vector are the vehicle's own: body and wheels.
N_VEHICLE_STATES = 14
#: The whole tracking state of eq 3.9: the vehicle's states, then the four road heights under the tyres.
N_TRACKING_STATES = len(TRACKING_STATES)
#: Slices of a tracking or regulator vector (and of any model that starts with it, as the hydraulic
#: vehicle does): the vehicle's own states, and the road heights.
VEHICLE_STATES = slice(0, N_VEHICLE_STATES)
ROAD_HEIGHT_STATES = slice(N_VEHICLE_STATES, N_TRACKING_STATES)

# The regulator state (eq 3.20). The printed eq 3.21 is garbled: it lists
# "z1'-dot ... z4'-dot" and drops the wheel heights, giving 14 names for 18
# states. The order used here is the one the Appendix B gain matrices and the
# printed C matrix use (and the one that reproduces Appendix B's K_e):
# phid, thd, phi', theta', z', zd, z1', z1d, ..., z4', z4d, z_lf, z_lr, z_rf, z_rr.
phi_rel, theta_rel, z_rel = sp.symbols("phi' theta' z'", **_R)
wheel_rel = sp.symbols("z1' z2' z3' z4'", **_R)
REGULATOR_STATES = (phid, thd, phi_rel, theta_rel, z_rel, zd,
                    *[s for pair in zip(wheel_rel, wheel_rates) for s in pair],
                    *road_heights)

#: Names of the measured variables of eq 4.34, in order.
MEASUREMENTS = ("defl_a", "defl_rate_a", "defl_b", "defl_rate_b",
                "defl_c", "defl_rate_c", "defl_d", "defl_rate_d")


@dataclass(frozen=True)
class Corner:
    """One suspension corner: where it sits on the body and what connects it to the road.

    ``x`` is the distance forward of the centre of gravity, ``y`` the distance
    to the left of it.
    """

    label: str          # a, b, c, d as in Appendix C
    position: str       # lf, lr, rf, rr
    index: int          # 1..4: the wheel, its mass M_i and actuator force F_i
    x: sp.Expr
    y: sp.Expr
    k: sp.Symbol
    c: sp.Symbol

    @property
    def mass(self):
        return P[f"M_{self.index}"]

    @property
    def force(self):
        return forces[self.index - 1]

    @property
    def wheel(self):
        return wheel_heights[self.index - 1]

    @property
    def wheel_rate(self):
        return wheel_rates[self.index - 1]

    @property
    def road(self):
        return road_heights[self.index - 1]


CORNERS = (
    Corner("a", "lf", 1, P["a"], P["t_f"] / 2, P["k_f"], P["c_f"]),
    Corner("b", "lr", 2, -P["b"], P["t_r"] / 2, P["k_r"], P["c_r"]),
    Corner("c", "rf", 3, P["a"], -P["t_f"] / 2, P["k_f"], P["c_f"]),
    Corner("d", "rr", 4, -P["b"], -P["t_r"] / 2, P["k_r"], P["c_r"]),
)


def corner_height(corner: Corner) -> sp.Expr:
    """Exact height of a body corner for bounce ``z``, roll ``phi`` and pitch ``theta``.

    The body is turned first by roll about its longitudinal axis, then by
    pitch about the lateral axis (``R = R_y(theta) R_x(phi)``); the vertical
    component of the turned corner position is ``y sin(phi) cos(theta) - x
    sin(theta)``. Positive roll lifts the left side and positive pitch lowers
    the nose, the signs of Appendix C (``z_a = z + t_f phi/2 - a theta``),
    which is what this becomes for small angles.
    """
    return z + corner.y * sp.sin(phi) * sp.cos(theta) - corner.x * sp.sin(theta)


def _linear_damper(corner, rate, corner_rate):
    return corner.c * rate


class Vehicle7DOF(Model):
    """The seven-degree-of-freedom ride model: bounce, pitch, roll and four wheels.

    Equations of motion (eqs 3.1-3.7 and Appendix C), written as physics:

    * each corner's suspension force is actuator + spring + damper,
      ``F_a = F_1 + k_f (z_1 - z_a) + c_f (z1d - z_a')``, acting upward on the
      body and downward on the wheel;
    * each tyre is a linear spring without damping, ``F_t1 = k_t (z_lf - z_1)``,
      always in contact;
    * the corner heights follow from the exact rigid-body kinematics of
      :func:`corner_height`, and their rates from its chain rule, so the
      small-angle matrices of Appendix C are what linearisation produces;
    * the body obeys Lagrange's equations with the generalised forces
      ``Q_j = sum F_i dz_i/dq_j`` of the corner forces (virtual work), for
      ``q = (phi, theta, z)``. With roll-then-pitch angles the body rates are
      ``(phid, thd cos phi, -thd sin phi)``; the yaw inertia is not in
      Appendix A and is taken equal to ``I_y``, which makes the rotational
      kinetic energy exactly ``(I_x phid^2 + I_y thd^2)/2`` and the body
      equations ``I_x phi'' = Q_phi``, ``I_y theta'' = Q_theta``,
      ``M_s z'' = Q_z`` (eqs 3.1-3.3 to first order);
    * each wheel has its own mass: ``M_i z_i'' = F_ti - F_i`` (eqs 3.4-3.7;
      the printed 3.5-3.7 say ``M_1`` for every wheel, a misprint);
    * forces are measured from static equilibrium, and gravity is left out.
      This is exact, not an approximation: the static preloads are vertical,
      and with ``Q = J^T F`` their generalised forces cancel gravity in every
      configuration, because the preloads have no moment about the centre of
      gravity (``F0_f a = F0_r b`` and left equals right).

    The road heights are states driven by their rates (eq 3.8), so that the
    tracking problem of section 3.2 can be posed.

    Parameters
    ----------
    damper : callable, optional
        ``damper(corner, rate, corner_rate) -> force``: the damper force on
        the body for the suspension rate ``rate = wheel rate - corner rate``,
        given also the absolute vertical rate of the body corner. The linear
        ``c * rate`` of the thesis by default; semi-active laws replace it.
    extra_parameters : sequence of ParameterSpec, optional
        Parameters a variant adds to Appendix A (a low damping value, say);
        the model's catalogue is then Appendix A followed by these.
    name : str
        Model name (also the name of its generated code).
    """

    def __init__(self, damper=None, extra_parameters=(), name="vehicle7dof"):
        damper = damper or _linear_damper
        catalogue = APPENDIX_A
        if extra_parameters:
            catalogue = Catalogue(f"Appendix A + {name}", list(APPENDIX_A.values()) + list(extra_parameters))
        q = (phi, theta, z)
        qd = (phid, thd, zd)
        generalised = [0, 0, 0]
        wheel_acc = []
        outputs = {}
        for corner in CORNERS:
            height = corner_height(corner)
            jac = [sp.diff(height, qi) for qi in q]
            rate = sum(j * v for j, v in zip(jac, qd))
            spring = corner.k * (corner.wheel - height)
            damping = damper(corner, corner.wheel_rate - rate, rate)
            suspension = corner.force + spring + damping
            tyre = P["k_t"] * (corner.road - corner.wheel)
            generalised = [g + suspension * j for g, j in zip(generalised, jac)]
            wheel_acc.append((tyre - suspension) / corner.mass)
            lab, i = corner.label, corner.index
            outputs.update({
                f"F_{lab}": suspension,
                f"F_spring_{lab}": spring,
                f"F_damp_{lab}": damping,
                f"F_act_{lab}": corner.force,
                f"F_t{i}": tyre,
                f"z_{lab}": height,
                f"zd_{lab}": rate,
                f"defl_{lab}": height - corner.wheel,
                f"defl_rate_{lab}": rate - corner.wheel_rate,
                f"tyre_defl_{i}": corner.road - corner.wheel,
            })
        rhs = [generalised[0] / P["I_x"], generalised[1] / P["I_y"], phid, thd, zd, generalised[2] / P["M_s"]]
        for corner, acc in zip(CORNERS, wheel_acc):
            rhs += [corner.wheel_rate, acc]
        rhs += list(road_rates)
        for key, expr in _relative_variables().items():
            outputs[str(key)] = expr
        super().__init__(name, TRACKING_STATES, INPUTS, ROAD_INPUTS, rhs, catalogue,
                         outputs=outputs,
                         description="7-DOF ride model (bounce, pitch, roll, four wheels) of the thesis")

    # Tracking system, eq 3.8 -------------------------------------------
    @cached_property
    def tracking(self):
        """``(A_tilde, B1_tilde, B2_tilde)`` of eq 3.8, by automatic linearisation."""
        lin = self.linearise(names=("A_tilde", "B1_tilde", "B2_tilde"))
        return lin.A, lin.B1, lin.B2

    # Regulator system, eqs 3.13-3.23 ----------------------------------
    @cached_property
    def D(self) -> LabelledMatrix:
        """The map ``x = D x_tilde`` of eq 3.20, derived from eqs 3.13-3.19."""
        rel = _relative_variables()
        regulator = [rel.get(s, s) for s in REGULATOR_STATES]
        D = sp.Matrix(regulator).jacobian(list(TRACKING_STATES)).applyfunc(lambda e: sp.factor_terms(sp.cancel(e)))
        return self.labelled("D", D, map(str, REGULATOR_STATES), self.state_names)

    @cached_property
    def D_inverse(self) -> sp.ImmutableMatrix:
        D = sp.Matrix(self.D.expr)
        n = D - sp.eye(D.rows)
        if n * n == sp.zeros(*D.shape):  # D = I + N with N nilpotent: the inverse is I - N
            return sp.ImmutableMatrix(sp.eye(D.rows) - n)
        return sp.ImmutableMatrix(D.inv().applyfunc(sp.simplify))

    @cached_property
    def regulator(self):
        """``(A, B1, B2)`` of eq 3.22: ``D A_tilde D^-1``, ``D B1_tilde``, ``D B2_tilde``."""
        A_t, B1_t, B2_t = self.tracking
        D = self.D.expr
        rows = list(map(str, REGULATOR_STATES))
        A = (D * A_t.expr * self.D_inverse).applyfunc(lambda e: sp.factor_terms(sp.cancel(e)))
        B1 = (D * B1_t.expr).applyfunc(sp.cancel)
        B2 = (D * B2_t.expr).applyfunc(sp.cancel)
        return (self.labelled("A", A, rows, rows),
                self.labelled("B1", B1, rows, B1_t.cols),
                self.labelled("B2", B2, rows, B2_t.cols))

    @cached_property
    def measurement_expressions(self):
        """The measured variables of eq 4.34 in the regulator variables.

        Suspension deflections ``z'_a - z'_1`` with the corner heights of eqs
        3.26-3.29 (``z'_a = z' + t_f phi'/2 - a theta'``), and their rates with
        the absolute velocities ("the previous state velocity variables are
        used", section 3.2).
        """
        out = {}
        for corner in CORNERS:
            rel_corner = z_rel + corner.y * phi_rel - corner.x * theta_rel
            rate_corner = zd + corner.y * phid - corner.x * thd
            out[f"defl_{corner.label}"] = rel_corner - wheel_rel[corner.index - 1]
            out[f"defl_rate_{corner.label}"] = rate_corner - corner.wheel_rate
        return {name: out[name] for name in MEASUREMENTS}

    @cached_property
    def C(self) -> LabelledMatrix:
        """The measurement matrix ``y = C x`` of eq 4.6 for eq 4.34 (8x14).

        Derived from :attr:`measurement_expressions`; they do not involve the
        road heights, which is checked.
        """
        y = sp.Matrix(list(self.measurement_expressions.values()))
        full = y.jacobian(list(REGULATOR_STATES))
        if any(e != 0 for e in full[:, ROAD_HEIGHT_STATES]):
            raise AssertionError("the measurements of eq 4.34 depend on the road heights")
        return self.labelled("C", full[:, VEHICLE_STATES], MEASUREMENTS, map(str, REGULATOR_STATES[VEHICLE_STATES]))

    def matrices(self) -> dict:
        """Every matrix of the foundation, by name, in the order reports use."""
        A_t, B1_t, B2_t = self.tracking
        A, B1, B2 = self.regulator
        return {"A_tilde": A_t, "B1_tilde": B1_t, "B2_tilde": B2_t, "D": self.D,
                "A": A, "B1": B1, "B2": B2, "C": self.C}

    # Symmetry ------------------------------------------------------------
    @staticmethod
    def mirror():
        """The left/right mirror image: a map of labels to ``(label, sign)`` and of parameters.

        Mirroring swaps corners a<->c and b<->d, wheels 1<->3 and 2<->4, and
        reverses roll. A physically consistent matrix ``M`` satisfies
        ``M[r, c] = s_r s_c M[r', c']`` with the masses swapped.
        """
        labels = {}
        swap = {"1": "3", "3": "1", "2": "4", "4": "2", "lf": "rf", "rf": "lf", "lr": "rr", "rr": "lr",
                "a": "c", "c": "a", "b": "d", "d": "b"}
        for s in TRACKING_STATES + REGULATOR_STATES + INPUTS + ROAD_INPUTS:
            name = str(s)
            labels[name] = (_swap_name(name, swap), -1 if name.startswith("phi") else 1)
        for m in MEASUREMENTS:
            labels[m] = (m[:-1] + swap[m[-1]], 1)
        params = {P["M_1"]: P["M_3"], P["M_3"]: P["M_1"], P["M_2"]: P["M_4"], P["M_4"]: P["M_2"]}
        return labels, params

    def rest_pose_residuals(self) -> dict:
        """Relative variables of a chassis that rests exactly on a planar road.

        The road plane under the car has height ``Z``, roll ``R`` and pitch
        ``T`` in the kinematics of Appendix C (road height at a corner is
        ``Z + y R - x T``); the chassis sits on it (``z = Z``, ``phi = R``,
        ``theta = T``) with undeflected tyres. Relative variables that measure
        the chassis against the road must then all be zero. Returns each
        relative variable's value (sympy, in ``Z, R, T``).
        """
        Z, R, T = sp.symbols("Z R T", real=True)
        pose = {z: Z, phi: R, theta: T}
        for corner in CORNERS:
            road = Z + corner.y * R - corner.x * T
            pose[corner.road] = road
            pose[corner.wheel] = road
        return {str(k): sp.simplify(v.subs(pose)) for k, v in _relative_variables().items()}


def _swap_name(name, swap):
    for suffix in ("lf", "rf", "lr", "rr"):
        if name.endswith(suffix):
            return name[: -len(suffix)] + swap[suffix]
    for i, ch in enumerate(name):
        if ch in "1234":
            return name[:i] + swap[ch] + name[i + 1:]
    return name


def _relative_variables() -> dict:
    """The relative variables of eqs 3.13-3.19 in the tracking states, as printed.

    Eq 3.14 is taken as printed, ``theta' = theta - ((z_lf - z_lr) + (z_rf -
    z_rr)) / (2 (a+b))``. Its sign is the opposite of the pitch convention of
    Appendix C (``z_a = z - a theta``: positive pitch lowers the nose), so a
    chassis that follows a pitched road exactly has ``theta' = 2 theta``,
    not zero; :meth:`Vehicle7DOF.rest_pose_residuals` shows it and the
    cross-check reports it. The printed D matrix has the printed sign, so it
    is kept, to reproduce the thesis.
    """
    a, b, t_f, t_r = P["a"], P["b"], P["t_f"], P["t_r"]
    z_lf, z_lr, z_rf, z_rr = road_heights
    rel = {
        phi_rel: phi - ((z_lf - z_rf) / t_f + (z_lr - z_rr) / t_r) / 2,                 # eq 3.13
        theta_rel: theta - ((z_lf - z_lr) / (a + b) + (z_rf - z_rr) / (a + b)) / 2,     # eq 3.14
        z_rel: z - b / (a + b) * (z_lf + z_rf) / 2 - a / (a + b) * (z_lr + z_rr) / 2,   # eq 3.15
    }
    for corner in CORNERS:                                                              # eqs 3.16-3.19
        rel[wheel_rel[corner.index - 1]] = corner.wheel - corner.road
    return rel


@lru_cache(maxsize=None)
def vehicle7dof() -> Vehicle7DOF:
    """The canonical 7-DOF vehicle of the thesis (built once, then shared)."""
    return Vehicle7DOF()
