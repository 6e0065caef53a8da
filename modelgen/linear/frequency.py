"""Frequency responses of the closed-loop vehicles (section 3.3): H(jw) of eq 3.38 and H'(jw) of eq 3.51."""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache

import numpy as np
import sympy as sp

from .controllers import LinearController
from ..errors import ParameterError
from ..symbolic.model import Model, check_shape

__all__ = [
    "BODY_OUTPUTS",
    "FAMILIES",
    "DEFAULT_PHASES_DEG",
    "ClosedLoop",
    "FamilyResponse",
    "check_frequencies",
    "frequency_grid",
    "closed_loop_matrices",
    "closed_loop",
    "frequency_response",
    "input_phases",
    "phase_from_wavelength",
    "phase_from_speed",
    "phase_family",
    "combine_inputs",
    "peak_frequency",
    "output_unit",
]

#: Absolute bounce, pitch and roll: the tracking states section 3.3 plots.
BODY_OUTPUTS = ("z", "theta", "phi")

#: Which wheels lag in each family (section 3.3) and the output each family plots by default.
#: Bounce and pitch: front inputs in phase, rear inputs lagging (eq 3.46); roll: left in phase,
#: right lagging.
FAMILIES = {
    "bounce": {"lagging": ("lr", "rr"), "output": "z"},
    "pitch": {"lagging": ("lr", "rr"), "output": "theta"},
    "roll": {"lagging": ("rf", "rr"), "output": "phi"},
}

#: Phase lags drawn by default, in degrees: in phase to anti-phase.
DEFAULT_PHASES_DEG = (0.0, 45.0, 90.0, 135.0, 180.0)

_CORNER_SUFFIXES = ("lf", "lr", "rf", "rr")


# --------------------------------------------------------------------------- grids
def check_frequencies(frequencies, name: str = "frequencies") -> np.ndarray:
    """Return ``frequencies`` (Hz) as a 1-D float array, or raise :class:`ParameterError`.

    The grid must be non-empty, finite, positive and strictly increasing.
    """
    try:
        f = np.asarray(frequencies, dtype=float)
    except (TypeError, ValueError):
        raise ParameterError(f"`{name}` must be an array of frequencies in Hz") from None
    if f.ndim != 1:
        raise ParameterError(f"`{name}` must be 1-dimensional (got shape {f.shape})")
    if f.size == 0:
        raise ParameterError(f"`{name}` is empty: give at least one frequency in Hz")
    if not np.all(np.isfinite(f)):
        raise ParameterError(f"all entries of `{name}` must be finite")
    if np.any(f <= 0):
        raise ParameterError(f"all entries of `{name}` must be positive (got minimum {f.min()!r} Hz)")
    if f.size > 1 and np.any(np.diff(f) <= 0):
        k = int(np.argmax(np.diff(f) <= 0))
        raise ParameterError(f"`{name}` must be strictly increasing (entry {k + 1} = {f[k + 1]!r} Hz "
                             f"follows {f[k]!r} Hz)")
    return f


def frequency_grid(f_min: float = 0.1, f_max: float = 20.0, n: int = 600) -> np.ndarray:
    """``n`` logarithmically spaced frequencies from ``f_min`` to ``f_max`` Hz (0.1-20 Hz, as the thesis plots)."""
    if not (np.isfinite(f_min) and np.isfinite(f_max) and 0 < f_min < f_max):
        raise ParameterError(f"frequency grid needs 0 < `f_min` < `f_max` (got {f_min!r}, {f_max!r})")
    if int(n) < 2:
        raise ParameterError(f"frequency grid needs `n` >= 2 points (got {n!r})")
    return np.geomspace(f_min, f_max, int(n))


