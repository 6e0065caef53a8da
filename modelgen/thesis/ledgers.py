"""The measured ledgers: numbers the study measured, kept as JSON in ``ledgers/`` and regenerated from the code that measures them.

Each ledger is a JSON file ``modelgen/thesis/ledgers/<name>.json`` with a
``description`` (what was measured and how), the ``conditions`` of the
measurement and its ``entries``. :func:`regenerate` measures a ledger afresh
(explanatory text, such as the reason an entry is outside tolerance, is
carried over from the file), :func:`differences` compares the two, numbers at
a relative tolerance, and ``python -m modelgen.thesis.ledgers --check``
(``--update``) does so for every ledger (rewrites the files).
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import time
from importlib import resources
from pathlib import Path

from ..errors import ParameterError
from ..simulation.simulate import simulate
from ..symbolic.hydraulics import HYDRAULICS, V_0, linear_coefficients, orifice_flow, thesis_coefficients
from ..symbolic.semiactive import ACTIVE_DAMPER_LAWS
from . import transcription
from .metrics import QUANTITIES, improvement, table_entries, total_cost
from .roadfit import road_case
from .study import CHAPTER6_TABLES, STUDY_TABLES, table_records
from .vehicles import semiactive_vehicle, vehicle

__all__ = ["LEDGERS", "RTOL", "load", "outside_tolerance", "regenerate", "differences", "write", "main"]

#: Relative tolerance of :func:`differences` for measured numbers: the simulations are deterministic, so
#: a regenerated number differs from the file's only by round-off.
RTOL = 1e-9


def _read(name):
    return json.loads(_file(name).read_text(encoding="utf-8"))


def _file(name):
    if name not in LEDGERS:
        raise ParameterError(f"unknown ledger {name!r}: ledgers are {', '.join(LEDGERS)}")
    return resources.files(__package__).joinpath("ledgers", f"{name}.json")


def load(name: str) -> dict:
    """The ledger ``name`` as stored: ``{"description", "conditions", "entries"}``.

    Raises
    ------
    ParameterError
        For a name not in :data:`LEDGERS`.
    """
    return _read(name)


def outside_tolerance(name: str) -> dict:
    """``{Record.key: reason}`` of an outside-tolerance ledger ('outside_tolerance_3_4' or 'outside_tolerance_6')."""
    if name not in ("outside_tolerance_3_4", "outside_tolerance_6"):
        raise ParameterError(f"`name` must be an outside-tolerance ledger (got {name!r})")
    return {(e["table"], e["vehicle"], e["quantity"]): e["reason"] for e in load(name)["entries"]}


# --------------------------------------------------------------------------- the measurements
def _outside(doc, tables):
    """The entries of ``tables`` outside tolerance, in table order, with the file's reasons carried over."""
    cond = doc["conditions"]
    reasons = {(e["table"], e["vehicle"], e["quantity"]): e["reason"] for e in doc["entries"]}
    records = table_records(tuple(cond["vehicles"]), cond["gains"])
    entries = []
    for r in records:
        if r.table in tables and r.within is False:
            table, number, quantity = r.key
            entries.append({"table": table, "vehicle": number, "quantity": quantity, "thesis": r.thesis,
                            "ours": r.ours, "tolerance": r.tolerance, "reason": reasons.get(r.key, "")})
    return entries


def _outside_3_4(doc):
    return _outside(doc, STUDY_TABLES)


def _outside_6(doc):
    return _outside(doc, CHAPTER6_TABLES)


def _c_low_sensitivity(doc):
    """Percent change of each listed entry from ``c_low = 0``, compiled RK4 at the ledger's step."""
    cond = doc["conditions"]
    cache = {}

    def entries(number, kind, c_low):
        key = (number, kind, c_low)
        if key not in cache:
            v = semiactive_vehicle(number, cond["gains"])
            case = road_case(kind)
            res = simulate(v.model, case.road, case.t_end, dt=cond["dt"], backend=cond["backend"],
                           method=cond["method"], params=v.params.replace(c_low=c_low))
            cache[key] = table_entries(res, v.study_params)
        return cache[key]

    out = []
    for e in doc["entries"]:
        base = entries(e["vehicle"], e["road"], 0.0)[e["quantity"]]
        changes = [{"c_low": c["c_low"],
                    "percent": 100 * (entries(e["vehicle"], e["road"], c["c_low"])[e["quantity"]] / base - 1)}
                   for c in e["changes"]]
        out.append({"vehicle": e["vehicle"], "road": e["road"], "quantity": e["quantity"], "changes": changes})
    return out


