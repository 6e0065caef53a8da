"""The vehicle with four nonlinear servo-valve actuators, simulated from its generated C with an implicit integrator, and compared with its first-order linearisation.

The model is :class:`~modelgen.symbolic.hydraulics.HydraulicVehicle` (force feedback
with flow compensation, the default): 26 states (the 18 tracking states and
eight chamber pressures), registered for code generation as
``vehicle7dof_hydraulic``. Its right-hand side and analytic state Jacobian
come from the generated C (:meth:`~modelgen.simulation.simulate.CompiledModel.rhs`,
:meth:`~modelgen.simulation.simulate.CompiledModel.jacobian`, one C call each; the
closed loop with the controller is the generated ``system_rhs``, with the
road heights evaluated from the road, never integrated). scipy's Radau
(implicit, L-stable, order 5) or BDF integrates it; the Newton matrix is the
closed-loop Jacobian assembled from ``df/dx`` (generated, exact) and
``df/du`` (forward differences in the four inputs: the only derivative the
generated code does not give, and one that only affects Newton's
convergence, not the solution). The run is split where a tyre meets or
leaves the road feature, as in the reference
:func:`~modelgen.symbolic.hydraulics.simulate_hydraulic_vehicle`.

Where the stiffness is
----------------------
With the default flow compensation the load-pressure equation is exactly
``F_out' = (F_des - F_out)/tau_h`` and the mean pressure is neutral, so the
hydraulics themselves are not stiff in this configuration (the Jacobian of
the uncontrolled model along the bump run has no eigenvalue faster than
about -140 1/s). Without the compensation (``compensation="none"``) the
piston flow is a hydraulic spring ``k_3 A_p^2`` = 1.2e7 N/m and a damper
``A_p^2/k_2`` = 3.7e5 N s/m against the wheel masses: stiff. In the closed
loop the fastest dynamics are vehicle 4's observer poles near -2253 1/s,
linear and the same as in the linear study. :func:`compare_with_linearisation`
measures both integrators.
"""

from __future__ import annotations

import math
import time

import numpy as np

from ..linear.controllers import LinearController
from ..errors import ParameterError, SimulationError
from ..symbolic.model import check_shape
from ..results import SimulationResult

__all__ = [
    "MODEL_NAME",
    "METHODS",
    "simulate_compiled_implicit",
    "simulate_hydraulic",
    "linearised_loop_controller",
    "compare_with_linearisation",
]

#: The registered name of the hydraulic vehicle in :data:`modelgen.symbolic.registry.MODELS`.
MODEL_NAME = "vehicle7dof_hydraulic"
#: The implicit methods of scipy's ``solve_ivp`` accepted here.
METHODS = ("Radau", "BDF")

_N_VEHICLE = 14
_N_TRACKING = 18


def _breaks(road, t_end):
    """Times where a tyre meets or leaves the road feature (kinks of the forcing), within ``(0, t_end)``."""
    out = [0.0]
    if hasattr(road, "arrival"):
        feature = getattr(road, "duration", None) or getattr(road, "rise_time", 0.0)
        for a in np.sort(np.concatenate([road.arrival, np.asarray(road.arrival) + feature])):
            if out[-1] < a < t_end:
                out.append(float(a))
    out.append(float(t_end))
    return out


def _widen(controller, n_x):
    """The controller measuring ``y = M x`` on the tracking states, as one on all ``n_x`` model states."""
    c = controller
    check_shape("controller.M", c.M, (None, _N_TRACKING))
    M = np.zeros((c.n_measurements, n_x))
    M[:, :_N_TRACKING] = c.M
    return LinearController(M=M, Dc=c.Dc, Ac=c.Ac, Bc=c.Bc, Cc=c.Cc, state_names=c.state_names)


