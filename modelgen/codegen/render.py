"""C code generation: sympy expressions -> common subexpressions -> C statements -> jinja2 templates."""

from __future__ import annotations

import json
import re
import textwrap
from dataclasses import dataclass, field
from pathlib import Path

import jinja2
import sympy as sp
from sympy.core.function import AppliedUndef

from ..symbolic.model import TIME, Model, jacobian
from .blocks import CPrinter, CodeBlock, cse_block, shared_cse
from .constants import LANES, MAX_BLOCKS, MAX_CONTROLLER, METHOD_CODES, ROAD_KINDS, STATUS, STOP_POLL_STEPS
from .paths import TEMPLATES

__all__ = [
    "TEMPLATES",
    "CPrinter",
    "CodeBlock",
    "CModel",
    "cse_block",
    "shared_cse",
    "check_emittable",
    "constants_context",
    "describe",
    "render",
    "template_environment",
    "count_flops",
    "function_body",
    "lane_form",
    "small_angle_test",
    "road_state_indices",
    "state_jacobian",
]

# Templates rendered for every model, and the file each becomes ({name} is the model name).
_FILES = (
    ("model.h.j2", "{name}.h"),
    ("model.c.j2", "{name}_model.c"),
    ("simulate.c.j2", "{name}_simulate.c"),
    ("lanes.c.j2", "{name}_lanes.c"),
    ("meta.json.j2", "{name}.json"),
)

_C_IDENTIFIER = re.compile(r"^[A-Za-z_][A-Za-z0-9_]*$")

# C99's keywords (and the common macros of math.h) that no name of a model may take.
_C_RESERVED = frozenset("""auto break case char const continue default do double else enum extern float for goto if
inline int long register restrict return short signed sizeof static struct switch typedef union unsigned void
volatile while _Bool _Complex _Imaginary NAN INFINITY""".split())

# Constructs that have no C: the printer would refuse them deep inside the rendering.
_UNPRINTABLE = (sp.Integral, sp.Derivative, sp.Sum, sp.Product, sp.Limit, AppliedUndef)


def _check_emittable(model: Model) -> None:
    """Refuse, naming the culprit, what cannot become C: bad names, no states, unprintable expressions."""
    if not model.states:
        raise ValueError(f"model {model.name!r} has no states: there is nothing to integrate")
    kinds = (("state", model.state_names), ("input", model.input_names), ("disturbance input", model.road_input_names),
             ("parameter", [str(s) for s in model.parameters]))
    for n in model.outputs:               # outputs are labels (``phi'``), written only in comments and the JSON
        if not isinstance(n, str) or not n.isprintable() or "*/" in n or '"' in n or "\\" in n:
            raise ValueError(f"output name {n!r} of model {model.name!r} cannot be written in a C comment and "
                             f"the JSON (printable text without */, quotes or backslashes)")
    for kind, names in kinds:
        for n in names:
            if not _C_IDENTIFIER.match(n):
                raise ValueError(f"{kind} name {n!r} of model {model.name!r} is not a C identifier "
                                 f"(letters, digits and _, not starting with a digit)")
            if n in _C_RESERVED:
                raise ValueError(f"{kind} name {n!r} of model {model.name!r} is a C keyword; rename it")
            if n == str(TIME):
                raise ValueError(f"{kind} name {n!r} of model {model.name!r} is the generated name of time; "
                                 f"rename it (time is modelgen.symbolic.model.TIME)")
    exprs = [(f"rhs[{i}] (d{n}/dt)", e) for i, (n, e) in enumerate(zip(model.state_names, model.rhs))]
    exprs += [(f"output {k!r}", sp.sympify(e)) for k, e in model.outputs.items()]
    from .blocks import CPrinter
    printer = CPrinter({})
    for where, expr in exprs:
        bad = expr.atoms(*_UNPRINTABLE)
        if bad:
            culprit = sorted(map(str, bad))[0]
            raise ValueError(f"{where} of model {model.name!r} contains {culprit}, which has no C form (an "
                             f"unevaluated integral, derivative, sum or limit, or a function with no definition); "
                             f"write it out in closed form")
        seen = set()
        for call in expr.atoms(sp.Function):                 # a function the C printer has no form for (besselj)
            kind = type(call)
            if kind in seen or _has_printer(printer, kind):
                continue
            seen.add(kind)
            try:                                             # printed itself only where the quick look says no
                printer.doprint(call)
            except NotImplementedError:
                raise ValueError(f"{where} of model {model.name!r} contains {call}: the C printer has no form for "
                                 f"{kind.__name__} (math.h has no such function); write it in functions C has, "
                                 f"or approximate it") from None


