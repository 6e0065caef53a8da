"""The error types of modelgen, defined once and subclassing the built-ins."""

__all__ = ["ModelgenError", "ParameterError", "ShapeError", "BuildError", "SimulationError"]


class ModelgenError(Exception):
    """Base class of every error modelgen raises on purpose."""


class ParameterError(ModelgenError, ValueError):
    """A parameter name, value or file is not acceptable."""


class ShapeError(ModelgenError, ValueError):
    """An array or matrix has the wrong shape or dtype."""


class BuildError(ModelgenError, RuntimeError):
    """Generating or compiling C code failed; the message carries the compiler's output."""


class SimulationError(ModelgenError, RuntimeError):
    """A simulation failed numerically; the message names the time and the state."""
