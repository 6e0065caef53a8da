"""The ``"linear"`` method: a model's linearisation (or any linear plant) in closed loop, stepped as exact discrete maps."""

from __future__ import annotations

import time

import numpy as np

from ..errors import ParameterError, SimulationError
from ..linear.system import LinearSystem, closed_loop, linear_plant
from ..parameters import ParameterSet
from .backends import Backend
from .methods import Method, integer_option
from .problem import MAX_STEPS

__all__ = ["Linear", "LinearModel", "rk4_step_matrices", "foh_step_matrices", "stable_substeps"]

_DISCRETISATIONS = ("rk4", "foh")


def _discretisation(name, value):
    if value not in _DISCRETISATIONS:
        raise ParameterError(f"unknown `{name}` {value!r} (known: {', '.join(_DISCRETISATIONS)})")
    return value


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


def foh_step_matrices(F, G, dt):
    """The exact step of ``z' = F z + G r`` for ``r`` linear over the step: ``z+ = Phi z + Ga r(t) + Gb r(t+dt)``."""
    import scipy.linalg as sla

    n, m = G.shape
    M = np.zeros((n + 2 * m, n + 2 * m))
    M[:n, :n] = F * dt
    M[:n, n:n + m] = G * dt
    M[n:n + m, n + m:] = np.eye(m)
    E = sla.expm(M)
    Phi, G1, G2 = E[:n, :n], E[:n, n:n + m], E[:n, n + m:]
    return Phi, G1 - G2, G2


class LinearModel(Backend):
    """A :class:`~modelgen.linear.system.LinearSystem` plant as a model :func:`~modelgen.simulation.simulate` runs.

    Its control inputs are the plant's, its disturbance inputs the rest; a
    road drives the plant's road-height states. It has no parameters.
    """

    backend = "numpy"

    def __init__(self, plant: LinearSystem):
        if not isinstance(plant, LinearSystem):
            raise ParameterError(f"`plant` must be a LinearSystem (got {type(plant).__name__})")
        road = list(plant.road_states)
        meta = {"name": plant.name or "linear", "states": plant.state_names, "inputs": plant.control_inputs,
                "road_inputs": plant.disturbance_inputs,
                "road_states": road if road else [-1] * len(plant.disturbance_inputs),
                "parameters": [], "defaults": [], "outputs": list(plant.output_names)}
        super().__init__(meta)
        self.plant = plant


