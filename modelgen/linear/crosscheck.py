"""A linearisation against matrices the user supplies (a hand derivation), entry by entry, with a verdict per entry."""

from __future__ import annotations

import json
import re
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import sympy as sp

from ..errors import ParameterError, ShapeError

__all__ = ["Difference", "MatrixCheck", "crosscheck", "read_printed", "verdict", "structure_evidence",
           "row_denominator_evidence", "frequency_evidence", "MISPRINT", "MODEL_DIFFERENCE", "UNDECIDED"]

#: The three verdicts of an entry that differs, for the thesis's matrices and a user's hand derivation alike.
MISPRINT = "misprint"                     # the evidence supports the derived entry: the printed one is a slip
MODEL_DIFFERENCE = "model difference"     # the evidence supports the printed entry: the model is not what was printed
UNDECIDED = "undecided"                   # nothing independent tells


@dataclass(frozen=True)
class Difference:
    """One printed entry (or row) that differs from the derived one, with its verdict and evidence.

    ``row`` and ``col`` are 1-based, as matrices are printed; ``col`` is
    ``None`` for a whole printed row that the model has not.
    """

    matrix: str
    row: int
    col: int | None
    row_label: str
    col_label: str
    printed: str
    derived: str
    verdict: str
    evidence: tuple

    def record(self) -> dict:
        """The JSON record of ``crosscheck --format json``."""
        return {"matrix": self.matrix, "row": self.row, "col": self.col, "row_label": self.row_label,
                "col_label": self.col_label, "printed": self.printed, "derived": self.derived,
                "verdict": self.verdict, "evidence": "; ".join(self.evidence)}


@dataclass(frozen=True)
class MatrixCheck:
    """The result of :func:`crosscheck`: how many entries of each matrix were compared, and those that differ."""

    compared: dict
    differences: tuple
    frequencies: tuple = ()

    @property
    def agrees(self) -> bool:
        return not self.differences

    def records(self) -> list[dict]:
        return [d.record() for d in self.differences]

    def report(self) -> str:
        """One line per matrix, then one per differing entry with its verdict and evidence."""
        lines = [f"{name}: {n} entries compared, {sum(d.matrix == name for d in self.differences)} differ"
                 for name, n in self.compared.items()]
        lines += [f"  {d.matrix}[{d.row},{d.col}] ({d.row_label}, {d.col_label}): printed {d.printed}, derived "
                  f"{d.derived}: {d.verdict} ({'; '.join(d.evidence)})" for d in self.differences]
        return "\n".join(lines) + "\n"


# --------------------------------------------------------------------------- evidence any cross-check uses
def verdict(supports_derived: bool, supports_printed: bool) -> str:
    """The verdict from which side the independent evidence supports."""
    if supports_derived and not supports_printed:
        return MISPRINT
    if supports_printed and not supports_derived:
        return MODEL_DIFFERENCE
    return UNDECIDED


def structure_evidence(derived, printed) -> list[str]:
    """What the printed entry is, in terms of the derived one: a sign slip, a factor, two symbols exchanged, a term lost or added."""
    d, p = sp.sympify(derived), sp.sympify(printed)
    if d == 0 or p == 0:
        return [f"printed {p} where the derivation gives {d}"] if d != p else []
    if sp.simplify(d + p) == 0:
        return ["the printed entry is the derived one with its sign flipped"]
    ratio = sp.simplify(p / d)
    if ratio.is_number:
        return [f"the printed entry is {ratio} times the derived one"]
    symbols = sorted(d.free_symbols | p.free_symbols, key=str)
    for i, a in enumerate(symbols):
        for b in symbols[i + 1:]:
            if sp.simplify(d.xreplace({a: b, b: a}) - p) == 0:
                return [f"the printed entry is the derived one with {a} and {b} exchanged"]
    dt, pt = sp.Add.make_args(sp.expand(d)), sp.Add.make_args(sp.expand(p))
    lost = [t for t in dt if not any(sp.simplify(t - q) == 0 for q in pt)]
    added = [t for t in pt if not any(sp.simplify(t - q) == 0 for q in dt)]
    if len(lost) == 1 and not added:
        return [f"the printed entry lacks the term {lost[0]} of the derived one"]
    if len(added) == 1 and not lost:
        return [f"the printed entry has a term {added[0]} the derived one has not"]
    return []


def _denominators(expr, among) -> set:
    return sp.fraction(sp.together(sp.sympify(expr)))[1].free_symbols & among