def simulate_compiled_implicit(model, road, t_end: float, controller: LinearController | None = None,
                               params=None, *, x0=None, method: str = "Radau", rtol: float = 1e-6,
                               atol=None, t_eval=None) -> SimulationResult:
    """Integrate a compiled model in closed loop with scipy's implicit ``method``, using the generated Jacobian.

    Parameters
    ----------
    model : CompiledModel or str
        A compiled model whose first 18 states are the vehicle's tracking
        states (``vehicle7dof``, ``vehicle7dof_hydraulic``).
    road : SlantedBump, Step or SampledRoad
    t_end : float
    controller : LinearController, optional
        Measuring ``y = M x_tilde`` on the 18 tracking states (or all states).
    params : optional
        As for :func:`modelgen.simulation.simulate.simulate`.
    x0 : array, optional
        Initial model state (zeros).
    method : {'Radau', 'BDF'}
    rtol : float
    atol : float or array, optional
        Per state of ``(x, xc)``; ``rtol`` times a typical size by default
        (1 cm, 1 mm, 1 mm/s ... and ``1e5 Pa`` for anything else larger).
    t_eval : array, optional
        Output times (increasing, within ``[0, t_end]``); the solver's steps otherwise.

    Returns
    -------
    SimulationResult
        States by name (road heights as evaluated), the model's outputs and
        inputs evaluated by the generated C at every output time, and
        ``info`` with the solver's counts (``nfev`` closed-loop evaluations,
        ``njev`` Jacobians, each costing one C Jacobian and 4 extra C right-hand sides,
        ``nlu``) and the wall time.

    Raises
    ------
    ParameterError, ShapeError
        For bad input.
    SimulationError
        If the solver fails, naming the time reached.
    """
    from scipy.integrate import solve_ivp

    from .simulate import CompiledModel, load

    cm = load(model, verbose=False) if isinstance(model, str) else model
    if not isinstance(cm, CompiledModel):
        raise ParameterError("`model` must be a CompiledModel or the name of a registered model")
    if method not in METHODS:
        raise ParameterError(f"unknown implicit `method` {method!r}: use one of {', '.join(METHODS)}")
    if not (isinstance(t_end, (int, float)) and math.isfinite(t_end) and t_end > 0):
        raise ParameterError(f"`t_end` must be positive and finite (got {t_end!r})")
    if not (isinstance(rtol, (int, float)) and 0 < rtol < 1):
        raise ParameterError(f"`rtol` must be in (0, 1) (got {rtol!r})")
    if controller is None:
        controller = LinearController(M=np.zeros((0, cm.n_x)), Dc=np.zeros((cm.n_u, 0)))
    if not isinstance(controller, LinearController):
        raise ParameterError("`controller` must be a LinearController")
    c = controller if controller.M.shape[1] == cm.n_x else _widen(controller, cm.n_x)
    p = cm.parameter_vector(params)
    g, y0 = cm.closed_loop(road, controller=c, params=p)
    n_x, nc = cm.n_x, c.n_states
    if x0 is not None:
        y0[:n_x] = check_shape("x0", x0, (n_x,))
    road_idx = list(cm.road_states)
    M, Dc, Cc = c.M.copy(), c.Dc, c.Cc
    M[:, road_idx] = 0.0            # road heights are inputs here, not states: no derivative through them

    def state_at(t, y):
        x = np.array(y[:n_x], dtype=float)
        x[road_idx] = road.heights(t)
        xc = y[n_x:]
        return x, xc, -(Cc @ xc + Dc @ (c.M @ x))

    counts = {"jac_rhs": 0}

    def jacobian(t, y):
        x, xc, u = state_at(t, y)
        w = road.rates(t)
        Jx = np.nan_to_num(cm.jacobian(t, x, u, w, p), nan=0.0, posinf=1e30, neginf=-1e30)
        f0 = cm.rhs(t, x, u, w, p)
        Ju = np.empty((n_x, cm.n_u))
        for k in range(cm.n_u):
            h = 1e-7 * max(1.0, abs(u[k]))
            du = u.copy()
            du[k] += h
            Ju[:, k] = (cm.rhs(t, x, du, w, p) - f0) / h
        counts["jac_rhs"] += cm.n_u + 1
        J = np.block([[Jx - Ju @ Dc @ M, -Ju @ Cc], [c.Bc @ M, c.Ac]])
        J[road_idx, :] = 0.0
        J[:, road_idx] = 0.0
        return J

    if atol is None:
        scale = np.ones(n_x + nc)
        scale[:n_x] = [1e-2 if s in ("phi", "theta", "phid", "thd") else 1e-3 for s in cm.state_names]
        big = np.abs(y0) > 1e3                          # pressures: a fraction of their size
        scale[big] = np.abs(y0[big])
        atol = rtol * scale
    breaks = _breaks(road, float(t_end))
    grid = None
    if t_eval is not None:
        grid = np.asarray(t_eval, dtype=float)
        if grid.ndim != 1 or grid.size == 0 or grid[0] < 0 or grid[-1] > t_end or np.any(np.diff(grid) <= 0):
            raise ParameterError("`t_eval` must be a non-empty increasing 1-D array within [0, t_end]")
    start = time.perf_counter()
    ts, ys, nfev, njev, nlu = [], [], 0, 0, 0
    y = y0
    for k, (t0, t1) in enumerate(zip(breaks[:-1], breaks[1:])):
        last = k == len(breaks) - 2
        seg_eval = None
        if grid is not None:
            sel = (grid >= t0) & ((grid <= t1) if last else (grid < t1))
            seg_eval = grid[sel]
        sol = solve_ivp(g, (t0, t1), y, method=method, jac=jacobian, rtol=rtol, atol=atol,
                        dense_output=grid is not None)
        if sol.status != 0 or not np.all(np.isfinite(sol.y)):
            raise SimulationError(f"{cm.name}: {method} failed at t = {sol.t[-1] if sol.t.size else t0:.6g} s: "
                                  f"{sol.message}")
        nfev, njev, nlu = nfev + sol.nfev, njev + sol.njev, nlu + sol.nlu
        if grid is None:
            keep = slice(None) if k == 0 else slice(1, None)
            ts.append(sol.t[keep])
            ys.append(sol.y[:, keep])
        elif seg_eval.size:
            ts.append(seg_eval)
            ys.append(sol.sol(seg_eval))
        y = sol.y[:, -1]
    elapsed = time.perf_counter() - start
    t = np.concatenate(ts)
    Y = np.hstack(ys)
    names = cm.state_names + c.state_names
    states = {name: Y[i].copy() for i, name in enumerate(names)}
    heights = road.heights(t)
    for j, i in enumerate(road_idx):
        states[cm.state_names[i]] = heights[j]
    outputs = {name: np.empty(t.size) for name in cm.output_names + cm.input_names}
    for k, tk in enumerate(t):
        x, xc, u = state_at(tk, Y[:, k])
        for name, value in cm.outputs(tk, x, u, road.rates(tk), p).items():
            outputs[name][k] = value
        for i, name in enumerate(cm.input_names):
            outputs[name][k] = u[i]
    info = {"method": method, "backend": "c+scipy", "model": cm.name, "rtol": rtol, "nfev": nfev, "njev": njev,
            "nlu": nlu, "jacobian_rhs_evals": counts["jac_rhs"], "segments": len(breaks) - 1,
            "seconds": elapsed}
    return SimulationResult(t, states, outputs, info)


