"""The variables of a model's FMU: value references, causality, variability, units, event indicators, dependencies."""

from __future__ import annotations

import hashlib
import re
import unicodedata
import uuid
from dataclasses import dataclass

import sympy as sp

from ..codegen.blocks import cse_block
from ..codegen.render import check_emittable
from ..errors import BuildError
from ..parameters import RULE_INTERVALS
from ..symbolic.model import TIME, Model

__all__ = ["Variable", "Unit", "ModelNames", "FMUVariables", "SOLVER_STEP", "SOLVER_METHOD", "SOLVER_METHODS",
           "DEFAULT_STEP", "event_indicators", "fmu_variables", "base_unit"]

#: The Co-Simulation parameters the FMU adds to the model's own (no model name can take them: a model's
#: names are C identifiers, these have a dot).
SOLVER_STEP = "solver.step"
SOLVER_METHOD = "solver.method"
#: The fixed-step methods of the Co-Simulation loop, by the value of ``solver.method``.
SOLVER_METHODS = ("rk4", "kutta-merson")
#: The default internal step of the Co-Simulation loop, s.
DEFAULT_STEP = 1e-4

# The SI base units of FMI 2.0's BaseUnit element, and the derived units the catalogues use.
_BASE = ("kg", "m", "s", "A", "K", "mol", "cd", "rad")
_DERIVED = {"N": {"kg": 1, "m": 1, "s": -2}, "Pa": {"kg": 1, "m": -1, "s": -2}}
_FACTOR = re.compile(r"^([A-Za-z]+)(?:\^(-?\d+(?:\.\d+)?))?$")


@dataclass(frozen=True)
class Variable:
    """One ScalarVariable of ``modelDescription.xml``.

    ``index`` is its 1-based position in ModelVariables (what ``derivative``
    and the ModelStructure refer to); ``vr`` its value reference among the
    variables of its ``type``.
    """

    name: str
    type: str
    vr: int
    index: int
    causality: str
    variability: str
    initial: str | None
    start: float | int | None
    unit: str
    description: str
    derivative: int | None = None
    minimum: float | int | None = None
    maximum: float | int | None = None


@dataclass(frozen=True)
class Unit:
    """A unit of UnitDefinitions: its name and, when it can be read, its SI base-unit exponents."""

    name: str
    exponents: tuple | None      # ((base unit, exponent), ...) or None when the name is not a product of units


def base_unit(name: str):
    """The SI base-unit exponents of a unit written as a product of powers (``"N s/m"``, ``"m^2/(s Pa^0.5)"``).

    Returns ``((base, exponent), ...)`` in FMI's order, ``()`` for the
    dimensionless ``"1"``, and ``None`` for anything else (``"-"``, two
    readings separated by a comma, a fractional power, which FMI's integer
    exponents cannot state), which is then declared without a BaseUnit.
    """
    text = name.strip()
    if text == "1":
        return ()
    if not text or "," in text:
        return None
    total: dict = {}

    def add(part, sign):
        for factor in part.split():
            if factor == "1":
                continue
            hit = _FACTOR.match(factor)
            if not hit or (hit.group(1) not in _BASE and hit.group(1) not in _DERIVED):
                return False
            power = sign * float(hit.group(2) or 1)
            for base, e in _DERIVED.get(hit.group(1), {hit.group(1): 1}).items():
                total[base] = total.get(base, 0.0) + e * power
        return True

    numerator, slash, denominator = text.partition("/")
    denominator = denominator.strip()
    if denominator.startswith("(") and denominator.endswith(")"):
        denominator = denominator[1:-1]
    if "(" in numerator + denominator or ")" in numerator + denominator or "/" in denominator:
        return None
    if not add(numerator, 1) or (slash and not add(denominator, -1)):
        return None
    if not all(float(e).is_integer() for e in total.values()):
        return None                      # FMI's BaseUnit exponents are integers (Pa^0.5 has none)
    return tuple((base, int(total[base])) for base in _BASE if total.get(base))


def event_indicators(model: Model) -> tuple:
    """The switching functions of ``model``'s right-hand side: where it is discontinuous, each crosses zero.

    A condition ``a < b`` (``<=``, ``>``, ``>=``) of a ``Piecewise`` gives
    ``a - b``; ``Heaviside(a)`` and ``sign(a)`` give ``a``. ``Abs``, ``Max``
    and ``Min`` are continuous and give none. Duplicates (and their
    negatives) are listed once, in a deterministic order.
    """
    found = []
    seen = set()

    def keep(expr):
        expr = sp.sympify(expr)
        if expr.is_number or expr in seen or -expr in seen:
            return
        seen.add(expr)
        found.append(expr)

    for f in model.rhs:
        for pw in sorted(f.atoms(sp.Piecewise), key=sp.default_sort_key):
            for _, cond in pw.args:
                for rel in sorted(sp.sympify(cond).atoms(sp.core.relational.Relational), key=sp.default_sort_key):
                    if isinstance(rel, (sp.StrictLessThan, sp.LessThan, sp.StrictGreaterThan, sp.GreaterThan)):
                        keep(rel.lhs - rel.rhs)
        for fn in (sp.Heaviside, sp.sign):
            for atom in sorted(f.atoms(fn), key=sp.default_sort_key):
                keep(atom.args[0])
    return tuple(found)


