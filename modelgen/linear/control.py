"""Control design of the thesis: the cost of eq 3.25, the tracking LQR (3.2, 4.1) and the Kalman-Bucy observer (4.2)."""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache

import numpy as np
import scipy.linalg as sla
import sympy as sp

from ..errors import ParameterError
from ..validation import check_shape
from ..parameters import APPENDIX_A, ParameterSet
from .design import riccati_residual, solve_riccati
from ..symbolic.vehicle7dof import CORNERS, INPUTS, N_VEHICLE_STATES, P, REGULATOR_STATES, VEHICLE_STATES, vehicle7dof

__all__ = [
    "COST_GROUPS",
    "cost_terms",
    "cost_matrices",
    "care_residual",
    "lqr",
    "TrackingLQR",
    "tracking_lqr",
    "kalman_bucy",
    "observer_noise",
    "Design",
    "design",
    "shifted_tracking_lqr",
]


#: The cost integrals of Tables 3.1-4.4, in the order of their rows, and the terms of eq 3.25 in each.
COST_GROUPS = {
    "J1": ("position",),                       # q1 (phi'^2 + theta'^2 + z'^2)
    "J2": ("velocity",),                       # q2 (phid^2 + thd^2 + zd^2)
    "J3": ("wheel",),                          # q3 (z1'^2 + ... + z4'^2)
    "J4": ("spring", "damper", "actuator"),    # q4 F_s^2 + q5 F_damp^2 + q6 F_act^2
}


def _reg(name):
    return REGULATOR_STATES[[str(s) for s in REGULATOR_STATES].index(name)]


@lru_cache(maxsize=None)
def cost_terms() -> dict:
    """The terms of the cost function Pi of eq 3.25, as sympy expressions.

    Returns a dict ``name -> (weight, [residuals])``: the term is ``weight *
    sum(r**2 for r in residuals)``, in the regulator variables of eq 3.20 and
    the actuator forces of eq 3.10.

    Notes
    -----
    The corner heights relative to the road are eqs 3.26-3.29, ``z'_a = z' +
    (t_f/2) phi' - a theta'`` etc., built from each corner's position (the same
    ``CORNERS`` the equations of motion use). The spring term is ``k (z'_i -
    z'_corner)``; the damper term is ``c (zd_i - zd_corner)`` with the absolute
    velocities ("the previous state velocity variables can be used", section
    3.2), ``zd_a = zd + (t_f/2) phid - a thd``.
    """
    phid, thd, phi_r, th_r, z_r, zd = (_reg(n) for n in ("phid", "thd", "phi'", "theta'", "z'", "zd"))
    springs, dampers, wheels = [], [], []
    for corner in CORNERS:
        i = corner.index
        wheel_rel, wheel_rate = _reg(f"z{i}'"), _reg(f"z{i}d")
        corner_rel = z_r + corner.y * phi_r - corner.x * th_r            # eqs 3.26-3.29
        corner_rate = zd + corner.y * phid - corner.x * thd
        springs.append(corner.k * (wheel_rel - corner_rel))
        dampers.append(corner.c * (wheel_rate - corner_rate))
        wheels.append(wheel_rel)
    return {
        "position": (P["q_1"], [phi_r, th_r, z_r]),
        "velocity": (P["q_2"], [phid, thd, zd]),
        "wheel": (P["q_3"], wheels),
        "spring": (P["q_4"], springs),
        "damper": (P["q_5"], dampers),
        "actuator": (P["q_6"], list(INPUTS)),
    }


@lru_cache(maxsize=None)
def _symbolic_cost_matrices():
    """``Q`` (18x18) and ``R`` (4x4) of eq 3.31 as sympy matrices: half the Hessian of Pi."""
    x = list(REGULATOR_STATES)
    u = list(INPUTS)
    Q = sp.zeros(len(x), len(x))
    R = sp.zeros(len(u), len(u))
    for weight, residuals in cost_terms().values():
        for r in residuals:
            gx = sp.Matrix([sp.diff(r, s) for s in x])
            gu = sp.Matrix([sp.diff(r, s) for s in u])
            if any(gx) and any(gu):
                raise AssertionError("a term of eq 3.25 mixes states and forces")
            Q += weight * gx * gx.T
            R += weight * gu * gu.T
    return sp.ImmutableMatrix(Q.applyfunc(sp.expand)), sp.ImmutableMatrix(R)


