"""A second, independent reading of the thesis text, checked against modelgen.thesis.transcription entry by entry.

The transcription in :mod:`modelgen.thesis.transcription` was typed by hand. This file reads
the same numbers straight from the thesis text by another route: a small
LaTeX-to-sympy converter for the Appendix C matrices, a number scanner for
Appendix A, Appendix B and the tables, and regular expressions for the
percentages stated in the prose. Where the two readings disagree, the test
names the matrix (or table), the row and the column.
"""

from __future__ import annotations

import math
import os
import re
from collections import Counter
from pathlib import Path

import numpy as np
import pytest
import sympy as sp

from modelgen.thesis import transcription as thesis
from modelgen.parameters import APPENDIX_A as CATALOGUE


# --------------------------------------------------------------------------
# Locating and slicing the text
# --------------------------------------------------------------------------

def _thesis_path() -> Path:
    override = os.environ.get("MODELGEN_THESIS")
    if override:
        return Path(override)
    return Path(__file__).resolve().parents[2] / "shared" / "thesis.txt"


@pytest.fixture(scope="module")
def text() -> str:
    path = _thesis_path()
    if not path.is_file():
        pytest.skip(
            f"thesis text not found at {path} (set MODELGEN_THESIS to its path to run these tests)"
        )
    return path.read_text(encoding="utf-8")


def _between(text: str, start: str, end: str | None) -> str:
    i = text.index(start)
    j = text.index(end, i) if end else len(text)
    return text[i:j]


_HEADING = re.compile(r"^\d+(?:\.\d+)? [A-Z]", re.M)


def _section(text: str, heading: str) -> str:
    """The text from the line ``heading`` up to the next numbered heading."""
    match = re.search(r"^" + re.escape(heading) + r"$", text, re.M)
    assert match, f"heading {heading!r} not found in the thesis"
    following = _HEADING.search(text, match.end())
    return text[match.start(): following.start() if following else len(text)]


# --------------------------------------------------------------------------
# A small LaTeX-to-sympy converter
# --------------------------------------------------------------------------

_SYMBOLS = {name: CATALOGUE.symbol(name) for name in CATALOGUE}

_TOKEN = re.compile(
    r"""\s*(?:
        (?P<frac>\\frac)
      | (?P<num>\d+\.\d*|\.\d+|\d+)
      | (?P<sym>[A-Za-z](?:_(?:\{[^{}]*\}|[A-Za-z0-9]))?)
      | (?P<op>[-+^(){}])
    )""",
    re.X,
)


def _tokens(latex: str) -> list[tuple[str, str]]:
    out, pos = [], 0
    latex = latex.strip()
    while pos < len(latex):
        match = _TOKEN.match(latex, pos)
        if not match or match.end() == pos:
            raise ValueError(f"cannot read {latex[pos:]!r} in {latex!r}")
        kind = match.lastgroup
        out.append((kind, match.group(kind)))
        pos = match.end()
        while pos < len(latex) and latex[pos].isspace():
            pos += 1
    return out


class _Parser:
    """Recursive descent over: sums of implicit products of numbers, symbols,
    ``\\frac{..}{..}``, parenthesised or braced groups, each with an optional ``^``."""

    def __init__(self, latex: str):
        self.latex = latex
        self.toks = _tokens(latex)
        self.i = 0

    def peek(self):
        return self.toks[self.i] if self.i < len(self.toks) else (None, None)

    def take(self, value=None):
        tok = self.peek()
        if tok[0] is None or (value is not None and tok[1] != value):
            raise ValueError(f"expected {value or 'more'} at token {self.i} of {self.latex!r}")
        self.i += 1
        return tok

    def parse(self) -> sp.Expr:
        expr = self.sum()
        if self.i != len(self.toks):
            raise ValueError(f"unread tokens {self.toks[self.i:]} in {self.latex!r}")
        return expr

    def sum(self):
        sign = 1
        if self.peek()[1] in ("-", "+"):
            sign = -1 if self.take()[1] == "-" else 1
        total = sign * self.product()
        while self.peek()[1] in ("-", "+"):
            sign = -1 if self.take()[1] == "-" else 1
            total += sign * self.product()
        return total

    def starts_factor(self):
        kind, value = self.peek()
        return kind in ("num", "sym", "frac") or value in ("(", "{")

    def product(self):
        if not self.starts_factor():
            raise ValueError(f"expected a factor at token {self.i} of {self.latex!r}")
        result = self.power()
        while self.starts_factor():
            result *= self.power()
        return result

    def power(self):
        base = self.primary()
        if self.peek()[1] == "^":
            self.take("^")
            base = base ** self.primary()
        return base

    def primary(self):
        kind, value = self.take()
        if kind == "num":
            return sp.Rational(value)
        if kind == "sym":
            name = value.replace("{", "").replace("}", "")
            if name not in _SYMBOLS:
                raise ValueError(f"{value!r} in {self.latex!r} is not an Appendix A parameter")
            return _SYMBOLS[name]
        if kind == "frac":
            numerator = self.group()
            return numerator / self.group()
        if value == "(":
            inner = self.sum()
            self.take(")")
            return inner
        if value == "{":
            inner = self.sum()
            self.take("}")
            return inner
        raise ValueError(f"unexpected {value!r} in {self.latex!r}")

    def group(self):
        self.take("{")
        inner = self.sum()
        self.take("}")
        return inner