def row_denominator_evidence(printed, derived, others, among, where: str):
    """Whether the printed entry divides by other symbols than the rest of its row (one equation, one mass).

    ``others`` are the other printed entries of the row; ``among`` the
    symbols that count (masses and inertias, or every parameter). Returns
    the evidence text, or ``None`` when the row does not tell.
    """
    mine, wanted = _denominators(printed, among), _denominators(derived, among)
    rest = set().union(*(_denominators(e, among) for e in others)) if others else set()
    if mine and mine != wanted and wanted <= rest and not mine <= rest:
        return (f"it divides by {', '.join(sorted(map(str, mine)))} where every other printed entry of {where} "
                f"uses {', '.join(sorted(map(str, rest)))}")
    return None


def undamped_frequencies(A) -> np.ndarray:
    """The undamped natural frequencies ``|lambda| / 2 pi`` of the oscillatory modes of ``A`` (Hz), ascending, once per pair."""
    lam = np.linalg.eigvals(np.asarray(A, dtype=float))
    return np.sort(np.abs(lam[lam.imag > 1e-9]) / (2 * np.pi))


def frequency_evidence(A, i, j, value, stated, tolerance=0.01):
    """What the printed value ``value`` at ``A[i, j]`` does to the natural frequencies, against the ``stated`` ones (Hz).

    Returns ``(text, supports_derived, supports_printed)``, or ``None`` when
    the entry moves no frequency by more than the tolerance (relative).
    """
    stated = np.sort(np.asarray(stated, dtype=float))
    A = np.array(A, dtype=float)
    derived = undamped_frequencies(A)
    A[i, j] = value
    printed = undamped_frequencies(A)
    if derived.size != printed.size:
        return (f"with the printed entry A has {printed.size} oscillatory modes, not {derived.size}",
                _match(derived, stated, tolerance), False)
    if np.all(np.abs(printed - derived) <= tolerance * derived):
        return None
    moved = ", ".join(f"{a:.4g} Hz (derived {b:.4g})" for a, b in zip(printed, derived)
                      if abs(a - b) > tolerance * b)
    text = f"with the printed entry the natural frequencies become {moved}"
    d_ok, p_ok = _match(derived, stated, tolerance), _match(printed, stated, tolerance)
    if stated.size:
        text += f"; stated {', '.join(f'{f:.4g}' for f in stated)} Hz"
    return text, d_ok and not p_ok, p_ok and not d_ok


def _match(frequencies, stated, tolerance) -> bool:
    """Every stated frequency is one of ``frequencies`` within the tolerance."""
    return bool(stated.size) and all(np.any(np.abs(frequencies - f) <= tolerance * f) for f in stated)


def read_printed(path) -> dict:
    """The matrices of a JSON or TOML file: ``{name: [[entry, ...], ...]}``, entries numbers or sympy strings.

    Raises
    ------
    ParameterError
        If the file is missing, not JSON or TOML, or holds no table of matrices.
    """
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8")
    except OSError as exc:
        raise ParameterError(f"`printed` file {path}: {exc.strerror or exc}") from None
    try:
        if path.suffix.lower() == ".toml":
            import tomllib
            data = tomllib.loads(text)
        else:
            data = json.loads(text)
    except ValueError as exc:
        raise ParameterError(f"`printed` file {path} cannot be read as {path.suffix.lstrip('.') or 'JSON'}: {exc}") from None
    if not isinstance(data, dict) or not data:
        raise ParameterError(f"`printed` file {path} must hold a table of matrices by name")
    return data


#: What a printed entry written as a string may hold: numbers, the parameters' names, these functions and
#: arithmetic. Anything else is refused before sympy sees it (sympify evaluates Python).
_FUNCTIONS = {"sqrt": sp.sqrt, "sin": sp.sin, "cos": sp.cos, "tan": sp.tan, "exp": sp.exp, "log": sp.log,
              "Abs": sp.Abs, "pi": sp.pi}
_TOKEN = re.compile(r"\s*(?:(?P<number>(?:\d+\.?\d*|\.\d+)(?:[eE][+-]?\d+)?)|(?P<name>[A-Za-z_][A-Za-z0-9_]*)"
                    r"|(?P<op>\*\*|[-+*/()]))")
_LONGEST = 2000