def _active_damper_alternatives(doc):
    """Misses of vehicle 8's ten value entries (Tables 6.5-6.6) and chapter 7's percentage, per reading."""
    cond = doc["conditions"]
    v8 = semiactive_vehicle(8, cond["gains"])
    bump = road_case("bump")
    passive = simulate("vehicle7dof", bump.road, bump.t_end, dt=cond["dt"], backend=cond["backend"],
                       method=cond["method"], params=v8.study_params)
    base = total_cost(table_entries(passive, v8.study_params))
    out = []
    for e in doc["entries"]:
        parallel, target = ACTIVE_DAMPER_LAWS[e["law"]]
        params = v8.params.replace(ad_parallel=parallel, ad_passive_target=target)
        controller = vehicle(e["feedback"], cond["gains"]).controller
        misses, cost = 0, None
        for kind, table in (("bump", "6.5"), ("step", "6.6")):
            case = road_case(kind)
            res = simulate(v8.model, case.road, case.t_end, dt=cond["dt"], backend=cond["backend"],
                           method=cond["method"], params=params, controller=controller)
            measured = table_entries(res, v8.study_params)
            printed = transcription.TABLES[table]["values"][8]
            misses += sum(abs(measured[q] / printed[q] - 1) > cond["relative_miss"] for q in QUANTITIES)
            cost = total_cost(measured) if kind == "bump" else cost
        out.append({"feedback": e["feedback"], "law": e["law"], "misses": misses,
                    "chapter7_percent": improvement(base, cost)})
    return out


def _hydraulic_coefficients(doc):
    """The linear coefficients of eqs 5.15-5.22 and the valve's rated flows for the documented parameter set."""
    d = HYDRAULICS.defaults()
    values = linear_coefficients(d)
    symbols = d.symbol_values()
    printed_tau = thesis_coefficients()["tau_h"].xreplace({V_0: HYDRAULICS.symbol("V_1") + HYDRAULICS.symbol("V_2")})
    rated = doc["conditions"]["rated_opening"]
    per_minute = 60e3   # m^3/s to L/min
    drop = doc["conditions"]["rating_drop"]
    values.update({
        "tau_h_printed_total_volume": float(printed_tau.xreplace(symbols)),
        "steady_piston_velocity": float(orifice_flow(d["c_v"], d["x_0"], (d["p_s"] - d["p_0"] - d["p_L0"]) / 2))
        / d["A_p"],
        "parallel_damper_without_compensation": d["A_p"] ** 2 / values["k_2"],
        "rated_flow_no_load": float(d["c_v"] * rated * math.sqrt((d["p_s"] - d["p_0"]) / 2)) * per_minute,
        "rated_flow_at_rating_drop": float(d["c_v"] * rated * math.sqrt(drop / 2)) * per_minute,
    })
    return [{**e, "value": values[e["name"]]} for e in doc["entries"]]


#: Every ledger: its name, the function that measures its entries from the stored document (whose
#: conditions say how), and the fields that identify an entry.
LEDGERS = {
    "outside_tolerance_3_4": (_outside_3_4, ("table", "vehicle", "quantity")),
    "outside_tolerance_6": (_outside_6, ("table", "vehicle", "quantity")),
    "c_low_sensitivity": (_c_low_sensitivity, ("vehicle", "road", "quantity")),
    "active_damper_alternatives": (_active_damper_alternatives, ("feedback", "law")),
    "hydraulic_coefficients": (_hydraulic_coefficients, ("name",)),
}


def regenerate(name: str) -> dict:
    """Measure the ledger ``name`` afresh: the stored document with its entries recomputed.

    The description, the conditions and any explanatory text are the file's; the numbers and, for
    an outside-tolerance ledger, the set of entries come from the study.

    Raises
    ------
    ParameterError
        For a name not in :data:`LEDGERS`.
    """
    doc = _read(name)
    measure, _ = LEDGERS[name]
    return {**doc, "entries": measure(doc)}


def _differ(a, b, rtol):
    if isinstance(a, bool) or isinstance(b, bool) or not isinstance(a, (int, float)) or not isinstance(b, (int, float)):
        return a != b
    if isinstance(a, int) and isinstance(b, int):
        return a != b
    return not math.isclose(a, b, rel_tol=rtol, abs_tol=0.0)


