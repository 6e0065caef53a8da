"""Linear simulation of a vehicle of the study on a road, in numpy: fixed-step fourth-order Runge-Kutta."""

from __future__ import annotations

import math
from functools import lru_cache

import numpy as np
import sympy as sp

from ..errors import ParameterError, SimulationError
from ..results import SimulationResult
from .roads import SampledRoad, SlantedBump, Step
from ..symbolic.vehicle7dof import REGULATOR_STATES, vehicle7dof

__all__ = ["simulate_linear", "check_simulation_grid", "output_matrices", "rk4_step_matrices", "stable_substeps"]

_N = 14


def check_simulation_grid(road, t_end: float, dt: float) -> int:
    """Validate the time grid for ``road`` and return the number of steps.

    Raises
    ------
    ParameterError
        If ``dt`` or ``t_end`` is not positive and finite, ``t_end`` is not a
        whole number of steps, the simulation ends before every tyre has
        passed the road feature, or a step ramp is shorter than one
        integration step (the integrator could not resolve it: use
        ``rise = 0`` for an ideal step, which the integrator sees as a jump).
    """
    for name, value in (("dt", dt), ("t_end", t_end)):
        if not (isinstance(value, (int, float)) and math.isfinite(value) and value > 0):
            raise ParameterError(f"simulation parameter `{name}` must be positive and finite (got {value!r})")
    n = int(round(t_end / dt))
    if abs(n * dt - t_end) > 1e-9 * t_end:
        raise ParameterError(f"simulation parameter `t_end` = {t_end} is not a whole number of steps dt = {dt}")
    if isinstance(road, (SlantedBump, Step)):
        feature = road.duration if isinstance(road, SlantedBump) else road.rise_time
        last = float(np.max(road.arrival)) + feature
        if t_end <= last:
            raise ParameterError(f"simulation parameter `t_end` = {t_end} s ends before the last tyre has "
                                 f"passed the road feature (at {last:.4f} s)")
        if isinstance(road, Step) and 0 < road.rise_time < dt:
            raise ParameterError(f"road parameter `rise` = {road.rise} m ({road.rise_time:.2e} s at "
                                 f"{road.speed} m/s) is shorter than the integration step dt = {dt} s: "
                                 "the step cannot be resolved")
    elif not isinstance(road, SampledRoad):
        raise ParameterError(f"`road` must be a SlantedBump, Step or SampledRoad (got {type(road).__name__})")
    return n


@lru_cache(maxsize=None)
def _output_gradients():
    model = vehicle7dof()
    names = list(model.outputs)
    exprs = sp.Matrix([model.outputs[k] for k in names])
    zero = {s: 0 for s in model.states + model.inputs + model.road_inputs}
    mats = [exprs.jacobian(list(v)).xreplace(zero) for v in (model.states, model.inputs)]
    return names, [model.labelled(f"H{i}", m, names, cols)
                   for i, (m, cols) in enumerate(zip(mats, (model.state_names, model.input_names)))]


def output_matrices(params=None):
    """``(names, Hx, Hu)``: the model's outputs linearised about rest, ``y = Hx x_tilde + Hu u``.

    The outputs of :class:`~modelgen.symbolic.vehicle7dof.Vehicle7DOF` use the exact
    kinematics; the linear study evaluates their first-order part, which is
    what the linear equations of motion are consistent with.
    """
    names, (Hx, Hu) = _output_gradients()
    return names, Hx.numeric(params), Hu.numeric(params)


def rk4_step_matrices(F, G, dt):
    """One classical RK4 step of ``z' = F z + G r(t)`` as ``z+ = Phi z + G0 r(t) + Gh r(t+dt/2) + G1 r(t+dt)``.

    For a linear system the four stages are linear in ``z`` and the input
    samples, so the step is exactly these four matrices (the result is
    identical to stepping RK4 stage by stage).
    """
    n, m = G.shape

    def f(z, r):
        return F @ z + G @ r

    def step(z, r0, rh, r1):
        k1 = f(z, r0)
        k2 = f(z + dt / 2 * k1, rh)
        k3 = f(z + dt / 2 * k2, rh)
        k4 = f(z + dt * k3, r1)
        return z + dt / 6 * (k1 + 2 * k2 + 2 * k3 + k4)

    I, Z, Zr, Ir = np.eye(n), np.zeros((n, m)), np.zeros((m, m)), np.eye(m)
    Phi = step(I, np.zeros((m, n)), np.zeros((m, n)), np.zeros((m, n)))
    return Phi, step(Z, Ir, Zr, Zr), step(Z, Zr, Ir, Zr), step(Z, Zr, Zr, Ir)


