"""Random roads in the time domain: a generated ISO 8608 profile through :func:`simulate`, the check of the Lyapunov analysis."""

from __future__ import annotations

import math

import numpy as np

from ..errors import ParameterError
from ..linear.randomroad import DEFAULT_CROSSFALL_CUTOFF, RandomRoadRMS, random_road_profile, roughness
from ..linear.system import LinearSystem, linear_plant
from ..parameters import SPEED
from .roads import SampledRoad
from .simulate import simulate

__all__ = ["simulated_rms"]


def _plant(plant, controller, params):
    if hasattr(plant, "plant") and hasattr(plant, "controller"):        # a vehicle of the study
        if controller is not None or params is not None:
            raise ParameterError("a vehicle carries its own controller and parameters: do not pass them too")
        return plant.plant, plant.controller
    if isinstance(plant, LinearSystem):
        return plant, controller
    if hasattr(plant, "rhs") and hasattr(plant, "catalogue"):
        return linear_plant(plant, params), controller
    raise ParameterError(f"`plant` must be a LinearSystem, a Model or a vehicle (got {type(plant).__name__})")


def simulated_rms(plant, road_class="C", speed: float = SPEED, *, controller=None, params=None,
                  duration: float = 300.0, outputs=None, coherence: float = 0.0, seed=None,
                  samples_per_wheelbase: int = 50, discard: float = 10.0,
                  crossfall_cutoff: float = DEFAULT_CROSSFALL_CUTOFF) -> RandomRoadRMS:
    """Sample RMS of the outputs over a generated random road: the time-domain check of :func:`~modelgen.linear.randomroad.random_road_rms`.

    The road (:func:`~modelgen.linear.randomroad.random_road_profile`) is
    sampled every ``dx = (a + b) / samples_per_wheelbase``, so that each rear
    tyre sees exactly the samples the front tyre saw ``(a + b) / V``
    earlier, and is linear between samples. The run is
    :func:`~modelgen.simulation.simulate` with method ``"linear"`` and the
    ``"foh"`` discretisation, exact for such a road, from rest, its step the
    sample interval. The first ``discard`` seconds are dropped.

    Parameters
    ----------
    plant : LinearSystem, Model or a vehicle of the study
        A vehicle brings its own controller and parameters.
    controller : LinearController, optional
    outputs : sequence of str, optional
        Names as :func:`~modelgen.linear.system.closed_loop` takes them
        (``"zdd"`` for the bounce acceleration); the plant's outputs by default.

    Notes
    -----
    A piecewise-linear road lacks the content above about ``V / dx`` that
    the white-slope road has; with 50 samples per wheelbase at 24.59 m/s
    that is above 460 Hz, where every response of the car has decayed. The
    sample RMS has a statistical error: over 400 s of class C at 24.59 m/s
    it is within about 3% of the Lyapunov value for the thesis's vehicles.
    """
    p, c = _plant(plant, controller, params)
    speed = float(speed)
    if not (math.isfinite(speed) and speed > 0):
        raise ParameterError(f"`speed` must be positive and finite (got {speed!r})")
    if not (math.isfinite(duration) and duration > discard >= 0):
        raise ParameterError(f"`duration` ({duration!r} s) must exceed `discard` ({discard!r} s)")
    if int(samples_per_wheelbase) < 2:
        raise ParameterError("`samples_per_wheelbase` must be at least 2")
    if p.wheelbase is None:
        raise ParameterError("the plant has no wheelbase (parameters `a`, `b`)")
    if len(p.road_states) != 4:
        raise ParameterError("a random road drives a plant with four road-height states (lf, lr, rf, rr)")
    m = int(samples_per_wheelbase)
    dx = p.wheelbase / m
    dt = dx / speed
    n = int(math.ceil(duration / dt)) + 1
    _, heights = random_road_profile(road_class, (n + m) * dx, dx, coherence, seed, start=-p.wheelbase,
                                     crossfall_cutoff=crossfall_cutoff)
    # WHEEL_ORDER: the front tyre at x = V t, the rear one at x = V t - (a + b), left then right track
    table = np.vstack([heights[0, m:m + n], heights[0, :n], heights[1, m:m + n], heights[1, :n]])
    t = dt * np.arange(n)
    names = tuple(p.output_names) if outputs is None else tuple(outputs)
    res = simulate(p, SampledRoad(t=t, heights_table=table), t[-1], dt=dt, method="linear", controller=c,
                   outputs=names, discretisation="foh")
    keep = res.t >= discard - 1e-9 * dt
    Y = np.array([res[name][keep] for name in names])
    cov = Y @ Y.T / Y.shape[1]
    return RandomRoadRMS(names, np.sqrt(np.diag(cov)), cov, road_class, roughness(road_class), speed,
                         float(coherence), "simulation",
                         {"duration_s": float(duration), "discard_s": float(discard), "dt_s": dt, "seed": seed,
                          "samples": int(Y.shape[1]), "crossfall_cutoff": float(crossfall_cutoff)})