def cost_matrices(params: ParameterSet | None = None, symbolic: bool = False):
    """``(Q, R)`` of eq 3.31 for the cost of eq 3.25, in the regulator state order.

    ``Q`` is 18x18 (its road-height rows and columns are zero: eq 3.25 has no
    term in the road heights) and ``R = q_6 I``. With ``symbolic=True`` the
    two are :class:`~modelgen.symbolic.model.LabelledMatrix` objects.
    """
    Q, R = _symbolic_cost_matrices()
    model = vehicle7dof()
    names = [str(s) for s in REGULATOR_STATES]
    Ql = model.labelled("Q", Q, names, names)
    Rl = model.labelled("R", R, model.input_names, model.input_names)
    if symbolic:
        return Ql, Rl
    return Ql.numeric(params), Rl.numeric(params)


# --------------------------------------------------------------------------- Riccati equations
def care_residual(A, B, Q, R, P) -> float:
    """Relative residual of ``A^T P + P A - P B R^-1 B^T P + Q = 0`` (eq 3.32).

    The norm of the left side divided by the largest norm of its four terms,
    so that round-off gives about ``1e-12`` whatever the scaling.
    """
    return riccati_residual(A, B, Q, R, P)


def _controllable(A, B) -> int:
    """Number of uncontrollable eigenvalues (PBH test, scaled)."""
    n = A.shape[0]
    bad = 0
    scale = np.linalg.norm(A) + np.linalg.norm(B)
    for lam in np.linalg.eigvals(A):
        s = np.linalg.svd(np.hstack([A - lam * np.eye(n), B]), compute_uv=False)
        if s[-1] < 1e-9 * scale:
            bad += 1
    return bad


def lqr(A, B, Q, R):
    """The stabilising solution of the control Riccati equation (eqs 3.32-3.33).

    Returns ``(K, P)`` with ``K = R^-1 B^T P``.

    Raises
    ------
    ParameterError
        If ``(A, B)`` has uncontrollable modes (the Riccati equation then has
        no stabilising solution unless those modes are stable) or ``R`` is not
        positive definite.
    """
    n = A.shape[0]
    A = check_shape("A", A, (n, n))
    B = check_shape("B", B, (n, None))
    Q = check_shape("Q", Q, (n, n))
    R = check_shape("R", R, (B.shape[1], B.shape[1]))
    if np.any(np.linalg.eigvalsh((R + R.T) / 2) <= 0):
        raise ParameterError("`R` must be positive definite (is q_6 positive?)")
    bad = _controllable(A, B)
    if bad:
        raise ParameterError(f"(A, B) has {bad} uncontrollable mode(s): the Riccati equation is ill-posed")
    Psol = solve_riccati(A, B, Q, R, "control")
    return np.linalg.solve(R, B.T @ Psol), Psol


@dataclass(frozen=True)
class TrackingLQR:
    """The solution of the tracking LQR of section 3.2 on the 18-state regulator system.

    Attributes
    ----------
    K : ndarray (4, 18)
        ``K_r`` of eq 3.24, ``u = -K x`` (Appendix B prints its transpose).
    K1, K2 : ndarray (4, 14), (4, 4)
        Its vehicle-state and road-height columns. ``K1`` is also the 14-state
        gain of section 4.1 (vehicles 3 and 4).
    P11, P12 : ndarray
        The Riccati blocks they come from.
    residual11, residual12 : float
        Relative residuals of the (1,1) block (the Riccati equation) and of
        the (1,2) block (the Sylvester equation).
    """

    K: np.ndarray
    K1: np.ndarray
    K2: np.ndarray
    P11: np.ndarray
    P12: np.ndarray
    residual11: float
    residual12: float