def simulate_hydraulic(road, t_end: float, controller: LinearController | None = None, params=None, *,
                       method: str = "Radau", rtol: float = 1e-6, t_eval=None) -> SimulationResult:
    """The vehicle with four servo-valve actuators from rest (every chamber at ``(p_s + p_0)/2``), compiled, implicit.

    ``params``: a ParameterSet of the hydraulic vehicle's catalogue (Appendix
    A and :data:`~modelgen.symbolic.hydraulics.HYDRAULICS`), its defaults when omitted.
    The result also carries the applied forces as ``F_1 .. F_4`` (the
    pistons' ``A_p (p_1 - p_2)``), so :mod:`modelgen.thesis.metrics` reads it like
    any vehicle's. See :func:`simulate_compiled_implicit`.

    Raises
    ------
    ParameterError
        Also for a parameter set with no valid operating point (``|p_L0| >= p_s - p_0``).
    """
    from ..symbolic.hydraulics import hydraulic_vehicle
    from ..symbolic.vehicle7dof import CORNERS

    model = hydraulic_vehicle()
    params = model._checked(params)
    res = simulate_compiled_implicit(MODEL_NAME, road, t_end, controller, params, x0=model.rest_state(params),
                                     method=method, rtol=rtol, t_eval=t_eval)
    for corner in CORNERS:
        res.outputs[str(corner.force)] = res.outputs[f"F_out_{corner.label}"]
    return res


def linearised_loop_controller(controller: LinearController, params=None) -> LinearController:
    """``controller`` with the first-order actuators that linearise the servo-valves (eq 5.26 with eq 5.22's ``tau_h``).

    ``params`` holds the hydraulic parameters (defaults of :data:`~modelgen.symbolic.hydraulics.HYDRAULICS`).
    """
    from ..linear.actuators import first_order_actuator
    from ..symbolic.hydraulics import HYDRAULICS, linear_coefficients
    from ..thesis.sweeps import actuated_controller

    hp = None
    if params is not None:
        hp = HYDRAULICS.defaults().replace(**{n: params[n] for n in HYDRAULICS})
    return actuated_controller(controller, first_order_actuator(linear_coefficients(hp)["tau_h"]))


def _relative(a, b):
    return float((a - b) / b) if b else float("nan")


