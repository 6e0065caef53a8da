"""The on/off dampers of section 6.1 with their law decided once per integration step, as a 1988 program would."""

from __future__ import annotations

from functools import lru_cache

import numpy as np
import sympy as sp

from ..errors import ParameterError
from ..parameters import ParameterSpec
from ..results import SimulationResult
from ..simulation.backends import NumpyModel
from ..symbolic.model import TIME, lambdified
from ..symbolic.semiactive import C_LOW
from ..symbolic.vehicle7dof import CORNERS, INPUTS, ROAD_HEIGHT_STATES, Vehicle7DOF
from .roadfit import road_case
from .vehicles import DT, semiactive_vehicle

__all__ = ["SWITCHED_VEHICLES", "SWITCH_DECISIONS", "held_switch_model", "onoff_simulation"]

#: The vehicles whose dampers switch on and off (section 6.1): 5 (baseline damping) and 7 (doubled).
SWITCHED_VEHICLES = (5, 7)
#: When the on/off law of eq 6.3 is decided: at every stage of RK4 (what the generated C does), or once
#: per integration step from the state at its start, held through its four stages (a program of 1988).
SWITCH_DECISIONS = ("stage", "step")


def _switch_parameter(corner):
    return ParameterSpec(f"on_{corner.label}", 1.0, "1", "nonnegative",
                         f"on/off damper {corner.label}: 1 switched on, 0 off (held over a step)")


@lru_cache(maxsize=None)
def held_switch_model() -> Vehicle7DOF:
    """The on/off vehicle with each damper's state a parameter: ``(on c + (1 - on) c_low) rate`` at each corner.

    With ``on`` set from eq 6.3 at each evaluation it is :func:`~modelgen.symbolic.semiactive.onoff_vehicle`;
    :func:`onoff_simulation` sets it once per step or at every stage. Not registered: it has no
    generated code, only the numpy backend.
    """
    switches = {c.label: _switch_parameter(c) for c in CORNERS}

    def damper(corner, rate, corner_rate):
        on = switches[corner.label].symbol
        return (on * corner.c + (1 - on) * C_LOW.symbol) * rate

    return Vehicle7DOF(damper=damper, extra_parameters=[C_LOW, *switches.values()], name="vehicle7dof_onoff_held")


@lru_cache(maxsize=None)
def _held_backend():
    """The numpy backend of :func:`held_switch_model`, eq 6.3's product ``rate * corner_rate`` per corner, and
    the model's right-hand side and outputs lambdified as the backend lambdifies them (the same functions of
    the same arguments; made here so that the backend's symbolic Jacobian, which RK4 does not use and which
    takes a second to derive, is never made)."""
    model = held_switch_model()
    power = [-model.outputs[f"defl_rate_{c.label}"] * model.outputs[f"zd_{c.label}"] for c in CORNERS]
    args = [TIME, list(model.states), list(model.inputs), list(model.road_inputs), list(model.parameters)]
    rhs, outputs = lambdified(args, list(model.rhs)), lambdified(args, list(model.outputs.values()))
    return (NumpyModel(model), sp.lambdify([list(model.states), list(model.parameters)], power, modules="numpy"),
            rhs, outputs)


def _recorded_outputs(be: NumpyModel, outputs, t, x, switched, on, p, road_inputs) -> dict:
    """The outputs at every recorded step, in one evaluation of the lambdified outputs over the whole record.

    ``x`` holds a state a row, ``switched`` the dampers' ``on`` parameters (at ``on`` in ``p``) of each
    row's decision, ``road_inputs`` a column a row; the inputs are zero. Each output is the elementwise
    numpy expression :meth:`NumpyModel.outputs` evaluates a point at a time (``outputs`` is that function, of
    :func:`_held_backend`), here on arrays.
    """
    n = t.size
    params = np.repeat(p[:, None], n, axis=1)
    params[on] = switched.T
    values = outputs(t, x.T, np.zeros((be.n_u, n)), road_inputs, params)
    return {name: np.broadcast_to(np.asarray(v, dtype=float), (n,)).copy() for name, v in zip(be.output_names, values)}


