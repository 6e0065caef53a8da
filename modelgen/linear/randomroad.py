"""Stationary random roads (ISO 8608) and the RMS response of the linear vehicles, by Lyapunov equation and by simulation."""

from __future__ import annotations

import math
from dataclasses import dataclass
from math import factorial

import numpy as np
import scipy.linalg as sla

from ..errors import ParameterError
from ..parameters import SPEED
from .frequency import output_unit
from .system import LinearSystem, frequency_response

__all__ = [
    "ISO_CLASSES",
    "N0",
    "WAVINESS",
    "RANDOM_ROAD_OUTPUTS",
    "DEFAULT_PADE_ORDER",
    "DEFAULT_CROSSFALL_CUTOFF",
    "RandomRoadRMS",
    "roughness",
    "displacement_psd",
    "rate_intensity",
    "pade_delay",
    "random_road_rms",
    "rms_by_class",
    "spectral_rms",
    "random_road_profile",
]

#: ISO 8608 road classes: the geometric mean of each class's displacement PSD ``Gd(n0)``, in m^3.
ISO_CLASSES = {"A": 16e-6, "B": 64e-6, "C": 256e-6, "D": 1024e-6, "E": 4096e-6}
#: The reference spatial frequency of ISO 8608, cycles/m.
N0 = 0.1
#: The waviness ``w`` of ``Gd(n) = Gd(n0) (n / n0)^-w``; 2 makes the road slope white.
WAVINESS = 2.0
#: What :func:`random_road_rms` reports by default: body accelerations, suspension travel
#: and dynamic tyre load at each corner (lf, lr, rf, rr = a, b, c, d = tyres 1-4).
RANDOM_ROAD_OUTPUTS = {
    "zdd": "bounce acceleration",
    "thdd": "pitch acceleration",
    "phidd": "roll acceleration",
    "defl_a": "suspension travel lf",
    "defl_b": "suspension travel lr",
    "defl_c": "suspension travel rf",
    "defl_d": "suspension travel rr",
    "F_t1": "dynamic tyre load lf",
    "F_t2": "dynamic tyre load lr",
    "F_t3": "dynamic tyre load rf",
    "F_t4": "dynamic tyre load rr",
}
#: Order of the Pade approximation of the front-to-rear delay in the Lyapunov path.
DEFAULT_PADE_ORDER = 8
#: Spatial frequency (cycles/m) below which the left and right tracks become coherent: 100 m wavelength.
DEFAULT_CROSSFALL_CUTOFF = 0.01

_TRACKS = {"left": ("lf", "lr"), "right": ("rf", "rr")}


# --------------------------------------------------------------------------- the road
def roughness(road_class) -> float:
    """``Gd(n0)`` in m^3 for an ISO 8608 class ``'A'``-``'E'``, or a positive number passed through."""
    if isinstance(road_class, str):
        key = road_class.strip().upper()
        if key not in ISO_CLASSES:
            raise ParameterError(f"unknown road class {road_class!r}: ISO 8608 classes are "
                                 f"{', '.join(ISO_CLASSES)} (or give Gd(n0) in m^3)")
        return ISO_CLASSES[key]
    try:
        value = float(road_class)
    except (TypeError, ValueError):
        raise ParameterError(f"`road_class` must be one of {', '.join(ISO_CLASSES)} or Gd(n0) in m^3 "
                             f"(got {road_class!r})") from None
    if not (math.isfinite(value) and value > 0):
        raise ParameterError(f"road roughness Gd(n0) must be positive and finite (got {value!r})")
    return value


def _speed(speed) -> float:
    try:
        v = float(speed)
    except (TypeError, ValueError):
        raise ParameterError(f"`speed` must be a number in m/s (got {speed!r})") from None
    if not (math.isfinite(v) and v > 0):
        raise ParameterError(f"`speed` must be positive and finite, in m/s (got {speed!r})")
    return v


