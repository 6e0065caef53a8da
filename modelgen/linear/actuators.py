"""Linear actuator dynamics between the commanded and the applied force (section 5.2, eqs 5.25-5.27), and the closed loop they make."""

from __future__ import annotations

import math
import numbers
from dataclasses import dataclass

import numpy as np

from .controllers import LinearController
from ..errors import ParameterError
from ..symbolic.model import check_shape

__all__ = [
    "ActuatorDynamics",
    "ideal_actuator",
    "first_order_actuator",
    "second_order_actuator",
    "series",
    "hydraulic_first_order",
    "ActuatedClosedLoop",
    "closed_loop_with_actuators",
]


def _number(name, value, *, positive=False, nonnegative=False, hint=""):
    if isinstance(value, bool) or not isinstance(value, numbers.Real):
        raise ParameterError(f"actuator parameter `{name}` must be a number (got {type(value).__name__} {value!r})")
    value = float(value)
    if not math.isfinite(value):
        raise ParameterError(f"actuator parameter `{name}` must be finite (got {value!r})")
    if positive and value <= 0:
        raise ParameterError(f"actuator parameter `{name}` must be positive (got {value!r}){hint}")
    if nonnegative and value < 0:
        raise ParameterError(f"actuator parameter `{name}` must be non-negative (got {value!r}){hint}")
    return value


def _channels(n):
    if isinstance(n, bool) or not isinstance(n, numbers.Integral) or n < 1:
        raise ParameterError(f"`n_channels` must be a positive integer (got {n!r})")
    return int(n)


@dataclass(frozen=True, eq=False)
class ActuatorDynamics:
    """``n`` identical, uncoupled actuators: ``xa' = A xa + B u_des``, ``u = C xa + D u_des``.

    ``u_des`` is the force the control law asks for, ``u`` the force applied
    to the vehicle. The states are not measured and not fed back (sections
    5.2: "its state variables can not be measured").

    Attributes
    ----------
    A, B, C, D : ndarray
        ``(na, na)``, ``(na, n)``, ``(n, na)``, ``(n, n)``.
    state_names : tuple of str
    description : str
    """

    A: np.ndarray
    B: np.ndarray
    C: np.ndarray
    D: np.ndarray
    state_names: tuple
    description: str = ""

    def __post_init__(self):
        D = check_shape("D", self.D, (None, None))
        n = D.shape[0]
        D = check_shape("D", D, (n, n))
        A = check_shape("A", self.A, (None, None))
        na = A.shape[0]
        A = check_shape("A", A, (na, na))
        for name, arr in (("A", A), ("B", check_shape("B", self.B, (na, n))),
                          ("C", check_shape("C", self.C, (n, na))), ("D", D)):
            object.__setattr__(self, name, np.ascontiguousarray(arr, dtype=float))
        if len(self.state_names) != na:
            raise ValueError(f"`state_names` has {len(self.state_names)} names for {na} actuator states")
        object.__setattr__(self, "state_names", tuple(self.state_names))

    @property
    def n_states(self) -> int:
        return self.A.shape[0]

    @property
    def n_channels(self) -> int:
        return self.D.shape[0]

    def frequency_response(self, omega) -> np.ndarray:
        """``F_out / F_des`` of each channel at angular frequencies ``omega`` (rad/s): shape ``(len(omega), n, n)``."""
        omega = np.atleast_1d(np.asarray(omega, dtype=float))
        eye = np.eye(self.n_states)
        out = []
        for w in omega:
            s = 1j * w
            out.append(self.C @ np.linalg.solve(s * eye - self.A, self.B) + self.D if self.n_states else self.D + 0j)
        return np.array(out)

    def dc_gain(self) -> np.ndarray:
        """The steady-state ``F_out / F_des`` matrix (the identity for every block here)."""
        return self.frequency_response([0.0])[0].real


def ideal_actuator(n_channels: int = 4) -> ActuatorDynamics:
    """No dynamics: the applied force is the commanded one (chapters 3 and 4)."""
    n = _channels(n_channels)
    return ActuatorDynamics(np.zeros((0, 0)), np.zeros((0, n)), np.zeros((n, 0)), np.eye(n), (), "ideal")


def first_order_actuator(tau_h: float, n_channels: int = 4) -> ActuatorDynamics:
    """``F_out / F_des = 1 / (tau_h s + 1)`` per channel (eqs 5.21, 5.26).

    Parameters
    ----------
    tau_h : float
        Time constant, s (the hydraulic one of eq 5.22, :func:`hydraulic_first_order`).
    n_channels : int
        Number of actuators (4: one per corner).

    Raises
    ------
    ParameterError
        If ``tau_h`` is not a positive finite number (an ideal actuator is
        :func:`ideal_actuator`, not ``tau_h = 0``).
    """
    tau = _number("tau_h", tau_h, positive=True, hint="; use ideal_actuator() for no dynamics")
    n = _channels(n_channels)
    eye = np.eye(n)
    return ActuatorDynamics(-eye / tau, eye / tau, eye, np.zeros((n, n)),
                            tuple(f"F_{i + 1}_applied" for i in range(n)), f"first order, tau_h = {tau:g} s")


