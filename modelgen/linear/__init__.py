"""Linear systems: one labelled state-space type and one closed loop, control design, controllers, actuators, frequency responses, random-road analysis, python-control interop."""

from .system import LinearSystem, closed_loop, linear_plant

__all__ = ["LinearSystem", "closed_loop", "linear_plant"]
