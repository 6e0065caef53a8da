"""LQR and Kalman-Bucy design on any linearisation, each checked as the thesis's tracking LQR is: validated inputs, residuals, poles."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.linalg as sla

from ..errors import ParameterError, ShapeError
from ..validation import check_shape
from .controllers import LinearController

__all__ = ["LQRDesign", "KalmanDesign", "lqr", "kalman_bucy", "riccati_residual", "solve_riccati"]

#: A Riccati solution whose relative residual is above this is refused as ill-conditioned.
RESIDUAL_LIMIT = 1e-8


# --------------------------------------------------------------------------- what the design is made on
@dataclass(frozen=True)
class _Plant:
    A: np.ndarray
    B: np.ndarray
    state_names: tuple
    input_names: tuple
    offsets: dict = None        # a linearisation's operating point where it is not zero: {name: value}


def _plant(system, params) -> _Plant:
    """``(A, B)`` of the control inputs and their names, from whatever the user designs on."""
    if hasattr(system, "linearise") and hasattr(system, "rhs"):          # a Model: about its equilibrium
        system = system.linearise()
    if hasattr(system, "B1") and hasattr(system, "A") and hasattr(system.A, "numeric"):   # a Linearisation
        if params is not None and not hasattr(params, "catalogue"):      # a dict of changes, or a vector
            params = system.A.catalogue.parameter_set(params)            # (checked, as simulate checks them)
        A, B = system.A.numeric(params), system.B1.numeric(params)
        _check_plant(A, B)
        names = set(system.A.rows) | set(system.B1.cols)
        offsets = {k: v for k, v in system.point(params).items() if k in names and v != 0}
        return _Plant(A, B, tuple(system.A.rows), tuple(system.B1.cols), offsets or None)
    if params is not None:
        raise ParameterError("`params` applies to a Model or a Linearisation only; a numeric system has "
                             "its values already")
    if hasattr(system, "control_inputs") and hasattr(system, "state_names"):  # a labelled LinearSystem plant
        nu = len(system.control_inputs)
        if nu == 0:
            raise ParameterError(f"system {system.name or ''!r} has no control inputs to design a gain for "
                                 f"(a closed loop?)")
        _check_plant(np.asarray(system.A), np.asarray(system.B))
        return _Plant(np.asarray(system.A), np.asarray(system.B)[:, :nu], tuple(system.state_names),
                      tuple(system.control_inputs))
    if hasattr(system, "A") and hasattr(system, "B"):                  # python-control StateSpace and alike
        A, B = np.asarray(system.A, dtype=float), np.asarray(system.B, dtype=float)
    elif isinstance(system, (tuple, list)) and len(system) == 2:
        A, B = system
    else:
        raise ParameterError(f"`system` must be a Model, a Linearisation, a LinearSystem, a StateSpace or a "
                             f"pair (A, B) (got {type(system).__name__})")
    A = check_shape("A", A, (None, None))
    A = check_shape("A", A, (A.shape[0], A.shape[0]))
    B = check_shape("B", B, (A.shape[0], None))
    _check_plant(A, B)
    return _Plant(A, B, tuple(f"x{i + 1}" for i in range(A.shape[0])), tuple(f"u{i + 1}" for i in range(B.shape[1])))


def _check_plant(A, B):
    if A.shape[0] == 0:
        raise ParameterError("the system has no states to design for")
    if not (np.all(np.isfinite(A)) and np.all(np.isfinite(B))):
        raise ParameterError("the system's matrices A and B must be finite")


def _weights(name, value, labels, *, definite: bool) -> np.ndarray:
    """A symmetric weight matrix over ``labels`` from an array, a scalar (times I) or a dict of diagonal entries."""
    n = len(labels)
    try:
        if isinstance(value, dict):
            unknown = sorted(set(value) - set(labels), key=str)
            if unknown:
                raise ParameterError(f"`{name}` names {unknown}, which are not among {', '.join(labels)}")
            W = np.zeros((n, n))
            for key, weight in value.items():
                W[labels.index(key), labels.index(key)] = _real(name, weight)
        elif np.ndim(value) == 0:
            W = _real(name, value) * np.eye(n)
        else:
            W = check_shape(name, value, (n, n))
    except (TypeError, ValueError) as exc:
        if isinstance(exc, (ParameterError, ShapeError)):
            raise
        raise ParameterError(f"`{name}` must be a real matrix, a number or a dict of numbers: {exc}") from None
    if not np.all(np.isfinite(W)):
        raise ParameterError(f"`{name}` must be finite")
    scale = max(np.linalg.norm(W), 1e-300)
    if np.linalg.norm(W - W.T) > 1e-12 * scale:
        raise ParameterError(f"`{name}` must be symmetric (largest asymmetry {np.max(np.abs(W - W.T)):.3g})")
    W = (W + W.T) / 2
    low = np.linalg.eigvalsh(W).min() if n else 0.0
    if definite and low <= 1e-14 * scale:
        raise ParameterError(f"`{name}` must be positive definite (smallest eigenvalue {low:.3g})")
    if not definite and low < -1e-12 * scale:
        raise ParameterError(f"`{name}` must be positive semi-definite (smallest eigenvalue {low:.3g})")
    return W


def _real(name, value) -> float:
    if isinstance(value, (complex, np.complexfloating)) or value is None or isinstance(value, (str, bytes)):
        raise ParameterError(f"`{name}` must hold real numbers (got {value!r})")
    return float(value)


def _modes_missed(A, B, names, *, what, stable_ok: bool, shapes=None):
    """The eigenvalues of ``A`` that ``B`` cannot reach (PBH test), as ``(lambda, main states)``; stable ones kept out
    if allowed. An eigenvalue whose eigenvectors are one (a Jordan block) is one mode; a mode's states are where its
    shape (an eigenvector of ``A``) is large. ``shapes``: the observability test, which runs on the transpose of the
    plant's ``A``, given here: the modes ``C`` (``B.T``) does not see at an eigenvalue are the null space of
    ``[A - lam I; C]``, each one a mode."""
    n = A.shape[0]
    scale = np.linalg.norm(A) + 1e-300
    B = _unit_columns(B)                         # the test must not depend on the inputs' units
    values, vectors = np.linalg.eig(A if shapes is None else shapes)
    where = lambda v: tuple(names[i] for i in np.flatnonzero(np.abs(v) > 0.3 * max(np.abs(v).max(), 1e-300)))
    missed, seen = [], []
    for lam, v in zip(values, vectors.T):
        if stable_ok and lam.real < -1e-9 * scale:
            continue
        unit = v / max(np.linalg.norm(v), 1e-300)
        same = [w for other, w in seen if abs(lam - other) <= 1e-9 * scale]
        seen.append((lam, unit))
        if shapes is not None:
            if not same:                         # every mode at lam, found at its first eigenvector
                _, sv, vh = np.linalg.svd(np.vstack([shapes - lam * np.eye(n), B.conj().T]))
                sv = np.concatenate([sv, np.zeros(n - sv.size)])
                missed += [(lam, where(u)) for u in vh[sv < 1e-9 * max(sv[0], 1e-300)].conj()]
            continue
        if any(abs(np.vdot(w, unit)) > 1 - 1e-6 for w in same):
            continue                             # the same eigenvector again: a Jordan block, one mode
        s = np.linalg.svd(np.hstack([A - lam * np.eye(n), B]), compute_uv=False)
        if s[-1] < 1e-9 * s[0]:
            missed.append((lam, where(v)))
    if missed:
        parts = [f"{lam.real:.4g}{lam.imag:+.4g}j (in {', '.join(states)})" for lam, states in missed]
        hint = ""
        if shapes is None and any(abs(lam) <= 1e-9 * scale for lam, _ in missed):
            hint = ("; integrators that no input reaches (road heights a tracking controller follows) are "
                    "solved exactly by modelgen.linear.control.tracking_lqr")
        raise ParameterError(f"{len(missed)} mode(s) {what}: {'; '.join(parts)}; the Riccati equation has no "
                             f"stabilising solution{hint}")


def _unit_columns(B):
    """``B`` with every nonzero column scaled to unit norm (zero columns kept)."""
    norms = np.linalg.norm(B, axis=0)
    return B / np.where(norms > 0, norms, 1.0)


def riccati_residual(A, B, Q, R, P) -> float:
    """Relative residual of ``A^T P + P A - P B R^-1 B^T P + Q = 0``: its norm over the largest of its four terms."""
    terms = [A.T @ P, P @ A, -P @ B @ np.linalg.solve(R, B.T @ P), Q]
    scale = max(max(np.linalg.norm(t) for t in terms), 1e-300)
    return float(np.linalg.norm(sum(terms)) / scale)


def solve_riccati(A, B, Q, R, what):
    """The symmetrised solution of ``A^T P + P A - P B R^-1 B^T P + Q = 0`` from scipy, or a ParameterError naming
    the ``what`` equation where scipy finds none (a Hamiltonian with eigenvalues on the imaginary axis, ...)."""
    try:
        P = sla.solve_continuous_are(A, B, Q, R)
    except (np.linalg.LinAlgError, ValueError) as exc:
        raise ParameterError(f"the {what} Riccati equation could not be solved: {exc}") from None
    return (P + P.T) / 2


def _check_solution(what, residual, P, poles):
    if not residual <= RESIDUAL_LIMIT:
        raise ParameterError(f"the {what} Riccati solution has a relative residual of {residual:.2g} "
                             f"(limit {RESIDUAL_LIMIT:g}): the problem is ill-conditioned; rescale the states or weights")
    low = np.linalg.eigvalsh(P).min() if P.size else 0.0
    if low < -1e-9 * max(np.linalg.norm(P), 1e-300):
        raise ParameterError(f"the {what} Riccati solution is not positive semi-definite (eigenvalue {low:.3g})")
    if poles.size and not poles.real.max() < 0:
        raise ParameterError(f"the {what} design is not stable (pole {poles[np.argmax(poles.real)]:.4g})")


def _report(title, rows):
    width = max(len(k) for k, _ in rows)
    return "\n".join([title] + [f"  {k:<{width}}  {v}" for k, v in rows]) + "\n"


def _check_about_zero(offsets, what):
    """Refuse a controller of a design about an operating point that is not zero: a :class:`LinearController` applies
    its law to the model's absolute state and gives the absolute inputs, which holds the plant elsewhere."""
    if offsets:
        shown = ", ".join(f"{k} = {v:.6g}" for k, v in offsets.items())
        raise ParameterError(
            f"this {what} is designed about the operating point {shown}, not about zero: a LinearController applies "
            f"u = -K x to the model's absolute state and gives the absolute inputs, so the loop would not hold the "
            f"plant at that point (it settles where -K x balances the load) and the linear method, which works in "
            f"deviations, would not agree with the others. Write the model in deviations from that point (its "
            f"states and inputs measured from it, its equilibrium zero, as the thesis's vehicle is), or, to apply "
            f"u = -K x to the absolute state all the same, LinearController.state_feedback(design.K)")


