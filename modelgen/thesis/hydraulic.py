"""Chapter 5's hydraulic vehicle against its linearisation: vehicle 4 with servo-valve actuators, both on the implicit method."""

from __future__ import annotations

import numpy as np

from ..linear.actuators import first_order_actuator, with_actuator
from ..linear.controllers import LinearController
from ..simulation.simulate import simulate
from ..symbolic.hydraulics import HYDRAULICS, hydraulic_vehicle, linear_coefficients
from ..symbolic.vehicle7dof import CORNERS, N_TRACKING_STATES
from ..validation import check_shape
from .roadfit import road_case
from .sweeps import ride_measures
from .vehicles import vehicle

__all__ = ["MODEL_NAME", "simulate_hydraulic", "widen", "linearised_loop_controller", "compare_with_linearisation"]

#: The registered name of the hydraulic vehicle in :data:`modelgen.symbolic.registry.MODELS`.
MODEL_NAME = "vehicle7dof_hydraulic"


def widen(controller: LinearController, n_x: int) -> LinearController:
    """``controller``, measuring ``y = M x_tilde`` on the 18 tracking states, as one on all ``n_x`` model states."""
    c = controller
    check_shape("controller.M", c.M, (None, N_TRACKING_STATES))
    M = np.zeros((c.n_measurements, n_x))
    M[:, :N_TRACKING_STATES] = c.M
    return LinearController(M=M, Dc=c.Dc, Ac=c.Ac, Bc=c.Bc, Cc=c.Cc, state_names=c.state_names)


def simulate_hydraulic(road, t_end: float, controller: LinearController | None = None, params=None, *,
                       rtol: float = 1e-6, dt: float | None = None, method: str = "radau", backend: str = "c"):
    """The vehicle with four servo-valve actuators from rest (every chamber at ``(p_s + p_0)/2``), on the implicit method.

    ``controller`` measures the 18 tracking states (a vehicle of the study's);
    ``params`` is a ParameterSet of the hydraulic vehicle's catalogue
    (Appendix A and :data:`~modelgen.symbolic.hydraulics.HYDRAULICS`), its
    defaults when omitted. The result also carries the applied forces as
    ``F_1 .. F_4`` (the pistons' ``A_p (p_1 - p_2)``), so
    :mod:`modelgen.thesis.metrics` reads it like any vehicle's.

    Raises
    ------
    ParameterError
        Also for a parameter set with no valid operating point (``|p_L0| >= p_s - p_0``).
    """
    model = hydraulic_vehicle()
    params = model._checked(params)
    n_x = len(model.states)
    c = None if controller is None else (controller if controller.M.shape[1] == n_x else widen(controller, n_x))
    res = simulate(MODEL_NAME if backend == "c" else model, road, t_end, dt=dt, method=method, controller=c,
                   params=params, x0=model.rest_state(params), backend=backend, rtol=rtol)
    for corner in CORNERS:
        res.outputs[str(corner.force)] = res.outputs[f"F_out_{corner.label}"]
    return res


def linearised_loop_controller(controller: LinearController, params=None) -> LinearController:
    """``controller`` with the first-order actuators that linearise the servo-valves (eq 5.26 with eq 5.22's ``tau_h``).

    ``params`` holds the hydraulic parameters (defaults of :data:`~modelgen.symbolic.hydraulics.HYDRAULICS`).
    """
    hp = None
    if params is not None:
        hp = HYDRAULICS.defaults().replace(**{n: params[n] for n in HYDRAULICS})
    return with_actuator(controller, first_order_actuator(linear_coefficients(hp)["tau_h"]))


def _cost(res) -> dict:
    s = res.stats
    return {"seconds": s.seconds, "nfev": s.nfev, "njev": s.njev, "nlu": res.info.get("nlu", 0)}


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
    ``reference=True`` the same Radau run on the numpy backend (the model's
    lambdified sympy form: a reference independent of the generated C).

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
    case = road_case(road) if height is None else road_case(road, height=height)
    v4 = vehicle(4, gains)
    n = int(round(case.t_end / dt))
    grid = np.linspace(0.0, n * dt, n + 1)
    hyd = simulate_hydraulic(case.road, grid[-1], v4.controller, rtol=rtol, dt=dt)
    lin_ctrl = linearised_loop_controller(v4.controller)
    lin = simulate("vehicle7dof", case.road, grid[-1], dt=dt, method="radau", controller=lin_ctrl,
                   params=v4.params, rtol=rtol)
    rk4 = simulate("vehicle7dof", case.road, grid[-1], dt=dt, controller=lin_ctrl, params=v4.params)
    rk4_seconds = rk4.stats.seconds
    measures = {"nonlinear": ride_measures(hyd, case.road, v4.params),
                "linearised": ride_measures(lin, case.road, v4.params),
                "linearised_rk4": ride_measures(rk4, case.road, v4.params)}
    cost = {"nonlinear": {**_cost(hyd), "jacobian_rhs_evals": hyd.info["jacobian_rhs_evals"]},
            "linearised": _cost(lin),
            "linearised_rk4": {"seconds": rk4_seconds, "nfev": rk4.stats.nfev}}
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
        ref = simulate_hydraulic(case.road, grid[-1], v4.controller, rtol=rtol, dt=dt, backend="numpy")
        cost["reference"] = _cost(ref)
        out["reference_trajectory"] = {
            name: float(np.max(np.abs(np.asarray(ref[name]) - np.asarray(hyd[name]))) / np.max(np.abs(hyd[name])))
            for name in ("z", "theta", "phi", "F_out_a")}
    return out
