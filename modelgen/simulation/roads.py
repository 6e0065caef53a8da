"""Disturbances: road profiles as known functions of time at the four tyres (Figures 3.9 and 3.10), and sampled or computed signals for any model."""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace

import numpy as np

from ..codegen.constants import ROAD_KINDS
from ..errors import ParameterError
from ..parameters import APPENDIX_A, SPEED

__all__ = ["Road", "SlantedBump", "Step", "SampledRoad", "SampledInput", "FunctionInput", "SPEED", "WHEEL_ORDER",
           "on_wheelbase"]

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
    ``wheelbase / speed`` after the front tyre on its side. ``wheelbase``
    ``None`` (the default) is the simulated model's ``a + b`` at each run's
    parameters where it has both, and the thesis's 2.663 m otherwise (and
    for the road alone: :meth:`heights`, :meth:`rates`, :attr:`arrival`).
    """

    height: float
    lr_delay: float = 0.0
    start: float = 0.0
    speed: float = SPEED
    wheelbase: float | None = None

    def __post_init__(self):
        _positive("height", self.height)
        _positive("lr_delay", self.lr_delay, allow_zero=True)
        _positive("start", self.start, allow_zero=True)
        _positive("speed", self.speed)
        if self.wheelbase is not None:
            _positive("wheelbase", self.wheelbase)

    @property
    def arrival(self) -> np.ndarray:
        """Times at which tyres lf, lr, rf, rr meet the feature, in s."""
        rear = (_DEFAULT_WHEELBASE if self.wheelbase is None else self.wheelbase) / self.speed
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

    def inputs(self, t) -> np.ndarray:
        """The disturbance inputs of a vehicle on this road: the height rates, :meth:`rates`."""
        return self.rates(t)

    def c_parameters(self) -> tuple[int, np.ndarray]:
        """``(kind, params)`` as the generated C road evaluator reads them."""
        raise NotImplementedError

    def breakpoints(self, t_end: float) -> list:
        """The times within ``(0, t_end)`` where a tyre meets or leaves the feature: kinks of the forcing.

        An integrator with error control is restarted there (no step straddles a kink).
        """
        feature = self._feature_time()
        times = np.sort(np.concatenate([self.arrival, self.arrival + feature]))
        return sorted({float(a) for a in times if 0.0 < a < t_end})


def on_wheelbase(road, parameter_names, p):
    """``road`` with the wheelbase it leaves to the model (``wheelbase=None``): ``a + b`` of the parameter vector
    ``p`` where the model has both (refused where they add up to no length); any other road, or a model without
    both, as it is (a road without a wheelbase uses the thesis's)."""
    if not isinstance(road, Road) or road.wheelbase is not None or not {"a", "b"} <= set(parameter_names):
        return road                          # (a model without a and b: the road's own, the thesis's wheelbase)
    total = float(p[parameter_names.index("a")] + p[parameter_names.index("b")])
    if not (math.isfinite(total) and total > 0):
        raise ParameterError(f"the road leaves its wheelbase to the model, whose a + b = {total!r} is no length: "
                             f"give the road a wheelbase")
    return replace(road, wheelbase=total)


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

    def _feature_time(self):
        return self.duration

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

    def _feature_time(self):
        return self.rise_time

    def c_parameters(self):
        return KIND_STEP, np.array([self.height, self.rise_time, *self.arrival], dtype=float)


def _samples(kind, what, t, values, rows):
    """Validated read-only copies of sample times ``t`` (n,) and ``values`` (rows, n) of a sampled road or input."""
    t = np.array(t, dtype=float)
    v = np.array(values, dtype=float)
    if t.ndim != 1 or t.size < 2:
        raise ParameterError(f"`t` of a sampled {kind} must be 1-D with at least 2 samples (got shape {t.shape})")
    if v.ndim != 2 or v.shape[1] != t.size or (rows is not None and v.shape[0] != rows):
        raise ParameterError(f"`{what}` of a sampled {kind}: expected shape ({rows or 'n_disturbances'}, {t.size}) "
                             f"but found {v.shape}")
    if not (np.all(np.isfinite(t)) and np.all(np.isfinite(v))):
        raise ParameterError(f"sampled {kind} times and {what} must all be finite")
    with np.errstate(over="ignore", invalid="ignore"):
        steps = np.diff(v, axis=1)
    if not np.all(np.isfinite(steps)):
        raise ParameterError(f"sampled {kind} {what}: the change between two samples overflows (values near "
                             f"+-1.8e308); interpolating between them would give infinities")
    if np.any(np.diff(t) <= 0):
        i = int(np.argmax(np.diff(t) <= 0))
        raise ParameterError(f"sampled {kind} times must be strictly increasing (t[{i}] = {t[i]} >= "
                             f"t[{i + 1}] = {t[i + 1]})")
    for arr in (t, v):
        arr.setflags(write=False)
    return t, v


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
        t, h = _samples("road", "heights", self.t, self.heights_table, 4)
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

    def inputs(self, t) -> np.ndarray:
        """The disturbance inputs of a vehicle on this road: the height rates, :meth:`rates`."""
        return self.rates(t)

    def c_parameters(self):
        return KIND_SAMPLED, np.concatenate([[self.t.size], self.t, self.heights_table.ravel()])

    def breakpoints(self, t_end: float) -> list:
        """None: a sampled road kinks at every sample, and the integrator's error control copes."""
        return []


@dataclass(frozen=True, eq=False)
class SampledInput:
    """The disturbance inputs ``w`` of any model given directly as samples, linear between them.

    Parameters
    ----------
    t : array_like, shape (n,)
        Strictly increasing sample times, in s.
    values : array_like, shape (n_disturbances, n)
        The value of each disturbance input at those times (held outside them).

    Notes
    -----
    For a model whose disturbance inputs are integrated into states (a
    vehicle's road height rates), give the heights instead: a
    :class:`SampledRoad`. A sampled input runs on every method and both
    backends: the generated C interpolates it with :func:`numpy.interp`'s
    formula (road kind ``input``).
    """

    t: np.ndarray = field()
    values: np.ndarray = field()

    def __post_init__(self):
        t, v = _samples("input", "values", self.t, self.values, None)
        object.__setattr__(self, "t", t)
        object.__setattr__(self, "values", v)

    @property
    def n_inputs(self) -> int:
        return self.values.shape[0]

    def inputs(self, t) -> np.ndarray:
        """``w(t)``: shape ``(n_disturbances,) + shape(t)``."""
        t = np.asarray(t, dtype=float)
        if not self.n_inputs:                 # a model without disturbance inputs
            return np.zeros((0,) + t.shape)
        return np.stack([np.interp(t, self.t, row) for row in self.values])

    def breakpoints(self, t_end: float) -> list:
        return []


@dataclass(frozen=True, eq=False)
class FunctionInput:
    """The disturbance inputs ``w`` of any model as a Python function of time, ``function(t) -> (n_disturbances,)``.

    Exact where a sampled signal would interpolate (a sinusoidal valve
    opening, a prescribed velocity). It runs on the numpy backend and the
    implicit methods, which evaluate it in Python; the generated C cannot
    call Python.
    """

    function: object
    n_inputs: int

    def __post_init__(self):
        if not callable(self.function):
            raise ParameterError(f"`function` of a FunctionInput must be callable (got {type(self.function).__name__})")

    def inputs(self, t) -> np.ndarray:
        w = np.asarray(self.function(float(t)), dtype=float).reshape(-1)
        if w.shape != (self.n_inputs,) or not np.all(np.isfinite(w)):
            raise ParameterError(f"FunctionInput returned {w!r} at t = {t!r}: expected {self.n_inputs} finite values")
        return w

    def breakpoints(self, t_end: float) -> list:
        return []