def latex_to_sympy(latex: str) -> sp.Expr:
    """One matrix cell of the thesis (``$..$`` stripped or not) as a sympy expression."""
    return _Parser(latex.strip().strip("$")).parse()


def test_converter_reads_the_forms_appendix_c_uses():
    a, b, c_f, c_r, t_f, k_f, k_r, I_x, I_y, M_1 = (
        _SYMBOLS[n] for n in ("a", "b", "c_f", "c_r", "t_f", "k_f", "k_r", "I_x", "I_y", "M_1")
    )
    assert latex_to_sympy(r"\frac{-c_f t_f^2 - c_r t_r^2}{2I_x}") == (
        -c_f * t_f**2 - c_r * _SYMBOLS["t_r"] ** 2
    ) / (2 * I_x)
    assert sp.simplify(latex_to_sympy(r"$2\frac{ak_f - bk_r}{I_y}$") - 2 * (a * k_f - b * k_r) / I_y) == 0
    assert latex_to_sympy(r"\frac{t_f c_f}{2M_1}") == t_f * c_f / (2 * M_1)
    assert latex_to_sympy(r"\frac{-1}{2(a+b)}") == -1 / (2 * (a + b))
    assert latex_to_sympy("-0.25") == sp.Rational(-1, 4)
    assert latex_to_sympy(r"\frac{bc_r}{I_y}") == b * c_r / I_y
    with pytest.raises(ValueError, match=r"z_\{1f\}"):
        latex_to_sympy("k_t z_{1f}")


# --------------------------------------------------------------------------
# Reading the printed blocks of Appendices B and C
# --------------------------------------------------------------------------

_BMATRIX = re.compile(r"\\begin\{bmatrix\}(.*?)\\end\{bmatrix\}", re.S)


def _cells_after(text: str, heading: str) -> list[list[str]]:
    """The cells of the block printed after ``heading``: a bmatrix, or tab-separated lines."""
    start = text.index(heading) + len(heading)
    rest = text[start:].lstrip("\n")
    if rest.startswith("$$"):
        body = _BMATRIX.match(rest, rest.index(r"\begin{bmatrix}")).group(1)
        return [[cell.strip() for cell in row.split("&")] for row in body.split(r"\\")]
    rows = []
    for line in rest.split("\n"):
        if not line.strip():
            break
        rows.append([cell.strip() for cell in line.split("\t")])
    return rows


def _printed_columns(heading: str, ncols: int) -> tuple[int, ...]:
    match = re.search(r"Columns (\d+) through (\d+)", heading)
    if match:
        first, last = int(match.group(1)), int(match.group(2))
    elif heading.startswith("First four columns"):
        first, last = 1, 4
    else:
        first, last = 1, ncols
    assert last - first + 1 == ncols, f"{heading!r} heads a block of {ncols} columns"
    return tuple(range(first, last + 1))


