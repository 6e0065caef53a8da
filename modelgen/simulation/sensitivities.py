"""Forward parameter sensitivities, integrated in the generated fixed-step loop alongside the states."""

from __future__ import annotations

from functools import lru_cache

import numpy as np

from ..errors import ParameterError
from ..linear.controllers import ControllerDesign, LinearController
from ..linear.system import LinearSystem
from ..parameters import ParameterSet
from ..results import SimulationResult
from ..symbolic.model import Model
from ..symbolic.sensitivity import (check_sensitivity_parameters, input_sensitivity_name,
                                    output_sensitivity_name, sensitivity_model, sensitivity_name)
from .backends import Backend, as_backend
from .methods import AdaptiveKuttaMerson, FixedStep
from .problem import prepare

__all__ = ["augmented_controller", "base_model", "sensitivity_backend", "simulate_sensitivities",
           "split_result", "CONTROLLER_GAINS", "DESIGNED_GAINS"]

#: How a LinearController enters the sensitivities: its matrices are numbers, not functions of the parameters.
CONTROLLER_GAINS = ("held fixed: du/dp is the controller applied to dx/dp (the gains' own dependence on the "
                    "parameters is included when the controller is given as a ControllerDesign)")
#: How a ControllerDesign enters them.
DESIGNED_GAINS = ("designed: du/dp includes the dependence of the designed controller's matrices on the "
                  "parameters (central differences of the design)")


def base_model(model) -> Model:
    """The sympy :class:`Model` behind ``model`` (a registered name, a Model or a backend made from either).

    Raises
    ------
    ParameterError
        For a linear plant or anything else without a sympy form.
    """
    if isinstance(model, LinearSystem):
        raise ParameterError("`sensitivities` need the sympy model (a name or a Model), not a LinearSystem")
    if isinstance(model, Backend):
        model = getattr(model, "model", model.name)
    if isinstance(model, str):
        model = _registered(model)
    if not isinstance(model, Model):
        raise ParameterError(f"`model` must be a model name or a Model to have sensitivities "
                             f"(got {type(model).__name__})")
    return model


@lru_cache(maxsize=None)
def _registered(name: str) -> Model:
    from ..symbolic.registry import model_factory
    return model_factory(name)()


@lru_cache(maxsize=32)
def _backend(model: Model, backend: str):
    return as_backend(model, backend)


@lru_cache(maxsize=32)
def sensitivity_backend(model: Model, parameters: tuple, outputs: tuple, backend: str):
    """The loaded augmented model (states and sensitivities) on ``backend``: generated and built once."""
    return as_backend(sensitivity_model(model, parameters, outputs), backend)


def augmented_controller(controller: LinearController | None, parameters: tuple,
                         n_x: int, derivatives=None) -> LinearController | None:
    """The controller acting on the augmented state ``[x, S_1, ..., S_k]``: copies of its matrices on the diagonal.

    A linear controller ``y = M x, xc' = Ac xc + Bc y, u = -(Cc xc + Dc y)`` is
    linear, so its response to ``S_k = dx/dp_k`` is the same map:
    ``dy/dp = M S_k, dxc/dp' = Ac dxc/dp + Bc dy/dp, du/dp = -(Cc dxc/dp + Dc dy/dp)``,
    with the gains held fixed (:data:`CONTROLLER_GAINS`). ``derivatives``
    (one ``{matrix: d matrix/d p_k}`` per parameter, of a designed controller)
    adds the gains' own dependence in the first block column:
    ``dy/dp = M S_k + dM x``, ``du/dp = -(Cc dxc/dp + dCc xc + Dc dy/dp + dDc y)``,
    ``dxc/dp' = Ac dxc/dp + dAc xc + Bc dy/dp + dBc y``. The copies' states are
    the controller states' sensitivities.
    """
    k = 1 + len(parameters)
    if controller is None:
        return None
    if not isinstance(controller, LinearController):
        raise ParameterError(f"`controller` must be a LinearController (got {type(controller).__name__})")
    c = controller
    if c.M.shape[1] != n_x:
        raise ParameterError(f"`controller.M` has {c.M.shape[1]} columns for a model of {n_x} states")
    names = tuple(c.state_names) + tuple(sensitivity_name(s, p) for p in parameters for s in c.state_names)

    if derivatives is not None and len(derivatives) != len(parameters):
        raise ParameterError(f"{len(derivatives)} controller derivatives for {len(parameters)} parameters")

    def arrow(key):
        a = getattr(c, key)
        r, q = a.shape
        out = np.zeros((r * k, q * k))
        for i in range(k):
            out[i * r:(i + 1) * r, i * q:(i + 1) * q] = a
            if derivatives is not None and i > 0:
                d = np.asarray(derivatives[i - 1][key], dtype=float)
                if d.shape != (r, q):
                    raise ParameterError(f"the derivative of the controller's `{key}` is {d.shape}, not {(r, q)}")
                out[i * r:(i + 1) * r, :q] = d
        return out

    return LinearController(M=arrow("M"), Dc=arrow("Dc"), Ac=arrow("Ac"), Bc=arrow("Bc"), Cc=arrow("Cc"),
                            state_names=names)