def _coherence(rho) -> float:
    rho = float(rho)
    if not (math.isfinite(rho) and -1.0 <= rho <= 1.0):
        raise ParameterError(f"`coherence` must lie in [-1, 1] (got {rho!r})")
    return rho


def displacement_psd(road_class, n) -> np.ndarray:
    """ISO 8608 one-sided displacement PSD ``Gd(n) = Gd(n0) (n / n0)^-2`` in m^3, ``n`` in cycles/m."""
    n = np.asarray(n, dtype=float)
    if np.any(~np.isfinite(n)) or np.any(n <= 0):
        raise ParameterError("spatial frequencies `n` must be positive and finite (cycles/m)")
    return roughness(road_class) * (n / N0) ** (-WAVINESS)


def rate_intensity(road_class, speed) -> float:
    """Intensity ``q`` (m^2/s) of the white road height rate of one track: ``E[w(t) w(t+s)] = q delta(s)``.

    Notes
    -----
    With waviness 2 the road slope ``dz/dx`` has the flat one-sided PSD
    ``(2 pi n)^2 Gd(n) = 4 pi^2 Gd(n0) n0^2``, i.e. it is white noise of
    intensity ``q_x = 2 pi^2 Gd(n0) n0^2`` (m) along the road, and the height is
    a random walk in distance: the road of eq 3.53, ``c V / w^2``. At speed
    ``V`` the height rate ``dz/dt = V dz/dx`` is white in time with intensity
    ``q = V q_x``, which is exactly the road rate input ``w`` of eq 3.11.
    """
    return 2 * math.pi ** 2 * roughness(road_class) * N0 ** 2 * _speed(speed)


def _tf2ss(num, den):
    """The controller canonical form of the SISO ``num(s)/den(s)`` (highest power first, ``len(num) == len(den)``).

    The realisation and the arithmetic of ``scipy.signal.tf2ss`` (tested equal to it), without importing
    ``scipy.signal``, which takes a second and a half.
    """
    num, den = np.asarray(num, dtype=float), np.asarray(den, dtype=float)
    num, den = num / den[0], den / den[0]
    k = den.size
    A = np.r_[-np.array([den[1:]]), np.eye(k - 2, k - 1)]
    B = np.eye(k - 1, 1)
    C = num[None, 1:] - np.outer(num[:1], den[1:])
    D = np.atleast_2d(num[:1]).reshape((1, 1))
    return A, B, C, D


def pade_delay(tau: float, order: int = DEFAULT_PADE_ORDER):
    """A state-space ``(A, B, C, D)`` of the ``[order/order]`` Pade approximant of ``e^{-s tau}``.

    ``P(s) = sum_k c_k (-s tau)^k / sum_k c_k (s tau)^k`` with
    ``c_k = (2N - k)! N! / ((2N)! k! (N - k)!)``: all-pass (``|P(jw)| = 1``)
    and ``P(0) = 1``; its phase follows ``-w tau`` closely up to about
    ``w tau ~ order`` (compare :func:`spectral_rms`). The controllable
    canonical form is built for ``tau = order`` (poles of order one) and
    balanced (both Gramians the identity), then scaled in time.
    """
    if not (math.isfinite(tau) and tau > 0):
        raise ParameterError(f"delay `tau` must be positive (got {tau!r})")
    N = int(order)
    if N < 1 or N != order:
        raise ParameterError(f"Pade `order` must be a positive integer (got {order!r})")
    c = np.array([factorial(2 * N - k) * factorial(N) / (factorial(2 * N) * factorial(k) * factorial(N - k))
                  for k in range(N + 1)])
    # Realised for the delay tau_r = N, whose poles are of order one, then scaled in time.
    tau_r = float(N)
    ck = c * tau_r ** np.arange(N + 1)
    den = ck[::-1]                                  # highest power first
    num = (ck * (-1.0) ** np.arange(N + 1))[::-1]
    A, B, C, D = _tf2ss(num, den)
    # Balanced realisation (square-root method): for an all-pass system both Gramians
    # become the identity, which keeps high orders well conditioned.
    Wc = sla.solve_continuous_lyapunov(A, -B @ B.T)
    Wo = sla.solve_continuous_lyapunov(A.T, -C.T @ C)
    Lc = np.linalg.cholesky((Wc + Wc.T) / 2)
    Lo = np.linalg.cholesky((Wo + Wo.T) / 2)
    U, S, Vt = np.linalg.svd(Lo.T @ Lc)
    T = Lc @ Vt.T / np.sqrt(S)
    Tinv = (U / np.sqrt(S)).T @ Lo.T
    A, B, C = Tinv @ A @ T, Tinv @ B, C @ T
    return A * (tau_r / tau), B * (tau_r / tau), C, D    # time scaling s -> s tau / tau_r