#: Appendix C headings, in the order printed, with the matrix each belongs to.
_APPENDIX_C_BLOCKS = [
    ("A_tilde", r"First four columns of \tilde{A} matrix"),
    ("A_tilde", r"Columns 5 through 11 of the \bar{A} matrix"),
    ("A_tilde", r"Columns 12 through 18 of the \tilde{A} matrix"),
    ("B1_tilde", r"The \tilde{B}_1 matrix:"),
    ("B2_tilde", r"The \tilde{B}_2 matrix:"),
    ("D", "Columns 15 through 18 of the D matrix:"),
    ("C", "Columns 1 through 7 of the C matrix:"),
    ("C", "Columns 8 through 14 of the C matrix:"),
]


def _read_appendix_c(text: str) -> dict[str, dict]:
    """``{name: {"rows": n, "cols": (...), "cells": {(row, col): expr}}}`` read from the text."""
    appendix = _between(text, "11 APPENDIX C", None)
    read: dict[str, dict] = {}
    for name, heading in _APPENDIX_C_BLOCKS:
        cells = _cells_after(appendix, heading)
        widths = {len(row) for row in cells}
        assert len(widths) == 1, f"{name}: block {heading!r} has ragged rows {sorted(widths)}"
        cols = _printed_columns(heading, widths.pop())
        entry = read.setdefault(name, {"rows": len(cells), "cols": (), "cells": {}})
        assert entry["rows"] == len(cells), f"{name}: blocks with {entry['rows']} and {len(cells)} rows"
        entry["cols"] += cols
        for r, row in enumerate(cells, start=1):
            for col, cell in zip(cols, row):
                entry["cells"][(r, col)] = latex_to_sympy(cell)
    return read


@pytest.fixture(scope="module")
def appendix_c(text):
    return _read_appendix_c(text)


def _numbers(cells) -> np.ndarray:
    return np.array([[float(cell.strip("$")) for cell in row] for row in cells])


@pytest.fixture(scope="module")
def appendix_b(text) -> dict[str, np.ndarray]:
    appendix = _between(text, "10 APPENDIX B", "11 APPENDIX C")
    blocks = [
        [[cell.strip() for cell in row.split("&")] for row in body.split(r"\\")]
        for body in _BMATRIX.findall(appendix)
    ]
    assert len(blocks) == 3, "Appendix B should print three bmatrix blocks (K_r, K_r, K_e 1-4)"
    second = _cells_after(appendix, "Columns 5 through 8 of optimal observer feedback gain matrix for\n"
                          "14 state variable feedback (types-3, 4 and 9):")
    return {
        "K_R_18": _numbers(blocks[0]),
        "K_R_14": _numbers(blocks[1]),
        "K_E": np.hstack([_numbers(blocks[2]), _numbers(second)]),
    }


# --------------------------------------------------------------------------
# Appendix C: every entry of every printed matrix
# --------------------------------------------------------------------------

@pytest.mark.parametrize("name", list(thesis.PRINTED))
def test_printed_matrix_layout_matches_the_text(appendix_c, name):
    printed = thesis.PRINTED[name]
    read = appendix_c[name]
    assert printed.rows == tuple(range(1, read["rows"] + 1)), (
        f"{name}: the text prints {read['rows']} rows, the transcription has {len(printed.rows)}"
    )
    assert printed.cols == read["cols"], (
        f"{name}: the text prints columns {read['cols']}, the transcription has {printed.cols}"
    )
    assert printed.entries.shape == (len(printed.rows), len(printed.cols))


@pytest.mark.parametrize("name", list(thesis.PRINTED))
def test_printed_matrix_entries_match_the_text(appendix_c, name):
    printed = thesis.PRINTED[name]
    mismatches = []
    for (row, col), expr in sorted(appendix_c[name]["cells"].items()):
        transcribed = printed.entry(row, col)
        if sp.simplify(transcribed - expr) != 0:
            mismatches.append(f"{name}[{row}, {col}]: transcribed {transcribed}, the text reads {expr}")
    assert not mismatches, "\n".join(mismatches)


def test_printed_matrix_symbols_are_the_catalogue_symbols():
    allowed = set(CATALOGUE.symbols)
    for name, printed in thesis.PRINTED.items():
        stray = printed.entries.free_symbols - allowed
        assert not stray, f"{name} uses symbols outside the Appendix A catalogue: {stray}"