# --------------------------------------------------------------------------- LQR
@dataclass(frozen=True)
class LQRDesign:
    """An LQR state feedback ``u = -K x`` with the evidence that it solves its problem.

    Unpacks as python-control's ``lqr`` does: ``K, P, poles = modelgen.lqr(...)``.

    Attributes
    ----------
    K : ndarray (n_u, n_x)
    P : ndarray (n_x, n_x)
        The stabilising solution of ``A^T P + P A - P B R^-1 B^T P + Q = 0``.
    poles : ndarray
        Eigenvalues of ``A - B K``.
    open_loop_poles : ndarray
    residual : float
        Relative residual of the Riccati equation (the thesis's gains reach about 1e-13).
    A, B, Q, R : ndarray
    state_names, input_names : tuple of str
    offsets : dict or None
        The states and inputs of the operating point the model was linearised about that are not zero, by name
        (``None`` for a point at zero, or a numeric system): :meth:`controller` refuses such a design.
    """

    K: np.ndarray
    P: np.ndarray
    poles: np.ndarray
    open_loop_poles: np.ndarray
    residual: float
    A: np.ndarray
    B: np.ndarray
    Q: np.ndarray
    R: np.ndarray
    state_names: tuple
    input_names: tuple
    offsets: dict = None

    def __iter__(self):
        return iter((self.K, self.P, self.poles))

    def controller(self) -> LinearController:
        """The state feedback as a controller that :func:`modelgen.simulate` runs.

        Raises
        ------
        ParameterError
            For a design about an operating point that is not zero (``offsets``): the controller would apply
            ``u = -K x`` to the absolute state.
        """
        _check_about_zero(self.offsets, "LQR")
        return LinearController.state_feedback(self.K)

    def gains(self) -> dict:
        """``{input: {state: gain}}``."""
        return {u: dict(zip(self.state_names, map(float, row))) for u, row in zip(self.input_names, self.K)}

    def report(self) -> str:
        """What was solved and how well, one line a check."""
        gain_check = np.linalg.norm(self.R @ self.K - self.B.T @ self.P) / max(np.linalg.norm(self.B.T @ self.P), 1e-300)
        return _report(f"LQR on {len(self.state_names)} states, {len(self.input_names)} inputs", [
            ("Riccati residual", f"{self.residual:.2e} (relative; refused above {RESIDUAL_LIMIT:g})"),
            ("K = R^-1 B^T P", f"{gain_check:.2e} (relative)"),
            ("P", f"symmetric, smallest eigenvalue {np.linalg.eigvalsh(self.P).min():.4g}"),
            ("slowest open-loop pole", f"real part {self.open_loop_poles.real.max():.4g} 1/s (the largest)"),
            ("slowest closed-loop pole", f"real part {self.poles.real.max():.4g} 1/s (the largest)"),
            ("fastest closed-loop pole", f"modulus {np.abs(self.poles).max():.4g} 1/s (the largest)"),
        ])