# --------------------------------------------------------------------------- Lyapunov path
@dataclass(frozen=True)
class RandomRoadRMS:
    """RMS responses of one vehicle on one stationary random road.

    Attributes
    ----------
    outputs : tuple of str
    rms : ndarray
        In the unit of each output (:func:`modelgen.linear.frequency.output_unit`).
    covariance : ndarray
        Their covariance matrix.
    road_class : str or float
    roughness : float
        ``Gd(n0)`` in m^3.
    speed, coherence : float
    method : str
        ``'lyapunov'``, ``'spectral'`` or ``'simulation'``.
    detail : dict
        How it was computed (Pade order, grid, duration, seed ...).
    """

    outputs: tuple
    rms: np.ndarray
    covariance: np.ndarray
    road_class: object
    roughness: float
    speed: float
    coherence: float
    method: str
    detail: dict

    def __getitem__(self, name: str) -> float:
        if name not in self.outputs:
            raise KeyError(f"no output {name!r}: outputs are {', '.join(self.outputs)}")
        return float(self.rms[self.outputs.index(name)])

    def as_dict(self) -> dict:
        return {name: float(v) for name, v in zip(self.outputs, self.rms)}

    @property
    def units(self) -> tuple:
        return tuple(output_unit(o) for o in self.outputs)


def _track_columns(loop: LinearSystem):
    """Input columns of the front and rear tyre of each track: ``{'left': (i_lf, i_lr), 'right': ...}``."""
    cols = {}
    for track, (front, rear) in _TRACKS.items():
        try:
            cols[track] = tuple(next(i for i, n in enumerate(loop.input_names) if n.endswith(c))
                                for c in (front, rear))
        except StopIteration:
            raise ParameterError(f"random roads need the four tyre inputs lf, lr, rf, rr "
                                 f"(the loop has {', '.join(loop.input_names)})") from None
    return cols


def _select(loop: LinearSystem, outputs):
    if outputs is None:
        outputs = tuple(o for o in RANDOM_ROAD_OUTPUTS if o in loop.output_names)
        if not outputs:
            outputs = loop.output_names
    outputs = (outputs,) if isinstance(outputs, str) else tuple(outputs)
    if not outputs:
        raise ParameterError("`outputs` is empty")
    return outputs, [loop.output_index(o) for o in outputs]


def _cutoff(value) -> float:
    v = float(value)
    if not (math.isfinite(v) and v > 0):
        raise ParameterError(f"`crossfall_cutoff` must be positive, in cycles/m (got {value!r})")
    return v


@dataclass(frozen=True)
class _TwoTracks:
    """The road of the two tracks as white noise ``n = (n_m, n_d)`` through a shaping filter.

    Track rates ``(w_l, w_r) = Cr xr + Dr n``, ``xr' = Ar xr + Br n``, ``E[n n^T] = W delta``.
    """

    q: float            # ISO rate intensity of one track (m^2/s)
    rho: float
    omega_d: float      # rad/s
    W: np.ndarray
    Ar: np.ndarray
    Br: np.ndarray
    Cr: np.ndarray
    Dr: np.ndarray

    def track_spectrum(self, w) -> np.ndarray:
        """Cross-spectral matrix of the two track rates, shape (2, 2, len(w))."""
        qm, qd = self.W[0, 0], self.W[1, 1]
        g = w ** 2 / (w ** 2 + self.omega_d ** 2)
        same = np.array([[1.0, 1.0], [1.0, 1.0]])
        diff = np.array([[1.0, -1.0], [-1.0, 1.0]])
        return qm * same[:, :, None] + 0.25 * qd * diff[:, :, None] * g


