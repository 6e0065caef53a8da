"""``python -m modelgen tables``: Tables 3.1-4.4 and 6.1-6.6 and chapter 7's percentages, the thesis's values beside ours."""

from __future__ import annotations

import math

from ..thesis.names import ALL_VEHICLES, GAIN_SOURCES, LINEAR_VEHICLES
from ._common import add_format_argument, add_params_argument, emit_json, format_table, load_params, require_finite, wrap

__all__ = ["NAME", "HELP", "add_arguments", "run"]

NAME = "tables"
HELP = "simulate vehicles 1-8 on the two roads and print Tables 3.1-4.4 and 6.1-6.6 beside the thesis's values"

#: The gain source the study recommends: the tables reproduce with Appendix B's printed gains
#: (8 of 90 entries outside tolerance, all of them small differences amplified in a percentage or a
#: two-digit integral) and not with the gains computed from the stated model and cost (41 outside).
RECOMMENDED_GAINS = "thesis"

_LABELS = {"peak_force": "Peak force transmitted (N)", "J1": "J1 = int q1 (phi'^2 + theta'^2 + z'^2)",
           "J2": "J2 = int q2 (phid^2 + thd^2 + zd^2)", "J3": "J3 = int q3 (z1'^2 + ... + z4'^2)",
           "J4": "J4 = int (q4 Fs^2 + q5 Fdamp^2 + q6 Fact^2)"}


def add_arguments(parser):
    parser.add_argument("--vehicles", default=",".join(map(str, ALL_VEHICLES)), metavar="LIST",
                        help=f"comma-separated vehicle numbers among {', '.join(map(str, ALL_VEHICLES))} (default: all)")
    parser.add_argument("--gains", default=RECOMMENDED_GAINS, choices=GAIN_SOURCES,
                        help=f"where the gains come from: Appendix B's printed ones or computed from the model "
                             f"(default: {RECOMMENDED_GAINS}, the recommended source)")
    add_params_argument(parser)
    add_format_argument(parser)


