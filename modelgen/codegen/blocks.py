"""Blocks of C statements from sympy expressions: the printer, common subexpressions, sine-cosine pairs.

:func:`cse_block` makes one block from one list of expressions; :func:`shared_cse` one block for each of
several lists and one for all of them, from one elimination, with the same statements in each.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import sympy as sp
from sympy.printing.c import C99CodePrinter
from sympy.printing.precedence import PRECEDENCE

__all__ = ["CPrinter", "CodeBlock", "cse_block", "shared_cse"]


class CPrinter(C99CodePrinter):
    """C99 printer that names model symbols by their array slots and prints every construct inline.

    * symbols print as the array element holding them (``x[3]``, ``p[12]``);
    * small integer powers become products (``x*x``) and ``x**-1`` a
      division, so the generated C has no ``pow`` where none is needed and
      its floating-point operations can be counted;
    * ``Piecewise`` becomes a nested conditional expression, with ``NAN``
      where no condition holds (what numpy's ``lambdify`` gives too);
    * ``sign``, ``Abs``, ``sqrt``, ``Max`` and ``Min`` use ``math.h``;
    * ``sin`` and ``cos`` are the generated files' own ``mg_sin`` and ``mg_cos``
      (``templates/_macros.j2``), which the batch kernel vectorises bit for bit.
    """

    def __init__(self, names: dict):
        super().__init__({"strict": True})
        self._slot = dict(names)

    def _print_Symbol(self, expr):
        if expr in self._slot:
            return self._slot[expr]
        return super()._print_Symbol(expr)

    def _print_Pow(self, expr):
        base, exp = expr.as_base_exp()
        b = self.parenthesize(base, PRECEDENCE["Pow"])
        if exp.is_Integer and 2 <= exp <= 4:
            return "(" + "*".join([b] * int(exp)) + ")"
        if exp == -1:
            return f"(1.0/{b})"
        if exp.is_Integer and -4 <= exp <= -2:
            return "(1.0/(" + "*".join([b] * int(-exp)) + "))"
        if exp == sp.Rational(1, 2):
            return f"sqrt({self._print(base)})"
        if exp == -sp.Rational(1, 2):
            return f"(1.0/sqrt({self._print(base)}))"
        if exp.is_Number:
            return f"pow({self._print(base)}, {self._print(sp.Float(exp))})"
        return f"pow({self._print(base)}, {self._print(exp)})"       # an exponent that varies (c |v|^n)

    def _print_Integer(self, expr):
        """A C integer literal while a double holds it exactly; beyond 2**53 (where one of 2**64 or more would wrap
        as a C integer) the double it rounds to, as numpy's arithmetic has it."""
        if abs(expr.p) < 2 ** 53:
            return super()._print_Integer(expr)
        value = float(expr.p)
        if value in (float("inf"), float("-inf")):
            raise ValueError(f"the integer {expr.p} is beyond the range of a double")
        return f"({value!r})"

    def _print_Exp1(self, expr):
        return repr(float(sp.E))       # (C99 has no M_E)

    def _print_Abs(self, expr):
        return f"fabs({self._print(expr.args[0])})"     # an integer-valued argument too: never C's int abs()

    def _print_BooleanTrue(self, expr):
        return "1"

    def _print_BooleanFalse(self, expr):
        return "0"

    def _print_Mod(self, expr):
        """sympy's and numpy's modulo (the sign of the divisor: ``Mod(-0.75, 1) = 0.25``), not C's ``fmod`` (the
        sign of the dividend): numpy's ``fmod`` then ``+ b`` where the two signs differ."""
        a, b = (self._print(arg) for arg in expr.args)
        r = f"fmod({a}, {b})"
        return f"({r} + ((({r}) != 0 && ((({r}) < 0) != (({b}) < 0))) ? ({b}) : 0.0))"

    def _print_Mul(self, expr):
        """A quotient of a varying numerator by parameters alone (the masses and inertias of ``dx = F/m``) as a
        product with their reciprocal, ``(F)*(1.0/p[9])``: the reciprocal depends on the parameters alone, so the
        division runs while F is computed, off the integration's chain of dependent operations (on the AMD host
        the scalar loop of vehicle 1 took 6 % less time; x*(1/m) may differ from x/m in the last bit). A
        quotient of parameters only, or one whose denominator also holds a state, keeps its one division."""
        recips = [a for a in expr.args if a.is_Pow and a.exp == -1 and a.base.is_Symbol
                  and self._slot.get(a.base, "").startswith("p[")]
        others = [a for a in expr.args if a not in recips]
        # only a numerator that varies: a quotient of parameters alone gains nothing, and one that also divides
        # by a state keeps that division on the chain anyway (one division, as before)
        if (not recips or all(self._slot.get(s, "").startswith("p[") for s in expr.free_symbols)
                or any(a.is_Pow and a.exp.is_negative for a in others)):
            return super()._print_Mul(expr)
        rest = self._print(sp.Mul(*others, evaluate=False))
        denominator = "*".join(self._slot[a.base] for a in recips)
        return f"({rest})*(1.0/{denominator})" if len(recips) == 1 else f"({rest})*(1.0/({denominator}))"

    def _print_Piecewise(self, expr):
        text = "NAN"
        for value, cond in reversed(expr.args):
            if cond == sp.true:
                text = f"({self._print(value)})"
            else:
                text = f"(({self._print(cond)}) ? ({self._print(value)}) : {text})"
        return text

    def _print_sign(self, expr):
        a = self._print(expr.args[0])
        return f"((double)(({a} > 0) - ({a} < 0)))"

    def _print_sin(self, expr):
        return f"mg_sin({self._print(expr.args[0])})"

    def _print_cos(self, expr):
        return f"mg_cos({self._print(expr.args[0])})"

    def _print_Rational(self, expr):
        return f"({expr.p}.0/{expr.q}.0)"


@dataclass(frozen=True)
class CodeBlock:
    """C statements computing ``target[i]`` for a list of expressions, after CSE.

    ``sincos`` are ``(C argument, sine name, cosine name)``: each angle whose
    sine and cosine both occur, computed together by one ``mg_sincos`` call
    ahead of the rest; ``temporaries`` are ``(name, C expression)`` in
    evaluation order; ``assignments`` are ``(index, C expression)`` for the
    non-zero entries (the target is zeroed first when ``zero_fill`` is set).
    A block of several lists (:func:`shared_cse`) has their sizes as
    ``parts`` and an entry's index counts through them in order.
    """

    temporaries: tuple
    assignments: tuple
    size: int
    zero_fill: bool = False
    sincos: tuple = ()
    parts: tuple = ()

    def lines(self, *targets: str) -> list[str]:
        """The statements, entry ``i`` assigned to ``targets[0][i]``; for a block of several ``parts``, one target a
        part, each part's entries from 0 in its own target.

        Raises
        ------
        ValueError
            If the count of targets is not the count of parts (one for a block of one list).
        """
        sizes = self.parts or (self.size,)
        if len(targets) != len(sizes):
            raise ValueError(f"a block of {len(sizes)} part(s) takes as many targets (got {len(targets)})")
        slot = [(target, i) for target, size in zip(targets, sizes) for i in range(size)]
        out = []
        for arg, sin_name, cos_name in self.sincos:
            out += [f"double {sin_name}, {cos_name};", f"mg_sincos({arg}, &{sin_name}, &{cos_name});"]
        out += [f"const double {name} = {code};" for name, code in self.temporaries]
        if self.zero_fill:
            out += [f"memset({target}, 0, {size} * sizeof(double));" for target, size in zip(targets, sizes) if size]
        out += [f"{slot[i][0]}[{slot[i][1]}] = {code};" for i, code in self.assignments]
        return out


def cse_block(exprs, names: dict, *, skip_zeros=False, prefix="tmp") -> CodeBlock:
    """Common-subexpression elimination of ``exprs`` and printing to C: :func:`shared_cse` of one list.

    Parameters
    ----------
    exprs : sequence of sympy.Expr
    names : dict of sympy.Symbol to str
        The C text of every free symbol (``{phi: "x[2]"}``).
    skip_zeros : bool
        Leave out entries that are identically zero (and zero the target first).
    prefix : str
        Prefix of the temporaries' names.

    Raises
    ------
    ValueError
        If an expression has a symbol ``names`` does not map; the message lists them.
    """
    exprs = [sp.sympify(e) for e in exprs]
    keep = [i for i, e in enumerate(exprs) if not (skip_zeros and e == 0)]
    block, _ = shared_cse([[exprs[i] for i in keep]], names, prefix=prefix)
    return replace(block, assignments=tuple((keep[j], code) for j, code in block.assignments), size=len(exprs),
                   zero_fill=skip_zeros)


def shared_cse(parts, names: dict, *, prefix="tmp") -> tuple:
    """One common-subexpression elimination of several lists of expressions (a model's right-hand side and its
    outputs): a :class:`CodeBlock` for each list alone, and one for all of them at once.

    Each list's block holds the temporaries (and sine-cosine pairs) its entries need, and the block of all
    of them (``parts``: the lists' sizes; its ``lines`` takes a target for each) holds every one once. A
    temporary is the same statement in every block it is in, so an entry computed by any block has the
    same bits: at a recorded step, the scalar loop and the batch kernel compute the next step's first
    stage and the outputs in one function, where the other stages compute the derivatives alone, and the
    trajectory is the same whichever steps are recorded. An angle is a sine-cosine pair where one list has
    both (:func:`_paired_sincos`).

    Raises
    ------
    ValueError
        If an expression has a symbol ``names`` does not map; the message lists them.
    """
    lists = [[sp.sympify(e) for e in part] for part in parts]
    exprs = [e for part in lists for e in part]
    missing = set().union(set(), *(e.free_symbols for e in exprs)) - set(names)
    if missing:
        raise ValueError(f"symbols without a C slot: {sorted(map(str, missing))}")
    kept, pairs = _paired_sincos(exprs, prefix, [len(part) for part in lists])
    temps, reduced = sp.cse(kept, symbols=sp.numbered_symbols(prefix, real=True), order="canonical")
    slots = dict(names)
    slots.update({sym: str(sym) for sym, _ in temps})
    slots.update({sym: str(sym) for _, sin_sym, cos_sym in pairs for sym in (sin_sym, cos_sym)})
    printer = CPrinter(slots)
    printed = [printer.doprint(e) for e in reduced]
    temp_code = [(sym, printer.doprint(value)) for sym, value in temps]

    def block(entries, sizes=()):
        """The block computing ``reduced[i]`` for ``i`` in ``entries`` (as its entries 0, 1, ...)."""
        needed = set().union(set(), *(reduced[i].free_symbols for i in entries))
        for sym, value in reversed(temps):          # a temporary's own operands, back to the model's symbols
            if sym in needed:
                needed |= value.free_symbols
        sincos = tuple((printer.doprint(arg), str(s), str(c)) for arg, s, c in pairs if s in needed or c in needed)
        temporaries = tuple((str(sym), code) for sym, code in temp_code if sym in needed)
        return CodeBlock(temporaries, tuple((j, printed[i]) for j, i in enumerate(entries)), len(entries),
                         sincos=sincos, parts=tuple(sizes))

    blocks, start = [], 0
    for part in lists:
        blocks.append(block(range(start, start + len(part))))
        start += len(part)
    return (*blocks, block(range(len(exprs)), [len(part) for part in lists]))


def _paired_sincos(exprs, prefix, sizes=None):
    """``exprs`` with ``sin(a)`` and ``cos(a)`` replaced by symbols wherever both occur, and the pairs.

    Returns ``(expressions, [(a, sine symbol, cosine symbol), ...])`` in a
    canonical order. An angle that itself holds a sine or cosine keeps its
    own ``mg_sin``/``mg_cos`` calls (its argument is printed ahead of the
    temporaries, so it must need none of them). ``sizes``: the lengths of
    consecutive lists within ``exprs`` (:func:`shared_cse`); an angle is
    paired where its sine and cosine both occur in one list, not where one
    list has the sine and another the cosine (that list's block alone would
    compute both, the cosine for nothing, and ahead of any branch).
    """
    sizes = [len(exprs)] if sizes is None else list(sizes)
    angles, start = set(), 0
    for size in sizes:
        trig = set().union(set(), *(e.atoms(sp.sin, sp.cos) for e in exprs[start:start + size]))
        angles |= {f.args[0] for f in trig if isinstance(f, sp.sin) and sp.cos(f.args[0]) in trig}
        start += size
    angles = sorted((a for a in angles if not a.has(sp.sin, sp.cos)), key=sp.default_sort_key)
    taken = set().union(set(), *(e.free_symbols for e in exprs))     # never a model symbol of the same name
    sin_syms = sp.numbered_symbols(f"{prefix}_sin", real=True, exclude=taken)
    cos_syms = sp.numbered_symbols(f"{prefix}_cos", real=True, exclude=taken)
    pairs, swap = [], {}
    for a in angles:
        sin_sym, cos_sym = next(sin_syms), next(cos_syms)
        pairs.append((a, sin_sym, cos_sym))
        swap.update({sp.sin(a): sin_sym, sp.cos(a): cos_sym})
    return ([e.xreplace(swap) for e in exprs] if swap else list(exprs)), pairs