# --------------------------------------------------------------------------- the closed loop
def closed_loop_matrices(A_tilde, B1_tilde, B2_tilde, controller: LinearController | None = None):
    """``(F, G)`` of the closed loop ``s' = F s + G w``, ``s = (x_tilde, xc)`` (eq 3.52 generalised).

    Parameters
    ----------
    A_tilde, B1_tilde, B2_tilde : ndarray (n, n), (n, nu), (n, nw)
        The tracking plant of eq 3.8 (road heights among its states, driven by
        the road height rates ``w``).
    controller : LinearController, optional
        ``y = M x_tilde``, ``xc' = Ac xc + Bc y``, ``u = -(Cc xc + Dc y)``.
        ``None`` is the passive vehicle (``u = 0``).

    Returns
    -------
    F : ndarray (n + nc, n + nc)
        ``[[A_tilde - B1_tilde Dc M, -B1_tilde Cc], [Bc M, Ac]]``. For full
        state feedback ``M = D``, ``Dc = K_r`` this is eq 3.52,
        ``A_tilde - B1_tilde K_r D``.
    G : ndarray (n + nc, nw)
        ``[B2_tilde; 0]``: the controller sees the road only through ``M x_tilde``.

    Notes
    -----
    For the observer of section 4.2 this is the true loop of eqs 4.17-4.19
    written on the tracking state. Eq 4.37 as printed drives the observer
    with ``K_e C D2 w``, a height map applied to the rates (see
    :meth:`modelgen.thesis.vehicles.Vehicle.closed_loop`); here the observer is
    driven by ``Bc M x_tilde``, which contains the road heights as states.
    """
    A = check_shape("A_tilde", A_tilde, (None, None))
    n = A.shape[0]
    A = check_shape("A_tilde", A, (n, n))
    B1 = check_shape("B1_tilde", B1_tilde, (n, None))
    B2 = check_shape("B2_tilde", B2_tilde, (n, None))
    if controller is None:
        return A.copy(), B2.copy()
    if not isinstance(controller, LinearController):
        raise ParameterError(f"`controller` must be a LinearController or None (got {type(controller).__name__})")
    c = controller
    check_shape("controller.M", c.M, (None, n))
    check_shape("controller.Dc", c.Dc, (B1.shape[1], None))
    nc = c.n_states
    F = np.block([[A - B1 @ c.Dc @ c.M, -B1 @ c.Cc],
                  [c.Bc @ c.M, c.Ac]])
    G = np.vstack([B2, np.zeros((nc, B2.shape[1]))])
    return F, G


@dataclass(frozen=True, eq=False)
class ClosedLoop:
    """A linear closed-loop vehicle with the road height rates as inputs.

    ``s' = A s + B w``, ``y = C s + D w``, with ``s = (x_tilde, xc)`` and
    ``w`` the road height rates of eq 3.11.

    Attributes
    ----------
    A, B, C, D : ndarray
    state_names, input_names, output_names : tuple of str
    road_states : tuple of int
        For each input ``w_k``, the index of the state it integrates (the road
        height under that tyre).
    wheelbase : float or None
        ``a + b`` in m, for phases derived from a speed (eq 3.46).
    name : str
    """

    A: np.ndarray
    B: np.ndarray
    C: np.ndarray
    D: np.ndarray
    state_names: tuple
    input_names: tuple
    output_names: tuple
    road_states: tuple
    wheelbase: float | None = None
    name: str = ""

    def output_index(self, name: str) -> int:
        if name not in self.output_names:
            raise ParameterError(f"no output named {name!r}: outputs are {', '.join(self.output_names)}")
        return self.output_names.index(name)

    def response(self, frequencies) -> np.ndarray:
        """``H(jw)`` of eq 3.38 from road height rates, shape ``(outputs, inputs, frequencies)``."""
        return frequency_response(self.A, self.B, self.C, self.D, frequencies)

    def height_response(self, frequencies) -> np.ndarray:
        """``H'(jw) = jw H(jw)`` from road heights (eq 3.51), shape ``(outputs, inputs, frequencies)``.

        Eq 3.51 defines the magnitude, ``|H'| = w |H|``; the factor ``j`` is the
        quarter-period lead of the rate over the height (eq 3.48), kept so
        that ``H'`` is the complex response to the road height itself.
        """
        f = check_frequencies(frequencies)
        return self.response(f) * (2j * np.pi * f)

    def height_input_form(self):
        """The same loop with the road heights as inputs: ``(A, B, C, D, state_names)``.

        The road-height states are removed; their columns become the input
        matrix. ``H_height(jw) = jw H(jw)`` exactly, for ``w > 0``.
        """
        road = list(self.road_states)
        keep = [i for i in range(self.A.shape[0]) if i not in road]
        A = self.A[np.ix_(keep, keep)]
        B = self.A[np.ix_(keep, road)]
        C = self.C[:, keep]
        D = self.C[:, road]
        if np.any(self.A[np.ix_(road, range(self.A.shape[0]))]) or np.any(self.D):
            raise ParameterError("the road-height states must be pure integrators of the road rates")
        return A, B, C, D, tuple(self.state_names[i] for i in keep)

    def poles(self) -> np.ndarray:
        return np.linalg.eigvals(self.A)