def _two_tracks(road_class, speed, coherence, crossfall_cutoff) -> _TwoTracks:
    q = rate_intensity(road_class, speed)
    rho = _coherence(coherence)
    wd = 2 * math.pi * _cutoff(crossfall_cutoff) * speed
    W = np.diag([q * (1 + rho) / 2, 2 * q * (1 - rho)])
    Ar = np.array([[-wd]])
    Br = np.array([[0.0, 1.0]])
    Cr = np.array([[-wd / 2], [wd / 2]])
    Dr = np.array([[1.0, 0.5], [1.0, -0.5]])
    return _TwoTracks(q, rho, wd, W, Ar, Br, Cr, Dr)


def _delay(loop, speed):
    if loop.wheelbase is None:
        raise ParameterError("the loop has no wheelbase (parameters `a`, `b`): rear = delayed front needs it")
    return loop.wheelbase / speed


def _road_system(loop, road: _TwoTracks, tau, pade_order):
    """``(AR, BR, CR, DR)``: noise ``n`` to the four tyre rates in the loop's input order."""
    Ap, Bp, Cp, Dp = pade_delay(tau, pade_order)
    N, nr = Ap.shape[0], road.Ar.shape[0]
    AR = np.zeros((nr + 2 * N, nr + 2 * N))
    BR = np.zeros((nr + 2 * N, 2))
    CR = np.zeros((len(loop.input_names), nr + 2 * N))
    DR = np.zeros((len(loop.input_names), 2))
    AR[:nr, :nr], BR[:nr] = road.Ar, road.Br
    for j, track in enumerate(("left", "right")):
        front, rear = _track_columns(loop)[track]
        sl = slice(nr + j * N, nr + (j + 1) * N)
        AR[sl, sl] = Ap
        AR[sl, :nr] = Bp @ road.Cr[j:j + 1]
        BR[sl] = Bp @ road.Dr[j:j + 1]
        CR[front, :nr], DR[front] = road.Cr[j], road.Dr[j]
        CR[rear, sl] = Cp[0]
        CR[rear, :nr] = Dp[0, 0] * road.Cr[j]
        DR[rear] = Dp[0, 0] * road.Dr[j]
    return AR, BR, CR, DR