def compare_with_linearisation(road: str = "bump", gains: str = "thesis", *, rtol: float = 1e-6,
                               dt: float = 0.001, reference: bool = False, height: float | None = None) -> dict:
    """Vehicle 4 with servo-valve actuators against vehicle 4 with their first-order linearisation, on ``road``.

    Both are the compiled models with the same implicit integrator
    (Radau, ``rtol``) on the same output grid (``dt``): the nonlinear
    ``vehicle7dof_hydraulic`` and the ``vehicle7dof`` with the first-order
    actuator of the same ``tau_h`` folded into the controller, so the
    difference is the hydraulics alone. Also run: the linearisation on the
    sweep's path (compiled fixed-step RK4 at ``dt``), and with
    ``reference=True`` the hydraulics engineer's reference
    (:func:`~modelgen.symbolic.hydraulics.simulate_hydraulic_vehicle`, lambdified sympy).

    Parameters
    ----------
    road : {'bump', 'step'}
    gains : {'thesis', 'computed'}
    height : float, optional
        Override the road feature's height (m), e.g. to see where the valve's
        nonlinearity starts to show.

    Returns
    -------
    dict
        ``measures`` (nonlinear, linearised, linearised_rk4, reference: each
        the quantities of :func:`modelgen.thesis.sweeps.ride_measures`),
        ``relative`` (nonlinear / linearised - 1 per quantity),
        ``trajectory`` (largest difference of z, theta, phi and F_1 over its
        largest value), ``pressures`` (range reached, Pa), ``cost`` (wall
        times and solver counts), ``tau_h``.
    """
    from ..symbolic.hydraulics import hydraulic_vehicle, linear_coefficients, simulate_hydraulic_vehicle
    from ..thesis.roadfit import road_case
    from .simulate import simulate
    from ..thesis.sweeps import ride_measures
    from ..thesis.vehicles import vehicle

    case = road_case(road) if height is None else road_case(road, height=height)
    v4 = vehicle(4, gains)
    n = int(round(case.t_end / dt))
    grid = np.linspace(0.0, n * dt, n + 1)
    hyd = simulate_hydraulic(case.road, grid[-1], v4.controller, rtol=rtol, t_eval=grid)
    lin_ctrl = linearised_loop_controller(v4.controller)
    lin = simulate_compiled_implicit("vehicle7dof", case.road, grid[-1], lin_ctrl, v4.params, rtol=rtol, t_eval=grid)
    t0 = time.perf_counter()
    rk4 = simulate("vehicle7dof", case.road, grid[-1], dt, controller=lin_ctrl, params=v4.params)
    rk4_seconds = time.perf_counter() - t0
    measures = {"nonlinear": ride_measures(hyd, case.road, v4.params),
                "linearised": ride_measures(lin, case.road, v4.params),
                "linearised_rk4": ride_measures(rk4, case.road, v4.params)}
    cost = {"nonlinear": {k: hyd.info[k] for k in ("seconds", "nfev", "njev", "nlu", "jacobian_rhs_evals")},
            "linearised": {k: lin.info[k] for k in ("seconds", "nfev", "njev", "nlu")},
            "linearised_rk4": {"seconds": rk4_seconds, "rhs_evals": rk4.info["rhs_evals"]}}
    trajectory = {}
    for name, lname in (("z", "z"), ("theta", "theta"), ("phi", "phi"), ("F_1", "F_1")):
        ref = np.asarray(lin[lname])
        trajectory[name] = float(np.max(np.abs(np.asarray(hyd[name]) - ref)) / np.max(np.abs(ref)))
    pressures = np.array([hyd[str(s)] for s in hydraulic_vehicle().pressure_states])
    out = {"road": road, "height": case.road.height, "gains": gains, "tau_h": linear_coefficients()["tau_h"],
           "rtol": rtol, "dt": dt, "measures": measures,
           "relative": {q: _relative(measures["nonlinear"][q], measures["linearised"][q])
                        for q in measures["nonlinear"]},
           "relative_rk4": {q: _relative(measures["linearised_rk4"][q], measures["linearised"][q])
                            for q in measures["linearised"]},
           "trajectory": trajectory,
           "pressures": {"min": float(pressures.min()), "max": float(pressures.max())},
           "valve_opening_max": float(max(np.max(np.abs(hyd[f"x_v_{c}"])) for c in "abcd")),
           "cost": cost}
    if reference:
        t0 = time.perf_counter()
        ref = simulate_hydraulic_vehicle(hydraulic_vehicle(), case.road, grid[-1], v4.controller, rtol=rtol,
                                         t_eval=grid)
        cost["reference"] = {"seconds": time.perf_counter() - t0, "nfev": ref.info["nfev"], "njev": ref.info["njev"]}
        out["reference_trajectory"] = {
            name: float(np.max(np.abs(np.asarray(ref[name]) - np.asarray(hyd[name]))) / np.max(np.abs(hyd[name])))
            for name in ("z", "theta", "phi", "F_out_a")}
    return out