def _plant_of(plant, controller, params):
    """``(model, params, A_tilde, B1_tilde, B2_tilde, controller, name)`` from a Model or a Vehicle."""
    if isinstance(plant, Model):
        params = params if params is not None else plant.catalogue.defaults()
        mats = plant.tracking if hasattr(plant, "tracking") else (lambda l: (l.A, l.B1, l.B2))(plant.linearise())
        A, B1, B2 = (m.numeric(params) for m in mats)
        return plant, params, A, B1, B2, controller, plant.name
    if hasattr(plant, "design") and hasattr(plant, "controller") and hasattr(plant, "model"):
        # a modelgen.thesis.vehicles.Vehicle: its numeric design and its own controller
        if controller is not None:
            raise ParameterError("a Vehicle carries its own controller: do not pass `controller` too")
        if params is not None and params is not plant.params:
            raise ParameterError("a Vehicle carries its own parameters: do not pass `params` too")
        d = plant.design
        return plant.model, plant.params, d.A_tilde, d.B1_tilde, d.B2_tilde, plant.controller, \
            f"vehicle {plant.number}"
    raise ParameterError(f"`plant` must be a Model or a modelgen.thesis.vehicles.Vehicle (got {type(plant).__name__})")


@lru_cache(maxsize=None)
def _output_jacobians(model: Model):
    """Symbolic Jacobians of the model's named outputs w.r.t. states, inputs and road inputs, at rest."""
    names = tuple(model.outputs)
    if not names:
        return names, None
    exprs = sp.Matrix([model.outputs[k] for k in names])
    rest = model.operating_point()
    mats = []
    for label, wrt in (("Hx", model.states), ("Hu", model.inputs), ("Hw", model.road_inputs)):
        jac = exprs.jacobian(list(wrt)).xreplace(rest) if wrt else sp.zeros(len(names), 0)
        mats.append(model.labelled(label, jac, names, map(str, wrt)))
    return names, mats


def _road_states(A, B1, B2, input_names):
    """Index of the state each road input integrates, checked."""
    out = []
    for k, name in enumerate(input_names):
        e = np.zeros(B2.shape[1])
        e[k] = 1.0
        rows = [i for i in range(A.shape[0])
                if not np.any(A[i]) and not np.any(B1[i]) and np.array_equal(B2[i], e)]
        if len(rows) != 1:
            raise ParameterError(f"road input {name!r} must drive exactly one state as a pure integrator "
                                 f"(found {len(rows)})")
        out.append(rows[0])
    return tuple(out)