def tracking_lqr(A, B, Q, R, n: int = N_VEHICLE_STATES) -> TrackingLQR:
    """LQR gains for the 18-state regulator system with its uncontrollable road heights.

    Parameters
    ----------
    A, B : ndarray (18, 18), (18, 4)
        ``A`` and ``B1`` of eq 3.23.
    Q, R : ndarray
        Weights of eq 3.31.
    n : int
        Number of vehicle states (14); the rest are road heights.

    Notes
    -----
    In regulator variables the road heights ``x2`` obey ``x2' = w``: ``A21 =
    0``, ``A22 = 0`` and ``B2 = 0``, so they are four uncontrollable
    integrators with eigenvalue 0. The 18-state Riccati equation therefore
    has no stabilising solution (its Hamiltonian has eigenvalues on the
    imaginary axis, and a general solver either fails or returns garbage),
    yet the optimal feedback is well defined. Partition ``P`` like ``x``.
    The (1,1) block of eq 3.32 involves ``P11`` alone::

        A11^T P11 + P11 A11 - P11 B1 R^-1 B1^T P11 + Q11 = 0,

    the 14-state Riccati equation of the vehicle (stabilisable, so it has a
    unique stabilising solution), which gives ``K1 = R^-1 B1^T P11``. The
    (1,2) block is linear in ``P12``::

        (A11 - B1 K1)^T P12 + P12 A22 = -(Q12 + P11 A12),

    a Sylvester equation; with ``A22 = 0`` it is a linear solve with the
    closed-loop matrix, which is non-singular because ``A11 - B1 K1`` is
    stable. Then ``K2 = R^-1 B1^T P12``. The (2,2) block would fix ``P22``
    but ``P22`` does not enter the gain (and with ``A22 = 0`` that block has
    no solution at all, which is the ill-posedness). This is exact: no shift
    or small weight on the road states is needed (compare
    :func:`shifted_tracking_lqr`).

    ``q_7 = 1e-10`` of Appendix A, never mentioned in the text, is most
    likely what the thesis's program needed instead: a small negative shift
    ``A22 = -q_7 I`` that makes the road integrators stable so that a
    general Riccati solver accepts the 18-state problem (the gain then
    changes by ``O(q_7)``, far below the printed digits). As a weight
    ``q_7 I`` on the road heights in ``Q`` it would do nothing at all: it
    enters only ``P22``, which no gain uses, and with ``A22 = 0`` it does not
    make the Riccati equation solvable (scipy fails on it either way). Either
    reading leaves the gains unchanged, so ``q_7`` is not used here; vehicle
    3's 14-state problem of section 4.1 is the (1,1) block above.
    """
    m = A.shape[0]
    A = check_shape("A", A, (m, m))
    B = check_shape("B", B, (m, None))
    Q = check_shape("Q", Q, (m, m))
    A11, A12, A21, A22 = A[:n, :n], A[:n, n:], A[n:, :n], A[n:, n:]
    B1, B2 = B[:n], B[n:]
    if np.any(A21) or np.any(B2):
        raise ParameterError("the road-height states must not be driven by the vehicle or the actuators "
                             "(A21 = 0 and B2 = 0 are required)")
    K1, P11 = lqr(A11, B1, Q[:n, :n], R)
    Acl = A11 - B1 @ K1
    rhs = -(Q[:n, n:] + P11 @ A12)
    P12 = sla.solve_sylvester(Acl.T, A22, rhs)
    K2 = np.linalg.solve(R, B1.T @ P12)
    res12 = np.linalg.norm(Acl.T @ P12 + P12 @ A22 - rhs) / max(np.linalg.norm(rhs), 1e-300)
    return TrackingLQR(K=np.hstack([K1, K2]), K1=K1, K2=K2, P11=P11, P12=P12,
                       residual11=care_residual(A11, B1, Q[:n, :n], R, P11), residual12=float(res12))


def shifted_tracking_lqr(A, B, Q, R, shift: float, n: int = N_VEHICLE_STATES) -> np.ndarray:
    """The 18-state gain from a general Riccati solver after shifting the road integrators to ``-shift``.

    This is what a program without :func:`tracking_lqr` must do to make the
    18-state problem solvable: give the road heights ``A22 = -shift I`` so
    that they are stable. It is here only as evidence about ``q_7``: with
    ``shift = q_7 = 1e-10`` it reproduces the exact gain to the solver's
    conditioning (the gain changes by ``O(shift)``); the road block of ``P``
    grows like ``1/shift``.
    """
    A = np.array(A, dtype=float)
    A[n:, n:] -= shift * np.eye(A.shape[0] - n)
    Psol = sla.solve_continuous_are(A, B, Q, R)
    return np.linalg.solve(R, B.T @ Psol)