def lqr(system, Q, R, *, params=None) -> LQRDesign:
    """The LQR gain of any linearisation: ``u = -K x`` minimising the integral of ``x^T Q x + u^T R u``.

    Parameters
    ----------
    system : Model, Linearisation, LinearSystem, StateSpace or (A, B)
        A model is linearised about its equilibrium; the control inputs of
        a labelled system are its ``B1`` (or its leading inputs).
    Q : array_like (n_x, n_x), float or dict
        State weights: a matrix, a scalar times the identity, or
        ``{state name: weight}`` on the diagonal.
    R : array_like (n_u, n_u), float or dict
        Input weights, likewise by input name.
    params : ParameterSet or dict, optional
        Values of a model's parameters (its defaults otherwise; a dict of changes, checked as ``simulate`` checks
        them).

    Returns
    -------
    LQRDesign

    Raises
    ------
    ParameterError
        If ``Q`` is not symmetric positive semi-definite or ``R`` not
        positive definite; if a mode that is not stable cannot be reached by
        the inputs, or one on the imaginary axis is not seen by ``Q`` (named
        by eigenvalue and states; for a vehicle's road-height integrators use
        the tracking LQR, :func:`modelgen.linear.control.tracking_lqr`); if
        the solution's residual shows an ill-conditioned problem.
    """
    plant = _plant(system, params)
    A, B = plant.A, plant.B
    if B.shape[1] == 0:
        raise ParameterError("the system has no control inputs")
    Q = _weights("Q", Q, plant.state_names, definite=False)
    R = _weights("R", R, plant.input_names, definite=True)
    _modes_missed(A, B, plant.state_names, what="that are not stable are not controllable", stable_ok=True)
    _imaginary_axis_unseen(A, _root(Q), plant.state_names, "Q")
    P = solve_riccati(A, B, Q, R, "control")
    K = np.linalg.solve(R, B.T @ P)
    poles = np.linalg.eigvals(A - B @ K)
    residual = riccati_residual(A, B, Q, R, P)
    _check_solution("control", residual, P, poles)
    return LQRDesign(K=K, P=P, poles=poles, open_loop_poles=np.linalg.eigvals(A), residual=residual,
                     A=A, B=B, Q=Q, R=R, state_names=plant.state_names, input_names=plant.input_names,
                     offsets=plant.offsets)