def test_b2_tilde_prints_nineteen_rows(appendix_c):
    # The thesis is wrong here: 18 states, but B2-tilde is printed with 19 rows.
    assert appendix_c["B2_tilde"]["rows"] == 19
    printed = thesis.PRINTED["B2_tilde"]
    assert printed.shape == (19, 4)
    assert "19" in printed.source
    assert printed.entries[15:, :] == sp.eye(4) and printed.entries[:15, :].is_zero_matrix


def test_d_quarter_entries_are_exact_and_noted():
    d = thesis.PRINTED["D"]
    for col in d.cols:
        assert d.entry(5, col) == sp.Rational(-1, 4)
        assert "-1/4" in d.notes[(5, col)]


def test_entry_refuses_what_is_not_printed():
    with pytest.raises(IndexError, match="column 1"):
        thesis.PRINTED["D"].entry(1, 1)
    with pytest.raises(IndexError, match="row 19"):
        thesis.PRINTED["A_tilde"].entry(19, 1)


def test_notes_name_printed_entries():
    for name, printed in thesis.PRINTED.items():
        for row, col in printed.notes:
            printed.entry(row, col)  # raises if the note points outside the printed matrix


# --------------------------------------------------------------------------
# Appendix A
# --------------------------------------------------------------------------

_APPENDIX_A_NAMES = {r"\bar{w}^2": "w2", r"\bar{z}_r^2": "zr2"}
_VALUE = re.compile(r"=\s*(\d*\.?\d+)(?:\(10\)\^\{(-?\d+)\})?")


def _read_appendix_a(text: str) -> dict[str, float]:
    appendix = _between(text, "9 APPENDIX A", "10 APPENDIX B")
    values = {}
    for line in appendix.splitlines()[1:]:
        cells = line.split("\t")
        for name, cell in zip(cells[0::2], cells[1::2]):
            name = name.strip()
            if not name:
                continue
            match = _VALUE.search(cell)
            assert match, f"Appendix A: no value in {cell!r} for {name!r}"
            mantissa, exponent = match.groups()
            key = _APPENDIX_A_NAMES.get(name, name)
            assert key not in values, f"Appendix A lists {key!r} twice"
            values[key] = float(f"{mantissa}e{exponent}") if exponent else float(mantissa)
    return values


def test_appendix_a_matches_the_text(text):
    read = _read_appendix_a(text)
    assert set(read) == set(thesis.APPENDIX_A), (
        f"names differ: only in text {set(read) - set(thesis.APPENDIX_A)}, "
        f"only transcribed {set(thesis.APPENDIX_A) - set(read)}"
    )
    wrong = [f"{k}: transcribed {thesis.APPENDIX_A[k]!r}, the text reads {v!r}"
             for k, v in read.items() if thesis.APPENDIX_A[k] != v]
    assert not wrong, "\n".join(wrong)


def test_appendix_a_names_are_catalogue_names():
    expected = ["a", "b", "c_f", "c_r", "I_x", "I_y", "k_f", "k_r", "k_t", "M_s", "M_1", "M_2",
                "M_3", "M_4", "t_f", "t_r"] + [f"q_{i}" for i in range(1, 8)] + ["w2", "zr2"]
    assert list(thesis.APPENDIX_A) == expected
    missing = [name for name in expected if name not in CATALOGUE]
    assert not missing, f"not in the parameter catalogue: {missing}"


# --------------------------------------------------------------------------
# Appendix B
# --------------------------------------------------------------------------

@pytest.mark.parametrize("name, shape", [("K_R_18", (18, 4)), ("K_R_14", (14, 4)), ("K_E", (14, 8))])
def test_gain_matrix_matches_the_text(appendix_b, name, shape):
    transcribed = getattr(thesis, name)
    read = appendix_b[name]
    assert transcribed.shape == shape
    assert read.shape == shape, f"{name}: the text prints {read.shape}, expected {shape}"
    wrong = [
        f"{name}[{i + 1}, {j + 1}]: transcribed {transcribed[i, j]!r}, the text reads {read[i, j]!r}"
        for i in range(shape[0]) for j in range(shape[1]) if transcribed[i, j] != read[i, j]
    ]
    assert not wrong, "\n".join(wrong)


def test_k_r_14_is_printed_as_the_first_14_rows_of_k_r_18():
    assert np.array_equal(thesis.K_R_14, thesis.K_R_18[:14])


