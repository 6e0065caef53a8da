"""Suspension design on the thesis's vehicles: J1-J4 and the peak force with exact gradients, optimised and swept."""

from __future__ import annotations

import numpy as np

from ..errors import ParameterError
from ..parameters import APPENDIX_A, ParameterSet
from ..simulation.objectives import Metric, Peak, QuadraticIntegral, parse_objective
from ..simulation.optimise import check_bounds, optimise
from ..simulation.sensitivities import base_model
from ..simulation.simulate import simulate_batch
from ..symbolic.vehicle7dof import CORNERS
from .names import DESIGN_VEHICLES
from .metrics import PRINT_INTERVAL, improvement, printed_times
from .roadfit import road_case
from .vehicles import SEMIACTIVE_DT, semiactive_vehicle, vehicle

__all__ = ["DESIGN_VEHICLES", "DESIGN_DT", "PASSIVE_OVER", "thesis_metrics", "design_vehicle", "optimise_vehicle",
           "grid_search", "passive_design"]

#: The step of the design runs, s: the chapter-6 step (RK4 on the compiled nonlinear model; vehicle 4's
#: observer needs less than 1.2 ms).
DESIGN_DT = SEMIACTIVE_DT


def thesis_metrics() -> dict:
    """``J1 .. J4`` (eq 3.25's groups, J4 by the study's "physical" reading) and ``peak_force`` as metrics.

    The integrands are those of :func:`modelgen.thesis.metrics.cost_integrands`
    written as quadratic forms in the 7-DOF model's outputs and states, with
    the cost weights ``q_1 .. q_6`` as parameters; the peak is read at the
    printed times (:data:`~modelgen.thesis.metrics.PRINT_INTERVAL`) as the
    tables' are, its gradient the subgradient at the active sample.
    """
    labels = [c.label for c in CORNERS]
    return {
        "J1": QuadraticIntegral("J1", [("q_1", s) for s in ("phi'", "theta'", "z'")]),
        "J2": QuadraticIntegral("J2", [("q_2", s) for s in ("phid", "thd", "zd")]),
        "J3": QuadraticIntegral("J3", [("q_3", f"z{c.index}'") for c in CORNERS]),
        "J4": QuadraticIntegral("J4", [("q_4", f"F_spring_{c}") for c in labels]
                                + [("q_5", f"F_damp_{c}") for c in labels]
                                + [("q_6", f"F_act_{c}") for c in labels]),
        "peak_force": Peak("peak_force", [f"F_{c}" for c in labels],
                           sample=lambda t: printed_times(t, PRINT_INTERVAL)),
    }


def design_vehicle(number: int, params: ParameterSet | None = None, gains: str = "computed"):
    """``(model name, controller, params)`` of vehicle ``number`` (:data:`DESIGN_VEHICLES`) for a design run.

    Raises
    ------
    ParameterError
        For a vehicle that is not one of :data:`DESIGN_VEHICLES` (the on/off and active dampers switch:
        their sensitivities hold between switches only).
    """
    if isinstance(number, bool) or not isinstance(number, (int, np.integer)) or int(number) not in DESIGN_VEHICLES:
        raise ParameterError(f"vehicle {number!r} cannot be designed: use one of "
                             f"{', '.join(map(str, DESIGN_VEHICLES))} (5, 7 and 8 switch)")
    params = params or APPENDIX_A.defaults()
    if int(number) == 6:
        v = semiactive_vehicle(6, params=params)
        return v.model, None, v.params
    v = vehicle(int(number), gains, params)
    return "vehicle7dof", (v.controller if int(number) != 1 else None), params


def optimise_vehicle(number: int, over: dict, objective="J1+J2+J3+J4", *, constraints=(), road: str = "bump",
                     method: str = "SLSQP", dt: float = DESIGN_DT, maxiter: int = 50, progress=None,
                     params: ParameterSet | None = None, gains: str = "computed", tol: float = 1e-8):
    """:func:`modelgen.simulation.optimise.optimise` on vehicle ``number`` over the thesis's ``road``, with :func:`thesis_metrics`.

    The vehicle's controller (vehicles 2-4) keeps the gains designed for
    ``params`` while the optimised parameters change.
    """
    model, controller, base = design_vehicle(number, params, gains)
    case = road_case(road)
    return optimise(model, case.road, objective, over=over, t_end=case.t_end, dt=dt, constraints=constraints,
                    metrics=thesis_metrics(), method=method, controller=controller, params=base,
                    maxiter=maxiter, progress=progress, tol=tol)