def _params(model: Model, params) -> ParameterSet:
    """``params`` checked against the model's own catalogue and its rules (the augmented build keeps no rules)."""
    return model.catalogue.parameter_set(params)


def split_result(res: SimulationResult, base: Model, parameters: tuple, controller_states: tuple,
                 outputs: tuple) -> SimulationResult:
    """The augmented run's result as the model's, with ``sensitivities[p]`` holding the derivatives by name."""
    names = base.state_names + tuple(controller_states)
    states = {n: res.states[n] for n in names}
    plain_out = {n: res.outputs[n] for n in outputs}
    plain_out.update({n: res.outputs[n] for n in base.input_names})
    sens = {}
    for p in parameters:
        s_states = {n: res.states[sensitivity_name(n, p)] for n in names}
        s_out = {n: res.outputs[output_sensitivity_name(n, p)] for n in outputs}
        s_out.update({n: res.outputs[input_sensitivity_name(n, p)] for n in base.input_names})
        sens[p] = SimulationResult(t=res.t, states=s_states, outputs=s_out, stats=res.stats,
                                   info={"parameter": p})
    info = dict(res.info, model=base.name, sensitivities=tuple(parameters), controller_gains=CONTROLLER_GAINS)
    return SimulationResult(t=res.t, states=states, outputs=plain_out, stats=res.stats, info=info,
                            sensitivities=sens)


def simulate_sensitivities(method, model, road, t_end, parameters, *, dt=None, controller=None, params=None,
                           x0=None, xc0=None, outputs=None, backend=None, options=None, stop=None) -> SimulationResult:
    """:func:`~modelgen.simulation.simulate` with the forward sensitivities to ``parameters``.

    The augmented model of :class:`~modelgen.symbolic.sensitivity.SensitivityModel`
    runs through the same generated fixed-step loop (road and controller
    evaluated at every stage), so the sensitivities are the exact derivatives
    of the discrete RK4 or Kutta-Merson solution, not of the exact flow: a
    central difference of two runs agrees with them to its own truncation
    and rounding error, whatever ``dt``.

    ``stop`` is the batch's stop flag (an int32 array the compiled loop polls), or None.

    Raises
    ------
    ParameterError
        For a method that is not fixed-step, an unknown parameter, or any input
        :func:`~modelgen.simulation.simulate` refuses.
    """
    if not isinstance(method, FixedStep) or isinstance(method, AdaptiveKuttaMerson):
        raise ParameterError(f"`sensitivities` are integrated by the fixed-step methods ('rk4', "
                             f"'kutta-merson'), not by {method.name!r}")
    base = base_model(model)
    parameters = check_sensitivity_parameters(parameters, tuple(base.catalogue), base.name)
    if outputs is None:
        outs = tuple(base.outputs)
    else:
        if isinstance(outputs, str):
            raise ParameterError("`outputs` must be a sequence of output names, not one string")
        outs = tuple(outputs)
        unknown = [o for o in outs if o not in base.outputs]
        if unknown:
            raise ParameterError(f"unknown outputs {unknown} of model {base.name!r} "
                                 f"(known: {', '.join(base.outputs)})")
    derivatives = None
    if isinstance(controller, ControllerDesign):
        at = _params(base, params)
        derivatives = [controller.derivative(at, p) for p in parameters]
        controller = controller.at(at)
    plain = prepare(_backend(base, backend or "c"), method, road, t_end, dt=dt, controller=controller,
                    params=params, x0=x0, xc0=xc0, outputs=outs, options=options)
    moving = [p for p in parameters if p in ("a", "b")]
    if moving and plain.road_given is not None and plain.model.n_w >= 2:
        raise ParameterError(f"`sensitivities` to {', '.join(map(repr, moving))}: the road's rear tyres follow the "
                             f"model's wheelbase a + b, and the sensitivity equations do not carry the road's timing; "
                             f"give the road a wheelbase (its rear tyres then stay where they are, and these are exact)")
    # the augmented loop linearised is block-triangular with the model's loop on its diagonal: the same
    # modes, so the model's stability check is the augmented one (whose generated Jacobian is NaN)
    method.check_step(plain)
    b = sensitivity_backend(base, parameters, outs, backend or "c")
    n_x, k = len(base.states), len(parameters)
    ctrl = augmented_controller(controller, parameters, n_x, derivatives)
    if x0 is not None:                           # checked by prepare (by name too): the plain run's own
        x0 = np.concatenate([plain.y0[:n_x], np.zeros(n_x * k)])
    nc = controller.n_states if controller is not None else 0
    if xc0 is not None:
        xc0 = np.concatenate([plain.y0[n_x:], np.zeros(nc * k)])
    record = outs + tuple(output_sensitivity_name(o, p) for p in parameters for o in outs)
    problem = prepare(b, method, road, t_end, dt=dt, controller=ctrl, params=_params(base, params), x0=x0,
                      xc0=xc0, outputs=record, options=options)
    res = b.run_loop(problem, stop)
    cnames = tuple(controller.state_names) if controller is not None else ()
    out = split_result(res, base, parameters, cnames, outs)
    if derivatives is not None:
        out.info["controller_gains"] = DESIGNED_GAINS
    return out