def _walk(path, a, b, rtol, out):
    if isinstance(a, dict) and isinstance(b, dict):
        for k in sorted(set(a) | set(b)):
            if k not in a or k not in b:
                out.append(f"{path}.{k}: {'only in the file' if k in a else 'only measured'}")
            else:
                _walk(f"{path}.{k}", a[k], b[k], rtol, out)
    elif isinstance(a, list) and isinstance(b, list):
        if len(a) != len(b):
            out.append(f"{path}: {len(a)} items in the file, {len(b)} measured")
        for i, (x, y) in enumerate(zip(a, b)):
            _walk(f"{path}[{i}]", x, y, rtol, out)
    elif _differ(a, b, rtol):
        rel = ""
        if isinstance(a, (int, float)) and isinstance(b, (int, float)) and a:
            rel = f" (relative {b / a - 1:+.2e})"
        out.append(f"{path}: file {a!r}, measured {b!r}{rel}")


def differences(name: str, fresh: dict | None = None, rtol: float = RTOL) -> list:
    """Readable lines saying where the stored ledger ``name`` and a fresh measurement differ (empty: none).

    Entries are matched by their identifying fields, so an entry that appears or disappears (an
    entry of a table that comes inside or goes outside the tolerance) is named as such; numbers are
    compared at relative tolerance ``rtol``, everything else exactly. An entry whose ``reason`` is
    empty is reported too.
    """
    stored = _read(name)
    fresh = regenerate(name) if fresh is None else fresh
    _, key_fields = LEDGERS[name]

    def keyed(doc):
        return {tuple(e[f] for f in key_fields): e for e in doc["entries"]}

    a, b = keyed(stored), keyed(fresh)
    out = [f"{name}: newly measured entry {k} (add it, with its reason where the ledger keeps one)"
           for k in b if k not in a]
    out += [f"{name}: entry {k} is in the file but no longer measured (remove it)" for k in a if k not in b]
    for k in a.keys() & b.keys():
        _walk(f"{name}{list(k)}", a[k], b[k], rtol, out)
    if [tuple(e[f] for f in key_fields) for e in stored["entries"] if tuple(e[f] for f in key_fields) in b] != \
            [k for k in b if k in a]:
        out.append(f"{name}: the entries are in another order than measured")
    out += [f"{name}{list(k)}: no reason recorded" for k, e in a.items() if e.get("reason", None) == ""]
    return out


def _dumps(value, indent=0, width=110):
    """JSON with every list or object that fits in ``width`` on one line (floats round-trip exactly)."""
    flat = json.dumps(value, ensure_ascii=False)
    if not isinstance(value, (dict, list)) or indent + len(flat) <= width:
        return flat
    pad = " " * (indent + 2)
    if isinstance(value, dict):
        items = [f"{pad}{json.dumps(k)}: {_dumps(v, indent + 2, width)}" for k, v in value.items()]
        return "{\n" + ",\n".join(items) + "\n" + " " * indent + "}"
    items = [pad + _dumps(v, indent + 2, width) for v in value]
    return "[\n" + ",\n".join(items) + "\n" + " " * indent + "]"


def write(name: str, doc: dict) -> Path:
    """Write ``doc`` as the ledger ``name`` (JSON; floats written to round-trip exactly)."""
    target = Path(str(_file(name)))
    target.write_text(_dumps(doc) + "\n", encoding="utf-8")
    return target


def main(argv=None) -> int:
    """``python -m modelgen.thesis.ledgers --check | --update [NAME ...]``: 0 when every ledger matches (or was written)."""
    parser = argparse.ArgumentParser(prog="python -m modelgen.thesis.ledgers",
                                     description="regenerate the measured ledgers and compare them with the files")
    mode = parser.add_mutually_exclusive_group(required=True)
    mode.add_argument("--check", action="store_true", help="fail with the differences if a ledger is out of date")
    mode.add_argument("--update", action="store_true", help="rewrite the ledger files from fresh measurements")
    parser.add_argument("names", nargs="*", metavar="NAME", help=f"ledgers (default: all: {', '.join(LEDGERS)})")
    args = parser.parse_args(argv)
    unknown = [n for n in args.names if n not in LEDGERS]
    if unknown:
        parser.error(f"unknown ledger {unknown[0]!r}: ledgers are {', '.join(LEDGERS)}")
    failed = False
    for name in args.names or LEDGERS:
        start = time.perf_counter()
        fresh = regenerate(name)
        seconds = time.perf_counter() - start
        if args.update:
            path = write(name, fresh)
            empty = [e for e in fresh["entries"] if e.get("reason", None) == ""]
            print(f"{name}: written to {path} ({seconds:.1f} s)"
                  + (f"; {len(empty)} entries need a reason" if empty else ""))
            continue
        diff = differences(name, fresh)
        failed |= bool(diff)
        print(f"{name}: {'differs' if diff else 'up to date'} ({seconds:.1f} s)")
        for line in diff:
            print("  " + line)
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
