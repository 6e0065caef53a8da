"""Simulation results: time, states and outputs as named numpy arrays, and one fixed statistics record."""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from functools import lru_cache

import numpy as np

__all__ = ["SimulationResult", "SimulationStats", "Columns", "column_indexes"]


class Columns(Mapping):
    """Named columns of 2-D arrays, read-only, each made a view when first read: how a compiled run's states and
    outputs are held until they are asked for.

    A batch returns thousands of results, most of whose 70-odd columns are never read one by one,
    and a view per name per result was a third of the batch kernel's Python time. A
    :class:`SimulationResult` keeps its columns so and hands out a plain dict of their views the
    first time its ``states`` or ``outputs`` are read (a dict, as pandas, ``|`` and ``isinstance``
    expect); ``result[name]`` reads one column without making the others. Pickled, it is a dict.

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
            block, column = self._index[name]         # KeyError names the missing name, as a dict's does
            view = self._views[name] = self._blocks[block][:, column]
            return view

    def plain(self) -> dict:
        """A dict of every column's view, in order."""
        return {name: self[name] for name in self._index}

    def __iter__(self):
        return iter(self._index)

    def __len__(self):
        return len(self._index)

    def __contains__(self, name):
        return name in self._index

    def __repr__(self):
        return f"Columns({self.plain()!r})"

    def __reduce__(self):
        return dict, (self.plain(),)


_LAZY = frozenset(("states", "outputs"))


@lru_cache(maxsize=64)
def column_indexes(state_names: tuple, out_names: tuple, input_names: tuple) -> tuple:
    """The :class:`Columns` indexes of a run's states (block 0: its state record) and outputs (block 0: its
    output record, then block 1: the inputs that are not outputs), shared by every run of one model,
    controller and outputs."""
    states = {n: (0, j) for j, n in enumerate(state_names)}
    outputs = {n: (0, j) for j, n in enumerate(out_names)}
    for j, n in enumerate(input_names):
        outputs.setdefault(n, (1, j))
    return states, outputs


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
        controller states), road heights as evaluated. (A compiled run holds
        them as :class:`Columns` until they are first read.)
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

    @classmethod
    def from_fields(cls, t, states, outputs, stats, info) -> "SimulationResult":
        """A result of these fields without the frozen dataclass's ``__init__`` (a field set at a time through
        ``object.__setattr__``: a third of a batch run's result), for the compiled loops, which make one per
        run; ``sensitivities`` empty."""
        new = object.__new__(cls)
        object.__getattribute__(new, "__dict__").update(t=t, states=states, outputs=outputs, stats=stats, info=info,
                                                        sensitivities={})
        return new

    def __getattribute__(self, name):
        value = object.__getattribute__(self, name)
        if name in _LAZY and type(value) is Columns:    # first read of a compiled run's columns: a plain dict
            value = value.plain()
            object.__setattr__(self, name, value)
        return value

    def __getitem__(self, name) -> np.ndarray:
        """A state or output by name (without making the other columns' views)."""
        states, outputs = object.__getattribute__(self, "states"), object.__getattribute__(self, "outputs")
        if name in states:
            return states[name]
        if name in outputs:
            return outputs[name]
        raise KeyError(f"no state or output named {name!r} (states: {', '.join(states)}; "
                       f"outputs: {', '.join(outputs)})")

    def __contains__(self, name):
        return name in object.__getattribute__(self, "states") or name in object.__getattribute__(self, "outputs")
