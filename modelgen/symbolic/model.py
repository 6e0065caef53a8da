"""First-order symbolic models, labelled matrices, and automatic linearisation."""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import numpy as np
import sympy as sp

from ..errors import ParameterError, ShapeError
from ..parameters import Catalogue, ParameterSet
from ..validation import check_shape

__all__ = ["LabelledMatrix", "Model", "Linearisation", "TIME", "lambdified", "jacobian"]

#: The independent variable; a right-hand side may depend on it explicitly.
TIME = sp.Symbol("t", real=True)


def lambdified(args, exprs, cse=True):
    """``sympy.lambdify(args, exprs)`` for numpy, every argument symbol first replaced by a Dummy: a model's symbol
    named like one of numpy's names (a parameter ``pi``, ``sin`` or ``exp``) would otherwise shadow it in the
    generated function (``pi * x`` computed with the parameter's value) or be called as a function. ``args`` are
    symbols and lists of symbols; ``exprs`` a list of expressions or a matrix; ``cse`` as sympy's."""
    flat = [s for a in args for s in (a if isinstance(a, (list, tuple)) else [a])]
    # named in argument order, so that the eliminated subexpressions (whose order sympy sorts by name) and with
    # them the floating-point operations are the same whenever the function is made
    subs = {s: sp.Dummy(f"arg{k:06d}") for k, s in enumerate(flat)}
    dummies = [[subs[s] for s in a] if isinstance(a, (list, tuple)) else subs[a] for a in args]
    exprs = exprs.xreplace(subs) if hasattr(exprs, "xreplace") else [sp.sympify(e).xreplace(subs) for e in exprs]
    return sp.lambdify(dummies, exprs, modules="numpy", cse=cse)


def jacobian(exprs, wrt) -> sp.Matrix:
    """The Jacobian of ``exprs`` by the symbols ``wrt`` where it exists, as the integrators need it between switches:
    the Dirac deltas of ``sign`` and ``Heaviside`` zero, ``floor`` and ``ceiling`` constant, ``Mod(a, b)`` and
    ``frac(a)`` differentiated as ``a - b floor(a/b)`` and ``a - floor(a)`` (sympy leaves their derivatives
    unevaluated, which neither C nor numpy can print)."""
    m = sp.Matrix(exprs)
    frozen = {}

    def freeze(e):
        d = sp.Dummy()
        frozen[d] = e
        return d

    if m.has(sp.floor, sp.ceiling, sp.Mod, sp.frac):
        m = m.replace(sp.Mod, lambda a, b: a - b * freeze(sp.floor(a / b)))
        m = m.replace(sp.frac, lambda a: a - freeze(sp.floor(a)))
        m = m.replace(lambda e: isinstance(e, (sp.floor, sp.ceiling)), freeze)
    J = m.jacobian(list(wrt)) if len(wrt) else sp.zeros(m.rows, 0)
    return J.xreplace(frozen).replace(sp.DiracDelta, lambda *args: sp.S.Zero)