def grid_search(number: int, over: dict, objective="J1+J2+J3+J4", *, n: int = 15, road: str = "bump",
                dt: float = DESIGN_DT, params: ParameterSet | None = None, gains: str = "computed") -> dict:
    """The objective on an ``n``-point grid per parameter of ``over`` (one simulation per point, all cores).

    Returns ``{"grid": [values per parameter], "values": array (n, ..., n), "best": {name: value},
    "best_value": float, "simulations": int}``.
    """
    model, controller, base = design_vehicle(number, params, gains)
    bounds = check_bounds(over, base.catalogue)
    if isinstance(n, bool) or not isinstance(n, int) or n < 2:
        raise ParameterError(f"`n` must be an integer of at least 2 (got {n!r})")
    metric: Metric = parse_objective(objective, thesis_metrics())
    case = road_case(road)
    names = tuple(bounds)
    axes = [np.linspace(*bounds[k], n) for k in names]
    mesh = np.meshgrid(*axes, indexing="ij")
    points = [dict(zip(names, map(float, vals))) for vals in zip(*(m.ravel() for m in mesh))]
    sets = [base.replace(**p) for p in points]
    known = base_model(model).outputs
    outs = tuple(s for s in metric.signals if s in known)
    values = []
    for k in range(0, len(sets), 16):           # in chunks: only the metric of each run is kept
        chunk = sets[k:k + 16]
        results = simulate_batch(model, case.road, case.t_end, dt=dt, params=chunk, controllers=controller,
                                 outputs=outs)
        values += [metric.value(r, p) for r, p in zip(results, chunk)]
    values = np.array(values).reshape(mesh[0].shape)
    i = np.unravel_index(int(np.argmin(values)), values.shape)
    return {"grid": [a.tolist() for a in axes], "values": values, "best": {k: float(axes[j][i[j]])
            for j, k in enumerate(names)}, "best_value": float(values[i]), "simulations": len(points)}


#: The bounds of the passive design study, N s/m: from a tenth to over six times Appendix A's dampers.
PASSIVE_OVER = {"c_f": (50.0, 5000.0), "c_r": (50.0, 5000.0)}
#: Where the printed sums of J1-J4 are, for each road: (table, vehicle) of vehicles 1, 6 and the active 2-4.
_PRINTED = {"bump": {1: "3.1", 6: "6.3", 2: "3.1", 3: "4.1", 4: "4.3"},
            "step": {1: "3.2", 6: "6.4", 2: "3.2", 3: "4.2", 4: "4.4"}}


def passive_design(roads=("bump", "step"), over=None, gains: str = "computed", params: ParameterSet | None = None,
                   dt: float = DESIGN_DT) -> dict:
    """The passive damping (vehicle 1's ``c_f``, ``c_r``) minimising J1+J2+J3+J4 on each of the thesis's roads.

    For every road: the optimum found by SLSQP on the exact gradients, the
    sums of vehicles 1 and 6 (twice the damping) simulated the same way
    (compiled nonlinear model, RK4 at ``dt``), the study's own sums of the
    active vehicles 2-4 (its tables' linear simulation) and the thesis's
    printed sums of all five; and, per active vehicle, the fraction of its
    improvement over vehicle 1 that the best passive car achieves: the ratio
    of the two percentage improvements over vehicle 1, each against vehicle 1
    simulated on its own path (``improvement`` and ``active_improvement``).
    """
    from . import transcription
    from .study import run_study

    params = params or APPENDIX_A.defaults()
    over = dict(over or PASSIVE_OVER)
    metric = parse_objective("J1+J2+J3+J4", thesis_metrics())
    study = run_study((1, 2, 3, 4), gains, params)
    out = {}
    for road in roads:
        case = road_case(road)
        res = optimise_vehicle(1, over, road=road, dt=dt, params=params, gains=gains)
        computed = {}
        for number in (1, 6):
            model, _, p = design_vehicle(number, params, gains)
            outs = tuple(s for s in metric.signals if s in base_model(model).outputs)
            r = simulate_batch(model, case.road, case.t_end, dt=dt, params=p, outputs=outs)[0]
            computed[number] = metric.value(r, p)
        computed["best"] = res.fun
        study_sums = {n: float(sum(study[road][n][q] for q in ("J1", "J2", "J3", "J4"))) for n in (1, 2, 3, 4)}
        printed = {n: float(sum(transcription.TABLES[t]["values"][n][q] for q in ("J1", "J2", "J3", "J4")))
                   for n, t in _PRINTED[road].items()}
        best = improvement(computed[1], res.fun)
        active = {n: improvement(study_sums[1], study_sums[n]) for n in (2, 3, 4)}
        toward = {n: best / active[n] for n in (2, 3, 4)}
        out[road] = {"optimum": res.params, "objective": res.fun, "iterations": res.nit,
                     "simulations": res.simulations, "success": res.success, "gradient": res.jac,
                     "computed": computed, "study": study_sums, "printed": printed, "improvement": best,
                     "active_improvement": active, "toward_active": toward,
                     "appendix_a": {k: params[k] for k in over}}
    return out
