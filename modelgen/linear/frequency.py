"""Frequency-response studies of the closed-loop vehicles (section 3.3): grids, input phase families, peaks.

The responses themselves are :meth:`~modelgen.linear.system.LinearSystem.response` (H(jw) of eq 3.38)
and :meth:`~modelgen.linear.system.LinearSystem.height_response` (H'(jw) of eq 3.51): Hz, shape
``(outputs, inputs, frequencies)``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..errors import ParameterError
from .system import LinearSystem, check_frequencies

__all__ = [
    "BODY_OUTPUTS",
    "FAMILIES",
    "DEFAULT_PHASES_DEG",
    "FamilyResponse",
    "frequency_grid",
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


def frequency_grid(f_min: float = 0.1, f_max: float = 20.0, n: int = 600) -> np.ndarray:
    """``n`` logarithmically spaced frequencies from ``f_min`` to ``f_max`` Hz (0.1-20 Hz, as the thesis plots)."""
    if not (np.isfinite(f_min) and np.isfinite(f_max) and 0 < f_min < f_max):
        raise ParameterError(f"frequency grid needs 0 < `f_min` < `f_max` (got {f_min!r}, {f_max!r})")
    if int(n) < 2:
        raise ParameterError(f"frequency grid needs `n` >= 2 points (got {n!r})")
    return np.geomspace(f_min, f_max, int(n))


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


def phase_family(loop: LinearSystem, family: str, phases_deg=DEFAULT_PHASES_DEG, frequencies=None,
                 output: str | None = None, speeds=()) -> FamilyResponse:
    """The frequency-response family of one figure of section 3.3.

    Parameters
    ----------
    loop : LinearSystem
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