def second_order_actuator(omega_n: float, zeta: float = 1.0, n_channels: int = 4) -> ActuatorDynamics:
    """``F_out / F_des = 1 / (s^2/omega_n^2 + 2 zeta s/omega_n + 1)`` per channel (eq 5.27, corrected).

    Eq 5.27 is printed ``1 / (omega_n^2 s^2 + 2 zeta s / omega_n + 1)``: its
    first term has units of s^2/s^2 times omega_n^4 against the others, so it
    is not a damping-ratio form at all; the second-order factor of eq 5.25,
    ``s^2/omega_n^2 + 2 zeta s/omega_n + 1``, is what is meant and what is
    built here. States per channel: the applied force and its rate,
    ``F'' = omega_n^2 (F_des - F) - 2 zeta omega_n F'``.

    Parameters
    ----------
    omega_n : float
        Natural frequency in rad/s. The thesis quotes it in Hz (0.5 to 20
        Hz in Figures 5.10-5.11): pass ``2 * pi * f``.
    zeta : float
        Damping ratio (1, critical, in the thesis's sweep).
    n_channels : int

    Raises
    ------
    ParameterError
        If ``omega_n`` is not positive and finite or ``zeta`` is negative.
    """
    wn = _number("omega_n", omega_n, positive=True)
    z = _number("zeta", zeta, nonnegative=True)
    n = _channels(n_channels)
    block = np.array([[0.0, 1.0], [-wn * wn, -2 * z * wn]])
    A = np.kron(np.eye(n), block)
    B = np.kron(np.eye(n), np.array([[0.0], [wn * wn]]))
    C = np.kron(np.eye(n), np.array([[1.0, 0.0]]))
    names = tuple(name for i in range(n) for name in (f"F_{i + 1}_applied", f"F_{i + 1}_applied_rate"))
    return ActuatorDynamics(A, B, C, np.zeros((n, n)), names,
                            f"second order, omega_n = {wn:g} rad/s ({wn / (2 * np.pi):g} Hz), zeta = {z:g}")


def series(first: ActuatorDynamics, second: ActuatorDynamics) -> ActuatorDynamics:
    """``second`` driven by ``first``: e.g. eq 5.25, the valve (second order) then the hydraulics (first order).

    The state names of ``first`` get the prefix ``"s1_"`` and those of
    ``second`` ``"s2_"`` so that they stay distinct.
    """
    if first.n_channels != second.n_channels:
        raise ParameterError(f"cannot connect {first.n_channels} actuator channels to {second.n_channels}")
    n1 = first.n_states
    A = np.block([[first.A, np.zeros((n1, second.n_states))], [second.B @ first.C, second.A]])
    B = np.vstack([first.B, second.B @ first.D])
    C = np.hstack([second.D @ first.C, second.C])
    names = tuple("s1_" + s for s in first.state_names) + tuple("s2_" + s for s in second.state_names)
    return ActuatorDynamics(A, B, C, second.D @ first.D, names, f"{first.description} -> {second.description}")


def hydraulic_first_order(params=None, n_channels: int = 4) -> ActuatorDynamics:
    """The first-order actuator whose ``tau_h`` is that of the servo-valve parameters (eq 5.22, derived).

    See :func:`modelgen.symbolic.hydraulics.linear_coefficients`.
    """
    from ..symbolic.hydraulics import linear_coefficients

    return first_order_actuator(linear_coefficients(params)["tau_h"], n_channels)


@dataclass(frozen=True, eq=False)
class ActuatedClosedLoop:
    """A linear plant, its controller and actuators in between, as state-space matrices.

    Two forms of the same loop:

    * ``A, B_w`` on ``z = (x, xc, xa)`` (plant in tracking form with the road
      heights as states, input the road rates ``w`` of eq 3.11), for
      frequency responses in ``w``;
    * ``F, G`` on ``z = (x[:n_vehicle], xc, xa)`` with the road heights
      ``r = x[n_vehicle:]`` as a known input (the form of
      :meth:`modelgen.thesis.vehicles.Vehicle.closed_loop`), for simulation.

    Attributes
    ----------
    A, B_w : ndarray
    F, G : ndarray
    state_names : tuple of str
        Names of ``z`` in the ``A`` form.
    n_plant, n_vehicle, n_controller, n_actuator : int
    K_commanded : ndarray (nu, len(z))
        ``u_des = K_commanded z`` (A form): the force the control law asks for.
    K_applied : ndarray (nu, len(z))
        The applied force ``u = K_applied z``.
    """

    A: np.ndarray
    B_w: np.ndarray
    F: np.ndarray
    G: np.ndarray
    state_names: tuple
    n_plant: int
    n_vehicle: int
    n_controller: int
    n_actuator: int
    K_commanded: np.ndarray
    K_applied: np.ndarray
    actuator: ActuatorDynamics

    def closed_loop(self):
        """``(F, G)``: ``z' = F z + G r(t)`` with the road heights ``r`` known (as ``Vehicle.closed_loop``)."""
        return self.F, self.G

    def poles(self) -> np.ndarray:
        """Eigenvalues of ``F`` (vehicle, controller and actuator states; no road integrators)."""
        return np.linalg.eigvals(self.F)

    def heights_state_names(self) -> tuple:
        """Names of the states of the ``F, G`` form."""
        n, p = self.n_vehicle, self.n_plant
        return self.state_names[:n] + self.state_names[p:]

    def frequency_response(self, omega, outputs) -> np.ndarray:
        """``outputs @ z`` per unit road height, ``(len(omega), n_out, n_road)``, from the ``F, G`` form.

        ``outputs`` is a matrix on the states of :meth:`heights_state_names`.
        """
        omega = np.atleast_1d(np.asarray(omega, dtype=float))
        Cz = check_shape("outputs", outputs, (None, self.F.shape[0]))
        eye = np.eye(self.F.shape[0])
        return np.array([Cz @ np.linalg.solve(1j * w * eye - self.F, self.G) for w in omega])


