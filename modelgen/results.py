"""Simulation results: time, states and outputs as named numpy arrays."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

__all__ = ["SimulationResult"]


@dataclass(frozen=True)
class SimulationResult:
    """What one simulation returns.

    Attributes
    ----------
    t : ndarray, shape (n,)
        Output times, in s.
    states : dict of str to ndarray (n,)
        Every state of the simulated system by name (vehicle states, and
        observer or actuator states where there are any).
    outputs : dict of str to ndarray (n,)
        Derived quantities by name (corner, spring, damper, actuator and tyre
        forces, deflections, relative body motion).
    info : dict
        How it was computed: method, step, number of right-hand-side
        evaluations, backend.
    """

    t: np.ndarray
    states: dict
    outputs: dict = field(default_factory=dict)
    info: dict = field(default_factory=dict)

    def __getitem__(self, name) -> np.ndarray:
        """A state or output by name."""
        if name in self.states:
            return self.states[name]
        if name in self.outputs:
            return self.outputs[name]
        raise KeyError(f"no state or output named {name!r} (states: {', '.join(self.states)}; "
                       f"outputs: {', '.join(self.outputs)})")

    def __contains__(self, name):
        return name in self.states or name in self.outputs