def test_gain_matrices_are_read_only():
    for name in ("K_R_18", "K_R_14", "K_E"):
        with pytest.raises(ValueError):
            getattr(thesis, name)[0, 0] = 0.0


# --------------------------------------------------------------------------
# Tables 3.1-6.6
# --------------------------------------------------------------------------

_CAPTION = re.compile(r"^Table (\d\.\d): (.*)$", re.M)
_NUMBER = re.compile(r"-?(?:\d+\.\d*|\.\d+|\d+)")


def _vehicles(cells) -> list[int]:
    return [int(m) for cell in cells for m in re.findall(r"\d+", cell)]


def _read_tables(text: str) -> dict[str, dict]:
    tables = {}
    for caption in _CAPTION.finditer(text):
        name, title = caption.group(1), caption.group(2).strip()
        lines = text[caption.end():].split("\n")[1:]
        while not lines[0].strip():
            lines.pop(0)
        header = lines.pop(0).split("\t")
        split = next(i for i, cell in enumerate(header) if "Improvement" in cell)
        value_vehicles = _vehicles(header[1:split])
        if not lines[0].split("\t")[0].strip() and _vehicles(lines[0].split("\t")):
            improvement_vehicles = _vehicles(lines.pop(0).split("\t"))
        else:
            improvement_vehicles = [v for v in value_vehicles if v != 1]
        rows = lines[: len(thesis.QUANTITIES)]
        table = {
            "title": title,
            "road": "bump" if "slanted bump" in title else "step" if "step" in title else None,
            "labels": {}, "values": {v: {} for v in value_vehicles},
            "improvement": {v: {} for v in improvement_vehicles}, "raw": {},
        }
        for quantity, line in zip(thesis.QUANTITIES, rows):
            cells = line.split("\t")
            label, numbers = cells[0], cells[1:]
            # A label in $..$ runs straight into the first number (no tab between them).
            if label.startswith("$"):
                end = label.rindex("$") + 1
                label, numbers = label[:end], [label[end:]] + numbers
            numbers = [cell for cell in numbers if cell.strip()]
            assert len(numbers) == len(value_vehicles) + len(improvement_vehicles), (
                f"Table {name}, row {quantity}: {len(numbers)} numbers for "
                f"{value_vehicles} and {improvement_vehicles}"
            )
            table["labels"][quantity] = label.strip()
            table["raw"][quantity] = [cell.strip() for cell in numbers]
            slots = [("values", v) for v in value_vehicles] + [("improvement", v) for v in improvement_vehicles]
            for (kind, vehicle), cell in zip(slots, numbers):
                table[kind][vehicle][quantity] = float(_NUMBER.search(cell).group())
        tables[name] = table
    return tables


@pytest.fixture(scope="module")
def tables(text):
    return _read_tables(text)


_TABLE_NAMES = ["3.1", "3.2", "4.1", "4.2", "4.3", "4.4", "6.1", "6.2", "6.3", "6.4", "6.5", "6.6"]


def test_every_table_is_transcribed(tables):
    assert sorted(tables) == _TABLE_NAMES
    assert sorted(thesis.TABLES) == _TABLE_NAMES


@pytest.mark.parametrize("name", _TABLE_NAMES)
def test_table_matches_the_text(tables, name):
    read, transcribed = tables[name], thesis.TABLES[name]
    problems = []
    for key in ("title", "road", "labels"):
        if transcribed[key] != read[key]:
            problems.append(f"Table {name} {key}: transcribed {transcribed[key]!r}, the text reads {read[key]!r}")
    for kind in ("values", "improvement"):
        if set(transcribed[kind]) != set(read[kind]):
            problems.append(
                f"Table {name} {kind}: vehicles {sorted(transcribed[kind])} transcribed, "
                f"{sorted(read[kind])} printed"
            )
            continue
        for vehicle, row in read[kind].items():
            for quantity, value in row.items():
                got = transcribed[kind][vehicle].get(quantity)
                if got != value:
                    problems.append(
                        f"Table {name} {kind} vehicle {vehicle} {quantity}: transcribed {got!r}, "
                        f"the text reads {value!r}"
                    )
            if list(transcribed[kind][vehicle]) != list(thesis.QUANTITIES):
                problems.append(f"Table {name} {kind} vehicle {vehicle}: quantities out of order")
    assert not problems, "\n".join(problems)


