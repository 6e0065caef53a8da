"""Natural frequencies and mode shapes of the 7-DOF vehicle, named by the motion that dominates them."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..parameters import APPENDIX_A, ParameterSet
from .vehicle7dof import VEHICLE_STATES

__all__ = ["Mode", "vehicle_modes", "MODE_NAMES"]

#: Mode names in the order the thesis states their frequencies (section 3.3).
MODE_NAMES = ("bounce", "pitch", "roll", "front wheel hop", "rear wheel hop")


@dataclass(frozen=True)
class Mode:
    """One oscillatory mode of the vehicle.

    ``undamped_hz`` is ``|lambda| / 2 pi`` (the natural frequency) and
    ``damped_hz`` is ``Im(lambda) / 2 pi``.
    """

    name: str
    detail: str
    undamped_hz: float
    damped_hz: float
    damping_ratio: float
    eigenvalue: complex


def vehicle_modes(A_tilde: np.ndarray, params: ParameterSet | None = None) -> list[Mode]:
    """The seven oscillatory modes of the vehicle states of ``A_tilde`` (18x18 or 14x14).

    Each mode is named by the coordinate with the largest corner displacement
    in its eigenvector: roll and pitch angles count with their lever arms
    (half track, distance to the axle), so that all are in metres. Wheel-hop
    modes come in pairs per axle: ``detail`` says whether the two wheels move
    in phase or in anti-phase.

    Returns
    -------
    list of Mode
        Sorted by undamped frequency.
    """
    p = params or APPENDIX_A.defaults()
    A = np.asarray(A_tilde, dtype=float)[VEHICLE_STATES, VEHICLE_STATES]
    values, vectors = np.linalg.eig(A)
    # positions of phi, theta, z, z1..z4 in the tracking state, with lever arms
    index = [2, 3, 4, 6, 8, 10, 12]
    arms = np.array([p["t_f"] / 2, max(p["a"], p["b"]), 1, 1, 1, 1, 1])
    modes = []
    for lam, vec in zip(values, vectors.T):
        if lam.imag <= 0:
            continue
        shape = vec[index] * arms
        k = int(np.argmax(np.abs(shape)))
        name = ("roll", "pitch", "bounce", "front wheel hop", "rear wheel hop",
                "front wheel hop", "rear wheel hop")[k]
        detail = ""
        if k >= 3:
            left, right = (shape[3], shape[5]) if name.startswith("front") else (shape[4], shape[6])
            detail = "in phase" if (left * np.conj(right)).real > 0 else "anti-phase"
        modes.append(Mode(name, detail, abs(lam) / (2 * np.pi), lam.imag / (2 * np.pi),
                          -lam.real / abs(lam), complex(lam)))
    return sorted(modes, key=lambda m: m.undamped_hz)
