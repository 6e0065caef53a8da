"""The runs of a parameter sweep: a full-factorial grid, a table of samples, or a seeded random design."""

from __future__ import annotations

import difflib
import math
import numbers

import numpy as np

from ..errors import ParameterError
from ..validation import finite_float, positive_int

__all__ = ["Design", "Samples", "Uniform", "Normal", "LatinHypercube", "RunTable", "run_table", "MAX_RUNS"]

#: The most runs one sweep may have: a grid whose product is larger is refused before anything is allocated.
MAX_RUNS = 50_000_000


def _values(name, values) -> np.ndarray:
    """``values`` as a 1-D finite float array named ``name`` in the messages."""
    if isinstance(values, (str, bytes)):
        raise ParameterError(f"`{name}` must be numbers (got the string {values!r})")
    try:
        arr = np.atleast_1d(np.asarray(values, dtype=float))
    except (TypeError, ValueError):
        raise ParameterError(f"`{name}` must be numbers (got {values!r})") from None
    if arr.ndim != 1:
        raise ParameterError(f"`{name}` must be one-dimensional (got shape {arr.shape})")
    if arr.size and not np.all(np.isfinite(arr)):
        bad = int(np.flatnonzero(~np.isfinite(arr))[0])
        raise ParameterError(f"`{name}` must be finite (entry {bad} is {arr[bad]!r})")
    return arr


def _check_names(names, known, where) -> None:
    for name in names:
        if not isinstance(name, str) or name not in known:
            close = difflib.get_close_matches(str(name), list(known), n=1)
            hint = f"; did you mean {close[0]!r}?" if close else ""
            raise ParameterError(f"{where}: unknown parameter {name!r}{hint} (known: {', '.join(known)})")


class Design:
    """A set of runs over some of a model's parameters.

    A subclass provides
    -------------------
    names : tuple of str
        The parameters it varies, in column order.
    n : int
        The number of runs.
    kind : str
        ``"samples"`` (a table: each run its own row) for every design here.
    columns() -> dict of str to ndarray (n,)
        The values of each parameter, one entry per run; the same on every call.
    """

    kind = "samples"
    names: tuple = ()
    n: int = 0

    def columns(self) -> dict:
        raise NotImplementedError

    def describe(self) -> str:
        return f"{type(self).__name__}({', '.join(self.names)}; n={self.n})"


class Samples(Design):
    """A table of runs given column by column: ``{name: values}``, every column the same length (or a DataFrame).

    Raises
    ------
    ParameterError
        For no columns, columns of different lengths, no rows, or values
        that are not finite numbers.
    """

    def __init__(self, table):
        if hasattr(table, "columns") and hasattr(table, "to_numpy"):        # a pandas DataFrame
            table = {str(c): table[c].to_numpy() for c in table.columns}
        if not hasattr(table, "items"):
            raise ParameterError(f"`params` samples must be a mapping of name to values or a DataFrame "
                                 f"(got {type(table).__name__})")
        cols = {name: _values(f"params[{name!r}]", v) for name, v in table.items()}
        if not cols:
            raise ParameterError("`params` is a table of samples with no columns")
        lengths = {name: c.size for name, c in cols.items()}
        if len(set(lengths.values())) != 1:
            raise ParameterError(f"`params` samples must have columns of one length (got {lengths})")
        n = next(iter(lengths.values()))
        if n == 0:
            raise ParameterError("`params` is a table of samples with no rows")
        self.names, self.n, self._cols = tuple(cols), n, cols

    def columns(self) -> dict:
        return {k: v.copy() for k, v in self._cols.items()}


def _seed(seed):
    if seed is None:
        return None
    if isinstance(seed, bool) or not isinstance(seed, numbers.Integral) or seed < 0:
        raise ParameterError(f"`seed` must be a non-negative integer or None (got {seed!r})")
    return int(seed)


class _Random(Design):
    """What the seeded designs share: ``{name: (a, b)}``, a count and a seed."""

    what = "(low, high)"

    def __init__(self, spec, *, n, seed):
        if not hasattr(spec, "items") or not spec:
            raise ParameterError(f"`{type(self).__name__}` needs a non-empty mapping of parameter name to "
                                 f"{self.what} (got {spec!r})")
        pairs = {}
        for name, pair in spec.items():
            try:
                a, b = pair
            except (TypeError, ValueError):
                raise ParameterError(f"`{type(self).__name__}`[{name!r}] must be a pair {self.what} "
                                     f"(got {pair!r})") from None
            pairs[name] = self._check(name, finite_float(f"{name} {self.what}[0]", a),
                                      finite_float(f"{name} {self.what}[1]", b))
        self.names = tuple(pairs)
        self.pairs = pairs
        self.n = positive_int("n", n, maximum=MAX_RUNS)
        self.seed = _seed(seed)

    def _check(self, name, low, high):
        if not low < high:
            raise ParameterError(f"`{type(self).__name__}`[{name!r}]: the low end {low!r} must be below "
                                 f"the high end {high!r}")
        return low, high

    def describe(self) -> str:
        ranges = ", ".join(f"{k} {a:g}..{b:g}" for k, (a, b) in self.pairs.items())
        return f"{type(self).__name__}({ranges}; n={self.n}, seed={self.seed})"