def _root(W):
    """The symmetric square root of a positive semi-definite ``W``."""
    values, vectors = np.linalg.eigh(W)
    return (vectors * np.sqrt(np.clip(values, 0.0, None))) @ vectors.T


def _imaginary_axis_unseen(A, C, names, what):
    """Refuse modes on the imaginary axis that ``C`` does not see (the Hamiltonian then has imaginary eigenvalues)."""
    n = A.shape[0]
    scale = np.linalg.norm(A) + 1e-300
    C = _unit_columns(C.T).T
    values, vectors = np.linalg.eig(A)
    for lam, v in zip(values, vectors.T):
        if abs(lam.real) > 1e-9 * scale:
            continue
        s = np.linalg.svd(np.vstack([A - lam * np.eye(n), C]), compute_uv=False)
        if s[-1] < 1e-9 * s[0]:
            weight = np.abs(v) / max(np.abs(v).max(), 1e-300)
            states = ", ".join(names[i] for i in np.flatnonzero(weight > 0.3))
            raise ParameterError(f"the mode at {lam.real:.3g}{lam.imag:+.3g}j (in {states}) is on the imaginary axis "
                                 f"and `{what}` does not weight it: the Riccati equation has no stabilising solution")


# --------------------------------------------------------------------------- Kalman-Bucy
@dataclass(frozen=True)
class KalmanDesign:
    """A steady-state Kalman-Bucy gain ``K_e`` for ``x' = A x + B u + w``, ``y = C x + v``.

    Attributes
    ----------
    K_e : ndarray (n_x, n_y)
        ``P C^T V22^-1`` (eq 4.28 with the transpose its shapes need).
    P : ndarray (n_x, n_x)
        The error covariance: ``A P + P A^T + V11 - P C^T V22^-1 C P = 0``.
    poles : ndarray
        Eigenvalues of ``A - K_e C``.
    residual : float
        Relative residual of the filter Riccati equation.
    A, B, C, V11, V22 : ndarray
    state_names, input_names, measurement_names : tuple of str
    offsets : dict or None
        As :class:`LQRDesign`'s.
    """

    K_e: np.ndarray
    P: np.ndarray
    poles: np.ndarray
    residual: float
    A: np.ndarray
    B: np.ndarray
    C: np.ndarray
    V11: np.ndarray
    V22: np.ndarray
    state_names: tuple
    input_names: tuple
    measurement_names: tuple
    offsets: dict = None

    def __iter__(self):
        return iter((self.K_e, self.P, self.poles))

    def controller(self, regulator) -> LinearController:
        """The observer-based controller ``u = -K x_hat`` of eqs 4.18-4.19, measuring ``y = C x``.

        ``regulator`` is an :class:`LQRDesign` on the same states and inputs, or a gain ``K``.
        """
        _check_about_zero(self.offsets or (regulator.offsets if isinstance(regulator, LQRDesign) else None),
                          "observer-based controller")
        K = check_shape("K", regulator.K if isinstance(regulator, LQRDesign) else regulator,
                        (self.B.shape[1], self.A.shape[0]))
        return LinearController.observer(self.A, self.B, self.C, self.K_e, K, M=self.C,
                                         state_names=tuple(f"{s}_hat" for s in self.state_names))

    def report(self) -> str:
        return _report(f"Kalman-Bucy filter on {len(self.state_names)} states, {len(self.measurement_names)} "
                       f"measurements", [
            ("Riccati residual", f"{self.residual:.2e} (relative; refused above {RESIDUAL_LIMIT:g})"),
            ("P", f"symmetric, smallest eigenvalue {np.linalg.eigvalsh(self.P).min():.4g}"),
            ("slowest observer pole", f"real part {self.poles.real.max():.4g} 1/s (the largest)"),
            ("fastest observer pole", f"modulus {np.abs(self.poles).max():.4g} 1/s (the largest)"),
        ])


