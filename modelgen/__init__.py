"""modelgen: vehicle ride models written once in sympy, linearised, checked against the thesis, and emitted as C."""

from .errors import BuildError, ModelgenError, ParameterError, ShapeError, SimulationError
from .symbolic.model import LabelledMatrix, Linearisation, Model
from .parameters import APPENDIX_A, Catalogue, ParameterSet, ParameterSpec

__all__ = [
    "APPENDIX_A", "Catalogue", "ParameterSet", "ParameterSpec",
    "Model", "LabelledMatrix", "Linearisation",
    "ModelgenError", "ParameterError", "ShapeError", "BuildError", "SimulationError",
    "vehicle7dof", "quarter_car", "load",
]

__version__ = "0.1.0"


def vehicle7dof():
    """The 7-DOF ride model of the thesis (see :mod:`modelgen.symbolic.vehicle7dof`)."""
    from .symbolic.vehicle7dof import vehicle7dof as build
    return build()


def quarter_car():
    """The 2-DOF quarter car (see :mod:`modelgen.symbolic.quarter_car`)."""
    from .symbolic.quarter_car import quarter_car as build
    return build()


def load(name="vehicle7dof", **options):
    """The compiled model ``name``, built on first use (see :func:`modelgen.simulation.simulate.load`)."""
    from .simulation.backends import load as _load
    return _load(name, **options)
