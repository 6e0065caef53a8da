"""The 7-DOF model's linearised matrices (eqs 3.8, 3.20-3.23, 4.6) reused from the derivation cache instead of derived on every run."""

from __future__ import annotations

import sympy as sp

from ..codegen import derived
from ..symbolic.model import LabelledMatrix
from ..symbolic.vehicle7dof import vehicle7dof

__all__ = ["DERIVED", "use_cached_matrices"]

#: The cached properties of :class:`~modelgen.symbolic.vehicle7dof.Vehicle7DOF` that are kept: the
#: tracking and regulator systems, ``D``, its inverse and ``C`` (about 1.3 s of sympy together).
DERIVED = ("tracking", "regulator", "D", "D_inverse", "C")


def _plain(value):
    """A matrix as pickle-ready data: a labelled one without its catalogue (the model's own is put back)."""
    if isinstance(value, LabelledMatrix):
        return ("labelled", value.name, sp.ImmutableMatrix(value.expr), value.rows, value.cols)
    if isinstance(value, tuple):
        return ("tuple", tuple(_plain(v) for v in value))
    if isinstance(value, sp.MatrixBase):
        return ("matrix", sp.ImmutableMatrix(value))
    raise TypeError(f"not a matrix: {type(value).__name__}")


def _rebuilt(model, plain):
    kind = plain[0]
    if kind == "labelled":
        _, name, expr, rows, cols = plain
        return model.labelled(name, expr, rows, cols)
    if kind == "tuple":
        return tuple(_rebuilt(model, v) for v in plain[1])
    return plain[1]


def _derive() -> dict:
    model = vehicle7dof()
    return {name: _plain(getattr(model, name)) for name in DERIVED}


def use_cached_matrices() -> None:
    """Give :func:`~modelgen.symbolic.vehicle7dof.vehicle7dof`'s model its matrices of :data:`DERIVED`.

    From the derivation cache (:mod:`modelgen.codegen.derived`, keyed by the
    source of this module and of the model's, sha256-verified) when they
    were derived before by the same code, else derived (and kept). Each is
    the value the model's property derives: the same expressions, labels
    and catalogue. A property already derived in this process is left as it is.
    """
    model = vehicle7dof()
    if all(name in model.__dict__ for name in DERIVED):
        return
    found = derived.cached("vehicle7dof-matrices", (__name__,), _derive)
    for name in DERIVED:
        if name not in model.__dict__:
            model.__dict__[name] = _rebuilt(model, found[name])    # what the cached_property keeps