class Uniform(_Random):
    """Independent uniform samples: ``Uniform({"k_f": (10000, 20000)}, n=1000, seed=1)``.

    Parameters
    ----------
    bounds : mapping of str to (low, high)
    n : int
        Runs (> 0).
    seed : int or None
        The seed of :func:`numpy.random.default_rng` (``None``: fresh entropy,
        a design that differs on every call).
    """

    def columns(self) -> dict:
        u = np.random.default_rng(self.seed).random((self.n, len(self.names)))
        return {k: a + (b - a) * u[:, i] for i, (k, (a, b)) in enumerate(self.pairs.items())}


class LatinHypercube(Uniform):
    """A Latin hypercube over the box ``bounds`` (:class:`scipy.stats.qmc.LatinHypercube`), ``n`` runs, seeded.

    Every parameter's range is cut into ``n`` equal strata and each stratum
    holds exactly one run: a better cover of the box than as many uniform
    samples.
    """

    def columns(self) -> dict:
        from scipy.stats import qmc

        rng = np.random.default_rng(self.seed)
        try:
            sampler = qmc.LatinHypercube(len(self.names), rng=rng)
        except TypeError:                                      # scipy < 1.15 calls it `seed`
            sampler = qmc.LatinHypercube(len(self.names), seed=rng)
        u = sampler.random(self.n)
        return {k: a + (b - a) * u[:, i] for i, (k, (a, b)) in enumerate(self.pairs.items())}


class Normal(_Random):
    """Independent normal samples: ``Normal({"M_s": (876, 40)}, n=1000, seed=1)``, each ``(mean, standard deviation)``.

    A draw that breaks a parameter's rule (a negative mass) is a run the
    sweep refuses: its row says so.
    """

    what = "(mean, std)"

    def _check(self, name, mean, std):
        if not std > 0:
            raise ParameterError(f"`Normal`[{name!r}]: the standard deviation must be positive (got {std!r})")
        return mean, std

    def columns(self) -> dict:
        z = np.random.default_rng(self.seed).standard_normal((self.n, len(self.names)))
        return {k: m + s * z[:, i] for i, (k, (m, s)) in enumerate(self.pairs.items())}

    def describe(self) -> str:
        spec = ", ".join(f"{k} {m:g}+-{s:g}" for k, (m, s) in self.pairs.items())
        return f"Normal({spec}; n={self.n}, seed={self.seed})"


class RunTable:
    """The sweep's parameter sets: the varied names, one column per name, and how they were made.

    Attributes
    ----------
    names : tuple of str
    columns : dict of str to ndarray (n,)
    n : int
    kind : {'grid', 'samples'}
    axes : dict of str to list of float
        The grid's axes (empty for samples): run ``j`` is the product's
        ``j``-th combination, the last axis varying fastest.
    description : str
    """

    def __init__(self, names, columns, kind, axes, description):
        self.names, self.columns, self.kind, self.axes = tuple(names), columns, kind, axes
        self.n = len(next(iter(columns.values())))
        self.description = description


def _grid(grid) -> RunTable:
    if not grid:
        raise ParameterError("`params` is an empty grid: give at least one parameter and its values")
    axes = {name: _values(f"params[{name!r}]", v) for name, v in grid.items()}
    for name, v in axes.items():
        if v.size == 0:
            raise ParameterError(f"`params[{name!r}]`: the grid axis has no values")
    n = math.prod(v.size for v in axes.values())
    if n > MAX_RUNS:
        raise ParameterError(f"`params`: the grid has {n} runs, more than {MAX_RUNS}")
    mesh = np.meshgrid(*axes.values(), indexing="ij")
    columns = {name: m.ravel().copy() for name, m in zip(axes, mesh)}
    shape = " x ".join(str(v.size) for v in axes.values())
    return RunTable(axes, columns, "grid", {k: v.tolist() for k, v in axes.items()},
                    f"grid {' x '.join(axes)} ({shape})")


def run_table(params, parameter_names) -> RunTable:
    """The runs ``params`` asks for, over parameters of ``parameter_names``, validated.

    Parameters
    ----------
    params : dict, DataFrame or Design
        A dict of name to values is a full-factorial grid (the last name
        varies fastest); a DataFrame or :class:`Samples` is a table, one run
        a row; :class:`Uniform`, :class:`Normal`, :class:`LatinHypercube`
        are seeded random designs.
    parameter_names : sequence of str
        The model's parameters.

    Raises
    ------
    ParameterError
        For an unknown parameter, an empty grid or axis, an empty table, or
        values that are not finite numbers.
    """
    known = tuple(parameter_names)
    if isinstance(params, Design):
        design = params
    elif hasattr(params, "columns") and hasattr(params, "to_numpy"):
        design = Samples(params)
    elif isinstance(params, dict):
        _check_names(params, known, "`params`")
        return _grid(params)
    else:
        raise ParameterError(f"`params` must be a grid (dict of name to values), a DataFrame of samples or a "
                             f"design (Samples, Uniform, Normal, LatinHypercube); got {type(params).__name__}")
    _check_names(design.names, known, "`params`")
    columns = design.columns()
    return RunTable(design.names, columns, design.kind, {}, design.describe())