def _has_printer(printer, kind) -> bool:
    """Whether ``printer`` has a method of its own for the function class ``kind`` (or one of its bases below
    ``Function``), or names it among its known functions: what its dispatch finds before the generic
    ``_print_Function``, which refuses any other in strict mode."""
    for klass in kind.__mro__:
        if klass is sp.Function:
            break
        if hasattr(printer, f"_print_{klass.__name__}"):
            return True
    return kind.__name__ in getattr(printer, "known_functions", {})


def check_emittable(model: Model) -> None:
    """Refuse a model that cannot become C, naming the culprit (the checks of :func:`describe`, without its CSE).

    Raises
    ------
    ValueError
        As :func:`describe` does.
    """
    if not isinstance(model.name, str) or not _C_IDENTIFIER.match(model.name) or model.name in _C_RESERVED:
        raise ValueError(f"model name {model.name!r} is not a C identifier (or is a C keyword)")
    _check_emittable(model)


def state_jacobian(model: Model) -> sp.Matrix:
    """``df/dx`` of the model, with the Dirac deltas of ``sign`` and ``Heaviside`` taken as zero.

    A numerical Jacobian is wanted away from the switching surfaces, where
    the derivative of ``sign(x)`` is zero; its delta at ``x = 0`` has no
    finite value to print.
    """
    own = getattr(model, "generated_jacobian", None)
    if own is not None:                   # a model that supplies its own (modelgen.symbolic.sensitivity)
        return own()
    return jacobian(model.rhs, model.states)


def road_state_indices(model: Model) -> tuple:
    """For each road input, the index of the state whose derivative it is (``-1`` if none).

    The simulators set these states to the road heights they evaluate
    instead of integrating the road velocity (an integrated road height
    drifts: after a bump it does not return exactly to zero).
    """
    out = []
    for w in model.road_inputs:
        hits = [i for i, f in enumerate(model.rhs) if f == w]
        out.append(hits[0] if len(hits) == 1 else -1)
    return tuple(out)


def _symbol_slots(model: Model) -> dict:
    slots = {TIME: "t"}
    for array, symbols in (("x", model.states), ("u", model.inputs), ("w", model.road_inputs),
                           ("p", model.parameters)):
        slots.update({s: f"{array}[{i}]" for i, s in enumerate(symbols)})
    return slots


def _wrap(prefix: str, names, width=96) -> list[str]:
    text = prefix + ", ".join(names) if names else prefix + "(none)"
    return textwrap.wrap(text, width, subsequent_indent=" " * 8, break_on_hyphens=False) or [prefix]