def _entry(name, i, j, text, symbols):
    """A printed entry given as a string, parsed only if it is numbers, parameter names and arithmetic."""
    where = f"printed {name}[{i + 1},{j + 1}]"
    if len(text) > _LONGEST:
        raise ParameterError(f"{where} is {len(text)} characters long (at most {_LONGEST})")
    pos = 0
    while pos < len(text):
        m = _TOKEN.match(text, pos)
        if m is None or m.end() == pos:
            if text[pos:].strip() == "":
                break
            raise ParameterError(f"{where} = {text!r}: {text[pos:pos + 20]!r} is not a number, a parameter, "
                                 f"an operator or one of {', '.join(_FUNCTIONS)}")
        if m["name"] is not None and m["name"] not in symbols and m["name"] not in _FUNCTIONS:
            raise ParameterError(f"{where} = {text!r} uses {m['name']!r}, which is not a parameter "
                                 f"(parameters: {', '.join(symbols)}) nor one of {', '.join(_FUNCTIONS)}")
        pos = m.end()
    try:
        expr = sp.sympify(text, locals={**_FUNCTIONS, **symbols})
    except (sp.SympifyError, TypeError, ValueError, SyntaxError) as exc:
        raise ParameterError(f"{where} = {text!r} cannot be read: {exc}") from None
    return expr


def _matrix(name, value, symbols):
    if isinstance(value, (sp.MatrixBase, np.ndarray)):
        value = value.tolist()
    if not isinstance(value, (list, tuple)) or not all(isinstance(row, (list, tuple)) for row in value):
        raise ParameterError(f"printed matrix {name!r} must be a list of rows (got {type(value).__name__})")
    for i, row in enumerate(value):
        for j, e in enumerate(row):
            if isinstance(e, (bool, np.bool_, sp.logic.boolalg.BooleanAtom, sp.core.relational.Relational)):
                raise ParameterError(f"printed {name}[{i + 1},{j + 1}] = {e!r} is a truth value, not a number")
    try:
        rows = [[_entry(name, i, j, e, symbols) if isinstance(e, str) else sp.sympify(e, strict=True)
                 for j, e in enumerate(row)] for i, row in enumerate(value)]
        P = sp.Matrix(rows)
    except ParameterError:
        raise
    except (sp.SympifyError, TypeError, ValueError) as exc:
        raise ParameterError(f"printed matrix {name!r} is not a list of rows of numbers or expressions: {exc}") from None
    for (i, j), e in np.ndenumerate(np.array(P.tolist(), dtype=object)):
        if e.has(sp.zoo, sp.oo, -sp.oo, sp.nan) or not e.is_extended_real and e.is_number:
            raise ParameterError(f"printed {name}[{i + 1},{j + 1}] = {e} is not a finite real number")
    return P


def crosscheck(linearisation, printed, *, stated_frequencies=None, seed: int = 0, n_random: int = 4) -> MatrixCheck:
    """Compare the matrices of ``linearisation`` with ``printed`` (a dict of matrices, or a JSON/TOML file), entry by entry.

    Each printed matrix is matched by name (``A``, ``B1``, ``B2`` or the
    names given to :meth:`Model.linearise`). An entry is equal when the
    difference simplifies to zero. Every other entry gets the evidence the
    thesis's cross-check uses and the same verdict (:data:`MISPRINT`,
    :data:`MODEL_DIFFERENCE`, :data:`UNDECIDED`): its values at the
    defaults and at ``n_random`` random parameter sets (each default times
    a factor in [0.5, 2]); what it is in terms of the derived entry (a sign
    slip, a factor, two symbols exchanged, a term lost or added); whether it
    divides by a different parameter than the rest of its row (which
    supports the derived entry); and, for ``A``, what it does to the natural
    frequencies, which supports whichever side matches
    ``stated_frequencies`` (Hz, e.g. measured ones; also read from the key
    ``stated_frequencies`` of the file).

    Raises
    ------
    ParameterError
        If a printed matrix is not one of the linearisation's, an entry
        uses a symbol that is not a parameter, or the file cannot be read.
    ShapeError
        If a printed matrix's shape differs from the derived one's.
    """
    if isinstance(printed, (str, Path)):
        printed = read_printed(printed)
    printed = dict(printed)
    if "stated_frequencies" in printed:
        from_file = printed.pop("stated_frequencies")
        stated_frequencies = from_file if stated_frequencies is None else stated_frequencies
    stated = _stated(stated_frequencies)
    derived = {m.name: m for m in (linearisation.A, linearisation.B1, linearisation.B2)}
    unknown = sorted(set(printed) - set(derived))
    if unknown:
        raise ParameterError(f"`printed` has matrices {unknown} that the linearisation has not "
                             f"(it has {sorted(derived)})")
    catalogue = linearisation.A.catalogue
    symbols = {str(s): s for s in catalogue.symbols}
    rng = np.random.default_rng(seed)
    samples = [catalogue.defaults()] + [
        catalogue.defaults().replace(**{n: catalogue[n].value * rng.uniform(0.5, 2.0) for n in catalogue})
        for _ in range(n_random)]
    A0 = linearisation.A.numeric(samples[0])
    compared, found = {}, []
    for name, value in printed.items():
        d = derived[name]
        P = _matrix(name, value, symbols)
        if P.shape != d.shape:
            raise ShapeError(f"printed {name} is {P.shape[0]}x{P.shape[1]}; the derived one is "
                             f"{d.shape[0]}x{d.shape[1]}")
        stray = P.free_symbols - set(catalogue.symbols)
        if stray:
            raise ParameterError(f"printed {name} uses symbols that are not parameters: {sorted(map(str, stray))}")
        compared[name] = P.rows * P.cols
        halves = _printed_precision(value)
        for i in range(P.rows):
            for j in range(P.cols):
                if sp.simplify(d.expr[i, j] - P[i, j]) == 0:
                    continue
                # a number can only mean the entry at the defaults, to the digits printed: compared there alone
                number = P[i, j].is_number and (i, j) in halves
                if number:
                    derived = float(d.expr[i, j].xreplace(samples[0].symbol_values()))
                    if abs(derived - float(P[i, j])) <= halves[i, j] * (1 + 1e-9) + 1e-12 * abs(derived):
                        continue
                found.append(_judge(name, d, P, i, j, samples[:1] if number else samples,
                                    A0 if name == linearisation.A.name else None, stated, set(catalogue.symbols)))
    freqs = tuple(float(f) for f in undamped_frequencies(A0))
    return MatrixCheck(compared, tuple(found), freqs)


