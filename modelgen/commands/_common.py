"""Arguments shared by several commands, and the checks every command's output passes before it is printed."""

from __future__ import annotations

import json
import math
import sys

import numpy as np

from ..errors import ModelgenError, ParameterError
from ..parameters import APPENDIX_A, ParameterSet

__all__ = ["add_params_argument", "add_format_argument", "load_params", "emit_json", "require_finite"]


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
    if isinstance(obj, dict):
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