def stable_substeps(F, G, dt, limit: int = 64):
    """The smallest ``k`` for which RK4 with step ``dt / k`` is stable on ``z' = F z``, and its step matrices.

    The observer of vehicle 4 has poles near -2253 1/s: with 0.002 s the
    classical RK4 step has ``|lambda| h = 4.5``, outside its stability
    interval (-2.785, 0), and the simulation would blow up. The thesis's
    Kutta-Merson method controls its local error and shortens the step by
    itself; here the step is divided until the discrete map is stable (no
    division is needed for vehicles 1-3). Nothing is divided for an unstable
    ``F``: that is reported by the blow-up check.
    """
    stable = np.max(np.linalg.eigvals(F).real) < 0
    for k in range(1, limit + 1):
        mats = rk4_step_matrices(F, G, dt / k)
        if not stable or np.max(np.abs(np.linalg.eigvals(mats[0]))) < 1.0:
            return k, mats
    raise SimulationError(f"no stable RK4 step found down to dt / {limit} = {dt / limit:.2e} s")


def simulate_linear(vehicle, road, t_end: float, dt: float = 0.002, outputs: bool = True) -> SimulationResult:
    """Simulate ``vehicle`` (a :class:`~modelgen.thesis.vehicles.Vehicle`) from rest on ``road``.

    Parameters
    ----------
    vehicle : Vehicle
        Model and controller (vehicle 1-4).
    road : SlantedBump, Step or SampledRoad
        Road heights under the four tyres, evaluated as known functions of
        time at every Runge-Kutta stage (never integrated from their rates).
    t_end, dt : float
        Simulation length and integration step, in s. The thesis used a
        fourth-order Kutta-Merson method with 0.002 s (section 4.2); this is
        the classical fourth-order Runge-Kutta method with the same step,
        divided where it would be unstable (:func:`stable_substeps`).
    outputs : bool
        Also compute the model's outputs (forces, deflections, relative
        variables) and the actuator forces ``F_1 .. F_4``.

    Returns
    -------
    SimulationResult
        ``states``: the 18 tracking states (road heights as evaluated) and
        the controller states; ``outputs``: model outputs, the regulator
        states of eq 3.20 and the forces ``F_1..F_4``.

    Raises
    ------
    ParameterError
        For a bad grid or road (see :func:`check_simulation_grid`).
    SimulationError
        If the state becomes non-finite, naming the time and the state.
    """
    n = check_simulation_grid(road, t_end, dt)
    F, G = vehicle.closed_loop()
    sub, (Phi, G0, Gh, G1) = stable_substeps(F, G, dt)
    h = dt / sub
    n *= sub
    t = np.arange(n + 1) * h
    r = road.heights(t)
    rh = road.heights(t[:-1] + h / 2)
    forcing = G0 @ r[:, :-1] + Gh @ rh + G1 @ r[:, 1:]
    z = np.zeros((F.shape[0], n + 1))
    zk = z[:, 0]
    with np.errstate(over="ignore", invalid="ignore"):       # a blow-up is reported below, with its time
        for k in range(n):
            zk = Phi @ zk + forcing[:, k]
            z[:, k + 1] = zk
    if not np.all(np.isfinite(z)):
        k = int(np.argmax(~np.all(np.isfinite(z), axis=0)))
        bad = int(np.argmax(~np.isfinite(z[:, k])))
        raise SimulationError(f"vehicle {vehicle.number}: state {vehicle.state_names()[bad]!r} became "
                              f"non-finite at t = {t[k]:.4f} s")
    x_t = np.vstack([z[:_N], r])
    xc = z[_N:]
    names = vehicle.model.state_names
    states = {name: x_t[i] for i, name in enumerate(names)}
    states.update({name: xc[i] for i, name in enumerate(vehicle.controller.state_names)})
    out = {}
    if outputs:
        c = vehicle.controller
        u = -(c.Cc @ xc + c.Dc @ (c.M @ x_t))
        onames, Hx, Hu = output_matrices(vehicle.params)
        y = Hx @ x_t + Hu @ u
        out = {name: y[i] for i, name in enumerate(onames)}
        x_reg = vehicle.design.D @ x_t
        out.update({name: x_reg[i] for i, name in enumerate(map(str, REGULATOR_STATES))})
        out.update({name: u[i] for i, name in enumerate(vehicle.model.input_names)})
    info = {"method": "rk4", "step": h, "substeps": sub, "requested_step": dt, "t_end": t_end, "backend": "numpy-linear",
            "vehicle": vehicle.number, "gains": vehicle.gains}
    return SimulationResult(t, states, out, info)

