"""The registry of models that ``python -m modelgen build`` generates: a name and a factory, nothing more."""

from __future__ import annotations

from ..errors import BuildError
from .hydraulics import hydraulic_vehicle
from .semiactive import active_damper_vehicle, onoff_vehicle
from .vehicle7dof import vehicle7dof

__all__ = ["MODELS", "model_factory"]

#: The models that ``python -m modelgen build`` generates, by name: each a factory returning a
#: :class:`~modelgen.symbolic.model.Model`, called only when the model's sympy form is needed.
MODELS = {
    "vehicle7dof": vehicle7dof,
    "vehicle7dof_onoff": onoff_vehicle,
    "vehicle7dof_active_damper": active_damper_vehicle,
    "vehicle7dof_hydraulic": hydraulic_vehicle,
}


def model_factory(name: str):
    """The function that builds model ``name``, or a :class:`BuildError` listing the known ones."""
    try:
        return MODELS[name]
    except KeyError:
        raise BuildError(f"unknown model {name!r} (known: {', '.join(MODELS)})") from None