@pytest.mark.parametrize("name", _TABLE_NAMES)
def test_table_anomalies_are_noted(tables, name):
    read, notes = tables[name], " ".join(thesis.TABLES[name]["notes"])
    for quantity, cells in read["raw"].items():
        for cell in cells:
            if not _NUMBER.fullmatch(cell):
                assert f"'{cell}'" in notes, f"Table {name} {quantity}: {cell!r} is printed without a note"
    if r"\dot" in read["labels"]["J1"]:
        assert "J1 row label prints dotted" in notes, f"Table {name}: dotted J1 label without a note"


def _declared(notes, prefix: str) -> set[str]:
    return {note[len(prefix):].split()[0].rstrip(":") for note in notes if note.startswith(prefix)}


@pytest.mark.parametrize("road", ["bump", "step"])
def test_vehicle_1_is_the_same_in_every_table_of_a_road_except_where_noted(road):
    names = [n for n, t in thesis.TABLES.items() if t["road"] == road]
    assert len(names) == 6
    differing, declared = set(), set()
    for quantity in thesis.QUANTITIES:
        common, _ = Counter(thesis.TABLES[n]["values"][1][quantity] for n in names).most_common(1)[0]
        differing |= {(n, quantity) for n in names if thesis.TABLES[n]["values"][1][quantity] != common}
    for n in names:
        declared |= {(n, q) for q in _declared(thesis.TABLES[n]["notes"], "vehicle 1 ")}
    assert differing == declared, f"vehicle 1 differs at {sorted(differing)}, notes declare {sorted(declared)}"


def test_the_only_vehicle_1_discrepancy_is_table_6_4_j4():
    assert thesis.TABLES["6.4"]["values"][1]["J4"] == 0.6742
    assert {thesis.TABLES[n]["values"][1]["J4"] for n in ("3.2", "4.2", "4.4", "6.2", "6.6")} == {0.6724}


@pytest.mark.parametrize("road, reference", [("bump", "3.1"), ("step", "3.2")])
def test_vehicle_2_improvement_is_the_same_in_every_table_of_a_road(road, reference):
    expected = thesis.TABLES[reference]["improvement"][2]
    for name, table in thesis.TABLES.items():
        if table["road"] == road and 2 in table["improvement"]:
            assert table["improvement"][2] == expected, f"Table {name}: vehicle 2 improvement differs"


@pytest.mark.parametrize("name", _TABLE_NAMES)
def test_printed_improvements_follow_from_printed_values_except_where_noted(name):
    # The thesis's own arithmetic: 100 (v1 - v) / v1 from the printed, rounded values.
    # Printed values carry 4-5 digits, so agreement is to about 0.015 percentage points.
    table = thesis.TABLES[name]
    v1 = table["values"][1]
    reference = thesis.TABLES["3.1" if table["road"] == "bump" else "3.2"]["values"]
    off = set()
    for vehicle, row in table["improvement"].items():
        values = table["values"][vehicle] if vehicle in table["values"] else reference[vehicle]
        for quantity, printed in row.items():
            recomputed = 100 * (v1[quantity] - values[quantity]) / v1[quantity]
            if not math.isclose(recomputed, printed, abs_tol=0.015):
                off.add(f"{vehicle} {quantity}")
    declared = _declared_improvements(table["notes"])
    assert off == declared, f"Table {name}: off {sorted(off)}, notes declare {sorted(declared)}"


def _declared_improvements(notes) -> set[str]:
    out = set()
    for note in notes:
        match = re.match(r"improvement vehicle (\d+) (\w+):", note)
        if match:
            out.add(f"{match.group(1)} {match.group(2)}")
    return out


# --------------------------------------------------------------------------
# Numbers stated in the prose
# --------------------------------------------------------------------------

_PCT = r"(more than )?(\d+\.\d+)%"