def closed_loop(plant, controller: LinearController | None = None, outputs=BODY_OUTPUTS,
                params=None) -> ClosedLoop:
    """The closed loop of a vehicle with named outputs, road height rates in.

    Parameters
    ----------
    plant : Model or modelgen.thesis.vehicles.Vehicle
        A tracking model (:class:`~modelgen.symbolic.vehicle7dof.Vehicle7DOF`, the quarter
        car ...) with ``controller``; or a vehicle of the study, which brings
        its own controller and parameters.
    controller : LinearController, optional
        On the model's state. ``None``: passive.
    outputs : sequence of str
        Each one of: a model state (``"z"``, ``"theta"``, ``"phi"``, ``"z1"``);
        a controller state; a named model output (``"F_a"``, ``"defl_a"``,
        ``"F_t1"``, ``"phi'"``); a control input (``"F_1"``); or the time
        derivative of a state, written as the state name followed by ``d``
        when that is not itself a name (``"zdd"``, ``"thdd"``, ``"phidd"``:
        body accelerations).
    params : ParameterSet, optional
        For a Model (catalogue defaults when omitted).

    Raises
    ------
    ParameterError
        For an unknown output name (the message lists the known ones).
    """
    model, params, A_t, B1_t, B2_t, ctrl, name = _plant_of(plant, controller, params)
    F, G = closed_loop_matrices(A_t, B1_t, B2_t, ctrl)
    n, nu, nw = A_t.shape[0], B1_t.shape[1], B2_t.shape[1]
    nc = F.shape[0] - n
    xnames = model.state_names
    cnames = ctrl.state_names if ctrl is not None else ()
    snames = tuple(xnames) + tuple(cnames)
    # u = Ku s: the control force as a function of the closed-loop state
    Ku = np.zeros((nu, n + nc)) if ctrl is None else np.hstack([-ctrl.Dc @ ctrl.M, -ctrl.Cc])
    onames, jac = _output_jacobians(model)
    Hx = Hu = Hw = None
    if jac is not None:
        Hx, Hu, Hw = (m.numeric(params) for m in jac)
    if isinstance(outputs, str):
        outputs = (outputs,)
    outputs = tuple(outputs)
    if not outputs:
        raise ParameterError("`outputs` is empty: name at least one state or output")
    C = np.zeros((len(outputs), n + nc))
    D = np.zeros((len(outputs), nw))
    for r, out in enumerate(outputs):
        if out in snames:
            C[r, snames.index(out)] = 1.0
        elif out in onames:
            i = onames.index(out)
            C[r, :n] = Hx[i]
            C[r] += Hu[i] @ Ku
            D[r] = Hw[i]
        elif out in model.input_names:
            C[r] = Ku[model.input_names.index(out)]
        elif out.endswith("d") and out[:-1] in snames:
            i = snames.index(out[:-1])
            C[r] = F[i]
            D[r] = G[i]
        else:
            known = list(snames) + list(onames) + list(model.input_names) + [s + "d" for s in xnames
                                                                             if s + "d" not in snames]
            raise ParameterError(f"unknown output {out!r}: outputs are {', '.join(known)}")
    wheelbase = float(params["a"] + params["b"]) if {"a", "b"} <= set(params.catalogue) else None
    return ClosedLoop(F, G, C, D, snames, model.road_input_names, outputs,
                      _road_states(A_t, B1_t, B2_t, model.road_input_names), wheelbase, name)


# --------------------------------------------------------------------------- H(jw)
def frequency_response(A, B, C, D, frequencies) -> np.ndarray:
    """``C (jw I - A)^-1 B + D`` for every frequency at once (eq 3.38 with outputs).

    Parameters
    ----------
    A, B, C, D : ndarray
        A state-space system.
    frequencies : array_like
        In Hz, strictly increasing and positive.

    Returns
    -------
    ndarray, complex, shape (outputs, inputs, frequencies)
        The layout of python-control's ``frequency_response``.

    Notes
    -----
    Eq 3.38 prints ``[jw I - (A - B1 K_r)] B2`` without the inverse. The
    linear systems for all frequencies are solved in one batched LAPACK call.
    """
    A = check_shape("A", A, (None, None))
    n = A.shape[0]
    A = check_shape("A", A, (n, n))
    B = check_shape("B", B, (n, None))
    C = check_shape("C", C, (None, n))
    D = check_shape("D", D, (C.shape[0], B.shape[1]))
    f = check_frequencies(frequencies)
    s = 2j * np.pi * f
    M = s[:, None, None] * np.eye(n) - A                      # (nf, n, n)
    X = np.linalg.solve(M, np.broadcast_to(B, (f.size,) + B.shape))   # (nf, n, m)
    H = C @ X + D                                              # (nf, p, m)
    return np.moveaxis(H, 0, -1)


