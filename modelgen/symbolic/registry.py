"""The registry of models that ``python -m modelgen build`` generates: a name and a factory, nothing more."""

from __future__ import annotations

from ..errors import BuildError

__all__ = ["MODELS", "RegisteredFactory", "model_factory"]


class RegisteredFactory:
    """The factory of a registered model, its module (and so sympy) imported on the first call.

    Calling it calls the model's own function (each cached with
    ``functools.lru_cache``, so that every call returns the same Model), so
    that naming or listing the registered models, or loading one that is
    already compiled, costs no import of sympy.

    Parameters
    ----------
    name : str
        The function's name, for display.
    locate : callable
        Returns the function, importing its module.
    """

    def __init__(self, name: str, locate):
        self.__name__ = self.__qualname__ = name
        self._locate = locate

    @property
    def function(self):
        """The model's factory function itself (importing its module)."""
        return self._locate()

    def __call__(self, *args, **kwargs):
        return self._locate()(*args, **kwargs)

    def __repr__(self):
        return f"<registered model factory {self.__name__}>"


# One function per module, each importing it when called (the imports stay visible to the render cache,
# which finds the files a rendering depends on by reading them).
def _vehicle7dof():
    from .vehicle7dof import vehicle7dof
    return vehicle7dof


def _onoff():
    from .semiactive import onoff_vehicle
    return onoff_vehicle


def _active_damper():
    from .semiactive import active_damper_vehicle
    return active_damper_vehicle


def _hydraulic():
    from .hydraulics import hydraulic_vehicle
    return hydraulic_vehicle


#: The models that ``python -m modelgen build`` generates, by name: each a factory returning a
#: :class:`~modelgen.symbolic.model.Model`, called only when the model's sympy form is needed.
MODELS = {
    "vehicle7dof": RegisteredFactory("vehicle7dof", _vehicle7dof),
    "vehicle7dof_onoff": RegisteredFactory("onoff_vehicle", _onoff),
    "vehicle7dof_active_damper": RegisteredFactory("active_damper_vehicle", _active_damper),
    "vehicle7dof_hydraulic": RegisteredFactory("hydraulic_vehicle", _hydraulic),
}


def model_factory(name: str):
    """The function that builds model ``name``, or a :class:`BuildError` listing the known ones (and the closest)."""
    try:
        return MODELS[name]
    except KeyError:
        import difflib
        close = difflib.get_close_matches(name, list(MODELS), n=1) if isinstance(name, str) else []
        hint = f"; did you mean {close[0]!r}?" if close else ""
        raise BuildError(f"unknown model {name!r}{hint} (known: {', '.join(MODELS)})") from None