def _read_reductions(section: str) -> dict:
    flat = " ".join(section.split())
    bump_peak = re.search(
        rf"slanted bump, peak bounce is reduced by {_PCT}, peak roll by {_PCT}, and peak pitch by {_PCT}",
        flat)
    bump_settling = re.search(
        rf"Roll response settles out {_PCT} faster, pitch {_PCT} faster, and.*?bounce {_PCT} faster",
        flat)
    step_peak = re.search(
        rf"peak bounce (?:overshoot )?is reduced by {_PCT} while peak pitch is reduced by {_PCT}", flat)
    step_settling = re.search(
        rf"settling time for the step response is {_PCT} faster for bounce and {_PCT} faster for pitch",
        flat)
    assert bump_peak and bump_settling and step_peak and step_settling, "reduction sentences not found"
    read = {"bump": {"peak": {}, "settling": {}}, "step": {"peak": {}, "settling": {}}}
    more_than = set()
    for road, kind, match, modes in [
        ("bump", "peak", bump_peak, ("bounce", "roll", "pitch")),
        ("bump", "settling", bump_settling, ("roll", "pitch", "bounce")),
        ("step", "peak", step_peak, ("bounce", "pitch")),
        ("step", "settling", step_settling, ("bounce", "pitch")),
    ]:
        for k, mode in enumerate(modes):
            qualifier, value = match.group(2 * k + 1), match.group(2 * k + 2)
            read[road][kind][mode] = float(value)
            if qualifier:
                more_than.add((road, kind, mode))
    return read, more_than


@pytest.mark.parametrize("vehicle", [2, 3, 4, 8])
def test_stated_reductions_match_the_text(text, vehicle):
    stated = thesis.STATED["response_reductions_percent"][vehicle]
    heading = {
        "section 3.4": "3.4 Vehicle Simulation",
        "section 4.1": "4.1 Road Height Removed From State Vector",
        "section 4.2": "4.2 Optimal Reconstruction of State Variables",
        "section 6.2": "6.2 Active Damper",
    }[stated["where"]]
    read, more_than = _read_reductions(_section(text, heading))
    for road in ("bump", "step"):
        assert stated[road] == read[road], f"vehicle {vehicle} {road}: {stated[road]} vs text {read[road]}"
    assert set(stated["more_than"]) == more_than, f"vehicle {vehicle}: 'more than' at {sorted(more_than)}"


def test_stated_cost_integral_improvements_match_chapter_7(text):
    items = re.findall(r"^(\d)\. (.*)$", _section(text, "7 CONCLUSIONS"), re.M)
    found = {int(n): [float(p) for p in re.findall(r"(\d+\.\d+)%", body)] for n, body in items}
    stated = thesis.STATED["cost_integral_improvement_percent"]
    assert [stated["value"][v] for v in (2, 3, 4, 5, 7, 8)] == (
        found[1] + found[2] + found[3] + found[5] + found[6]
    )
    assert "33.8% improvement for two times the baseline damping ratio (vehicle 6)" in dict(items)["5"]
    assert "vehicle 6" in stated["notes"][7]


def test_stated_frequencies_speed_and_integration_match_the_text(text):
    section = " ".join(_section(text, "3.3 Frequency Response").split())
    sprung = re.search(r"([\d.]+) Hz, ([\d.]+) Hz, and ([\d.]+) Hz respectively", section).groups()
    wheels = re.search(r"([\d.]+) Hz for the front and ([\d.]+) Hz for the rear", section).groups()
    freqs = thesis.STATED["natural_frequencies_hz"]["value"]
    assert (freqs["bounce"], freqs["pitch"], freqs["roll"]) == tuple(map(float, sprung))
    assert (freqs["front_wheel_hop"], freqs["rear_wheel_hop"]) == tuple(map(float, wheels))

    speed = re.search(r"traveling at ([\d.]+) m/sec", _section(text, "3.4 Vehicle Simulation")).group(1)
    assert thesis.STATED["speed_m_per_s"]["value"] == float(speed)

    observer = " ".join(_section(text, "4.2 Optimal Reconstruction of State Variables").split())
    step, order, method = re.search(
        r"step size needed in the simulation is ([\d.]+) seconds using a (\w+) order ([\w-]+) integration",
        observer).groups()
    assert thesis.STATED["step_size_s"]["value"] == float(step)
    assert thesis.STATED["integration_method"]["value"] == method
    assert order == "fourth" and thesis.STATED["integration_method"]["order"] == 4