@dataclass
class CModel:
    """Everything the templates need to emit one model (see :func:`describe`)."""

    name: str
    description: str
    states: tuple
    inputs: tuple
    road_inputs: tuple
    parameters: tuple
    defaults: tuple
    outputs: tuple
    road_states: tuple
    rhs: CodeBlock
    jacobian: CodeBlock
    output_block: CodeBlock
    rhs_outputs: CodeBlock          # the right-hand side and the outputs in one (shared_cse)
    comments: dict = field(default_factory=dict)
    rules: tuple = ()               # each parameter's rule and unit (its catalogue's), for the compiled backend
    units: tuple = ()

    @property
    def rhs_flops(self) -> dict:
        """Operations of one right-hand-side evaluation, counted from the C it prints as."""
        return count_flops("\n".join(self.rhs.lines("dx")))

    @property
    def rhs_outputs_flops(self) -> dict:
        """Operations of the right-hand side and every output in one (a recorded step's first stage)."""
        return count_flops("\n".join(self.rhs_outputs.lines("dx", "out")))

    @property
    def prefix(self):
        return self.name

    @property
    def macro(self):
        return self.name.upper()


def describe(model: Model) -> CModel:
    """Collect the symbol orders and the CSE'd C code of ``model``'s right-hand side, Jacobian and outputs.

    The right-hand side and the outputs come from one CSE (:func:`shared_cse`): each alone, and both in
    one function whose shared temporaries are computed once, with the bits of each alone.

    Raises
    ------
    ValueError
        If the model name or a state, input or parameter name is not
        a C identifier, is a C keyword or is ``t`` (the generated name of
        time), the model has no states, an expression has no C form (an
        unevaluated ``Integral``, an undefined ``Function``), or uses a
        symbol that is not a state, input, road input, parameter or time
        (all checked before any C is written; the message names the culprit).
    """
    check_emittable(model)
    slots = _symbol_slots(model)
    outputs = model.outputs
    rhs, out, rhs_out = shared_cse([list(model.rhs), list(outputs.values())], slots)
    jac = cse_block(list(state_jacobian(model)), slots, skip_zeros=True)
    n = len(model.states)
    comments = {
        "t": ["t: time, s"],
        "x": _wrap(f"x[{n}]: ", model.state_names),
        "dx": [f"dx[{n}]: time derivatives of x, in the order of x"],
        "u": _wrap(f"u[{len(model.inputs)}]: ", model.input_names),
        "w": _wrap(f"w[{len(model.road_inputs)}]: ", model.road_input_names),
        "p": _wrap(f"p[{len(model.parameters)}]: ", [str(s) for s in model.parameters]),
        "jac": [f"jac[{n}*{n}]: row-major, jac[i*{n} + j] = d dx[i] / d x[j]"],
        "out": _wrap(f"out[{len(outputs)}]: ", list(outputs)),
    }
    defaults = tuple(float(model.catalogue[str(s)].value) for s in model.parameters)
    rules = tuple(model.catalogue[str(s)].rule for s in model.parameters)
    units = tuple(model.catalogue[str(s)].unit for s in model.parameters)
    return CModel(model.name, model.description, model.state_names, model.input_names,
                  model.road_input_names, tuple(str(s) for s in model.parameters), defaults,
                  tuple(outputs), road_state_indices(model), rhs, jac, out, rhs_out, comments, rules, units)


def _c_macro(name: str) -> str:
    """``"kutta-merson"`` -> ``"KUTTA_MERSON"``: the C macro suffix of a constant's name."""
    macro = name.upper().replace("-", "_")
    if not _C_IDENTIFIER.match(macro):
        raise ValueError(f"constant name {name!r} does not make a C macro name")
    return macro


def _enum(table: dict, what: str) -> dict:
    # The C compares against the first and last code and zero-fills its status, so every table must
    # number its entries 0, 1, ..., n-1.
    if sorted(table.values()) != list(range(len(table))):
        raise ValueError(f"{what} must be numbered 0..{len(table) - 1}, found {sorted(table.values())}")
    return dict(table)