class Linear(Method):
    """The model's linearisation about its operating point, closed with the controller, as a discrete map per step.

    The plant is :func:`~modelgen.linear.system.linear_plant` at the run's
    parameters (or the :class:`~modelgen.linear.system.LinearSystem` given as
    the model), the loop :func:`~modelgen.linear.system.closed_loop`, road
    heights known inputs at every step and half step. Options:

    ``discretisation``
        ``"rk4"`` (default): classical RK4, whose step on a linear system is
        exactly four matrices; ``dt`` is divided until the map is stable
        (:func:`stable_substeps`; vehicle 4's observer needs it at 2 ms), and
        every substep is recorded. ``"foh"``: the exact step for a
        disturbance linear over each step (a sampled road with samples at the
        steps).
    ``max_substeps``
        The most divisions of ``dt`` tried (64).
    ``max_steps``
        Refused before the run if the steps are more.

    Outputs: the model's (linearised), and also any state derivative
    (``"zdd"``), as :func:`~modelgen.linear.system.closed_loop` names them.
    """

    name = "linear"
    backends = ("numpy",)
    default_backend = "numpy"
    dt_meaning = "the step, s (divided where RK4 would be unstable)"
    options = {"discretisation": ("rk4", _discretisation), "max_substeps": (64, integer_option),
               "max_steps": (MAX_STEPS, integer_option)}

    def runs_in_python(self, backend) -> bool:
        return True

    def output_known(self, model, name) -> bool:
        """States and control inputs, and state derivatives (``"zdd"``), are outputs of the linear loop too."""
        return (name in model.state_names or name in model.input_names
                or (name.endswith("d") and name[:-1] in model.state_names))

    def plant(self, problem) -> LinearSystem:
        b = problem.model
        if isinstance(b, LinearModel):
            return b.plant
        if not hasattr(b, "model"):
            raise ParameterError("method 'linear' needs the model's sympy form: the numpy backend")
        params = ParameterSet(b.catalogue, dict(zip(b.parameter_names, problem.p)))
        if getattr(b.model, "_equilibrium", None):      # a point the model names: zero or not at these parameters
            offsets = {k: v for k, v in b.model.operating_values(params).items() if v != 0}
            if offsets:
                shown = ", ".join(f"{k} = {v:.6g}" for k, v in offsets.items())
                raise ParameterError(
                    f"method 'linear' integrates the deviations from {b.name!r}'s operating point ({shown}), which "
                    f"is not zero: its states, inputs and outputs would be deviations under the absolute names, its "
                    f"initial state and controller read as deviations, and the other methods (which apply no input "
                    f"without a controller) would not agree. Use a nonlinear method ('rk4'), or write the model in "
                    f"deviations from that point (its equilibrium zero, as the thesis's vehicle is)")
        return linear_plant(b.model, params)

    def run(self, problem, stop=None):
        b, o = problem.model, problem.options
        plant = self.plant(problem)
        controls = tuple(plant.control_inputs)
        loop = closed_loop(plant, problem.controller, outputs=tuple(problem.out_names) + controls)
        road_idx = [i for i in b.road_states if i >= 0]
        heights = bool(road_idx)
        form = loop.height_input_form() if heights else loop
        F, G, C, D = form.A, form.B, form.C, form.D
        signal = problem.heights if heights else problem.inputs
        dt, n = problem.dt, problem.n_steps
        last = problem.t_end - (n - 1) * dt            # the last interval, shortened to end on t_end
        if o["discretisation"] == "rk4":
            sub, mats = stable_substeps(F, G, dt, o["max_substeps"])
            if abs(last - dt) > 1e-12 * dt:
                sub = max(sub, stable_substeps(F, G, last, o["max_substeps"])[0])
                mats = rk4_step_matrices(F, G, dt / sub)
        else:
            sub, mats = 1, foh_step_matrices(F, G, dt)
        if sub * n > o["max_steps"]:
            raise ParameterError(f"{sub * n} steps (dt divided by {sub}) is more than `max_steps` = {o['max_steps']}")
        h = dt / sub
        full = n if abs(last - dt) <= 1e-12 * dt else n - 1
        t = np.arange(full * sub + 1) * h
        segments = [(mats, full * sub)]
        if full < n:
            h_last = last / sub
            t = np.concatenate([t, t[-1] + h_last * np.arange(1, sub + 1)])
            tail = rk4_step_matrices(F, G, h_last) if o["discretisation"] == "rk4" else foh_step_matrices(F, G, h_last)
            segments.append((tail, sub))
        start = time.perf_counter()
        m = G.shape[1]
        r = np.asarray(signal(t), dtype=float).reshape(m, t.size)
        if o["discretisation"] == "rk4":
            rh = np.asarray(signal(t[:-1] + np.diff(t) / 2), dtype=float).reshape(m, t.size - 1)
        z = np.zeros((F.shape[0], t.size))
        z[:, 0] = np.delete(problem.y0, road_idx) if heights else problem.y0
        zk = z[:, 0]
        k = 0
        with np.errstate(over="ignore", invalid="ignore"):       # a blow-up is reported below, with its time
            for step, count in segments:
                Phi = step[0]
                if o["discretisation"] == "rk4":
                    _, G0, Gh, G1 = step
                    forcing = G0 @ r[:, k:k + count] + Gh @ rh[:, k:k + count] + G1 @ r[:, k + 1:k + count + 1]
                else:
                    _, Ga, Gb = step
                    forcing = Ga @ r[:, k:k + count] + Gb @ r[:, k + 1:k + count + 1]
                for j in range(count):
                    zk = Phi @ zk + forcing[:, j]
                    z[:, k + j + 1] = zk
                k += count
        seconds = time.perf_counter() - start
        if not np.all(np.isfinite(z)):
            k = int(np.argmax(~np.all(np.isfinite(z), axis=0)))
            bad = int(np.argmax(~np.isfinite(z[:, k])))
            raise SimulationError(f"{b.name}: state {form.state_names[bad]!r} became non-finite at "
                                  f"t = {t[k]:.4f} s")
        y = C @ z + D @ r
        Y = _with_heights(z, r, road_idx) if heights else z
        n_out = len(problem.out_names)
        return b.result(problem, t, Y.T, y[n_out:].T, y[:n_out].T, steps=k, nfev=k,
                        seconds=seconds, substeps=sub, requested_step=dt, step=h,
                        discretisation=o["discretisation"])


def _with_heights(z, r, road_idx):
    """The full state rows: the stepped states with the road heights put back at their indices."""
    n = z.shape[0] + len(road_idx)
    Y = np.empty((n, z.shape[1]))
    mask = np.ones(n, dtype=bool)
    mask[road_idx] = False
    Y[mask] = z
    Y[road_idx] = r[:len(road_idx)]
    return Y
