"""Simulation results: time, states and outputs as named numpy arrays, and one fixed statistics record."""

from __future__ import annotations

from collections.abc import MutableMapping
from dataclasses import dataclass, field

import numpy as np

__all__ = ["SimulationResult", "SimulationStats", "Columns"]


class Columns(MutableMapping):
    """Named columns of 2-D arrays, a mapping of name to 1-D array whose views are made when first read.

    What a run's ``states`` and ``outputs`` are: a batch of runs returns thousands of results, most
    of whose 70-odd columns are never read one by one, and a view per name per result was a
    third of the batch's Python time. A column read is a view of its block (read again, the
    same object); assigning or deleting a name turns the mapping into a plain dict of views
    first. Pickled, it is a plain dict.

    Parameters
    ----------
    index : dict of str to (int, int)
        Each name's block and column, in the mapping's order (shared by the results of a batch).
    blocks : tuple of ndarray (n, k)
        The arrays the columns are taken from.
    """

    __slots__ = ("_index", "_blocks", "_views")

    def __init__(self, index: dict, blocks: tuple):
        self._index, self._blocks, self._views = index, blocks, {}

    def __getitem__(self, name) -> np.ndarray:
        try:
            return self._views[name]
        except KeyError:
            if self._index is None:
                raise
        block, column = self._index[name]             # KeyError names the missing name, as a dict's does
        view = self._views[name] = self._blocks[block][:, column]
        return view

    def _plain(self) -> dict:
        """Every column made a view, the index dropped: the mapping as it is written to."""
        if self._index is not None:
            self._views = {name: self[name] for name in self._index}
            self._index = self._blocks = None
        return self._views

    def __setitem__(self, name, value):
        self._plain()[name] = value

    def __delitem__(self, name):
        del self._plain()[name]

    def __iter__(self):
        return iter(self._views if self._index is None else self._index)

    def __len__(self):
        return len(self._views if self._index is None else self._index)

    def __contains__(self, name):
        return name in (self._views if self._index is None else self._index)

    def __repr__(self):
        return f"Columns({dict(self)!r})"

    def __reduce__(self):
        return dict, (dict(self),)

    def copy(self) -> dict:
        return dict(self)


@dataclass(frozen=True)
class SimulationStats:
    """How a simulation was computed: the same fields for every method and backend.

    Attributes
    ----------
    method : str
        The method's name in :data:`modelgen.simulation.METHODS`.
    backend : str
        ``"c"`` (the generated C) or ``"numpy"`` (the reference).
    steps : int
        Accepted integration steps.
    rejected : int
        Rejected steps of an adaptive method (0 for a fixed step).
    nfev : int
        Evaluations of the closed-loop right-hand side (for ``"linear"``, the
        steps of the discrete map, each worth one evaluation of the loop).
    njev : int
        Evaluations of the Jacobian (implicit methods; 0 otherwise).
    seconds : float
        Wall time of the integration, s.
    """

    method: str
    backend: str
    steps: int = 0
    rejected: int = 0
    nfev: int = 0
    njev: int = 0
    seconds: float = 0.0

    def as_dict(self) -> dict:
        return {"method": self.method, "backend": self.backend, "steps": self.steps, "rejected": self.rejected,
                "nfev": self.nfev, "njev": self.njev, "seconds": self.seconds}


@dataclass(frozen=True)
class SimulationResult:
    """What every simulation returns, whatever its method and backend.

    Attributes
    ----------
    t : ndarray, shape (n,)
        Output times, in s.
    states : mapping of str to ndarray (n,)
        Every state of the simulated system by name (model states, then
        controller states), road heights as evaluated: a dict, or the
        :class:`Columns` of the compiled loops (a mapping like a dict).
    outputs : mapping of str to ndarray (n,)
        The recorded model outputs and the control inputs, by name.
    stats : SimulationStats
        Method, backend, steps, rejected steps, evaluations, wall time.
    info : dict
        What else the method reports (the model, ``dt``, ``t_end``, the
        substeps of ``"linear"``, the segments of an implicit run ...).
    sensitivities : dict of str to SimulationResult
        Empty unless asked for (``simulate(..., sensitivities=...)``): for
        each parameter, the derivatives of every state and recorded output
        (and control input) with respect to it, by the same names.
    """

    t: np.ndarray
    states: dict
    outputs: dict = field(default_factory=dict)
    stats: SimulationStats = None
    info: dict = field(default_factory=dict)
    sensitivities: dict = field(default_factory=dict)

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
