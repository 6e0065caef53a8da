"""Simulation: one :func:`simulate` contract over a table of methods and two backends, roads and batches."""

from .backends import CompiledModel, NumpyModel, load, numpy_model
from .roads import FunctionInput, SampledInput, SampledRoad, SlantedBump, Step
from .simulate import METHODS, simulate, simulate_batch, summary

__all__ = ["METHODS", "simulate", "simulate_batch", "summary", "load", "numpy_model", "CompiledModel", "NumpyModel",
           "SlantedBump", "Step", "SampledRoad", "SampledInput", "FunctionInput"]