def run(args) -> int:
    # here, not at the top: parsing the command needs no sympy or scipy
    from ..thesis.roadfit import FITTED
    from ..thesis.study import CHAPTER6_TABLES, STUDY_TABLES, chapter7, response_reductions, table_records
    from ..thesis.vehicles import ACTIVE_DAMPER_FEEDBACK, SEMIACTIVE_DT, check_gain_source, parse_vehicles

    check_gain_source(args.gains)
    numbers = parse_vehicles(args.vehicles)
    params = load_params(args)
    records = table_records(numbers, args.gains, params)
    actives = [v for v in numbers if v != 1]
    ch7 = chapter7(args.gains, params, actives) if actives else {}
    require_finite("tables", {"records": [r.as_dict() for r in records], "chapter 7": ch7}, params)
    if args.format == "json":
        out = [r.as_dict() for r in records]
        for v, c in ch7.items():
            stated = c["thesis"] is not None
            rec = {"table": "chapter 7", "vehicle": v,
                   "quantity": f"% improvement of the sum of J1-J4 (bump) over vehicle {c['basis']}",
                   "thesis": c["thesis"], "ours": c["ours"], "deviation": c["ours"] - c["thesis"] if stated else None,
                   "tolerance": 3.0 if stated else None,
                   "within_tolerance": abs(c["ours"] - c["thesis"]) <= 3.0 if stated else None,
                   "basis": c["basis"]}
            rec.update({k: c[k] for k in ("tables", "over_vehicle_1", "tables_over_vehicle_1") if k in c})
            if v == 7:
                rec["note"] = _V7_NOTE
            out.append(rec)
        emit_json(out)
        return 0
    print(f"Tables with gains = {args.gains!r}"
          + (" (recommended)" if args.gains == RECOMMENDED_GAINS else f" (recommended: {RECOMMENDED_GAINS!r})"))
    b, s = FITTED["bump"], FITTED["step"]
    print(wrap(f"roads (fitted to vehicle 1 only): bump {b['height']} m high, {b['length']} m long, right side "
               f"{b['lr_delay']} s after the left, {b['t_end']} s; step {s['height']} m, rise {s['rise']} m, "
               f"{s['t_end']} s"))
    print("tolerance: 5% of the printed value or 2 units of its last printed digit, whichever is larger")
    if any(v not in LINEAR_VEHICLES for v in numbers):
        print(wrap(f"Tables 6.1-6.6: every vehicle (1 included) on the compiled C path, nonlinear 7-DOF model, RK4 "
                   f"at dt = {1e3 * SEMIACTIVE_DT:g} ms with the switching laws evaluated at every stage (halving the "
                   f"step moves no entry by more than 0.2%, vehicle 7's step peak read from the printout by 1%); on/off c_low = 0 (the thesis gives none); vehicle 8's "
                   f"dampers follow vehicle {ACTIVE_DAMPER_FEEDBACK}'s observer-based control force, passive dampers "
                   f"kept in parallel"))
    by_table = {}
    for r in records:
        by_table.setdefault(r.table, []).append(r)
    for table, recs in by_table.items():
        if table in STUDY_TABLES:
            road, active = STUDY_TABLES[table]
            against = f"vehicle {active}"
        else:
            road, shown, _ = CHAPTER6_TABLES[table]
            against = "vehicles " + " and ".join(map(str, shown)) if len(shown) > 1 else f"vehicle {shown[0]}"
        print()
        print(f"Table {table} ({road}, {against} against vehicle 1)")
        rows = []
        for r in recs:
            label = _LABELS[r.quantity] if r.kind == "value" else f"% improvement, {r.quantity}"
            flag = "" if r.within is None else ("ok" if r.within else "MISS")
            rows.append([label, str(r.vehicle), "-" if r.thesis is None else _fmt(r.thesis), _fmt(r.ours),
                         "-" if r.deviation is None else _fmt(r.deviation), flag])
        print(format_table(["", "veh", "thesis", "ours", "deviation", ""], rows, indent="  "))
    if ch7:
        print()
        print("Chapter 7: % improvement of the sum of the four cost integrals on the bump over vehicle 1")
        for v, c in ch7.items():
            basis = "" if c["basis"] == 1 else f" over vehicle {c['basis']}"
            printed = f", printed tables {c['tables']:.1f}" if "tables" in c else ""
            if c["thesis"] is None:
                print(wrap(f"vehicle {v}{basis}: not stated, ours {c['ours']:.1f}{printed}", indent="  "))
            else:
                print(wrap(f"vehicle {v}{basis}: thesis {c['thesis']:.1f}, ours {c['ours']:.1f} "
                           f"({c['ours'] - c['thesis']:+.1f} points){printed}", indent="  "))
            if "over_vehicle_1" in c:
                print(wrap(f"vehicle {v} over vehicle 1: not stated, ours {c['over_vehicle_1']:.1f}, "
                           f"printed tables {c['tables_over_vehicle_1']:.1f}", indent="  "))
        if 7 in ch7:
            print(wrap(f"({_V7_NOTE})", indent="  "))
        linear_actives = [v for v in actives if v in LINEAR_VEHICLES]
        if linear_actives:
            print()
            print(wrap("Peak and settling-time reductions over vehicle 1 stated in the text "
                       "(settling: 5% band of vehicle 1's peak)"))
            rows = []
            for rec in response_reductions(args.gains, params, linear_actives):
                th = "-" if rec["thesis"] is None else (">" if rec["thesis_more_than"] else "") + f"{rec['thesis']:.1f}"
                ours = ("unsettled" if not math.isfinite(rec["ours"])
                        else (">" if rec["more_than"] else "") + f"{rec['ours']:.1f}")
                rows.append([f"vehicle {rec['vehicle']}", rec["road"], rec["measure"], rec["motion"], th, ours])
            print(format_table(["", "road", "measure", "motion", "thesis %", "ours %"], rows, labels=4, indent="  "))
    missed = sum(1 for r in records if r.within is False)
    print()
    print(f"{missed} of {sum(1 for r in records if r.within is not None)} entries outside tolerance")
    return 0


_V7_NOTE = ("chapter 7 gives 33.8% 'for two times the baseline damping ratio (vehicle 6)'; from the printed "
            "Table 6.3 that is vehicle 7's improvement over vehicle 6, so vehicle 7 is compared with vehicle 6")


def _fmt(x):
    if x == 0:
        return "0"
    if abs(x) >= 100:
        return f"{x:.2f}"
    if abs(x) >= 1:
        return f"{x:.3f}"
    return f"{x:.5f}"
