"""The printed text of every table entry (``.2800``, ``1830.0``), read from the transcription's own source.

:data:`~modelgen.thesis.transcription.tables.TABLES` holds floats, which lose the trailing zeros the
thesis prints; the literals in ``tables.py`` keep them. This module reads those literals (with
:mod:`ast`, nothing is executed) so that a table can show a printed value at its printed precision.
"""

from __future__ import annotations

import ast
from functools import lru_cache
from pathlib import Path

from . import tables

__all__ = ["printed_text", "printed_decimals"]


@lru_cache(maxsize=1)
def _literals() -> dict:
    """``{(table, kind, vehicle, quantity): literal text}`` for every entry of ``TABLES``."""
    source = Path(tables.__file__).read_text(encoding="utf-8")
    tree = ast.parse(source)
    found = None
    for node in tree.body:
        target = node.target if isinstance(node, ast.AnnAssign) else (node.targets[0] if isinstance(node, ast.Assign)
                                                                        else None)
        if isinstance(target, ast.Name) and target.id == "TABLES":
            found = node.value
    if not isinstance(found, ast.Dict):
        raise RuntimeError("modelgen/thesis/transcription/tables.py: no TABLES dict literal to read")
    lines = source.encode("utf-8").splitlines(keepends=True)   # ast's offsets count UTF-8 bytes

    def segment(node):
        # ast.get_source_segment, without splitting the whole source again for each of the entries
        if node.end_lineno != node.lineno:
            return ast.get_source_segment(source, node)
        return lines[node.lineno - 1][node.col_offset:node.end_col_offset].decode("utf-8")

    out = {}
    for table_key, table in zip(found.keys, found.values):
        for kind_key, kind in zip(table.keys, table.values):
            kind_name = ast.literal_eval(kind_key)
            if kind_name not in ("values", "improvement"):
                continue
            for vehicle_key, row in zip(kind.keys, kind.values):
                if not (isinstance(row, ast.Call) and getattr(row.func, "id", None) == "_row"):
                    raise RuntimeError(f"TABLES[{ast.literal_eval(table_key)!r}][{kind_name!r}]: a row is not _row(...)")
                for quantity, arg in zip(tables.QUANTITIES, row.args):
                    text = segment(arg)
                    out[(ast.literal_eval(table_key), kind_name, ast.literal_eval(vehicle_key), quantity)] = text
    return out


def printed_text(table: str, kind: str, vehicle: int, quantity: str) -> str | None:
    """The entry as the thesis prints it, with a leading zero (``"0.2800"``, ``"2222.9"``); None if not printed.

    ``kind`` is ``"values"`` or ``"improvement"``; ``None`` entries (not printed) give None.
    """
    text = _literals().get((table, kind, vehicle, quantity))
    if text is None or text == "None":
        return None
    if float(text) != tables.TABLES[table][kind][vehicle][quantity]:
        raise RuntimeError(f"printed text {text!r} of Table {table} does not match its value")   # cannot happen
    return text


def printed_decimals(text: str) -> int:
    """The number of decimals of a printed number (``"0.2800"`` -> 4, ``"1830.0"`` -> 1, ``"31"`` -> 0)."""
    return len(text.split(".", 1)[1]) if "." in text else 0
