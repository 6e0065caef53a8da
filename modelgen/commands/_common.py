"""What the commands share: their common arguments, the JSON output, and text wrapped to 100 columns."""

from __future__ import annotations

import json
import re
import sys
import textwrap

from ..errors import ShapeError
from ..parameters import APPENDIX_A, ParameterSet

__all__ = ["add_params_argument", "add_format_argument", "load_params", "emit_json", "format_table", "wrap", "WIDTH"]

#: How wide the text output of every command is, in columns.
WIDTH = 100


def emit_json(obj) -> None:
    """Write ``obj`` as JSON to stdout (the ``--format json`` of every command)."""
    json.dump(obj, sys.stdout, indent=1)
    sys.stdout.write("\n")


def add_params_argument(parser):
    parser.add_argument("--params", metavar="FILE",
                        help="TOML or JSON file of parameter values that differ from Appendix A")


def add_format_argument(parser):
    parser.add_argument("--format", choices=("text", "json"), default="text",
                        help="output format (default: text)")


def load_params(args) -> ParameterSet:
    """The parameter set the command line asks for (Appendix A unless ``--params`` is given)."""
    if getattr(args, "params", None):
        return ParameterSet.from_file(args.params, APPENDIX_A)
    return APPENDIX_A.defaults()


def wrap(text: str, *, indent: str = "", rest: str | None = None) -> str:
    """``text`` as lines of at most :data:`WIDTH` columns; the first starts with ``indent``, the others with ``rest``
    (default: as many spaces)."""
    rest = " " * len(indent) if rest is None else rest
    return textwrap.fill(text, WIDTH, initial_indent=indent, subsequent_indent=rest, break_long_words=False,
                         break_on_hyphens=False)


_NUMBER = re.compile(r"[<>]?[-+]?(\d[\d,]*\.?\d*|\.\d+)([eE][-+]?\d+)?%?|[-+]?(nan|inf)")


def _aligned_right(cells) -> bool:
    """A column of numbers is right-aligned: one number at least, and no other cell than a number or one word."""
    filled = [c.strip() for c in cells if c.strip()]
    return any(_NUMBER.fullmatch(c) for c in filled) and not any(" " in c for c in filled)


def format_table(header, rows, *, width: int = WIDTH, labels: int = 1, group: int = 1, group_names=None,
                 indent: str = "") -> str:
    """A text table that fits ``width`` columns: the columns are split into blocks, one below the other,
    with the row labels repeated in each (as numpy wraps a wide array).

    Parameters
    ----------
    header : sequence of str
        The heading of every column, the label columns included.
    rows : sequence of sequences of str
        The cells, already formatted; each row as long as ``header``.
    labels : int
        How many leading columns label the rows, repeated in every block.
    group : int
        The other columns come in groups of this many, which a block never splits.
    group_names : sequence of str, optional
        One heading per group, centred over it on a line above ``header``.
    indent : str
        Put before every line (counted in ``width``).

    A column of numbers is right-aligned (a one-word cell such as ``-`` or
    ``unsettled`` may stand among them), any other column left-aligned; columns
    are at least two spaces apart. A block is wider than ``width`` only if the
    labels and one group alone are.

    Raises
    ------
    ShapeError
        If a row is not as long as ``header``, or the groups or their names do not fit the columns.
    """
    header = [str(h) for h in header]
    rows = [[str(c) for c in row] for row in rows]
    ncols = len(header)
    for row in rows:
        if len(row) != ncols:
            raise ShapeError(f"a row has {len(row)} cells where the header has {ncols}")
    if (ncols - labels) % group:
        raise ShapeError(f"{ncols - labels} value columns do not come in groups of {group}")
    columns = [[header[j]] + [row[j] for row in rows] for j in range(ncols)]
    widths = [max(map(len, col)) for col in columns]
    if group > 1:                        # the same place in every group, the same width: the blocks line up
        for k in range(group):
            same = range(labels + k, ncols, group)
            for j in same:
                widths[j] = max(widths[i] for i in same)
    right = [_aligned_right(col[1:]) for col in columns]
    groups = [list(range(k, k + group)) for k in range(labels, ncols, group)]
    names = list(group_names) if group_names is not None else None
    if names is not None and len(names) != len(groups):
        raise ShapeError(f"{len(names)} group names for {len(groups)} groups")
    gap = 2
    for name, g in zip(names or (), groups):     # a heading wider than its group widens the group's last column
        widths[g[-1]] += max(0, len(name) - sum(widths[j] for j in g) - gap * (len(g) - 1))
    lead = len(indent) + sum(widths[:labels]) + gap * labels

    def cell(j, text):
        return text.rjust(widths[j]) if right[j] else text.ljust(widths[j])

    blocks, current, used = [], [], lead
    for k, g in enumerate(groups):
        span = sum(widths[j] + gap for j in g)
        if current and used + span - gap > width:
            blocks.append(current)
            current, used = [], lead
        current.append(k)
        used += span
    blocks.append(current)
    out = []
    for b, block in enumerate(blocks):
        cols = list(range(labels)) + [j for k in block for j in groups[k]]
        lines = []
        if names is not None:
            line = " " * (sum(widths[:labels]) + gap * labels)
            for k in block:
                span = sum(widths[j] for j in groups[k]) + gap * (len(groups[k]) - 1)
                line += names[k].center(span) + " " * gap
            lines.append(line)
        for r in range(len(rows) + 1):
            lines.append((" " * gap).join(cell(j, columns[j][r]) for j in cols))
        if b:
            out.append("")
        out += [(indent + line).rstrip() for line in lines]
    return "\n".join(out)
