"""Forward sensitivity equations of a model as a model: states ``x`` and the columns of ``S = dx/dp``."""

from __future__ import annotations

from functools import lru_cache

import sympy as sp

from ..errors import ParameterError
from .model import Model, jacobian

__all__ = ["SensitivityModel", "sensitivity_model", "sensitivity_name", "input_sensitivity_name",
           "output_sensitivity_name", "check_sensitivity_parameters"]


def sensitivity_name(state: str, parameter: str) -> str:
    """The name of the state ``d state / d parameter`` in the augmented model (a C identifier)."""
    return f"S__{state}__{parameter}"


def input_sensitivity_name(inp: str, parameter: str) -> str:
    """The name of the input ``d u / d parameter``, the controller's response to the state sensitivities."""
    return f"S__{inp}__{parameter}"


def output_sensitivity_name(output: str, parameter: str) -> str:
    """The label of the output ``d output / d parameter``."""
    return f"d[{output}]/d[{parameter}]"


def check_sensitivity_parameters(names, known, model_name: str) -> tuple:
    """``names`` as a tuple of distinct parameter names of the model, or a ParameterError naming the bad one."""
    if isinstance(names, str):
        names = (names,)
    try:
        names = tuple(names)
    except TypeError:
        raise ParameterError(f"`sensitivities` must be a sequence of parameter names "
                             f"(got {type(names).__name__})") from None
    if not names:
        raise ParameterError("`sensitivities` is empty: name at least one parameter")
    for n in names:
        if not isinstance(n, str) or n not in known:
            raise ParameterError(f"`sensitivities`: unknown parameter {n!r} of model {model_name!r} "
                                 f"(known: {', '.join(known)})")
    repeated = sorted({n for n in names if names.count(n) > 1})
    if repeated:
        raise ParameterError(f"`sensitivities` names {repeated} twice")
    return names


class SensitivityModel(Model):
    """The model ``x' = f(t, x, u, w, p)`` together with its forward sensitivities for parameters ``p_k``.

    Its states are ``x`` followed by one block ``S_k = dx/dp_k`` per parameter,
    ``S_k' = (df/dx) S_k + (df/du) v_k + df/dp_k``; its inputs are ``u``
    followed by one block ``v_k = du/dp_k`` per parameter, which the
    simulation loop fills by applying the controller to the ``S_k`` blocks
    (a linear controller is linear, so ``du/dp`` is the same map applied to
    ``S``; see :func:`modelgen.simulation.sensitivities.augmented_controller`).
    Its outputs are the model's followed by ``dg/dp_k = (dg/dx) S_k +
    (dg/du) v_k + dg/dp_k`` for every output ``g``. The road does not depend on
    the parameters: the road-height states keep a zero sensitivity.

    Piecewise right-hand sides (switching dampers, ``sign``, ``Abs``) are
    differentiated branch by branch: these are the sensitivities of the
    piecewise-smooth flow, without the jump terms a crossing of a switching
    surface adds to the true derivative of the trajectory. What holds: the
    fixed-step loop evaluates the switching law at every stage, so its
    solution is a smooth function of the parameters as long as no stage's
    switch flips, and there these are its exact derivatives, through every
    switch of the run. What does not: they are not the derivative of the
    continuous flow across a switch (whose switching time moves with the
    parameters, adding ``(f+ - f-) dtau/dp``), and where a change of a
    parameter flips a stage's switch the discrete solution jumps.

    Attributes
    ----------
    base : Model
    sensitivity_parameters : tuple of str
    """

    def __init__(self, base: Model, parameters, outputs=None):
        names = check_sensitivity_parameters(parameters, tuple(base.catalogue), base.name)
        wanted = tuple(base.outputs) if outputs is None else tuple(outputs)
        unknown = [o for o in wanted if o not in base.outputs]
        if unknown:
            raise ParameterError(f"unknown outputs {unknown} of model {base.name!r}")
        x, u, w = list(base.states), list(base.inputs), list(base.road_inputs)
        f = base.rhs
        fx = jacobian(f, x)
        fu = jacobian(f, u) if u else sp.zeros(len(x), 0)
        s_states, s_inputs, rhs = [], [], list(f)
        blocks = []
        for name in names:
            p = base.catalogue.symbol(name)
            S = [sp.Symbol(sensitivity_name(str(s), name), real=True) for s in x]
            v = [sp.Symbol(input_sensitivity_name(str(s), name), real=True) for s in u]
            fp = jacobian(f, [p])
            Sm = sp.Matrix(S)
            vm = sp.Matrix(v) if v else sp.zeros(0, 1)
            col = fx * Sm + (fu * vm if v else sp.zeros(len(x), 1)) + fp
            rhs += list(col)
            s_states += S
            s_inputs += v
            blocks.append((p, Sm, vm))
        outputs = dict(base.outputs)
        for key in wanted:
            g = sp.sympify(base.outputs[key])
            gx = jacobian([g], x)
            gu = jacobian([g], u) if u else None
            for name, (p, Sm, vm) in zip(names, blocks):
                dg = (gx * Sm)[0] + ((gu * vm)[0] if u else 0) + jacobian([g], [p])[0]
                outputs[output_sensitivity_name(key, name)] = dg
        super().__init__(f"{base.name}_sens_{'_'.join(names)}", x + s_states, u + s_inputs, w, rhs,
                         base.catalogue, outputs=outputs,
                         description=f"{base.name} with its forward sensitivities to {', '.join(names)}")
        self.base = base
        self.sensitivity_parameters = names
        self.sensitivity_outputs = wanted

    def generated_jacobian(self) -> sp.Matrix:
        """What the generated C's state Jacobian holds: NaN throughout.

        The augmented Jacobian needs the second derivatives of ``f`` (minutes
        of sympy for the hydraulic vehicle), and only the implicit methods use
        it; the sensitivities run on the fixed-step methods, which do not.
        NaN, not a guess, so that nothing can use it unnoticed.
        """
        n = len(self.states)
        return sp.Matrix(n, n, lambda i, j: sp.nan)


@lru_cache(maxsize=32)
def sensitivity_model(base: Model, parameters: tuple, outputs: tuple | None = None) -> SensitivityModel:
    """The :class:`SensitivityModel` of ``base`` for ``parameters`` and the sensitivities of ``outputs``
    (all by default), made once per model and tuples."""
    return SensitivityModel(base, parameters, outputs)