def observer_noise(params: ParameterSet | None = None, n: int = N_VEHICLE_STATES):
    """``(V11, V22)`` of eqs 4.35-4.36 in the 14-state regulator order.

    Notes
    -----
    The printed ``diag`` of eq 4.35 has 15 entries for 14 states: eight zeros
    and then ``1/M_1^2 0 1/M_2^2 0 1/M_3^2 0 1/M_4^2``. The text says the
    intensities are "the mean squared acceleration imparted in the unsprung
    mass" by the road, ``k_t zbar_r / M_i``, which acts on the wheel-rate
    equations: ``z1d, z2d, z3d, z4d`` (0-based positions 7, 9, 11, 13). That
    is the printed list with one leading zero removed. Dropping the last
    entry instead (positions 8, 10, 12 and 13's neighbour) would put the noise
    on the wheel positions, and gives an observer gain three orders of
    magnitude from Appendix B; the chosen reading reproduces Appendix B's
    ``K_e`` to its printed digits, which settles it.
    """
    params = params or APPENDIX_A.defaults()
    d = np.zeros(n)
    for corner in CORNERS:
        i = corner.index
        d[[str(s) for s in REGULATOR_STATES].index(f"z{i}d")] = 1.0 / params[f"M_{i}"] ** 2
    V11 = params["k_t"] ** 2 * params["zr2"] * np.diag(d)
    V22 = params["w2"] * np.eye(8)
    return V11, V22


def kalman_bucy(A, C, V11, V22):
    """The steady-state Kalman-Bucy gain (eqs 4.28-4.29).

    Returns ``(K_e, P)`` with ``0 = A P + P A^T + V11 - P C^T V22^-1 C P`` and
    ``K_e = P C^T V22^-1``. (Eq 4.28 prints ``P C V22^-1``; the transpose is
    needed for the shapes to agree.)
    """
    n = A.shape[0]
    A = check_shape("A", A, (n, n))
    C = check_shape("C", C, (None, n))
    Psol = solve_riccati(A.T, C.T, V11, V22, "filter")
    return Psol @ C.T @ np.linalg.inv(V22), Psol


# --------------------------------------------------------------------------- the whole design
@dataclass(frozen=True)
class Design:
    """Every numeric matrix of the control study for one parameter set.

    Attributes
    ----------
    A_tilde, B1_tilde, B2_tilde, D : ndarray
        Tracking system of eq 3.8 and the map of eq 3.20.
    A, B1, B2 : ndarray
        Regulator system of eq 3.23.
    C : ndarray (8, 14)
        Measurements of eq 4.34.
    Q, R : ndarray
        Weights of eq 3.31.
    lqr : TrackingLQR
        The computed ``K_r`` (18 states) and its blocks.
    K_r, K_r_14 : ndarray (4, 18), (4, 14)
        The computed gains, ``u = -K x``.
    K_e : ndarray (14, 8)
        The computed observer gain.
    P_e : ndarray
        Its Riccati solution.
    V11, V22 : ndarray
        Noise intensities of eqs 4.35-4.36.
    kalman_residual : float
    """

    params: ParameterSet
    A_tilde: np.ndarray
    B1_tilde: np.ndarray
    B2_tilde: np.ndarray
    D: np.ndarray
    A: np.ndarray
    B1: np.ndarray
    B2: np.ndarray
    C: np.ndarray
    Q: np.ndarray
    R: np.ndarray
    lqr: TrackingLQR
    K_e: np.ndarray
    P_e: np.ndarray
    V11: np.ndarray
    V22: np.ndarray
    kalman_residual: float

    @property
    def K_r(self):
        return self.lqr.K

    @property
    def K_r_14(self):
        return self.lqr.K1


@lru_cache(maxsize=8)
def design(params: ParameterSet | None = None) -> Design:
    """The computed control design (LQR and observer) for ``params`` (Appendix A by default)."""
    params = params or APPENDIX_A.defaults()
    model = vehicle7dof()
    A_t, B1_t, B2_t = (m.numeric(params) for m in model.tracking)
    A, B1, B2 = (m.numeric(params) for m in model.regulator)
    D = model.D.numeric(params)
    C = model.C.numeric(params)
    Q, R = cost_matrices(params)
    sol = tracking_lqr(A, B1, Q, R)
    V11, V22 = observer_noise(params)
    A11 = A[VEHICLE_STATES, VEHICLE_STATES]
    K_e, P_e = kalman_bucy(A11, C, V11, V22)
    res = care_residual(A11.T, C.T, V11, V22, P_e)
    return Design(params, A_t, B1_t, B2_t, D, A, B1, B2, C, Q, R, sol, K_e, P_e, V11, V22, res)
