"""The numbers of the thesis's appendices exactly as printed: Appendix A's parameters, Appendix B's gains, Appendix C's matrices."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import sympy as sp

from ...parameters import APPENDIX_A as CATALOGUE

__all__ = [
    "APPENDIX_A",
    "PrintedMatrix",
    "PRINTED",
    "K_R_18",
    "K_R_14",
    "K_E",
    "NOTES",
]

# This module is reference data. Nothing in it is corrected: where the thesis
# is wrong, the entry is kept as printed and the mistake is described in a note.
# Nothing here may be used inside a computation; compare against it instead.

#: Appendix A as printed; ``w2`` is \bar{w}^2 and ``zr2`` is \bar{z}_r^2.
APPENDIX_A: dict[str, float] = {
    "a": 0.945,
    "b": 1.718,
    "c_f": 348.0,
    "c_r": 782.0,
    "I_x": 438.0,
    "I_y": 2337.0,
    "k_f": 12480.0,
    "k_r": 15730.0,
    "k_t": 240000.0,
    "M_s": 876.0,
    "M_1": 153.0,
    "M_2": 85.0,
    "M_3": 153.0,
    "M_4": 85.0,
    "t_f": 1.512,
    "t_r": 1.470,
    "q_1": 10.0,
    "q_2": 7.5,
    "q_3": 50.0,
    "q_4": 5e-7,
    "q_5": 5e-7,
    "q_6": 5e-7,
    "q_7": 1e-10,
    "w2": 1e-6,
    "zr2": 6.375e-7,
}

#: Remarks on the printed material that belong to no single entry.
NOTES: dict[str, tuple[str, ...]] = {
    "Appendix A": (
        "q_7 = 1(10)^{-10} is listed but the text never uses or explains it.",
        "Appendix A spells the measurement noise \\bar{w}^2; section 4.2 spells it \\bar{w}_2^2 "
        "(eq. 4.36 and the paragraph after it).",
        "Powers of ten are printed as 5(10)^{-7}; they are transcribed as 5e-7.",
    ),
    "Appendix B": (
        "K_r is printed 18x4 and 14x4 (one row per state, one column per force F_1..F_4), "
        "the transpose of the K_r in u = -K_r x (eq. 3.24).",
        "The 14-state K_r (types 3, 4 and 9) is printed identical, digit for digit, to the first "
        "14 rows of the 18-state K_r, although vehicle 3 (section 4.1) solves a different "
        "Riccati problem.",
        "The two K_e blocks are left-right mirror images of each other: rows 1 and 3 change sign, "
        "rows 2, 4, 5 and 6 are equal, rows 7-10 and 11-14 swap. This fits a row order "
        "phidot, thetadot, phi', theta', z', zdot, z1', z1dot, ... (as in eq. 3.9), not the "
        "order of eq. 4.1, which starts with phi'.",
        "K_r is a near left-right mirror image of itself (columns 1<->3 and 2<->4 swapped, "
        "rows 1 and 3 negated, rows 7-10 <-> 11-14 and 15-16 <-> 17-18 swapped) to within "
        "1.5% in every row except 7, 8, 11 and 12, which miss by 28% or more "
        "(e.g. K_r[8, 1] = -128.475 against K_r[12, 3] = -11.093).",
        "K_e[8, 2] = -1239.082 and K_e[10, 4] = -2229.262 are three orders of magnitude "
        "larger than their neighbours; printed so.",
    ),
    "Appendix C": (
        "The tyre-force equations print z_{1f} and z_{1r} (digit one) where eq. 3.9 has "
        "z_{lf} and z_{lr} (letter l); F_{t3} and F_{t4} use z_{rf} and z_{rr}.",
        "The A-tilde column blocks are headed 'First four columns of \\tilde{A} matrix', "
        "'Columns 5 through 11 of the \\bar{A} matrix' and 'Columns 12 through 18 of the "
        "\\tilde{A} matrix'; the middle heading's \\bar{A} is read as \\tilde{A}.",
        "Only columns 15-18 of D are printed.",
        "C is printed in two pieces, columns 1-7 and 'Columns 8 through 14 of the C matrix'. "
        "The second piece is the file's last line, which has no trailing newline, so a "
        "line-counting reader (sed, wc -l) misses it and the text seems to break off after "
        "the heading. Both pieces are transcribed: C is 8x14.",
        "Eqs. 3.5-3.7 (chapter 3) print M_1 as the mass of every unsprung body; "
        "Appendix A gives M_1..M_4.",
    ),
}


@dataclass(frozen=True)
class PrintedMatrix:
    """A matrix of Appendix C, or the printed part of one, exactly as the thesis prints it.

    Parameters
    ----------
    name : {'A_tilde', 'B1_tilde', 'B2_tilde', 'D', 'C'}
        Which matrix.
    rows : tuple of int
        The 1-based row numbers, as printed.
    cols : tuple of int
        The 1-based column numbers, as printed (``D`` prints only columns 15-18).
    entries : sympy.ImmutableMatrix
        ``len(rows) x len(cols)`` entries in the Appendix A parameter symbols.
    source : str
        Where in the thesis the matrix is printed.
    notes : dict of (int, int) to str
        Notes keyed by the printed (row, col): readings that needed a choice and
        entries that disagree with the equations of motion. An entry with a
        note is still transcribed as printed.

    Raises
    ------
    ValueError
        If ``name`` is unknown, the shape of ``entries`` does not match
        ``rows`` and ``cols``, or a note names an entry that is not printed.
    """

    name: str
    rows: tuple[int, ...]
    cols: tuple[int, ...]
    entries: sp.ImmutableMatrix
    source: str
    notes: dict[tuple[int, int], str] = field(default_factory=dict, hash=False)

    def __post_init__(self):
        if self.name not in _NAMES:
            raise ValueError(f"`name` must be one of {', '.join(_NAMES)} (got {self.name!r})")
        shape = (len(self.rows), len(self.cols))
        if self.entries.shape != shape:
            raise ValueError(
                f"`entries` of {self.name}: expected shape {shape} but found {self.entries.shape}"
            )
        for row, col in self.notes:
            if row not in self.rows or col not in self.cols:
                raise ValueError(f"{self.name}: note for ({row}, {col}), which is not printed")

    def entry(self, row: int, col: int) -> sp.Expr:
        """The entry at printed row ``row`` and column ``col`` (1-based, as in the thesis).

        Raises
        ------
        IndexError
            If the thesis prints no such row or column of this matrix.
        """
        if row not in self.rows:
            raise IndexError(f"{self.name} prints no row {row} (rows {self.rows[0]}-{self.rows[-1]})")
        if col not in self.cols:
            raise IndexError(
                f"{self.name} prints no column {col} (columns {self.cols[0]}-{self.cols[-1]})"
            )
        return self.entries[self.rows.index(row), self.cols.index(col)]

    @property
    def shape(self) -> tuple[int, int]:
        """``(len(rows), len(cols))``."""
        return self.entries.shape


_NAMES = ("A_tilde", "B1_tilde", "B2_tilde", "D", "C")
_SYMBOLS = {name: CATALOGUE.symbol(name) for name in CATALOGUE}


_PARSED: dict = {}    # cell text -> expression: 656 cells, 84 different texts (most are 0)


def _cell(text: str) -> sp.Expr:
    """The expression of one cell, parsed once per text (sympy expressions are immutable)."""
    if text not in _PARSED:
        _PARSED[text] = sp.sympify(text, locals=_SYMBOLS)
    return _PARSED[text]


def _block(text: str, ncols: int) -> list[list[sp.Expr]]:
    """Rows of ``e | e | ...`` (sympy syntax, catalogue symbols) as lists of expressions."""
    rows = []
    for line in text.strip().splitlines():
        cells = [cell.strip() for cell in line.split("|")]
        if len(cells) != ncols:
            raise ValueError(f"expected {ncols} cells, got {len(cells)} in {line!r}")
        rows.append([_cell(cell) for cell in cells])
    return rows


def _zero_rows(count: int, ncols: int) -> str:
    return "\n".join(" | ".join(["0"] * ncols) for _ in range(count))


# Appendix C, "First four columns of \tilde{A} matrix" (a bmatrix of 18 rows).
_A_TILDE_1_4 = f"""
(-c_f*t_f**2 - c_r*t_r**2)/(2*I_x) | 0 | (-k_f*t_f**2 - k_r*t_r**2)/(2*I_x) | 0
0 | (-c_f*a**2 - c_r*b**2)/I_y | 0 | (-k_f*a**2 - k_r*b**2)/I_y
1 | 0 | 0 | 0
0 | 1 | 0 | 0
0 | 0 | 0 | 0
0 | 2*(a*c_f - b*c_r)/M_s | 0 | 2*(a*k_f - b*k_r)/M_s
0 | 0 | 0 | 0
t_f*c_f/(2*M_1) | -a*c_f/M_1 | t_f*k_f/(2*M_1) | -a*k_f/M_1
0 | 0 | 0 | 0
t_r*c_r/(2*M_2) | b*c_r/M_2 | t_r*k_r/(2*M_2) | b*k_r/M_2
0 | 0 | 0 | 0
-t_f*c_f/(2*M_3) | -a*c_f/M_3 | -t_f*k_f/(2*M_3) | -a*k_f/M_3
0 | 0 | 0 | 0
-t_r*c_r/(2*M_4) | b*c_r/M_4 | -t_r*k_r/(2*M_4) | b*k_r/M_4
{_zero_rows(4, 4)}
"""

# Appendix C, "Columns 5 through 11 of the \bar{A} matrix" (tab-separated, 18 rows).
_A_TILDE_5_11 = f"""
0 | 0 | t_f*k_f/(2*I_x) | t_f*c_f/(2*I_x) | t_r*k_r/(2*I_x) | t_r*c_r/(2*I_x) | -t_f*k_f/(2*I_x)
2*(a*k_f - b*k_r)/I_y | 2*(a*c_f - b*c_r)/I_y | -a*k_f/I_y | -a*c_f/I_y | b*k_r/I_y | b*c_r/I_y | -a*k_f/I_y
0 | 0 | 0 | 0 | 0 | 0 | 0
0 | 0 | 0 | 0 | 0 | 0 | 0
0 | 1 | 0 | 0 | 0 | 0 | 0
2*(-k_f - k_r)/M_s | 2*(-c_f - c_r)/M_s | k_f/M_s | c_f/M_s | k_r/M_s | c_r/M_s | k_f/M_s
0 | 0 | 0 | 1 | 0 | 0 | 0
k_f/M_1 | c_f/M_1 | (-k_f - k_t)/M_1 | -c_f/M_1 | 0 | 0 | 0
0 | 0 | 0 | 0 | 0 | 1 | 0
k_r/M_2 | c_r/M_2 | 0 | 0 | (-k_r - k_t)/M_2 | -c_r/M_2 | 0
0 | 0 | 0 | 0 | 0 | 0 | 0
k_f/M_3 | c_f/M_3 | 0 | 0 | 0 | 0 | (-k_f - k_t)/M_3
0 | 0 | 0 | 0 | 0 | 0 | 0
k_r/M_4 | c_r/M_4 | 0 | 0 | 0 | 0 | 0
{_zero_rows(4, 7)}
"""

# Appendix C, "Columns 12 through 18 of the \tilde{A} matrix" (tab-separated, 18 rows).
_A_TILDE_12_18 = f"""
-t_f*c_f/(2*I_x) | -t_r*k_r/(2*I_x) | -t_r*c_r/(2*I_x) | 0 | 0 | 0 | 0
-a*c_f/I_y | b*k_r/I_y | b*c_r/I_y | 0 | 0 | 0 | 0
0 | 0 | 0 | 0 | 0 | 0 | 0
0 | 0 | 0 | 0 | 0 | 0 | 0
0 | 0 | 0 | 0 | 0 | 0 | 0
c_f/M_s | k_r/M_s | c_r/M_s | 0 | 0 | 0 | 0
0 | 0 | 0 | 0 | 0 | 0 | 0
0 | 0 | 0 | k_t/M_1 | 0 | 0 | 0
0 | 0 | 0 | 0 | 0 | 0 | 0
0 | 0 | 0 | 0 | k_t/M_2 | 0 | 0
1 | 0 | 0 | 0 | 0 | 0 | 0
0 | 0 | 0 | 0 | 0 | k_t/M_3 | 0
0 | 0 | 1 | 0 | 0 | 0 | 0
0 | 0 | 0 | 0 | 0 | 0 | k_t/M_4
{_zero_rows(4, 7)}
"""

# Appendix C, "The \tilde{B}_1 matrix:" (a bmatrix of 18 rows).
_B1_TILDE = f"""
t_f/(2*I_x) | t_r/(2*I_x) | -t_f/(2*I_x) | -t_r/(2*I_x)
-a/I_y | b/I_y | -a/I_y | b/I_y
{_zero_rows(3, 4)}
1/M_s | 1/M_s | 1/M_s | 1/M_s
0 | 0 | 0 | 0
-1/M_1 | 0 | 0 | 0
0 | 0 | 0 | 0
0 | -1/M_2 | 0 | 0
0 | 0 | 0 | 0
0 | 0 | -1/M_1 | 0
0 | 0 | 0 | 0
0 | 0 | 0 | -1/M_1
{_zero_rows(4, 4)}
"""

# Appendix C, "The \tilde{B}_2 matrix:" (a bmatrix of 19 rows: 15 zero rows, then I_4).
_B2_TILDE = f"""
{_zero_rows(15, 4)}
1 | 0 | 0 | 0
0 | 1 | 0 | 0
0 | 0 | 1 | 0
0 | 0 | 0 | 1
"""

# Appendix C, "Columns 15 through 18 of the D matrix:" (tab-separated, 18 rows).
# The printed -0.25 is exact, so it is transcribed as the rational -1/4.
_D_15_18 = """
0 | 0 | 0 | 0
0 | 0 | 0 | 0
-1/(2*t_f) | -1/(2*t_r) | 1/(2*t_f) | 1/(2*t_r)
-1/(2*(a + b)) | 1/(2*(a + b)) | -1/(2*(a + b)) | 1/(2*(a + b))
-1/4 | -1/4 | -1/4 | -1/4
0 | 0 | 0 | 0
-1 | 0 | 0 | 0
0 | 0 | 0 | 0
0 | -1 | 0 | 0
0 | 0 | 0 | 0
0 | 0 | -1 | 0
0 | 0 | 0 | 0
0 | 0 | 0 | -1
0 | 0 | 0 | 0
1 | 0 | 0 | 0
0 | 1 | 0 | 0
0 | 0 | 1 | 0
0 | 0 | 0 | 1
"""

# Appendix C, "Columns 1 through 7 of the C matrix:" (a bmatrix of 8 rows).
_C_1_7 = """
0 | 0 | t_f/2 | -a | 1 | 0 | -1
t_f/2 | -a | 0 | 0 | 0 | 1 | 0
0 | 0 | t_r/2 | b | 1 | 0 | 0
t_r/2 | b | 0 | 0 | 0 | 1 | 0
0 | 0 | -t_f/2 | -a | 1 | 0 | 0
-t_f/2 | -a | 0 | 0 | 0 | 1 | 0
0 | 0 | -t_r/2 | b | 1 | 0 | 0
-t_r/2 | b | 0 | 0 | 0 | 1 | 0
"""

# Appendix C, "Columns 8 through 14 of the C matrix:" (a bmatrix of 8 rows, the file's last line).
_C_8_14 = """
0 | 0 | 0 | 0 | 0 | 0 | 0
-1 | 0 | 0 | 0 | 0 | 0 | 0
0 | -1 | 0 | 0 | 0 | 0 | 0
0 | 0 | -1 | 0 | 0 | 0 | 0
0 | 0 | 0 | -1 | 0 | 0 | 0
0 | 0 | 0 | 0 | -1 | 0 | 0
0 | 0 | 0 | 0 | 0 | -1 | 0
0 | 0 | 0 | 0 | 0 | 0 | -1
"""


def _joined(*blocks) -> sp.ImmutableMatrix:
    """Column blocks ``(text, ncols)`` side by side."""
    pieces = [_block(text, ncols) for text, ncols in blocks]
    nrows = {len(piece) for piece in pieces}
    if len(nrows) != 1:
        raise ValueError(f"column blocks have different row counts {sorted(nrows)}")
    return sp.ImmutableMatrix([sum((piece[i] for piece in pieces), []) for i in range(nrows.pop())])


_D_EQ_315 = (
    "Read as printed: -0.25, exact, transcribed as the rational -1/4. Eq. 3.15 gives "
    "-b/(2(a+b)) in columns 15 and 17 and -a/(2(a+b)) in columns 16 and 18, which is -1/4 "
    "only if a = b; with Appendix A it is {value} here."
)

#: The five matrices of Appendix C, as printed.
PRINTED: dict[str, PrintedMatrix] = {
    "A_tilde": PrintedMatrix(
        name="A_tilde",
        rows=tuple(range(1, 19)),
        cols=tuple(range(1, 19)),
        entries=_joined((_A_TILDE_1_4, 4), (_A_TILDE_5_11, 7), (_A_TILDE_12_18, 7)),
        source=(
            "Appendix C, three pieces joined: 'First four columns of \\tilde{A} matrix' "
            "(columns 1-4, bmatrix), 'Columns 5 through 11 of the \\bar{A} matrix' (columns "
            "5-11, tab-separated) and 'Columns 12 through 18 of the \\tilde{A} matrix' "
            "(columns 12-18, tab-separated); 18 rows each"
        ),
        notes={
            (1, 5): "Reading: the heading of columns 5-11 says \\bar{A}; read as \\tilde{A}, "
            "since it is the middle piece of the 18-column A-tilde.",
            (2, 2): "Anomaly: printed (-c_f a^2 - c_r b^2)/I_y. Eq. 3.2 with Appendix C gives "
            "twice this, 2(-c_f a^2 - c_r b^2)/I_y (each axle has two dampers).",
            (2, 4): "Anomaly: printed (-k_f a^2 - k_r b^2)/I_y. Eq. 3.2 with Appendix C gives "
            "twice this, 2(-k_f a^2 - k_r b^2)/I_y.",
            (2, 5): "Reading: printed 2\\frac{ak_f - bk_r}{I_y}, i.e. 2(a k_f - b k_r)/I_y.",
            (2, 6): "Reading: printed 2\\frac{ac_f - bc_r}{I_y}, i.e. 2(a c_f - b c_r)/I_y.",
            (6, 5): "Reading: printed 2\\frac{-k_f - k_r}{M_s}, i.e. 2(-k_f - k_r)/M_s.",
            (6, 6): "Reading: printed 2\\frac{-c_f - c_r}{M_s}, i.e. 2(-c_f - c_r)/M_s.",
            (12, 12): "Anomaly: printed 0. The z_3 equation (eq. 3.6 with F_c) gives -c_f/M_3 "
            "here, as -c_f/M_1 and -c_r/M_2 stand at (8, 8) and (10, 10).",
            (14, 13): "Anomaly: printed 0. The z_4 equation (eq. 3.7 with F_d) gives "
            "(-k_r - k_t)/M_4 here.",
            (14, 14): "Anomaly: printed 0. The z_4 equation (eq. 3.7 with F_d) gives -c_r/M_4 here.",
        },
    ),
    "B1_tilde": PrintedMatrix(
        name="B1_tilde",
        rows=tuple(range(1, 19)),
        cols=(1, 2, 3, 4),
        entries=sp.ImmutableMatrix(_block(_B1_TILDE, 4)),
        source="Appendix C, 'The \\tilde{B}_1 matrix:' (bmatrix, 18 rows x 4 columns)",
        notes={
            (12, 3): "Anomaly: printed -1/M_1; the force F_3 acts on M_3, so -1/M_3 is meant. "
            "Numerically the same with Appendix A (M_1 = M_3 = 153 kg).",
            (14, 4): "Anomaly: printed -1/M_1; the force F_4 acts on M_4, so -1/M_4 is meant. "
            "Numerically different with Appendix A (M_1 = 153 kg, M_4 = 85 kg).",
        },
    ),
    "B2_tilde": PrintedMatrix(
        name="B2_tilde",
        rows=tuple(range(1, 20)),
        cols=(1, 2, 3, 4),
        entries=sp.ImmutableMatrix(_block(_B2_TILDE, 4)),
        source=(
            "Appendix C, 'The \\tilde{B}_2 matrix:' (bmatrix). It prints 19 rows, not 18: "
            "rows 1-15 are zero and rows 16-19 hold the 4x4 identity"
        ),
        notes={
            (16, 1): "Anomaly: B2-tilde prints 19 rows (15 zero rows, then the identity). For the "
            "18 states of eq. 3.9 the road-height rates enter rows 15-18, so one zero row is too "
            "many; transcribed as printed, 19x4.",
        },
    ),
    "D": PrintedMatrix(
        name="D",
        rows=tuple(range(1, 19)),
        cols=(15, 16, 17, 18),
        entries=sp.ImmutableMatrix(_block(_D_15_18, 4)),
        source=(
            "Appendix C, 'Columns 15 through 18 of the D matrix:' (tab-separated, 18 rows); "
            "columns 1-14 are not printed"
        ),
        notes={
            (5, 15): _D_EQ_315.format(value="-0.3226"),
            (5, 16): _D_EQ_315.format(value="-0.1774"),
            (5, 17): _D_EQ_315.format(value="-0.3226"),
            (5, 18): _D_EQ_315.format(value="-0.1774"),
        },
    ),
    "C": PrintedMatrix(
        name="C",
        rows=tuple(range(1, 9)),
        cols=tuple(range(1, 15)),
        entries=_joined((_C_1_7, 7), (_C_8_14, 7)),
        source=(
            "Appendix C, 'Columns 1 through 7 of the C matrix:' and 'Columns 8 through 14 of "
            "the C matrix:' (two bmatrix blocks, 8 rows each), joined. The second block is the "
            "last line of the text file, which lacks a trailing newline, so a line-based reader "
            "sees the text break off after its heading; the block is there and is transcribed"
        ),
        notes={
            (2, 1): "Reading: the columns follow the state order phidot, thetadot, phi', theta', "
            "z', zdot, z1', z1dot, ... (eq. 3.9 with primes): row 2 (rate of z'_a - z'_1) has "
            "t_f/2, -a, 1, -1 in columns 1, 2, 6 and 8. This is not the order of eq. 4.1.",
        },
    ),
}


# Appendix B, "Feedback gain matrix for 18 state variable feedback(type-2)".
K_R_18: np.ndarray = np.array(
    [
        [2022.396, 1912.242, -2021.458, -1910.420],
        [-3363.783, 2742.049, -3354.376, 2754.662],
        [4744.883, 4374.338, -4782.329, -4363.217],
        [-10900.107, 8062.379, -10899.791, 8139.961],
        [7234.908, 4965.373, 7273.676, 4898.856],
        [2777.987, 1576.832, 2774.325, 1566.049],
        [-3934.736, -1860.419, -722.245, 1264.983],
        [-128.475, 45.490, 9.270, -27.113],
        [-2553.258, -5121.686, 1727.217, -621.449],
        [33.799, 22.884, -21.366, 3.034],
        [-541.012, 935.651, -2911.566, -1339.031],
        [10.244, -25.957, -11.093, 43.059],
        [1734.301, -621.806, -2547.096, -5115.795],
        [-21.161, 3.032, 34.294, 22.842],
        [2091.156, -2408.671, 2208.658, -2270.185],
        [-2089.261, 2410.527, -2210.080, 2268.396],
        [2223.728, -2278.723, 2108.987, -2395.426],
        [-2225.620, 2276.866, -2107.561, 2397.216],
    ]
)
K_R_18.flags.writeable = False

# Appendix B, "Feedback gain matrix for 14 state variable feedback (types-3, 4 and 9)".
K_R_14: np.ndarray = np.array(
    [
        [2022.396, 1912.242, -2021.458, -1910.420],
        [-3363.783, 2742.049, -3354.376, 2754.662],
        [4744.883, 4374.338, -4782.329, -4363.217],
        [-10900.107, 8062.379, -10899.791, 8139.961],
        [7234.908, 4965.373, 7273.676, 4898.856],
        [2777.987, 1576.832, 2774.325, 1566.049],
        [-3934.736, -1860.419, -722.245, 1264.983],
        [-128.475, 45.490, 9.270, -27.113],
        [-2553.258, -5121.686, 1727.217, -621.449],
        [33.799, 22.884, -21.366, 3.034],
        [-541.012, 935.651, -2911.566, -1339.031],
        [10.244, -25.957, -11.093, 43.059],
        [1734.301, -621.806, -2547.096, -5115.795],
        [-21.161, 3.032, 34.294, 22.842],
    ]
)
K_R_14.flags.writeable = False

# Appendix B, optimal observer gain for 14 state variable feedback (types-3, 4 and 9):
# columns 1-4 (bmatrix) and columns 5-8 (tab-separated), joined.
K_E: np.ndarray = np.hstack(
    [
        np.array(
            [
                [-1.630, 8.501, -2.008, 8.111],
                [0.675, -2.305, -0.921, 4.028],
                [-0.088, 1.884, -0.154, 1.924],
                [0.046, -0.710, -0.062, 0.980],
                [-0.086, 1.470, -0.083, 1.197],
                [-1.349, 5.798, -1.200, 5.500],
                [-0.667, 3.443, -0.066, 1.721],
                [-3.342, -1239.082, -1.762, 6.743],
                [0.001, 1.718, -0.692, 4.206],
                [-1.393, 7.003, -4.350, -2229.262],
                [-0.022, 0.744, 0.042, -1.189],
                [-0.728, 0.695, 1.136, -3.462],
                [0.007, -1.188, -0.026, 1.498],
                [1.002, -3.434, -1.277, 5.494],
            ]
        ),
        np.array(
            [
                [1.630, -8.501, 2.008, -8.111],
                [0.675, -2.305, -0.921, 4.028],
                [0.088, -1.884, 0.154, -1.924],
                [0.046, -0.710, -0.062, 0.980],
                [-0.086, 1.470, -0.083, 1.197],
                [-1.349, 5.798, -1.200, 5.500],
                [-0.022, 0.744, 0.042, -1.189],
                [-0.728, 0.695, 1.136, -3.462],
                [0.007, -1.188, -0.026, 1.498],
                [1.002, -3.434, -1.277, 5.494],
                [-0.667, 3.443, -0.066, 1.721],
                [-3.342, -1239.082, -1.762, 6.743],
                [0.001, 1.718, -0.692, 4.206],
                [-1.393, 7.003, -4.350, -2229.262],
            ]
        ),
    ]
)
K_E.flags.writeable = False