class LabelledMatrix:
    """A symbolic matrix with the ordered labels of its rows and columns.

    Entries are sympy expressions in the parameter symbols of ``catalogue``;
    :meth:`numeric` evaluates them for a :class:`ParameterSet`.

    Parameters
    ----------
    name : str
        The name used in reports (``"A_tilde"``).
    expr : sympy.Matrix
        The entries.
    rows, cols : sequence of str
        Labels of the rows and columns, in order.
    catalogue : Catalogue
        Where the parameter symbols come from.
    """

    def __init__(self, name: str, expr, rows, cols, catalogue: Catalogue):
        self.name = name
        self.expr = sp.ImmutableMatrix(expr)
        self.rows = tuple(str(r) for r in rows)
        self.cols = tuple(str(c) for c in cols)
        self.catalogue = catalogue
        if self.expr.shape != (len(self.rows), len(self.cols)):
            raise ShapeError(
                f"`{name}`: expected ({len(self.rows)}, {len(self.cols)}) from its labels "
                f"but found {self.expr.shape}"
            )
        stray = self.expr.free_symbols - set(catalogue.symbols)
        if stray:
            hint = ("; time (modelgen.TIME) among them: a right-hand side that depends on time explicitly has no "
                    "time-invariant linearisation" if TIME in stray else "")
            raise ParameterError(f"`{name}` has symbols that are not parameters: {sorted(map(str, stray))}{hint}")

    @property
    def shape(self):
        return self.expr.shape

    @cached_property
    def _function(self):
        return lambdified([list(self.catalogue.symbols)], self.expr, cse=False)   # (a parameter named pi: no clash)

    def numeric(self, params: ParameterSet | None = None) -> np.ndarray:
        """The matrix evaluated at ``params`` (Appendix defaults when omitted)."""
        params = self._params(params)
        value = self._function(params.vector(self.catalogue.symbols))
        return np.array(value, dtype=float).reshape(self.shape)

    def _params(self, params):
        if params is None:
            return self.catalogue.defaults()
        if not isinstance(params, ParameterSet) or params.catalogue is not self.catalogue:
            raise ParameterError(f"`params` must be a ParameterSet of {self.catalogue.title}")
        return params

    def entry(self, row: str, col: str) -> sp.Expr:
        """The entry at the row and column with these labels."""
        return self.expr[self.rows.index(row), self.cols.index(col)]

    def __repr__(self):
        return f"LabelledMatrix({self.name!r}, {self.shape[0]}x{self.shape[1]})"


@dataclass(frozen=True)
class Linearisation:
    """The Jacobians of a model about an operating point: ``x' = A x + B1 u + B2 w``."""

    A: LabelledMatrix
    B1: LabelledMatrix
    B2: LabelledMatrix
    about: dict

    def point(self, params: ParameterSet | None = None) -> dict:
        """The operating point's values at ``params`` (the defaults when omitted), by name."""
        return _point_values(self.about, self.A.catalogue, self.A._params(params))


def _point_values(point: dict, catalogue, params) -> dict:
    """``{name: value}`` of an operating point ``{symbol: expression of the parameters}`` at ``params``."""
    params = params if params is not None else catalogue.defaults()
    subs = dict(zip(catalogue.symbols, params.vector(catalogue.symbols)))
    return {str(s): float(sp.sympify(v).xreplace(subs)) for s, v in point.items()}