def constants_context() -> dict:
    """The constants of :mod:`modelgen.codegen.constants`, as every template receives them (``c``).

    Raises
    ------
    ValueError
        If an enumeration is not numbered 0..n-1 (the generated C relies on
        it) or the ``ok`` status is not 0.
    """
    if STATUS.get("ok") != 0:
        raise ValueError(f"the 'ok' status must be 0 (the C zero-fills its status), found {STATUS.get('ok')!r}")
    return {"method_codes": _enum(METHOD_CODES, "METHOD_CODES"), "road_kinds": _enum(ROAD_KINDS, "ROAD_KINDS"),
            "status": _enum(STATUS, "STATUS"), "max_controller": int(MAX_CONTROLLER),
            "stop_poll_steps": int(STOP_POLL_STEPS), "lanes": int(LANES), "max_blocks": int(MAX_BLOCKS)}


_ARRAY_SLOT = re.compile(r"(?<![\w\]])(x|u|w|p)\[(\d+)\]")
_ASSIGNMENT = re.compile(r"^(dx|out)\[(\d+)\] = ")
_TRIG_CALL = re.compile(r"(?<![\w.])mg_(sin|cos|sincos)\(")


def lane_form(lines, small_angles=False) -> list[str]:
    """Generated C statements rewritten for the batch kernel's lane loop (``templates/lanes.c.j2``).

    Every array element read (``x[3]``, ``p[12]``) is loaded once into a local (``const double x_3 =
    x[3 * NL + l];``, entry 3 of lane ``l``) ahead of the statements, so that the conditional
    expressions of a switching law hold no memory access and the compiler can turn them into vector
    selects; every assignment ``dx[3] = ...`` stores to ``dx[3 * NL + l]``; and ``mg_sin(``,
    ``mg_cos(`` and ``mg_sincos(`` become the kernel's vectorisable ``K(mg_sin)(&bad, `` and so on
    (``K`` names the instruction set's copy), which flag an argument beyond their range (where the
    scalar functions take libm's). With ``small_angles`` the ``mg_sincos`` calls become
    ``K(mg_sincos_small)(`` instead, for a loop whose angles are all below pi/4 (:func:`small_angle_test`).
    The rest of each statement is unchanged, so every lane computes what the scalar code does, bit for bit.
    """
    used, body = {}, []
    for line in lines:
        target = ""
        m = _ASSIGNMENT.match(line)
        if m:                                   # an output slot: stored, never read
            target, line = f"{m.group(1)}[{m.group(2)} * NL + l] = ", line[m.end():]
        line = _ARRAY_SLOT.sub(lambda mt: used.setdefault(mt.group(0), f"{mt.group(1)}_{mt.group(2)}"), line)
        if small_angles:
            line = line.replace("mg_sincos(", "K(mg_sincos_small)(")
        body.append(target + _TRIG_CALL.sub(lambda mt: f"K(mg_{mt.group(1)})(&bad, ", line))
    loads = [f"const double {local} = {slot[:slot.index('[')]}[{slot[slot.index('[') + 1:-1]} * NL + l];"
             for slot, local in sorted(used.items(), key=lambda kv: (kv[0][0], int(kv[0][kv[0].index('[') + 1:-1])))]
    return loads + body


#: Below this angle the generated sine and cosine skip their reduction by pi/2, which gives the angle itself
#: and a zero tail there exactly (any bound under pi/4 would do; the scalar code and the kernel share this one).
SMALL_ANGLE = "0.78"


def small_angle_test(block: CodeBlock) -> list[str]:
    """Lane-loop statements that clear ``small`` unless every ``mg_sincos`` angle of ``block`` is below
    :data:`SMALL_ANGLE`.

    Below pi/4 the kernel's reduction by pi/2 gives the angle itself and a zero tail exactly, so a
    block whose lanes' angles are all small may skip it (``K(mg_sincos_small)``) and get the same bits.
    """
    angles = [f"const double angle_{j} = {arg};" for j, (arg, _, _) in enumerate(block.sincos)]
    return lane_form(angles) + [f"small &= fabs(angle_{j}) < {SMALL_ANGLE};" for j in range(len(angles))]


