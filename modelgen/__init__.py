"""modelgen: vehicle ride models written once in sympy, linearised, checked against the thesis, and emitted as C.

What a user types is here: ``modelgen.load("vehicle7dof")``,
``modelgen.simulate(model, modelgen.SlantedBump(height=0.05), 1.0, dt=0.001)``,
``modelgen.vehicle7dof()``, ``modelgen.Model(...)``. Importing the package
is cheap: the names below are imported on first use (PEP 562), so that
``import modelgen`` loads neither sympy nor jinja2 nor matplotlib.
"""

import importlib

from .errors import BuildError, ModelgenError, ParameterError, ShapeError, SimulationError

__version__ = "0.1.0"

# Name -> the module that defines it; imported on first access.
_LAZY = {
    "Model": "modelgen.symbolic.model",
    "TIME": "modelgen.symbolic.model",
    "Catalogue": "modelgen.parameters",
    "ParameterSpec": "modelgen.parameters",
    "ParameterSet": "modelgen.parameters",
    "load": "modelgen.simulation.backends",
    "build": "modelgen.codegen.build",
    "crosscheck": "modelgen.linear.crosscheck",
    "lqr": "modelgen.linear.design",
    "kalman_bucy": "modelgen.linear.design",
    "LinearController": "modelgen.linear.controllers",
    "ControllerDesign": "modelgen.linear.controllers",
    "export_fmu": "modelgen.fmu.export",
    "simulate": "modelgen.simulation.simulate",
    "simulate_batch": "modelgen.simulation.simulate",
    "summary": "modelgen.simulation.simulate",
    "sweep": "modelgen.simulation.sweep",
    "optimise": "modelgen.simulation.optimise",
    "SlantedBump": "modelgen.simulation.roads",
    "Step": "modelgen.simulation.roads",
    "SampledRoad": "modelgen.simulation.roads",
    "SampledInput": "modelgen.simulation.roads",
    "FunctionInput": "modelgen.simulation.roads",
    "vehicle7dof": "modelgen.symbolic.vehicle7dof",
    "quarter_car": "modelgen.symbolic.quarter_car",
}

__all__ = [
    "Model", "TIME", "Catalogue", "ParameterSpec", "ParameterSet",
    "load", "build", "crosscheck", "lqr", "kalman_bucy", "LinearController", "ControllerDesign", "export_fmu",
    "simulate", "simulate_batch", "summary", "sweep", "optimise",
    "SlantedBump", "Step", "SampledRoad", "SampledInput", "FunctionInput",
    "vehicle7dof", "quarter_car",
    "ModelgenError", "ParameterError", "ShapeError", "BuildError", "SimulationError",
]


def __getattr__(name):
    try:
        module = _LAZY[name]
    except KeyError:
        raise AttributeError(f"module 'modelgen' has no attribute {name!r}") from None
    if name == "sweep":
        importlib.import_module("modelgen.thesis.sweep_metrics")     # the thesis's five metrics, the defaults
    value = getattr(importlib.import_module(module), name)
    globals()[name] = value      # later lookups do not come back here
    return value


def __dir__():
    return sorted(set(globals()) | set(__all__))
