"""Road profiles as known functions of time at the four tyres (Figures 3.9 and 3.10)."""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from ..codegen.constants import ROAD_KINDS
from ..errors import ParameterError
from ..parameters import APPENDIX_A

__all__ = ["Road", "SlantedBump", "Step", "SampledRoad", "SPEED", "WHEEL_ORDER"]

#: The speed of every simulation of the thesis, 24.59 m/s (55 mph), section 3.4.
SPEED = 24.59
#: The order of the four road heights everywhere: under wheels 1-4.
WHEEL_ORDER = ("lf", "lr", "rf", "rr")

_DEFAULT_WHEELBASE = APPENDIX_A["a"].value + APPENDIX_A["b"].value

# Road kinds as the generated C code knows them.
KIND_BUMP, KIND_STEP, KIND_SAMPLED = ROAD_KINDS["bump"], ROAD_KINDS["step"], ROAD_KINDS["sampled"]


def _positive(name, value, allow_zero=False):
    value = float(value)
    if not math.isfinite(value):
        raise ParameterError(f"road parameter `{name}` must be finite (got {value!r})")
    if value < 0 or (value == 0 and not allow_zero):
        rule = "non-negative" if allow_zero else "positive"
        raise ParameterError(f"road parameter `{name}` must be {rule} (got {value!r})")
    return value


@dataclass(frozen=True)
class Road:
    """Common part of the analytic roads: when each tyre meets the feature.

    The left front tyre meets it at ``start``, the right front ``lr_delay``
    later (a slanted feature reaches one side first), and each rear tyre
    ``wheelbase / speed`` after the front tyre on its side.
    """

    height: float
    lr_delay: float = 0.0
    start: float = 0.0
    speed: float = SPEED
    wheelbase: float = _DEFAULT_WHEELBASE

    def __post_init__(self):
        _positive("height", self.height)
        _positive("lr_delay", self.lr_delay, allow_zero=True)
        _positive("start", self.start, allow_zero=True)
        _positive("speed", self.speed)
        _positive("wheelbase", self.wheelbase)

    @property
    def arrival(self) -> np.ndarray:
        """Times at which tyres lf, lr, rf, rr meet the feature, in s."""
        rear = self.wheelbase / self.speed
        s, d = self.start, self.lr_delay
        return np.array([s, s + rear, s + d, s + d + rear])

    def heights(self, t) -> np.ndarray:
        """Road heights under the four tyres at times ``t``: shape ``(4,) + shape(t)``, in m."""
        t = np.asarray(t, dtype=float)
        return self._profile(t[None, ...] - self.arrival.reshape((4,) + (1,) * t.ndim))

    def rates(self, t) -> np.ndarray:
        """Time derivatives of :meth:`heights` (the road input ``w`` of eq 3.11), in m/s."""
        t = np.asarray(t, dtype=float)
        return self._profile_rate(t[None, ...] - self.arrival.reshape((4,) + (1,) * t.ndim))

    def c_parameters(self) -> tuple[int, np.ndarray]:
        """``(kind, params)`` as the generated C road evaluator reads them."""
        raise NotImplementedError


@dataclass(frozen=True)
class SlantedBump(Road):
    """A half-sine bump of ``height`` over ``length`` metres of travel, met first by the left side.

    At each tyre ``z(s) = height sin(pi s / length)`` for ``0 <= s <= length``,
    ``s = speed (t - arrival)``, and zero elsewhere (Figure 3.9).
    """

    length: float = 1.0

    def __post_init__(self):
        super().__post_init__()
        _positive("length", self.length)

    @property
    def duration(self) -> float:
        """Time a tyre spends on the bump, in s."""
        return self.length / self.speed

    def _profile(self, tau):
        inside = (tau >= 0) & (tau <= self.duration)
        return np.where(inside, self.height * np.sin(np.pi * np.clip(tau, 0, None) / self.duration), 0.0)

    def _profile_rate(self, tau):
        inside = (tau >= 0) & (tau <= self.duration)
        omega = np.pi / self.duration
        return np.where(inside, self.height * omega * np.cos(omega * np.clip(tau, 0, None)), 0.0)

    def c_parameters(self):
        return KIND_BUMP, np.array([self.height, self.duration, *self.arrival], dtype=float)


@dataclass(frozen=True)
class Step(Road):
    """A step up of ``height``, rising linearly over ``rise`` metres of travel (Figure 3.10).

    ``rise = 0`` is an ideal step. A rise shorter than what the integration
    step resolves is refused by the simulators, not here.
    """

    rise: float = 0.0

    def __post_init__(self):
        super().__post_init__()
        _positive("rise", self.rise, allow_zero=True)

    @property
    def rise_time(self) -> float:
        """Time the tyre takes to climb the step, in s."""
        return self.rise / self.speed

    def _profile(self, tau):
        if self.rise_time == 0:
            return np.where(tau >= 0, self.height, 0.0)
        return self.height * np.clip(tau / self.rise_time, 0.0, 1.0)

    def _profile_rate(self, tau):
        if self.rise_time == 0:
            return np.zeros_like(tau)
        inside = (tau >= 0) & (tau < self.rise_time)
        return np.where(inside, self.height / self.rise_time, 0.0)

    def c_parameters(self):
        return KIND_STEP, np.array([self.height, self.rise_time, *self.arrival], dtype=float)


@dataclass(frozen=True, eq=False)
class SampledRoad:
    """An arbitrary road given by sampled heights under the four tyres, linearly interpolated.

    Parameters
    ----------
    t : array_like, shape (n,)
        Strictly increasing sample times, in s.
    heights : array_like, shape (4, n)
        Heights under tyres lf, lr, rf, rr at those times, in m. Outside the
        samples the first and last values are held.
    """

    t: np.ndarray = field()
    heights_table: np.ndarray = field()

    def __post_init__(self):
        t = np.ascontiguousarray(self.t, dtype=float)
        h = np.ascontiguousarray(self.heights_table, dtype=float)
        if t.ndim != 1 or t.size < 2:
            raise ParameterError(f"`t` of a sampled road must be 1-D with at least 2 samples (got shape {t.shape})")
        if h.shape != (4, t.size):
            raise ParameterError(f"`heights` of a sampled road: expected shape (4, {t.size}) but found {h.shape}")
        if not (np.all(np.isfinite(t)) and np.all(np.isfinite(h))):
            raise ParameterError("sampled road times and heights must all be finite")
        if np.any(np.diff(t) <= 0):
            i = int(np.argmax(np.diff(t) <= 0))
            raise ParameterError(f"sampled road times must be strictly increasing (t[{i}] = {t[i]} >= t[{i + 1}] = {t[i + 1]})")
        object.__setattr__(self, "t", t)
        object.__setattr__(self, "heights_table", h)

    def heights(self, t) -> np.ndarray:
        t = np.asarray(t, dtype=float)
        return np.stack([np.interp(t, self.t, row) for row in self.heights_table])

    def rates(self, t) -> np.ndarray:
        t = np.asarray(t, dtype=float)
        slopes = np.diff(self.heights_table, axis=1) / np.diff(self.t)
        idx = np.clip(np.searchsorted(self.t, t, side="right") - 1, 0, self.t.size - 2)
        inside = (t >= self.t[0]) & (t < self.t[-1])
        return np.where(inside, slopes[:, idx], 0.0)

    def c_parameters(self):
        return KIND_SAMPLED, np.concatenate([[self.t.size], self.t, self.heights_table.ravel()])