def template_environment(templates: Path | str = TEMPLATES) -> jinja2.Environment:
    """The jinja2 environment every generated file is rendered with (strict, trimmed, deterministic)."""
    env = jinja2.Environment(
        loader=jinja2.FileSystemLoader(str(templates)),
        undefined=jinja2.StrictUndefined,
        trim_blocks=True,
        lstrip_blocks=True,
        keep_trailing_newline=True,
        autoescape=False,
    )
    env.filters["tojson"] = lambda v: json.dumps(v)
    env.filters["cdouble"] = lambda v: repr(float(v))
    env.filters["cmacro"] = _c_macro
    env.filters["lanes"] = lane_form
    env.filters["small_angle_test"] = small_angle_test
    env.globals["small_angle"] = SMALL_ANGLE     # the macros read it (imported templates see the globals)
    return env


def render(model: Model | CModel, templates: Path | str = TEMPLATES) -> dict[str, str]:
    """Render every template for ``model``: ``{file name: text}``, byte-for-byte deterministic."""
    cm = model if isinstance(model, CModel) else describe(model)
    env = template_environment(templates)
    constants = constants_context()
    files = {}
    for template, target in _FILES:
        files[target.format(name=cm.name)] = env.get_template(template).render(
            m=cm, c=constants, template=f"templates/{template}", file=target.format(name=cm.name))
    return files


def function_body(source: str, function: str) -> str:
    start = source.index(f"void {function}(")
    open_brace = source.index("{", start)
    depth, i = 0, open_brace
    while True:
        if source[i] == "{":
            depth += 1
        elif source[i] == "}":
            depth -= 1
            if depth == 0:
                return source[open_brace + 1:i]
        i += 1


_TOKEN = re.compile(r"\d+\.?\d*(?:[eE][+-]?\d+)?|\.\d+(?:[eE][+-]?\d+)?|[A-Za-z_]\w*|==|!=|<=|>=|&&|\|\||\S")
_MATH = {"sin", "cos", "tan", "exp", "log", "sqrt", "pow", "fabs", "fmax", "fmin", "atan2", "asin", "acos",
         "atan", "sinh", "cosh", "tanh", "mg_sin", "mg_cos", "mg_sincos"}


def count_flops(c_code: str) -> dict:
    """Floating-point operations in a piece of generated C, counted from its tokens.

    Returns ``{"add": ..., "mul": ..., "div": ..., "flops": add+mul+div,
    "calls": {name: n}, "compare": n}``; a subtraction counts as an add, a
    unary minus is not counted (it is a sign flip), and calls of ``math.h``
    functions are listed apart rather than weighted (the generated ``mg_sin``,
    ``mg_cos`` and ``mg_sincos`` as ``sin``, ``cos`` and ``sincos``).
    """
    code = re.sub(r"/\*.*?\*/", " ", c_code, flags=re.S)
    code = re.sub(r"//[^\n]*", " ", code)
    tokens = _TOKEN.findall(code)
    add = mul = div = compare = 0
    calls: dict = {}
    operand_end = False  # whether the previous token ends an operand
    for i, tok in enumerate(tokens):
        if tok in ("+", "-"):
            add += operand_end
        elif tok == "*":
            # 'double *x' never occurs inside generated bodies; '*' is always a product here
            mul += 1
        elif tok == "/":
            div += 1
        elif tok in ("<", ">", "<=", ">=", "==", "!="):
            compare += 1
        elif tok in _MATH and i + 1 < len(tokens) and tokens[i + 1] == "(":
            name = tok.removeprefix("mg_")
            calls[name] = calls.get(name, 0) + 1
        operand_end = bool(re.match(r"[\w.]", tok)) or tok in (")", "]")
        if tok in _MATH or tok in ("double", "const", "return", "sizeof"):
            operand_end = False
    return {"add": add, "mul": mul, "div": div, "flops": add + mul + div, "compare": compare,
            "calls": dict(sorted(calls.items()))}
