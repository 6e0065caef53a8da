"""Conversion of the linear closed-loop vehicles to python-control state-space objects."""

from __future__ import annotations

from ..errors import ParameterError
from .frequency import BODY_OUTPUTS
from .system import LinearSystem, closed_loop

__all__ = ["to_statespace"]

_INPUT_FORMS = ("rate", "height")


def to_statespace(loop_or_vehicle, outputs=None, inputs: str = "height", name: str | None = None):
    """A ``control.StateSpace`` of a closed-loop vehicle, with named states, inputs and outputs.

    Parameters
    ----------
    loop_or_vehicle : LinearSystem, modelgen.thesis.vehicles.Vehicle or Model
        A loop from :func:`modelgen.linear.system.closed_loop`, or anything that
        function accepts (then built with ``outputs``).
    outputs : sequence of str, optional
        Outputs when a loop has to be built (ignored for a LinearSystem): by default the body's ``z``, ``theta``
        and ``phi`` for a model that has them (the thesis's vehicle), else the model's outputs and control inputs
        (as :func:`~modelgen.linear.system.closed_loop` has them).
    inputs : {'height', 'rate'}
        ``'height'``: the road heights under the tyres are the inputs
        (``z_lf`` ...), the road states removed; its frequency response is
        ``H'(jw)`` of eq 3.51. ``'rate'``: the tracking form of eq 3.52 with
        the road height rates (``zd_lf`` ...) as inputs and the road heights as
        (marginal, integrating) states; its frequency response is ``H(jw)``.
    name : str, optional
        The system's name (the loop's name by default).

    Returns
    -------
    control.StateSpace
        ``sys.input_labels``, ``sys.output_labels`` and ``sys.state_labels``
        carry the names, so ``sys['z', 'z_lf']`` and
        ``control.frequency_response(sys, omega)`` work as usual.

    Raises
    ------
    ParameterError
        For an unknown input form.
    ImportError
        If python-control (``pip install control``, >= 0.10) is missing.
    """
    import control

    if inputs not in _INPUT_FORMS:
        raise ParameterError(f"unknown input form {inputs!r}: use one of {', '.join(_INPUT_FORMS)}")
    if isinstance(loop_or_vehicle, LinearSystem):
        loop = loop_or_vehicle
    else:
        if outputs is None:
            model = getattr(loop_or_vehicle, "plant", loop_or_vehicle)
            names = set(getattr(model, "state_names", ())) | set(getattr(model, "output_names", ()))
            outputs = BODY_OUTPUTS if set(BODY_OUTPUTS) <= names else None
        loop = closed_loop(loop_or_vehicle, outputs=outputs)
    sysname = name or (loop.name or "vehicle").replace(" ", "_")
    if inputs == "rate":
        return control.ss(loop.A, loop.B, loop.C, loop.D, inputs=list(loop.input_names),
                          outputs=list(loop.output_names), states=list(loop.state_names), name=sysname)
    if not loop.rates_integrated:
        raise ParameterError(f"inputs='height' takes the road heights as inputs in place of road-height states that "
                             f"integrate the road rates; {loop.name or 'this system'!r} has none such (its "
                             f"disturbance inputs: {', '.join(loop.disturbance_inputs) or 'none'}): inputs='rate' "
                             f"gives the system with its inputs as they are")
    h = loop.height_input_form()
    return control.ss(h.A, h.B, h.C, h.D, inputs=list(h.input_names), outputs=list(h.output_names),
                      states=list(h.state_names), name=sysname)