def _printed_precision(value) -> dict:
    """``{(i, j): half a unit of the last digit}`` of each entry of a printed matrix given as a decimal fraction (a
    number, or a string that is one): ``0.0033333`` is 1/300 to within 5e-8. An integer as written (``0``, ``-60``,
    ``60.0``, ``1e6``) is taken as exact: a structural zero must stay able to show a lost term."""
    from decimal import Decimal, InvalidOperation

    if isinstance(value, (sp.MatrixBase, np.ndarray)):
        value = value.tolist()
    halves = {}
    for i, row in enumerate(value):
        for j, e in enumerate(row):
            if isinstance(e, (bool, np.bool_)):
                continue
            text = repr(float(e)) if isinstance(e, (float, np.floating)) else str(e).strip() if isinstance(
                e, (int, np.integer, str)) else None
            try:
                digits = Decimal(text) if text is not None else None
            except InvalidOperation:
                continue
            if digits is not None and digits.is_finite():
                exact = digits == digits.to_integral_value()
                halves[i, j] = 0.0 if exact else 0.5 * 10.0 ** digits.as_tuple().exponent
    return halves


def _stated(value) -> np.ndarray:
    if value is None:
        return np.zeros(0)
    try:
        f = np.asarray(value, dtype=float).reshape(-1)
    except (TypeError, ValueError):
        raise ParameterError(f"`stated_frequencies` must be a list of frequencies in Hz (got {value!r})") from None
    if not np.all(np.isfinite(f)) or np.any(f <= 0):
        raise ParameterError(f"`stated_frequencies` must be positive and finite (got {f.tolist()})")
    return f


def _judge(name, d, P, i, j, samples, A0, stated, parameters) -> Difference:
    d_expr, p_expr = d.expr[i, j], P[i, j]
    try:
        values = [(float(d_expr.xreplace(s.symbol_values())), float(p_expr.xreplace(s.symbol_values())))
                  for s in samples]
    except TypeError:
        raise ParameterError(f"printed {name}[{i + 1},{j + 1}] = {p_expr} is not a real number at the "
                             f"parameters' values") from None
    if not np.all(np.isfinite(values)):
        raise ParameterError(f"printed {name}[{i + 1},{j + 1}] = {p_expr} is not finite at the parameters' values")
    unequal = sum(not np.isclose(a, b, rtol=1e-12, atol=0.0) for a, b in values)
    evidence = [f"at the defaults printed {values[0][1]:.6g}, derived {values[0][0]:.6g}; unequal at {unequal} of "
                f"{len(values)} parameter sets"]
    evidence += structure_evidence(d_expr, p_expr)
    supports_derived = supports_printed = False
    row = [P[i, k] for k in range(P.cols) if k != j]
    text = row_denominator_evidence(p_expr, d_expr, row, parameters, f"row {i + 1}")
    if text:
        evidence.append(text)
        supports_derived = True
    if A0 is not None:
        effect = frequency_evidence(A0, i, j, values[0][1], stated)
        if effect:
            evidence.append(effect[0])
            supports_derived |= effect[1]
            supports_printed |= effect[2]
    return Difference(name, i + 1, j + 1, d.rows[i], d.cols[j], str(p_expr), str(d_expr),
                      verdict(supports_derived, supports_printed), tuple(evidence))