def _check_name(kind: str, name: str, model: str) -> None:
    if not isinstance(name, str) or not name.strip():
        raise BuildError(f"{kind} name {name!r} of model {model!r} is not a valid FMI variable name (it is empty)")
    bad = [c for c in name if unicodedata.category(c) in ("Cc", "Cs", "Cn")]
    if bad:
        raise BuildError(f"{kind} name {name!r} of model {model!r} is not a valid FMI variable name: it holds the "
                         f"control or unassigned character U+{ord(bad[0]):04X}")


def _positions(symbols, index_of) -> tuple:
    return tuple(sorted(index_of[s] for s in symbols if s in index_of))


@dataclass(frozen=True)
class ModelNames:
    """The names and defaults of a model in the order of its generated C (what the FMU templates read as ``m``)."""

    name: str
    description: str
    states: tuple
    inputs: tuple
    road_inputs: tuple
    parameters: tuple
    defaults: tuple
    outputs: tuple

    @property
    def prefix(self) -> str:
        return self.name

    @property
    def macro(self) -> str:
        return self.name.upper()

    @classmethod
    def of(cls, model: Model) -> "ModelNames":
        params = tuple(str(s) for s in model.parameters)
        return cls(model.name, model.description, model.state_names, model.input_names, model.road_input_names,
                   params, tuple(float(model.catalogue[n].value) for n in params), tuple(model.outputs))


@dataclass(frozen=True)
class FMUVariables:
    """Everything the FMU templates need besides the model's own C (see :func:`fmu_variables`)."""

    cmodel: ModelNames
    guid: str
    variables: tuple
    parameters: tuple
    states: tuple
    derivatives: tuple
    inputs: tuple
    outputs: tuple
    solver: tuple
    units: tuple
    rules: tuple                 # per parameter: 0 finite, 1 nonnegative, 2 positive
    indicators: tuple            # sympy expressions
    indicator_block: object      # CodeBlock z[NZ]
    input_jacobian: object       # CodeBlock d dx / d [u, w], row-major NX x (NU + NW)
    output_jacobian: object      # CodeBlock d out / d [x, u, w], row-major NOUT x (NX + NU + NW)
    output_dependencies: tuple   # per output: positions of the states and inputs it depends on
    derivative_dependencies: tuple
    initial_dependencies: dict   # index -> positions (states, inputs and parameters)

    @property
    def n_indicators(self) -> int:
        return len(self.indicators)


def _jacobian(exprs, symbols) -> list:
    """Row-major ``d exprs / d symbols``, differentiating only where a symbol occurs, Dirac deltas taken as zero
    (as :func:`~modelgen.codegen.render.state_jacobian` does: the Jacobian is wanted away from the switches)."""
    out = []
    for e in exprs:
        free = e.free_symbols
        for s in symbols:
            d = e.diff(s) if s in free else sp.S.Zero
            out.append(d.replace(sp.DiracDelta, lambda *args: sp.S.Zero) if d.has(sp.DiracDelta) else d)
    return out


