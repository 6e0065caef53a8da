"""Checks at the boundary, one wording per rule: shapes, finite numbers, positive counts."""

from __future__ import annotations

import math
import numbers

import numpy as np

from .errors import ParameterError, ShapeError

__all__ = ["check_shape", "finite_float", "finite_array", "positive_int", "MAX_INT"]


def check_shape(name: str, array, shape) -> np.ndarray:
    """Return ``array`` as a float array, or raise naming ``name`` and the expected shape.

    ``None`` in ``shape`` matches any length.

    Raises
    ------
    ShapeError
        ``"`M`: expected shape (4, 18) but found (4, 14)"``, or a non-numeric dtype.
    """
    arr = np.asarray(array)
    if arr.dtype.kind not in "fiu":
        raise ShapeError(f"`{name}` must be a real numeric array (got dtype {arr.dtype})")
    if arr.ndim != len(shape) or any(e is not None and e != n for e, n in zip(shape, arr.shape)):
        want = "(" + ", ".join("any" if e is None else str(e) for e in shape) + ("," if len(shape) == 1 else "") + ")"
        raise ShapeError(f"`{name}`: expected shape {want} but found {arr.shape}")
    return arr.astype(float, copy=False)


def finite_float(name: str, value, *, positive: bool = False) -> float:
    """``value`` as a finite float (and ``> 0`` with ``positive``), or a :class:`ParameterError` naming ``name``."""
    if isinstance(value, bool):
        raise ParameterError(f"`{name}` must be a number (got {value!r})")
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise ParameterError(f"`{name}` must be a number (got {value!r})") from None
    except OverflowError:
        raise ParameterError(f"`{name}` must be finite (got an integer of {len(str(value))} digits)") from None
    if not math.isfinite(v):
        raise ParameterError(f"`{name}` must be finite (got {v!r})")
    if positive and v <= 0:
        raise ParameterError(f"`{name}` must be positive (got {v!r})")
    return v


def finite_array(name: str, value, shape) -> np.ndarray:
    """A C-contiguous float copy of ``value`` with ``shape``, every entry finite."""
    arr = check_shape(name, value, shape)
    if not np.all(np.isfinite(arr)):
        bad = int(np.flatnonzero(~np.isfinite(arr.ravel()))[0])
        raise ParameterError(f"all entries of `{name}` must be finite (entry {bad} is {arr.ravel()[bad]!r})")
    return np.array(arr, dtype=np.float64, order="C")


#: The largest count any option may be: the generated C holds counts in ``int64_t``.
MAX_INT = 2 ** 63 - 1


def positive_int(name: str, value, *, maximum: int | None = None) -> int:
    """``value`` as a positive ``int`` (at most ``maximum``, and never above :data:`MAX_INT`), or a
    :class:`ParameterError` naming ``name``."""
    if isinstance(value, bool) or not isinstance(value, numbers.Integral) or value < 1:
        raise ParameterError(f"`{name}` must be a positive integer (got {value!r})")
    limit = MAX_INT if maximum is None else min(maximum, MAX_INT)
    if value > limit:
        raise ParameterError(f"`{name}` must be at most {limit} (got {value!r})")
    return int(value)