def closed_loop_with_actuators(A, B1, B2, controller: LinearController, actuator: ActuatorDynamics | None = None,
                               *, n_vehicle: int = 14, state_names=None) -> ActuatedClosedLoop:
    """Put ``actuator`` between ``controller`` and the plant ``x' = A x + B1 u + B2 w``.

    ``u_des = -(Cc xc + Dc M x)`` from the controller goes into the
    actuators, whose output ``u`` drives the plant; the actuator states are
    not fed back (section 5.2). With ``actuator=None`` (ideal) the loop is
    that of chapters 3-4.

    Parameters
    ----------
    A, B1, B2 : array_like
        The plant in tracking form (eq 3.8): ``(n, n)``, ``(n, nu)``, ``(n, nw)``;
        for the vehicle ``n = 18``, the last four states the road heights.
    controller : LinearController
        Measuring ``y = M x`` on the plant state.
    actuator : ActuatorDynamics, optional
        ``nu`` channels; ideal when omitted.
    n_vehicle : int
        How many leading plant states are not road heights (14); the rest
        become the known input of the ``F, G`` form.
    state_names : sequence of str, optional
        Names of the plant states (``x1 ..`` by default).

    Raises
    ------
    ShapeError
        If the matrices, controller and actuator do not fit together.
    """
    A = check_shape("A", A, (None, None))
    n = A.shape[0]
    A = check_shape("A", A, (n, n))
    B1 = check_shape("B1", B1, (n, None))
    nu = B1.shape[1]
    B2 = check_shape("B2", B2, (n, None))
    if not isinstance(controller, LinearController):
        raise ParameterError("`controller` must be a LinearController")
    c = controller
    check_shape("controller.M", c.M, (None, n))
    check_shape("controller.Dc", c.Dc, (nu, None))
    act = ideal_actuator(nu) if actuator is None else actuator
    if not isinstance(act, ActuatorDynamics):
        raise ParameterError("`actuator` must be an ActuatorDynamics (or None for an ideal actuator)")
    if act.n_channels != nu:
        raise ParameterError(f"the actuator has {act.n_channels} channels for {nu} plant inputs")
    if isinstance(n_vehicle, bool) or not isinstance(n_vehicle, numbers.Integral) or not 0 < n_vehicle <= n:
        raise ParameterError(f"`n_vehicle` must be an integer in 1..{n} (got {n_vehicle!r})")
    names = tuple(state_names) if state_names is not None else tuple(f"x{i + 1}" for i in range(n))
    if len(names) != n:
        raise ParameterError(f"`state_names` has {len(names)} names for {n} plant states")
    nc, na = c.n_states, act.n_states
    # u_des = Kx x + Kc xc, then u = Ca xa + Da u_des.
    Kx, Kc = -c.Dc @ c.M, -c.Cc
    K_cmd = np.hstack([Kx, Kc, np.zeros((nu, na))])
    K_app = np.hstack([act.D @ Kx, act.D @ Kc, act.C])
    top = np.hstack([A, np.zeros((n, nc + na))]) + B1 @ K_app
    mid = np.hstack([c.Bc @ c.M, c.Ac, np.zeros((nc, na))])
    bot = np.hstack([np.zeros((na, n + nc)), act.A]) + act.B @ K_cmd
    A_cl = np.vstack([top, mid, bot])
    B_w = np.vstack([B2, np.zeros((nc + na, B2.shape[1]))])
    keep = list(range(n_vehicle)) + list(range(n, n + nc + na))
    road = list(range(n_vehicle, n))
    F = A_cl[np.ix_(keep, keep)]
    G = A_cl[np.ix_(keep, road)]
    all_names = names + tuple(c.state_names) + act.state_names
    return ActuatedClosedLoop(A_cl, B_w, F, G, all_names, n, int(n_vehicle), nc, na, K_cmd, K_app, act)