# --------------------------------------------------------------------------- phase families
def phase_from_wavelength(wavelength, wheelbase: float) -> np.ndarray:
    """Rear-wheel phase lag ``sigma = 2 pi (a + b) / T`` of eq 3.46, in radians, for road wavelength ``T`` (m)."""
    T = np.asarray(wavelength, dtype=float)
    if np.any(~np.isfinite(T)) or np.any(T <= 0):
        raise ParameterError("road `wavelength` must be positive and finite")
    if not (np.isfinite(wheelbase) and wheelbase > 0):
        raise ParameterError(f"`wheelbase` must be positive (got {wheelbase!r})")
    return 2 * np.pi * wheelbase / T


def phase_from_speed(frequencies, speed: float, wheelbase: float) -> np.ndarray:
    """Rear-wheel phase lag at each frequency for a car at ``speed`` (m/s): ``w (a + b) / V``.

    This is eq 3.46 with the wavelength of each frequency, ``T = V / f``:
    the phase of the rear tyres meeting what the front tyres met
    ``(a + b) / V`` seconds earlier.
    """
    f = check_frequencies(frequencies)
    if not (np.isfinite(speed) and speed > 0):
        raise ParameterError(f"`speed` must be positive, in m/s (got {speed!r})")
    return phase_from_wavelength(speed / f, wheelbase)


def input_phases(family: str, sigma, input_names=("zd_lf", "zd_lr", "zd_rf", "zd_rr")) -> np.ndarray:
    """The phase lag of each road input for one member of a family (radians).

    ``family`` 'bounce' or 'pitch': front inputs 0, rear inputs ``sigma``;
    'roll': left inputs 0, right inputs ``sigma``. ``sigma`` is a scalar or
    an array over frequency; the result has shape ``(inputs,) + shape(sigma)``.
    """
    if family not in FAMILIES:
        raise ParameterError(f"unknown family {family!r}: use one of {', '.join(FAMILIES)}")
    sigma = np.asarray(sigma, dtype=float)
    lagging = FAMILIES[family]["lagging"]
    rows = []
    for name in input_names:
        corner = next((c for c in _CORNER_SUFFIXES if name.endswith(c)), None)
        if corner is None:
            raise ParameterError(f"road input {name!r} is not at a corner (lf, lr, rf, rr): "
                                 "phase families need the four tyres")
        rows.append(sigma if corner in lagging else np.zeros_like(sigma))
    return np.array(rows)


def combine_inputs(H_prime: np.ndarray, phases: np.ndarray) -> np.ndarray:
    """The response to unit road heights with phase lags: ``sum_k H'_ik e^{-j sigma_k}`` (eq 3.45).

    ``H_prime`` has shape (outputs, inputs, frequencies); ``phases`` (inputs,)
    or (inputs, frequencies). Returns (outputs, frequencies), complex; its
    magnitude is the amplitude of the summed sinusoids of eq 3.45.

    Notes
    -----
    Eqs 3.39-3.44 write the inputs as ``sin(w t + sigma_k)`` while calling
    ``sigma_k`` a lag; a rear tyre meets the road after the front one, so the
    lag is taken as a lag: ``sin(w t - sigma_k)``. (The sign matters: the
    magnitude of ``H_f + H_r e^{-j sigma}`` is not that of ``H_f + H_r
    e^{+j sigma}`` unless ``H_r / H_f`` is real.)
    """
    phases = np.asarray(phases, dtype=float)
    if phases.ndim == 1:
        phases = phases[:, None]
    return np.sum(H_prime * np.exp(-1j * phases)[None, :, :], axis=1)


@dataclass(frozen=True)
class FamilyResponse:
    """``|H'|`` of one output for a family of phase lags: what one figure of section 3.3 shows.

    Attributes
    ----------
    frequencies : ndarray (nf,)
        In Hz.
    response : ndarray complex (members, nf)
        Complex response to unit road height amplitude.
    labels : tuple of str
        Legend entry of each member (``"σ = 90°"``).
    family, output, unit, vehicle : str
    phases : tuple
        Each member's lag in radians (a float, or an array over frequency).
    """

    frequencies: np.ndarray
    response: np.ndarray
    labels: tuple
    family: str
    output: str
    unit: str
    vehicle: str
    phases: tuple

    @property
    def magnitude(self) -> np.ndarray:
        return np.abs(self.response)