class Model:
    """A model ``x' = f(t, x, u, w, p)`` written in sympy.

    Shaped like sympy's ``KanesMethod``: read-only properties for the
    equations, states, inputs and parameters, in a documented order, and
    linearisation as its own step returning labelled matrices.

    Parameters
    ----------
    name : str
        Identifier, also the name of its generated C code.
    states : sequence of sympy.Symbol
        The state vector ``x``, in order.
    inputs : sequence of sympy.Symbol
        The control inputs ``u`` (actuator forces), in order.
    road_inputs : sequence of sympy.Symbol
        The disturbance inputs ``w``, in order. A road (``SlantedBump``, ``Step``,
        ``SampledRoad``) gives them the rates of the road heights under the tyres,
        in the order lf, lr, rf, rr, and needs each to be the derivative of a
        road-height state (``z_r' = w``, read by the rest of the model), as the
        vehicle's are; a ``SampledInput`` gives them any signal as it is.
    rhs : sequence of sympy.Expr
        ``f``, one entry per state.
    catalogue : Catalogue
        The parameters, their defaults and rules.
    outputs : dict of str to sympy.Expr, optional
        Named output quantities (forces, deflections) as functions of
        ``t, x, u, w, p``.
    equilibrium : dict, optional
        Values of states and inputs at the operating point used by
        :meth:`linearise` (zero for every one not given).
    description : str, optional

    Raises
    ------
    ValueError
        If ``rhs`` has the wrong length, names repeat, or an expression uses a
        symbol that is neither a state, an input, a parameter nor time (the
        message lists the missing ones).
    """

    def __init__(self, name, states, inputs, road_inputs, rhs, catalogue: Catalogue, *,
                 outputs=None, equilibrium=None, description=""):
        self._name = name
        self._states = tuple(states)
        self._inputs = tuple(inputs)
        self._road_inputs = tuple(road_inputs)
        self._rhs = sp.ImmutableMatrix(list(rhs))
        self._catalogue = catalogue
        self._outputs = dict(outputs or {})
        self.description = description
        if self._rhs.shape != (len(self._states), 1):
            raise ValueError(f"`rhs` has {self._rhs.shape[0]} entries for {len(self._states)} states")
        names = [str(s) for s in self.states + self.inputs + self.road_inputs] + list(catalogue)
        repeated = sorted({n for n in names if names.count(n) > 1})
        if repeated:
            raise ValueError(f"names used twice among states, inputs and parameters: {repeated}")
        recorded = {str(sym): sym for sym in self.states + self.inputs}     # a result has these under their names
        clash = [str(k) for k, e in self._outputs.items()
                 if str(k) in recorded and sp.sympify(e) != recorded[str(k)]]  # (an output that is the signal: fine)
        if clash:       # a result is read by name: the output would hide the state or input recorded under it
            raise ParameterError(f"outputs of {self.name!r} named like its states or control inputs but not equal to "
                                 f"them: {clash}; a result reads every signal by its name, and has the state or input "
                                 f"under it already")
        self._check_coverage("rhs", list(self._rhs))
        for key, expr in self._outputs.items():
            self._check_coverage(f"output {key!r}", [expr])
        self._equilibrium = self._by_symbol(equilibrium, "equilibrium")

    def _by_symbol(self, values, what) -> dict:
        """``values`` (a mapping of states, inputs and road inputs, by symbol or by name) by symbol; a key that is
        none of them is refused, naming it (a name or a symbol of other assumptions was ignored before)."""
        symbols = {str(s): s for s in self.states + self.inputs + self.road_inputs}
        known = set(symbols.values())
        out = {}
        for key, value in dict(values or {}).items():
            symbol = symbols.get(key) if isinstance(key, str) else key if key in known else None
            if symbol is None:
                hint = (f" (a symbol {key!r} of other assumptions than the model's)"
                        if str(key) in symbols else "")
                raise ValueError(f"`{what}` of {self.name!r} sets {key!r}{hint}, which is not a state, input or road "
                                 f"input of the model (they are: {', '.join(symbols)})")
            if symbol in out:
                raise ValueError(f"`{what}` of {self.name!r} sets {str(symbol)!r} twice (by name and by symbol)")
            out[symbol] = value
        return out

    def _check_coverage(self, what, exprs):
        known = set(self.states + self.inputs + self.road_inputs + catalogue_symbols(self.catalogue)) | {TIME}
        missing = set().union(*(sp.sympify(e).free_symbols for e in exprs)) - known
        if missing:
            names = {str(s) for s in known - {TIME}}
            hints = [f"{n!r} is named as a symbol of the model but has other assumptions: use the model's own "
                     f"(a parameter's is catalogue.symbol({n!r}))" for n in sorted(map(str, missing)) if n in names]
            if "t" in map(str, missing):           # TIME is known: this t has other assumptions
                hints.append("time is modelgen.TIME, sympy.Symbol('t', real=True)")
            raise ValueError(f"{what} of model {self.name!r} uses unknown symbols: {sorted(map(str, missing))}"
                             + "".join(f"; {h}" for h in hints))

    # Read-only description ------------------------------------------------
    name = property(lambda self: self._name, doc="Identifier of the model.")
    states = property(lambda self: self._states, doc="State symbols, in order.")
    inputs = property(lambda self: self._inputs, doc="Control input symbols, in order.")
    road_inputs = property(lambda self: self._road_inputs, doc="Road input symbols, in order.")
    rhs = property(lambda self: self._rhs, doc="The right-hand side f as a column matrix.")
    catalogue = property(lambda self: self._catalogue, doc="The parameter catalogue.")
    outputs = property(lambda self: dict(self._outputs), doc="Named output expressions.")

    @property
    def parameters(self):
        """Parameter symbols, in catalogue order."""
        return catalogue_symbols(self.catalogue)

    @property
    def state_names(self):
        return tuple(map(str, self.states))

    @property
    def input_names(self):
        return tuple(map(str, self.inputs))

    @property
    def road_input_names(self):
        return tuple(map(str, self.road_inputs))

    def labelled(self, name, expr, rows, cols) -> LabelledMatrix:
        """A :class:`LabelledMatrix` over this model's parameters."""
        return LabelledMatrix(name, expr, rows, cols, self.catalogue)

    def operating_point(self, about=None) -> dict:
        """Values of every state and input at the operating point (zeros by default)."""
        point = {s: 0 for s in self.states + self.inputs + self.road_inputs}
        point.update(self._equilibrium)
        point.update(self._by_symbol(about, "about"))
        return point

    def operating_values(self, params: ParameterSet | None = None, about=None) -> dict:
        """The operating point's values at ``params`` (the defaults when omitted), by name: every state, input and
        road input, zero where the point does not set it."""
        return _point_values(self.operating_point(about), self.catalogue, params)

    def linearise(self, about=None, names=("A", "B1", "B2")) -> Linearisation:
        """Jacobians of :attr:`rhs` with respect to states, inputs and road inputs.

        Parameters
        ----------
        about : dict, optional
            Operating point overriding the model's equilibrium: values of states, inputs and road inputs, by
            symbol or by name (``{"z": -m g / k}``).
        names : tuple of str
            Names given to the three matrices.

        Raises
        ------
        ValueError
            If the operating point is not an equilibrium (``f != 0`` there), or ``about`` sets what is not a state,
        input or road input.
        """
        point = self.operating_point(about)
        residual = sp.simplify(self.rhs.subs(TIME, 0).xreplace(point))
        if any(e != 0 for e in residual):
            raise ParameterError(f"the operating point is not an equilibrium of {self.name!r}: f = {list(residual)}; "
                                 f"name the point it rests at (Model(..., equilibrium={{...}}), or about=)")
        blocks = []
        for label, wrt in zip(names, (self.states, self.inputs, self.road_inputs)):
            jac = jacobian(self.rhs, wrt).xreplace(point) if wrt else sp.zeros(len(self.states), 0)
            jac = jac.applyfunc(lambda e: sp.factor_terms(sp.cancel(e)))
            blocks.append(self.labelled(label, jac, self.state_names, map(str, wrt)))
        return Linearisation(*blocks, about=point)

    @cached_property
    def _numeric_rhs(self):
        args = [TIME, list(self.states), list(self.inputs), list(self.road_inputs), list(self.parameters)]
        return lambdified(args, list(self.rhs), cse=False)   # (a symbol named pi or sin shadows nothing)

    def evaluate_rhs(self, t, x, u, w, params: ParameterSet | None = None) -> np.ndarray:
        """``f(t, x, u, w, p)`` evaluated numerically (a reference, not a fast path)."""
        params = params or self.catalogue.defaults()
        x = check_shape("x", x, (len(self.states),))
        u = check_shape("u", u, (len(self.inputs),))
        w = check_shape("w", w, (len(self.road_inputs),))
        p = params.vector(self.parameters)
        return np.array(self._numeric_rhs(float(t), x, u, w, p), dtype=float)

    def __repr__(self):
        return (f"Model({self.name!r}: {len(self.states)} states, {len(self.inputs)} inputs, "
                f"{len(self.road_inputs)} road inputs, {len(self.catalogue)} parameters)")


def catalogue_symbols(catalogue: Catalogue) -> tuple:
    return catalogue.symbols
