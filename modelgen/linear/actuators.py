"""Linear actuator dynamics between the commanded and the applied force (section 5.2, eqs 5.25-5.27), and a controller driving through them."""

from __future__ import annotations

import math
import numbers
from dataclasses import dataclass

import numpy as np

from .controllers import LinearController
from ..errors import ParameterError
from ..validation import check_shape
from .system import frequency_response

__all__ = [
    "ActuatorDynamics",
    "ideal_actuator",
    "first_order_actuator",
    "second_order_actuator",
    "series",
    "hydraulic_first_order",
    "with_actuator",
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

    def frequency_response(self, frequencies) -> np.ndarray:
        """``F_out / F_des`` at ``frequencies`` in Hz: shape ``(n, n, frequencies)``, as every response of modelgen."""
        return frequency_response(self.A, self.B, self.C, self.D, frequencies)

    def dc_gain(self) -> np.ndarray:
        """The steady-state ``F_out / F_des`` matrix (the identity for every block here)."""
        if not self.n_states:
            return self.D.copy()
        return self.D - self.C @ np.linalg.solve(self.A, self.B)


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


def with_actuator(controller: LinearController, actuator: ActuatorDynamics) -> LinearController:
    """``controller`` with ``actuator`` between its command and the plant, as one :class:`LinearController`.

    The controller state becomes ``(xc, xa)``: ``xc' = Ac xc + Bc y`` (the
    observer driven by the commanded force, unchanged), ``xa' = Aa xa + Ba
    u_des`` with ``u_des = -(Cc xc + Dc y)``, and the applied force ``u = Ca
    xa + Da u_des``. The actuator states are not fed back (section 5.2). Its
    closed loop with a plant is :func:`modelgen.linear.system.closed_loop`, and
    every simulator runs it like any controller.

    Raises
    ------
    ParameterError
        If the actuator's channels do not match the controller's inputs.
    """
    if not isinstance(controller, LinearController):
        raise ParameterError("`controller` must be a LinearController")
    if not isinstance(actuator, ActuatorDynamics):
        raise ParameterError("`actuator` must be an ActuatorDynamics")
    c, a = controller, actuator
    if a.n_channels != c.n_inputs:
        raise ParameterError(f"the actuator has {a.n_channels} channels for {c.n_inputs} controller outputs")
    nc, na = c.n_states, a.n_states
    Ac = np.block([[c.Ac, np.zeros((nc, na))], [-a.B @ c.Cc, a.A]])
    Bc = np.vstack([c.Bc, -a.B @ c.Dc])
    Cc = np.hstack([a.D @ c.Cc, -a.C])        # u = -(Cc z + Dc y) = Ca xa - Da (Cc xc + Dc y)
    Dc = a.D @ c.Dc
    return LinearController(M=c.M, Dc=Dc, Ac=Ac, Bc=Bc, Cc=Cc, state_names=c.state_names + a.state_names)