def random_road_rms(loop: LinearSystem, road_class="C", speed: float = SPEED, outputs=None,
                    coherence: float = 0.0, pade_order: int = DEFAULT_PADE_ORDER,
                    crossfall_cutoff: float = DEFAULT_CROSSFALL_CUTOFF) -> RandomRoadRMS:
    """RMS of the outputs of ``loop`` on an ISO 8608 road, from the Lyapunov equation (no simulation).

    Parameters
    ----------
    loop : LinearSystem
        From :func:`modelgen.linear.frequency.closed_loop`, with the outputs wanted
        (body accelerations ``zdd``, ``thdd``, ``phidd``; ``defl_a``..``defl_d``;
        ``F_t1``..``F_t4``).
    road_class : {'A', 'B', 'C', 'D', 'E'} or float
        ISO 8608 class, or ``Gd(n0)`` in m^3.
    speed : float
        m/s (the thesis's 24.59 by default).
    outputs : sequence of str, optional
        A subset of the loop's outputs (the :data:`RANDOM_ROAD_OUTPUTS` it has by default).
    coherence : float
        Correlation ``rho`` in [-1, 1] of the left and right tracks' height
        rates at wavelengths shorter than ``1 / crossfall_cutoff``: 0
        independent tracks, 1 identical tracks (no roll input).
    pade_order : int
        Order of the Pade approximation of the front-to-rear delay.
    crossfall_cutoff : float
        Spatial frequency ``n_d`` (cycles/m) below which the two tracks
        become coherent (see Notes).

    Returns
    -------
    RandomRoadRMS

    Raises
    ------
    ParameterError
        For a bad class, speed, coherence or cut-off, or an output whose
        variance is infinite on this road (one that follows the road's random
        walk, like the absolute bounce ``z``, or feeds the white road rate
        straight through).

    Notes
    -----
    Road model. Each track is the ISO 8608 road of waviness 2, whose height
    rate is white noise of intensity ``q`` (:func:`rate_intensity`). The
    tracks are written as their mean and their difference,
    ``z_l = z_m + z_d / 2``, ``z_r = z_m - z_d / 2``. The mean is a random
    walk (rate intensity ``q (1 + rho) / 2``). The difference, the road's
    cross-slope times the track, is a stationary first-order process,
    ``z_d' = -w_d z_d + n_d`` with ``w_d = 2 pi n_d V`` and intensity
    ``2 q (1 - rho)``. Above ``n_d`` each track has the ISO spectrum and the
    two have correlation ``rho``; at wavelengths longer than ``1 / n_d`` (100 m
    by default) they become coherent, as real roads do, whose crossfall is
    bounded. Two independent random-walk tracks would let the cross-slope
    wander without bound; with ``t_f != t_r`` (1.512 and 1.47 m) a cross-slope
    warps the car, and the suspension travel and tyre loads would have no
    stationary variance. Each rear tyre sees what the front tyre on its
    side saw ``tau = (a + b) / V`` earlier: its rate is the front rate through
    a Pade approximant of ``e^{-s tau}`` (:func:`pade_delay`; the exact delay
    is the reference of :func:`spectral_rms`).

    The marginal road integrators. The road heights are states that
    integrate ``w`` (eq 3.8), and the mean track is a random walk without a
    stationary variance: the Lyapunov equation of the whole loop is
    singular. This is treated exactly, without a low-frequency cut-off on
    the heave: the zero eigenvalues of the augmented matrix ``F`` (one per
    road state) are split off with their spectral projector. With ``V0`` and
    ``U0`` right and left null vectors (``U0 V0 = I``), ``s = T xi + V0 eta``:
    ``eta' = U0 G n`` is the random walk, and ``xi' = Fs xi + Ls G n`` is
    stable, with the stationary covariance ``X`` of ``Fs X + X Fs^T + Ls G W
    G^T Ls^T = 0`` (``scipy.linalg.solve_continuous_lyapunov``). An output
    ``y = C s`` is stationary exactly when ``C V0 U0 G = 0`` (it does not see
    the excited random-walk direction: a car resting on a level road raised
    or lowered has no body acceleration, suspension travel or dynamic tyre
    load); then its covariance is ``C T X T^T C^T``. Otherwise it is refused.
    """
    speed = _speed(speed)
    road = _two_tracks(road_class, speed, coherence, crossfall_cutoff)
    names, rows = _select(loop, outputs)
    tau = _delay(loop, speed)
    AR, BR, CR, DR = _road_system(loop, road, tau, pade_order)
    A, B, C, D = loop.A, loop.B, loop.C[rows], loop.D[rows]
    n, nR = A.shape[0], AR.shape[0]
    F = np.block([[A, B @ CR], [np.zeros((nR, n)), AR]])
    G = np.vstack([B @ DR, BR])
    Ca = np.hstack([C, D @ CR])
    Da = D @ DR
    if np.any(np.abs(Da) > 1e-12 * (1 + np.abs(Ca).max())):
        bad = [names[i] for i in np.nonzero(np.any(np.abs(Da) > 0, axis=1))[0]]
        raise ParameterError(f"output(s) {', '.join(bad)} feed the white road rate straight through: "
                             "their variance on a random-walk road is infinite")
    k = len(loop.road_states)
    U, S, Vh = np.linalg.svd(F)
    if S[-k] > 1e-9 * S[0] or (S.size > k and S[-k - 1] < 1e-12 * S[0]):
        raise ParameterError(f"the loop should have exactly {k} road integrators as its zero eigenvalues "
                             "(is the vehicle unstable or a controller integrating?)")
    V0 = Vh[-k:].T
    U0 = U[:, -k:].T
    U0 = np.linalg.solve(U0 @ V0, U0)
    leak = Ca @ V0 @ (U0 @ G)
    scale = np.abs(Ca).max(axis=1) * np.abs(G).max() + 1e-300
    bad = [names[i] for i in np.nonzero(np.abs(leak).max(axis=1) > 1e-8 * scale)[0]]
    if bad:
        raise ParameterError(f"output(s) {', '.join(bad)} follow the road's random walk (no stationary "
                             "variance): use accelerations, deflections or tyre loads")
    T = sla.null_space(U0)
    Ls = np.linalg.inv(np.hstack([T, V0]))[: T.shape[1]]
    Fs, Gs = Ls @ F @ T, Ls @ G
    if np.max(np.linalg.eigvals(Fs).real) >= 0:
        raise ParameterError("the closed loop is not asymptotically stable apart from the road integrators")
    X = sla.solve_continuous_lyapunov(Fs, -Gs @ road.W @ Gs.T)
    X = (X + X.T) / 2
    Cs = Ca @ T
    cov = Cs @ X @ Cs.T
    cov = (cov + cov.T) / 2
    return RandomRoadRMS(names, np.sqrt(np.clip(np.diag(cov), 0, None)), cov, road_class, roughness(road_class),
                         speed, road.rho, "lyapunov",
                         {"pade_order": int(pade_order), "delay_s": tau, "rate_intensity": road.q,
                          "crossfall_cutoff": float(crossfall_cutoff)})