def phase_family(loop: ClosedLoop, family: str, phases_deg=DEFAULT_PHASES_DEG, frequencies=None,
                 output: str | None = None, speeds=()) -> FamilyResponse:
    """The frequency-response family of one figure of section 3.3.

    Parameters
    ----------
    loop : ClosedLoop
    family : {'bounce', 'pitch', 'roll'}
    phases_deg : sequence of float
        Fixed phase lags of the lagging wheels, in degrees (eq 3.46 for a
        fixed road wavelength).
    frequencies : array_like, optional
        In Hz; :func:`frequency_grid` (0.1-20 Hz) by default.
    output : str, optional
        The plotted output (by default z, theta or phi for the family).
    speeds : sequence of float
        Also members whose rear lag follows from driving at these speeds
        (m/s), ``sigma = w (a + b) / V`` (bounce and pitch only).

    Returns
    -------
    FamilyResponse
    """
    f = frequency_grid() if frequencies is None else check_frequencies(frequencies)
    if family not in FAMILIES:
        raise ParameterError(f"unknown family {family!r}: use one of {', '.join(FAMILIES)}")
    output = output or FAMILIES[family]["output"]
    i = loop.output_index(output)
    Hp = loop.height_response(f)[i:i + 1]
    members, labels = [], []
    for deg in phases_deg:
        members.append(np.deg2rad(float(deg)))
        labels.append(f"σ = {float(deg):g}°")
    for v in speeds:
        if family == "roll":
            raise ParameterError("`speeds` set the rear lag: they apply to the bounce and pitch families")
        if loop.wheelbase is None:
            raise ParameterError("the loop has no wheelbase: phases from a speed need `a` and `b`")
        members.append(phase_from_speed(f, v, loop.wheelbase))
        labels.append(f"V = {float(v):g} m/s")
    if not members:
        raise ParameterError("no family member: give `phases_deg` or `speeds`")
    resp = np.array([combine_inputs(Hp, input_phases(family, s, loop.input_names))[0] for s in members])
    return FamilyResponse(f, resp, tuple(labels), family, output, output_unit(output) + "/m",
                          loop.name, tuple(members))


def peak_frequency(frequencies, magnitude, band=None) -> float:
    """The frequency (Hz) of the largest ``magnitude`` within ``band = (lo, hi)`` Hz.

    Refined by a parabola through the three grid points around the maximum,
    in log frequency and log magnitude (exact for a locally quadratic peak).
    """
    f = check_frequencies(frequencies)
    m = np.asarray(magnitude, dtype=float)
    if m.shape != f.shape:
        raise ParameterError(f"`magnitude` has shape {m.shape}, `frequencies` {f.shape}")
    idx = np.arange(f.size)
    if band is not None:
        idx = idx[(f >= band[0]) & (f <= band[1])]
        if idx.size == 0:
            raise ParameterError(f"no frequency of the grid lies in the band {band} Hz")
    k = int(idx[np.argmax(m[idx])])
    if k == 0 or k == f.size - 1:
        return float(f[k])
    x = np.log(f[k - 1:k + 2])
    y = np.log(m[k - 1:k + 2])
    a, b, _ = np.polyfit(x, y, 2)
    if a >= 0:
        return float(f[k])
    return float(np.exp(-b / (2 * a)))


def output_unit(name: str) -> str:
    """The SI unit of a 7-DOF state or output name (``"m"``, ``"rad/s^2"``, ``"N"`` ...)."""
    if name.startswith("F_"):
        return "N"
    if name.startswith("defl_rate"):
        return "m/s"
    if name.startswith(("defl", "tyre_defl")):
        return "m"
    stem, rates = name.rstrip("'"), 0
    while stem.endswith("d") and rates < 2:
        stem, rates = stem[:-1], rates + 1
    return ("rad" if name.startswith(("ph", "th")) else "m") + ("", "/s", "/s^2")[rates]