def onoff_simulation(number: int, road: str, *, decide: str = "step", dt: float = DT, t_end: float | None = None,
                     gains: str = "thesis", params=None) -> SimulationResult:
    """Vehicle 5 or 7 on the study's ``road`` by classical RK4 in numpy, the on/off law decided per ``decide``.

    ``"stage"`` decides eq 6.3 (``rate * corner_rate < 0``: on) at every RK4 stage, which is what
    :func:`modelgen.simulation.simulate` runs (the generated C evaluates the law inside the
    right-hand side); ``"step"`` decides it once per step from the state at the step's start and
    holds it through the step. :func:`modelgen.simulation.simulate` has no hook between steps, so
    this is a loop of its own on :func:`held_switch_model`'s numpy backend, the road heights set
    from the road at every stage as the simulators do; with ``"stage"`` it reproduces the compiled
    simulation (tested). The record holds every step, the recorded outputs evaluated with the
    decision the next step takes.

    Parameters
    ----------
    number : {5, 7}
    road : {'bump', 'step'}
        The study's road (:func:`~modelgen.thesis.roadfit.road_case`).
    decide : {'step', 'stage'}
    dt : float
        The step, s (the thesis's 2 ms by default).
    t_end : float, optional
        The road case's simulation length by default.
    gains, params
        As for :func:`~modelgen.thesis.vehicles.semiactive_vehicle` (vehicles 5 and 7 have no gains).

    Raises
    ------
    ParameterError
        For a vehicle other than 5 or 7, an unknown road or decision, or a step that is not positive.
    """
    if number not in SWITCHED_VEHICLES:
        raise ParameterError(f"`number` must be one of the on/off vehicles {SWITCHED_VEHICLES} (got {number!r})")
    if decide not in SWITCH_DECISIONS:
        raise ParameterError(f"unknown `decide` {decide!r}: use one of {', '.join(SWITCH_DECISIONS)}")
    if isinstance(dt, bool) or not isinstance(dt, (int, float)) or not dt > 0:
        raise ParameterError(f"`dt` must be a positive number of seconds (got {dt!r})")
    case = road_case(road)
    t_end = case.t_end if t_end is None else t_end
    v = semiactive_vehicle(number, gains, params)
    be, power, rhs, outputs = _held_backend()
    p = be.parameter_vector({n: v.params[n] for n in v.params})
    on = [be.parameter_names.index(f"on_{c.label}") for c in CORNERS]
    u = np.zeros(len(INPUTS))
    u_list = u.tolist()
    roads = np.arange(ROAD_HEIGHT_STATES.start, ROAD_HEIGHT_STATES.stop)
    n = int(np.ceil(t_end / dt - 1e-9))
    starts = np.arange(n) * dt
    ends = np.append(starts[1:], t_end)
    stage_t = np.stack([starts, (starts + ends) / 2, ends])               # the road at every stage, once
    heights = case.road.heights(stage_t)[:len(roads)]
    inputs = case.road.inputs(stage_t)[:len(roads)]

    def switch(x):
        p[on] = (np.asarray(power(x, p), dtype=float) < 0).astype(float)   # eq 6.3: on when it removes energy

    def g(t, x, s, k):
        x = x.copy()
        x[roads] = heights[:, s, k]
        if decide == "stage":
            switch(x)
        # NumpyModel.rhs's evaluation, on Python floats (the same IEEE operations and numpy's functions, faster)
        dx = np.array(rhs(float(t), x.tolist(), u_list, inputs[:, s, k].tolist(), p.tolist()), dtype=float)
        dx[roads] = 0.0
        return dx

    x = np.zeros(be.n_x)
    x[roads] = case.road.heights(0.0)[:len(roads)]
    switch(x)
    t_rec, x_rec, on_rec = [0.0], [x.copy()], [p[on].copy()]
    for k in range(n):
        t0, h = starts[k], ends[k] - starts[k]
        k1 = g(t0, x, 0, k)
        k2 = g(t0 + h / 2, x + h / 2 * k1, 1, k)
        k3 = g(t0 + h / 2, x + h / 2 * k2, 1, k)
        k4 = g(t0 + h, x + h * k3, 2, k)
        x = x + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
        x[roads] = heights[:, 2, k]
        switch(x)
        t_rec.append(ends[k])
        x_rec.append(x.copy())
        on_rec.append(p[on].copy())
    t_rec, x_rec = np.array(t_rec), np.array(x_rec)
    outs = _recorded_outputs(be, outputs, t_rec, x_rec, np.array(on_rec), on, p,
                             np.column_stack([case.road.inputs(0.0)[:len(roads)], inputs[:, 2, :]]))
    for name in be.input_names:
        outs[name] = np.zeros_like(t_rec)
    return SimulationResult(t=t_rec, states={name: x_rec[:, i] for i, name in enumerate(be.state_names)},
                            outputs=outs, info={"model": be.name, "dt": dt, "t_end": t_end, "decide": decide})