def kalman_bucy(system, C, V11, V22, *, params=None) -> KalmanDesign:
    """The steady-state Kalman-Bucy observer gain of any linearisation (the thesis's section 4.2, for anyone's model).

    Parameters
    ----------
    system : Model, Linearisation, LinearSystem, StateSpace or (A, B)
    C : array_like (n_y, n_x) or sequence of state names
        What is measured: a matrix, or the states measured directly.
    V11 : array_like (n_x, n_x), float or dict
        Process-noise intensity (by state name on the diagonal, if a dict).
    V22 : array_like (n_y, n_y), float or dict
        Measurement-noise intensity (positive definite; by measured state name, if a dict).
    params : ParameterSet or dict, optional
        As for :func:`lqr`.

    Returns
    -------
    KalmanDesign

    Raises
    ------
    ParameterError
        If the noise intensities are not symmetric (semi-)definite, a mode
        that is not stable is not observable from ``C``, one on the imaginary
        axis is not excited by ``V11``, or the solution's residual shows an
        ill-conditioned problem.
    """
    plant = _plant(system, params)
    A, B, names = plant.A, plant.B, plant.state_names
    if isinstance(C, (str, bytes)) or np.ndim(C) == 0:
        raise ParameterError("`C` must be a matrix (n_y, n_x) or a list of measured state names")
    if len(C) and all(isinstance(c, str) for c in C):
        unknown = [c for c in C if c not in names]
        if unknown:
            raise ParameterError(f"`C` names {unknown}, which are not states ({', '.join(names)})")
        measured = tuple(C)
        C = np.eye(len(names))[[names.index(c) for c in C]]
    else:
        C = check_shape("C", C, (None, len(names)))
        measured = tuple(f"y{i + 1}" for i in range(C.shape[0]))
    if C.shape[0] == 0:
        raise ParameterError("`C` measures nothing")
    V11 = _weights("V11", V11, names, definite=False)
    V22 = _weights("V22", V22, measured, definite=True)
    _modes_missed(A.T, C.T, names, what="that are not stable are not observable from `C`", stable_ok=True, shapes=A)
    _imaginary_axis_unseen(A.T, _root(V11), names, "V11")
    P = solve_riccati(A.T, C.T, V11, V22, "filter")
    K_e = P @ C.T @ np.linalg.inv(V22)
    poles = np.linalg.eigvals(A - K_e @ C)
    residual = riccati_residual(A.T, C.T, V11, V22, P)
    _check_solution("filter", residual, P, poles)
    return KalmanDesign(K_e=K_e, P=P, poles=poles, residual=residual, A=A, B=B, C=C, V11=V11, V22=V22,
                        state_names=names, input_names=plant.input_names, measurement_names=measured,
                        offsets=plant.offsets)
