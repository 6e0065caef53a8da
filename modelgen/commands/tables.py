"""``python -m modelgen tables``: Tables 3.1-4.4 and chapter 7's percentages, the thesis's values beside ours."""

from __future__ import annotations

import math

from ..cli import emit_json
from ..errors import ParameterError
from ..roadfit import FITTED
from ..study import STUDY_TABLES, chapter7, response_reductions, table_records
from ..vehicles import GAIN_SOURCES, parse_vehicles
from ._common import add_format_argument, add_params_argument, load_params

NAME = "tables"
HELP = "simulate vehicles 1-4 on the two roads and print Tables 3.1-4.4 beside the thesis's values"

#: The gain source the study recommends: the tables reproduce with Appendix B's printed gains
#: (8 of 90 entries outside tolerance, all of them small differences amplified in a percentage or a
#: two-digit integral) and not with the gains computed from the stated model and cost (41 outside).
RECOMMENDED_GAINS = "thesis"

_LABELS = {"peak_force": "Peak force transmitted (N)", "J1": "J1 = int q1 (phi'^2 + theta'^2 + z'^2)",
           "J2": "J2 = int q2 (phid^2 + thd^2 + zd^2)", "J3": "J3 = int q3 (z1'^2 + ... + z4'^2)",
           "J4": "J4 = int (q4 Fs^2 + q5 Fdamp^2 + q6 Fact^2)"}


def add_arguments(parser):
    parser.add_argument("--vehicles", default="1,2,3,4", metavar="LIST",
                        help="comma-separated vehicle numbers among 1, 2, 3, 4 (default: all)")
    parser.add_argument("--gains", default=RECOMMENDED_GAINS, metavar="SOURCE",
                        help=f"where the gains come from: {' or '.join(GAIN_SOURCES)} "
                             f"(default: {RECOMMENDED_GAINS}, the recommended source)")
    add_params_argument(parser)
    add_format_argument(parser)


def run(args) -> int:
    if args.gains not in GAIN_SOURCES:
        raise ParameterError(f"unknown gain source {args.gains!r}: use one of {', '.join(GAIN_SOURCES)}")
    numbers = parse_vehicles(args.vehicles)
    params = load_params(args)
    records = table_records(numbers, args.gains, params)
    actives = [v for v in numbers if v != 1]
    ch7 = chapter7(args.gains, params, actives) if actives else {}
    if args.format == "json":
        out = [r.as_dict() for r in records]
        out += [{"table": "chapter 7", "vehicle": v, "quantity": "% improvement of the sum of J1-J4 (bump)",
                 "thesis": c["thesis"], "ours": c["ours"], "deviation": c["ours"] - c["thesis"],
                 "tolerance": 3.0, "within_tolerance": abs(c["ours"] - c["thesis"]) <= 3.0}
                for v, c in ch7.items()]
        emit_json(out)
        return 0
    print(f"Tables 3.1-4.4 with gains = {args.gains!r}"
          + (" (recommended)" if args.gains == RECOMMENDED_GAINS else f" (recommended: {RECOMMENDED_GAINS!r})"))
    b, s = FITTED["bump"], FITTED["step"]
    print(f"roads (fitted to vehicle 1 only): bump {b['height']} m high, {b['length']} m long, right side "
          f"{b['lr_delay']} s after the left, {b['t_end']} s; step {s['height']} m, rise {s['rise']} m, {s['t_end']} s")
    print("tolerance: 5% of the printed value or 2 units of its last printed digit, whichever is larger")
    by_table = {}
    for r in records:
        by_table.setdefault(r.table, []).append(r)
    for table, recs in by_table.items():
        road, active = STUDY_TABLES[table]
        print()
        print(f"Table {table} ({road}, vehicle {active} against vehicle 1)")
        print(f"  {'':44s}{'veh':>4s}{'thesis':>12s}{'ours':>12s}{'deviation':>12s}{'':>4s}")
        for r in recs:
            label = _LABELS[r.quantity] if r.kind == "value" else f"% improvement, {r.quantity}"
            flag = "" if r.within is None else ("ok" if r.within else "MISS")
            th = "-" if r.thesis is None else _fmt(r.thesis)
            dev = "-" if r.deviation is None else _fmt(r.deviation)
            print(f"  {label:44s}{r.vehicle:>4d}{th:>12s}{_fmt(r.ours):>12s}{dev:>12s}  {flag}")
    if ch7:
        print()
        print("Chapter 7: % improvement of the sum of the four cost integrals on the bump over vehicle 1")
        for v, c in ch7.items():
            print(f"  vehicle {v}: thesis {c['thesis']:.1f}, ours {c['ours']:.1f} ({c['ours'] - c['thesis']:+.1f} points)")
        print()
        print("Peak and settling-time reductions over vehicle 1 stated in the text (settling: 5% band of vehicle 1's peak)")
        for rec in response_reductions(args.gains, params, actives):
            th = "-" if rec["thesis"] is None else (">" if rec["thesis_more_than"] else "") + f"{rec['thesis']:.1f}"
            ours = "unsettled" if not math.isfinite(rec["ours"]) else (">" if rec["more_than"] else "") + f"{rec['ours']:.1f}"
            print(f"  vehicle {rec['vehicle']} {rec['road']:4s} {rec['measure']:8s} {rec['motion']:6s} "
                  f"thesis {th:>6s}  ours {ours:>6s}")
    missed = sum(1 for r in records if r.within is False)
    print()
    print(f"{missed} of {sum(1 for r in records if r.within is not None)} entries outside tolerance")
    return 0


def _fmt(x):
    if x == 0:
        return "0"
    if abs(x) >= 100:
        return f"{x:.2f}"
    if abs(x) >= 1:
        return f"{x:.3f}"
    return f"{x:.5f}"