def rms_by_class(loop: LinearSystem, classes=tuple(ISO_CLASSES), speed: float = SPEED, outputs=None,
                 coherence: float = 0.0, pade_order: int = DEFAULT_PADE_ORDER,
                 crossfall_cutoff: float = DEFAULT_CROSSFALL_CUTOFF) -> dict:
    """:func:`random_road_rms` for several road classes: ``{class: RandomRoadRMS}``.

    One Lyapunov solve suffices: the covariance is proportional to ``Gd(n0)``.
    """
    classes = tuple(classes)
    if not classes:
        raise ParameterError("`classes` is empty: give ISO 8608 classes such as 'A', 'C'")
    for c in classes:
        roughness(c)
    ref = random_road_rms(loop, classes[0], speed, outputs, coherence, pade_order, crossfall_cutoff)
    out = {}
    for c in classes:
        ratio = roughness(c) / ref.roughness
        out[c] = RandomRoadRMS(ref.outputs, ref.rms * math.sqrt(ratio), ref.covariance * ratio, c, roughness(c),
                               ref.speed, ref.coherence, ref.method, dict(ref.detail))
    return out


# --------------------------------------------------------------------------- frequency-domain reference
def spectral_rms(loop: LinearSystem, road_class="C", speed: float = SPEED, outputs=None, coherence: float = 0.0,
                 crossfall_cutoff: float = DEFAULT_CROSSFALL_CUTOFF, omega=None) -> RandomRoadRMS:
    """RMS from the spectral integral with the exact delay ``e^{-jw tau}``: an independent reference.

    ``var y_i = (1/pi) int_0^inf Re[H E S E^H H^H]_ii dw``: ``H`` the loop's
    response to the four road rates, ``S`` the cross-spectrum of the two
    track rates (the road of :func:`random_road_rms`), ``E`` the map of the
    two tracks to the tyres, ``[1, e^{-jw tau}]`` on each side. A trapezoid
    rule in ``log w`` over ``omega`` (rad/s; 1e-3 to 1e6, 8000 points by default).
    """
    speed = _speed(speed)
    road = _two_tracks(road_class, speed, coherence, crossfall_cutoff)
    names, rows = _select(loop, outputs)
    tau = _delay(loop, speed)
    w = np.geomspace(1e-3, 1e6, 8000) if omega is None else np.asarray(omega, dtype=float)
    H = frequency_response(loop.A, loop.B, loop.C[rows], loop.D[rows], w / (2 * np.pi))   # (p, 4, nw)
    cols = _track_columns(loop)
    delay = np.exp(-1j * w * tau)
    Ht = np.zeros((len(rows), 2, w.size), dtype=complex)
    for j, track in enumerate(("left", "right")):
        front, rear = cols[track]
        Ht[:, j] = H[:, front] + H[:, rear] * delay
    S = np.einsum("iaw,abw,jbw->ijw", Ht, road.track_spectrum(w), Ht.conj()).real    # (p, p, nw)
    cov = np.trapezoid(S * w, np.log(w), axis=-1) / np.pi
    cov = (cov + cov.T) / 2
    return RandomRoadRMS(names, np.sqrt(np.clip(np.diag(cov), 0, None)), cov, road_class, roughness(road_class),
                         speed, road.rho, "spectral",
                         {"omega_min": float(w[0]), "omega_max": float(w[-1]), "points": int(w.size),
                          "delay_s": tau, "crossfall_cutoff": float(crossfall_cutoff)})


