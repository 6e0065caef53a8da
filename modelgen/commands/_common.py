"""What the commands share: their common arguments, the checks every output passes before it is printed, the JSON output, and text wrapped to 100 columns."""

from __future__ import annotations

import json
import math
import re
import sys
import textwrap
from collections.abc import Mapping

import numpy as np

from ..errors import ModelgenError, ParameterError, ShapeError
from ..parameters import APPENDIX_A, ParameterSet

__all__ = ["add_params_argument", "add_format_argument", "load_params", "emit_json", "require_finite", "format_table",
           "wrap", "WIDTH"]

#: How wide the text output of every command is, in columns.
WIDTH = 100


def emit_json(obj) -> None:
    """Write ``obj`` as JSON to stdout (the ``--format json`` of every command).

    The whole text is made before anything is written, so a refusal prints
    nothing; JSON has no NaN or Infinity, and none is ever written.

    Raises
    ------
    ModelgenError
        If ``obj`` holds a NaN or an infinity (the message says where).
    """
    try:
        text = json.dumps(obj, indent=1, allow_nan=False)
    except ValueError:
        where, value = _first_non_finite(obj, "")
        raise ModelgenError(f"the output is not finite: {where or 'a value'} = {value!r}; nothing was written") from None
    sys.stdout.write(text)
    sys.stdout.write("\n")


def require_finite(what: str, values: dict, params: ParameterSet, evaluate=None) -> None:
    """Refuse results (``{name: array or number}``) that hold a NaN or an infinity, naming the parameters behind it.

    The defaults give finite results, so the values changed from them are
    what drove a result non-finite. With ``evaluate(params) -> values``,
    each changed value is tried alone and only those that are enough by
    themselves are named (all of them when none is).

    Raises
    ------
    ParameterError
        ``"the matrices are not finite (A_tilde[0][2] = inf) with I_x = 1e-12, k_f = 1e12 ..."``.
    ModelgenError
        If the defaults themselves give a non-finite result (a bug, not bad input).
    """
    where, value = _first_non_finite(values, "")
    if where is None:
        return
    changed = params.changed()
    if not changed:
        raise ModelgenError(f"the {what} are not finite ({where} = {value!r}) with the default parameters")
    names = list(changed)
    if evaluate is not None and len(names) > 1:
        alone = [n for n in names if _first_non_finite(
            evaluate(params.catalogue.defaults().replace(**{n: changed[n]})), "")[0] is not None]
        names = alone or names
    listed = ", ".join(f"{n} = {changed[n]:g}" for n in names)
    raise ParameterError(f"the {what} are not finite ({where} = {value!r}) with {listed} "
                         f"(changed from {params.catalogue.title}); choose values nearer the defaults")


def _first_non_finite(obj, path):
    """``(path, value)`` of the first NaN or infinity in nested dicts, lists and arrays, or ``(None, None)``."""
    if isinstance(obj, (float, np.floating)):
        return (None, None) if math.isfinite(obj) else (path, float(obj))
    if isinstance(obj, np.ndarray):
        if obj.dtype.kind in "fc":
            bad = np.argwhere(~np.isfinite(obj))
            if bad.size:
                index = tuple(int(i) for i in bad[0])
                return path + "".join(f"[{i}]" for i in index), obj[index].item()
        elif obj.dtype == object:
            return _first_non_finite(obj.tolist(), path)
        return None, None
    if isinstance(obj, Mapping):
        items = ((f"{path}.{k}" if path else str(k), v) for k, v in obj.items())
    elif isinstance(obj, (list, tuple)):
        items = ((f"{path}[{i}]", v) for i, v in enumerate(obj))
    else:
        return None, None
    for p, v in items:
        found = _first_non_finite(v, p)
        if found[0] is not None:
            return found
    return None, None


def add_params_argument(parser):
    parser.add_argument("--params", metavar="FILE",
                        help="TOML or JSON file of parameter values that differ from Appendix A "
                             "(a regular file of at most 1 MiB; see README, Limits)")


def add_format_argument(parser):
    parser.add_argument("--format", choices=("text", "json"), default="text",
                        help="output format (default: text)")


def load_params(args) -> ParameterSet:
    """The parameter set the command line asks for (Appendix A unless ``--params`` is given).

    Raises
    ------
    ParameterError
        For a file that cannot be used; one line naming the file and what is wrong.
    """
    if getattr(args, "params", None) is not None:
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