def fmu_variables(model: Model) -> FMUVariables:
    """The ScalarVariables, units, event indicators and model structure of the FMU of ``model``.

    Value references, per type, in this order: the parameters (catalogue
    order), the states, their derivatives, the control inputs, the
    disturbance inputs, the outputs, then ``solver.step`` (Real);
    ``solver.method`` is Integer 0.

    Raises
    ------
    BuildError
        If a name is not a valid FMI variable name (empty, or holding a
        control character) or two variables would have one name.
    ValueError
        If the model cannot be emitted as C (see :func:`~modelgen.codegen.render.describe`).
    """
    check_emittable(model)
    cm = ModelNames.of(model)
    for kind, names in (("output", cm.outputs), ("state", cm.states), ("input", cm.inputs),
                        ("disturbance input", cm.road_inputs), ("parameter", cm.parameters)):
        for n in names:
            _check_name(kind, n, model.name)
    cat = model.catalogue
    rows = []

    def add(name, type_, causality, variability, initial, start, unit="", description="", derivative=None,
            minimum=None, maximum=None):
        vr = sum(1 for r in rows if r.type == type_)
        v = Variable(name, type_, vr, len(rows) + 1, causality, variability, initial, start, unit, description,
                     derivative, minimum, maximum)
        rows.append(v)
        return v

    rules = []
    params = []
    for name in cm.parameters:
        spec = cat[name]
        rules.append({"finite": 0, "nonnegative": 1, "positive": 2}[spec.rule])
        low, high = RULE_INTERVALS[spec.rule]         # what modelgen accepts, which the unit checks too
        params.append(add(name, "Real", "parameter", "tunable", "exact", float(spec.value), spec.unit,
                          spec.description, minimum=low, maximum=high))
    states = [add(n, "Real", "local", "continuous", "exact", 0.0, description=f"state {n}") for n in cm.states]
    derivs = [add(f"der({n})", "Real", "local", "continuous", None, None, description=f"time derivative of {n}",
                  derivative=s.index) for n, s in zip(cm.states, states)]
    inputs = [add(n, "Real", "input", "continuous", None, 0.0, description="control input") for n in cm.inputs]
    inputs += [add(n, "Real", "input", "continuous", None, 0.0, description="disturbance input")
               for n in cm.road_inputs]
    outputs = [add(n, "Real", "output", "continuous", None, None, description="model output") for n in cm.outputs]
    solver = [add(SOLVER_STEP, "Real", "parameter", "fixed", "exact", DEFAULT_STEP, "s",
                  "Co-Simulation: the internal fixed step (the communication step is split into equal steps "
                  "no longer than this)"),
              add(SOLVER_METHOD, "Integer", "parameter", "fixed", "exact", 0, "",
                  "Co-Simulation: the fixed-step method, "
                  + ", ".join(f"{i} {m}" for i, m in enumerate(SOLVER_METHODS)),
                  minimum=0, maximum=len(SOLVER_METHODS) - 1)]
    names = [r.name for r in rows]
    repeated = sorted({n for n in names if names.count(n) > 1})
    if repeated:
        raise BuildError(f"model {model.name!r}: the FMU would have two variables named {repeated[0]!r} "
                         f"(an output or state named like another variable, or like der(state)); rename it")
    units = []
    for u in dict.fromkeys(r.unit for r in rows if r.unit):
        units.append(Unit(u, base_unit(u)))

    # Structure: which states and inputs every derivative and output depends on (structurally, from the
    # free symbols), and the analytic Jacobians behind fmi2GetDirectionalDerivative.
    index_of = {}
    for s, v in zip(model.states, states):
        index_of[s] = v.index
    for s, v in zip(list(model.inputs) + list(model.road_inputs), inputs):
        index_of[s] = v.index
    param_index = {s: v.index for s, v in zip(model.parameters, params)}
    out_exprs = [sp.sympify(e) for e in model.outputs.values()]
    deriv_deps = tuple(_positions(f.free_symbols, index_of) for f in model.rhs)
    out_deps = tuple(_positions(e.free_symbols, index_of) for e in out_exprs)
    initial = {}
    for v, e in list(zip(outputs, out_exprs)) + list(zip(derivs, model.rhs)):
        initial[v.index] = tuple(sorted(_positions(e.free_symbols, index_of)
                                        + _positions(e.free_symbols, param_index)))
    slots = {TIME: "t"}
    for array, symbols in (("x", model.states), ("u", model.inputs), ("w", model.road_inputs),
                           ("p", model.parameters)):
        slots.update({s: f"{array}[{i}]" for i, s in enumerate(symbols)})
    knowns_in = list(model.inputs) + list(model.road_inputs)
    knowns = list(model.states) + knowns_in
    jac_in = _jacobian(list(model.rhs), knowns_in)
    jac_out = _jacobian(out_exprs, knowns)
    indicators = event_indicators(model)
    z_block = cse_block(list(indicators), slots, prefix="zt")
    in_block = cse_block(jac_in, slots, skip_zeros=True, prefix="jt")
    out_block = cse_block(jac_out, slots, skip_zeros=True, prefix="ot")
    digest = hashlib.sha256()
    for part in (cm.name, repr(cm.defaults), repr(names), repr(model.rhs), repr(out_exprs), repr(indicators)):
        digest.update(part.encode() + b"\0")
    guid = "{" + str(uuid.UUID(bytes=digest.digest()[:16])) + "}"
    return FMUVariables(cm, guid, tuple(rows), tuple(params), tuple(states), tuple(derivs), tuple(inputs),
                        tuple(outputs), tuple(solver), tuple(units), tuple(rules), indicators, z_block, in_block,
                        out_block, out_deps, deriv_deps, initial)