# --------------------------------------------------------------------------- time-domain path
def random_road_profile(road_class, length: float, dx: float, coherence: float = 0.0, seed=None,
                        start: float = 0.0, crossfall_cutoff: float = DEFAULT_CROSSFALL_CUTOFF):
    """A sampled two-track ISO 8608 road (waviness 2): ``(x, heights)``, heights (2, n) in m, left and right.

    The road of :func:`random_road_rms`, sampled exactly at spacing ``dx``: the
    mean track is a Brownian path in distance, increments ``N(0, q_x (1 +
    rho) / 2 dx)`` with ``q_x = 2 pi^2 Gd(n0) n0^2``; the difference of the
    tracks is the stationary Ornstein-Uhlenbeck process of decay
    ``2 pi n_d`` per metre and intensity ``2 q_x (1 - rho)``, advanced by its
    exact one-step recursion from a stationary start. The mean track is zero
    at ``x = start``. Vectorised and seeded (``numpy.random.default_rng(seed)``).
    """
    Gd0 = roughness(road_class)
    rho = _coherence(coherence)
    kappa = 2 * math.pi * _cutoff(crossfall_cutoff)
    if not (math.isfinite(dx) and dx > 0):
        raise ParameterError(f"`dx` must be positive (got {dx!r})")
    if not (math.isfinite(length) and length > dx):
        raise ParameterError(f"`length` must exceed `dx` (got {length!r})")
    n = int(math.ceil(length / dx)) + 1
    qx = 2 * math.pi ** 2 * Gd0 * N0 ** 2
    rng = np.random.default_rng(seed)
    e = rng.standard_normal((2, n))
    mean = np.concatenate([[0.0], np.cumsum(math.sqrt(qx * (1 + rho) / 2 * dx) * e[0, 1:])])
    qd = 2 * qx * (1 - rho)
    a = math.exp(-kappa * dx)
    sd_stat = math.sqrt(qd / (2 * kappa))
    drive = sd_stat * math.sqrt(1 - a * a) * e[1]
    drive[0] = sd_stat * e[1, 0]
    from scipy.signal import lfilter   # here: importing scipy.signal takes a second and a half

    diff = lfilter([1.0], [1.0, -a], drive)              # d_k = a d_{k-1} + drive_k, exactly
    heights = np.vstack([mean + diff / 2, mean - diff / 2])
    return start + dx * np.arange(n), heights
