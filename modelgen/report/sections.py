"""The report's sections: each stage runs its part of the study and computes the data its section shows."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import sympy as sp
from scipy.constants import g as GRAVITY

from ..codegen import build, derived
from ..errors import ModelgenError
from ..linear.frequency import BODY_OUTPUTS as FREQUENCY_OUTPUTS
from ..linear.system import closed_loop
from ..linear.randomroad import RANDOM_ROAD_OUTPUTS, rms_by_class
from ..parameters import APPENDIX_A, SPEED
from ..thesis.hydraulic import compare_with_linearisation

from ..simulation.backends import load
from ..symbolic.hydraulics import (HYDRAULICS, V_0, linear_coefficients, load_pressure_linearisation,
                                   thesis_coefficients)
from ..thesis import ledgers, peak_readings, questions, study, sweeps
from ..thesis.crosscheck import crosscheck
from ..thesis.gaincompare import compare_gains
from ..thesis.roadfit import FITTED, road_case
from ..thesis.transcription.printed import printed_decimals
from ..thesis.vehicles import ALL_VEHICLES, SEMIACTIVE_DT, vehicle
from . import figures
from .design_section import stage_design
from .workers import Workers
from . import findings as fd
from .open_questions import questions_section
from .page import SectionBuilder
from .table_text import QUANTITY_WORD, printed_pair, readable, signed
from .vehicles_table import VEHICLE_ROWS, stage_vehicles, table_caption

__all__ = [
    "Context",
    "STAGES",
    "APART",
    "GAIN_SOURCE_STAGE",
    "stage_build",
    "stage_crosscheck",
    "stage_gains",
    "gains_section",
    "stage_roads",
    "stage_tables",
    "tables_section",
    "stage_frequency",
    "stage_time",
    "stage_actuators",
    "with_key_points",
    "actuators_section",
    "stage_hydraulics",
    "hydraulics_section",
    "stage_random",
    "random_section",
    "stage_questions",
    "questions_section",
    "KEY_POINTS",
    "HYDRAULIC_RTOL",
]


class Context:
    """What the stages share: the figures' folder, the parameters, the gain source (chosen by the gains stage),
    and the :class:`~modelgen.report.workers.Workers` that draw the figures (at once unless given)."""

    def __init__(self, figures_dir: Path, gains: str | None, workers: Workers | None = None):
        self.figures_dir = Path(figures_dir)
        self.params = APPENDIX_A.defaults()
        self.gains = gains
        self.workers = Workers(0) if workers is None else workers

    def draw(self, kind: str, number: str, **data) -> Path:
        """Draw (or have drawn) thesis figure ``number`` of ``kind`` (see :func:`figures.draw`); returns its path."""
        return self.workers.draw(kind, self.figure_path(number), **data)

    def figure_path(self, number: str) -> Path:
        """The PNG of thesis figure ``number`` ('3.3' -> fig_3_3.png)."""
        return self.figures_dir / f"fig_{number.replace('.', '_')}.png"


def stage_build(ctx):
    """Generate and compile the C code (instant with a warm cache)."""
    diff = build.check(cached=True)   # `build --check` (CI) derives afresh; here the render cache will do
    if diff:
        raise ModelgenError("generated/ is out of date (below): `python -m modelgen build` writes the models' folders "
                            "again; a stray entry, not a registered model's, is to be removed by hand:\n" + diff[:2000])
    for name in build.MODELS:
        load(name, verbose=False)
    doc = SectionBuilder("Generated code")
    doc.para(f"generated/ is up to date with the templates and the models; compiled and loaded: "
             f"{', '.join(build.MODELS)}.")
    return [doc.done()]


def stage_crosscheck(ctx):
    """The derived matrices against Appendix C, the errata found and the natural frequencies.

    The cross-check depends only on the package's code (the model, the transcription): it is reused from the
    derivation cache (:mod:`modelgen.codegen.derived`) while that code is unchanged.
    """
    res = derived.cached("crosscheck", (crosscheck.__module__,), crosscheck)
    doc = SectionBuilder("Cross-check of the derived matrices against Appendix C")
    total = sum(res.compared.values())
    doc.para(f"{total} printed entries compared symbolically and at Appendix A and random parameter sets; "
             f"{len(res.differences)} differ. Each is listed with the verdict and the evidence the tool computed.")
    doc.table(["matrix", "row", "col", "labels", "printed", "derived", "verdict", "evidence"],
              [[d.matrix, d.row, "-" if d.col is None else d.col, f"{d.row_label}, {d.col_label}", d.printed,
                d.derived, d.verdict, "; ".join(d.evidence)] for d in res.differences],
              caption="Errata of Appendix C found by the cross-check")
    doc.table(["mode", "stated (Hz)", "derived |λ|/2π", "derived Im λ/2π", "printed Ã |λ|/2π"],
              [[r["mode"], r["stated_hz"], r["derived_undamped_hz"], r["derived_damped_hz"], r["printed_undamped_hz"]]
               for r in res.frequencies],
              flags=[abs(r["derived_undamped_hz"] - r["stated_hz"]) > fd.FREQUENCY_RESOLUTION_HZ
                     for r in res.frequencies],
              caption=fd.frequency_caption(res.frequencies),
              legend=f"the derived undamped frequency more than {fd.FREQUENCY_RESOLUTION_HZ:g} Hz from the stated one")
    doc.bullets(res.notes)
    return [doc.done()]


def _gain_source_counts(params):
    counts = {}
    for source in ("thesis", "computed"):
        recs = study.table_records((1, 2, 3, 4), source, params)
        counts[source] = (sum(1 for r in recs if r.within is False), sum(1 for r in recs if r.within is not None))
    return counts


def stage_gains(ctx):
    """Appendix B's gains against the computed ones, and the gain source the tables were made with."""
    counts = _gain_source_counts(ctx.params)
    if ctx.gains is None:
        fewest = min(m for m, _ in counts.values())
        ctx.gains = next(s for s, (m, _) in counts.items() if m == fewest)
    return [gains_section(compare_gains(), counts, ctx.gains)]


def gains_section(cmp: dict, counts: dict, used: str):
    """The gains section for :func:`~modelgen.thesis.gaincompare.compare_gains`' result and the misses per source."""
    doc = SectionBuilder("Gains: computed against Appendix B")
    ke, kr, kr14, f = cmp["K_e"], cmp["K_r"], cmp["K_r_14"], cmp["findings"]
    trunc = f["K_e_truncated_not_rounded"]
    doc.para(fd.k_e_sentence(ke["max_absolute"], f["K_e_matches_printed_digits"]) + " "
             + fd.truncation_verdict(trunc["fraction_truncated"], trunc["fraction_rounded"]))
    doc.para(fd.k_r_difference_sentence(*_k_r_extremes(kr), kr14["max_relative"]) + " Mirror asymmetry (0 for an "
             f"exact gain of this symmetric car): computed {kr['asymmetry_computed']:.1e}, printed "
             f"{kr['asymmetry_thesis']:.3f}; printed K_e {ke['asymmetry_thesis']:.1e}. "
             + fd.k_r_14_sentence(f["K_r_14_equals_first_rows_of_K_r"]))
    difference = float(np.max(np.abs(kr["difference"])) / np.max(np.abs(kr["computed"])))
    doc.para(fd.inverse_optimality_sentence(f["inverse_optimality_thesis"]["residual"],
                                            f["inverse_optimality_computed_rounded"]["residual"],
                                            f["K_e_matches_printed_digits"], f["q7_shift_relative_gain_change"],
                                            difference))
    doc.table(["gain source", "entries of Tables 3.1-4.4 outside tolerance"],
              [[fd.gain_source(s), f"{m} of {n}"] for s, (m, n) in counts.items()],
              caption="Which gains the thesis's tables were made with: Tables 3.1-4.4 (vehicles 1-4, both roads) "
                      "with each gain source")
    doc.para(fd.recommendation_sentence(counts, used))
    rows = []
    for i, r in enumerate(kr["rows"]):
        for j, c in enumerate(kr["cols"]):
            rows.append([r, c, kr["computed"][i, j], kr["thesis"][i, j], 100 * kr["relative"][i, j]])
    doc.table(["state", "force", "computed", "Appendix B", "computed / Appendix B − 1 (%)"], rows,
              flags=[abs(x[4]) > 5 if np.isfinite(x[4]) else False for x in rows],
              caption="K_r (18x4), entry by entry: the gain computed from the stated model and cost against "
                      "Appendix B's", legend="more than 5% from Appendix B's entry")
    return doc.done()


def _k_r_extremes(kr: dict):
    """The largest absolute difference of K_r (with the largest printed entry) and the largest entry-wise one."""
    diff, printed, rel = np.abs(kr["difference"]), np.abs(kr["thesis"]), np.abs(kr["relative"])
    i, j = np.unravel_index(np.argmax(diff), diff.shape)
    si, sj = np.unravel_index(np.argmax(printed), printed.shape)
    ri, rj = np.unravel_index(np.nanargmax(rel), rel.shape)
    largest = {"value": float(diff[i, j]), "state": kr["rows"][i], "force": kr["cols"][j],
               "scale": float(printed[si, sj]), "scale_state": kr["rows"][si], "scale_force": kr["cols"][sj]}
    entry = {"value": float(rel[ri, rj]), "state": kr["rows"][ri], "force": kr["cols"][rj],
             "computed": float(kr["computed"][ri, rj]), "printed": float(kr["thesis"][ri, rj])}
    return largest, entry


def stage_roads(ctx):
    """The two roads fitted to vehicle 1, their fit residuals and Figures 3.9-3.10."""
    doc = SectionBuilder("Road profiles identified from vehicle 1")
    doc.para("Figures 3.9 and 3.10 are lost. Each road's parameters were fitted to vehicle 1's column of Table 3.1 "
             "(bump) or 3.2 (step) only; every other vehicle's numbers are predictions.")
    doc.table(["road", "fitted parameters (m, s)"],
              [[k, ", ".join(f"{n} = {v:g}" for n, v in vals.items())] for k, vals in FITTED.items()],
              caption="The two roads' parameters, fitted to vehicle 1's entries of Tables 3.1 and 3.2")
    recs = [r for r in study.table_records((1,), ctx.gains, ctx.params) if r.vehicle == 1 and r.table in ("3.1", "3.2")]
    doc.table(["table", "quantity", "printed", "ours", "ours / printed − 1 (%)"],
              [[r.table, _QUANTITY_LABEL.get(r.quantity, r.quantity), *printed_pair(r), signed(100 * r.relative)]
               for r in recs],
              caption="Fit residuals: vehicle 1 on the fitted roads against Tables 3.1 (slanted bump) and 3.2 (step)")
    for kind, number in (("bump", "3.9"), ("step", "3.10")):
        case = road_case(kind)
        t = np.arange(-0.05, min(case.t_end, 1.0), 0.001)     # from before t = 0: the step at 0 is seen
        h = case.road.heights(t)
        path = ctx.draw("time_history", number, t=t,
                        series={f"tyre {w}": h[i] for i, w in enumerate(("lf", "lr", "rf", "rr"))},
                        title=f"Figure {number}: {kind} road under the four tyres (identified"
                              + ("; left and right coincide)" if kind == "step" else
                                 f"; the right side meets it {FITTED['bump']['lr_delay']:g} s after the left)"),
                        ylabel="road height (m)")
        doc.figure(path, f"Figure {number}: the {kind} road profile identified from vehicle 1")
    return [doc.done()]


_QUANTITY_LABEL = {"peak_force": "peak force transmitted (N)", "J1": "J1 = ∫q1(φ'²+θ'²+z'²)dt",
                   "J2": "J2 = ∫q2(φ̇²+θ̇²+ż²)dt", "J3": "J3 = ∫q3(z1'²+…+z4'²)dt",
                   "J4": "J4 = ∫(q4Fs²+q5Fdamp²+q6Fact²)dt"}


def _reasons(gains):
    """The recorded reasons of the entries outside tolerance, for the gains the ledgers were measured with."""
    out = {}
    for name in ("outside_tolerance_3_4", "outside_tolerance_6"):
        if ledgers.load(name)["conditions"]["gains"] == gains:
            out.update(ledgers.outside_tolerance(name))
    return out


def stage_tables(ctx):
    """Tables 3.1-4.4 and 6.1-6.6, chapter 7's percentages and the text's peak and settling reductions."""
    vehicles = tuple(sorted(ALL_VEHICLES))
    records = study.table_records(vehicles, ctx.gains, ctx.params)
    ch7 = study.chapter7(ctx.gains, ctx.params, tuple(v for v in vehicles if v != 1))
    red = study.response_reductions(ctx.gains, ctx.params, tuple(v for v in (2, 3, 4, 8) if v in vehicles))
    return [tables_section(records, _reasons(ctx.gains), ch7, red, ctx.gains, _reduction_gaps(red, ctx))]


def _reduction_gaps(reductions, ctx) -> dict:
    """The explanation of each stated peak reduction more than :data:`~.findings.REDUCTION_GAP_POINTS` from ours."""
    gaps, cache = {}, {}
    for r in reductions:
        if r["measure"] == "settling" or r["thesis"] is None or not np.isfinite(r["ours"]) \
                or abs(r["ours"] - r["thesis"]) <= fd.REDUCTION_GAP_POINTS:
            continue
        peers = {q["vehicle"]: q["thesis"] for q in reductions if q["road"] == r["road"] and q["motion"] == r["motion"]
                 and q["measure"] != "settling" and q["thesis"] is not None}
        where = (r["road"], r["motion"])
        if where not in cache:
            cache[where] = peak_readings.peak_readings(tuple(peers), r["road"], r["motion"], ctx.gains, ctx.params)
        gaps[(r["vehicle"], r["road"], r["measure"], r["motion"])] = fd.reduction_gap_sentence(
            r["vehicle"], r["road"], r["measure"], r["motion"], peers, cache[where])
    return gaps


def tables_section(records, reasons: dict, ch7: dict, reductions, gains: str, gaps=None):
    """The tables section for the study's records, the ledgers' reasons (``{key: reason}``), chapter 7 and the reductions.

    ``gaps`` maps ``(vehicle, road, measure, motion)`` of a reduction far from the text's to the sentence that
    explains it (:func:`~modelgen.report.findings.reduction_gap_sentence`); those rows are shaded.
    """
    doc = SectionBuilder("Tables: the thesis's values beside ours")
    misses = [r for r in records if r.within is False]
    n_all = sum(1 for r in records if r.within is not None)
    doc.para(f"Made with {fd.gain_source(gains)}. The thesis's values are shown as printed, ours to one more "
             "decimal. Tolerance: 5% of the printed value or 2 units of its last printed digit, whichever is larger. "
             + fd.misses_sentence(len(misses), n_all, sum(1 for r in misses if not reasons.get(r.key))))
    by_table = {}
    for r in records:
        by_table.setdefault(r.table, []).append(r)
    for table, recs in by_table.items():
        rows = []
        for r in recs:
            printed, ours = printed_pair(r)
            value = r.kind == "value"
            rows.append([r.vehicle, _QUANTITY_LABEL.get(r.quantity, r.quantity) if value
                         else f"% improvement, {QUANTITY_WORD.get(r.quantity, r.quantity)}", printed, ours,
                         signed(100 * r.relative) if value and r.relative is not None else None,
                         None if value or r.deviation is None else signed(r.deviation),
                         None if r.tolerance is None else
                         f"±{r.tolerance:.{printed_decimals(printed) if printed else 2}f}"])
        doc.table(["vehicle", "quantity", "thesis", "ours", "ours / thesis − 1 (%)", "ours − thesis (points)",
                   "tolerance"], rows, [r.within is False for r in recs], caption=table_caption(table))
    if misses:
        doc.heading("Entries outside tolerance and why")
        doc.bullets([f"Table {r.table}, vehicle {r.vehicle}, "
                     f"{QUANTITY_WORD.get(r.quantity, r.quantity) if r.kind == 'value' else '% improvement in ' + QUANTITY_WORD.get(r.quantity, r.quantity)}: "
                     f"thesis {printed_pair(r)[0]}, ours {printed_pair(r)[1]}. "
                     + readable(reasons.get(r.key) or f"no reason recorded for {fd.gain_source(gains)}")
                     for r in misses])
    doc.heading("Chapter 7: improvement of the sum of the four cost integrals on the bump")
    doc.table(["vehicle", "over vehicle", "thesis (%)", "ours (%)", "ours − thesis (points)",
               "from the printed tables (%)"],
              [[v, c["basis"], None if c["thesis"] is None else f"{c['thesis']:.1f}", f"{c['ours']:.2f}",
                None if c["thesis"] is None else signed(c["ours"] - c["thesis"]),
                None if c.get("tables") is None else f"{c['tables']:.2f}"] for v, c in ch7.items()],
              flags=[c["thesis"] is not None and abs(c["ours"] - c["thesis"]) > fd.CHAPTER7_POINTS
                     for c in ch7.values()],
              caption="Chapter 7's percentages (slanted bump, sum J1 + J2 + J3 + J4): the text's, ours, and those "
                      "of the printed tables", legend=f"more than {fd.CHAPTER7_POINTS:g} points from the text")
    doc.para(fd.chapter7_sentence(ch7))
    if 7 in ch7:
        c = ch7[7]
        doc.para(fd.chapter7_basis_sentence(c["thesis"], c["tables"], c["tables_over_vehicle_1"],
                                            c["over_vehicle_1"]))
    doc.heading("Peak and settling-time reductions stated in the text")
    gaps = dict(gaps or {})
    key = [(r["vehicle"], r["road"], r["measure"], r["motion"]) for r in reductions]
    doc.table(["vehicle", "road", "measure", "motion", "thesis (%)", "ours (%)", "ours − thesis (points)"],
              [[r["vehicle"], r["road"], r["measure"], r["motion"],
                None if r["thesis"] is None else (">" if r["thesis_more_than"] else "") + f"{r['thesis']:.1f}",
                (">" if r["more_than"] else "") + fd.percent_text(r["ours"]),
                None if r["thesis"] is None or r["more_than"] or r["thesis_more_than"] or not np.isfinite(r["ours"])
                else signed(r["ours"] - r["thesis"])]
               for r in reductions],
              flags=[k in gaps for k in key],
              caption="Reductions over vehicle 1 of the peaks and settling times of bounce, pitch and roll that "
                      "sections 3.4, 4.1, 4.2 and 6.2 state, beside ours",
              legend=f"a peak more than {fd.REDUCTION_GAP_POINTS:g} points from the text, explained below")
    if gaps:
        doc.bullets([gaps[k] for k in key if k in gaps])
    doc.para(f"Settling times use a band of {100 * study.SETTLING_BAND:g}% of vehicle 1's peak deviation; the thesis "
             "does not define its band, so they are shown, not tested.")
    return doc.done()


def stage_frequency(ctx):
    """Figures 3.3-4.12: the frequency-response families of vehicles 1-4."""
    doc = SectionBuilder("Frequency responses")
    doc.para("|H'(jω)| of eq 3.51 (response per metre of road height) for families of phase angles between the "
             "wheels (eq 3.46): front and rear for bounce and pitch, left and right for roll. Thin lines mark the "
             f"stated natural frequencies. Drawn with {fd.gain_source(ctx.gains)}, as the tables. With the two "
             "sides in phase (σ = 0°) the passive car does not roll at all; "
             + ("the printed K_r is left/right asymmetric, so vehicles 2-4 built with it do." if ctx.gains == "thesis"
                else "nor do vehicles 2-4 with the computed gains, which are symmetric."))
    for number, spec in figures.THESIS_FIGURES.items():
        if spec["kind"] != "frequency_response" or "actuator" in spec:
            continue
        loop = vehicle(spec["vehicle"], ctx.gains, ctx.params).loop(outputs=FREQUENCY_OUTPUTS)   # the tables' gains
        path = ctx.draw("frequency_response", number, **figures.thesis_figure_data(number, loop=loop))
        doc.figure(path, f"Figure {number}: {spec['family']} frequency response of vehicle {spec['vehicle']}")
    return [doc.done()]


_MOTION_STATE = {"bounce": ("z", "bounce z (m)"), "pitch": ("theta", "pitch θ (rad)"), "roll": ("phi", "roll φ (rad)")}


def stage_time(ctx):
    """The time-history figures of chapters 3, 4 and 6."""
    doc = SectionBuilder("Time responses on the two roads")
    doc.para("Vehicles 1-4 by the linear model (the tables' path), vehicles 5-8 by the nonlinear model in the "
             f"generated C, RK4 at {1e3 * SEMIACTIVE_DT:g} ms with the switching laws evaluated at every stage.")
    for number, spec in figures.THESIS_FIGURES.items():
        if spec["kind"] != "time_history":
            continue
        state, ylabel = _MOTION_STATE[spec["motion"]]
        series, t = {}, None
        for n in spec["vehicles"]:
            res = study.simulate_vehicle(n, spec["road"], ctx.gains, ctx.params)
            t = res.t if t is None else t          # vehicles may record at different steps
            series[f"vehicle {n} ({VEHICLE_ROWS[n - 1].name})"] = np.interp(t, res.t, res[state])
        path = ctx.draw("time_history", number, t=t, series=series,
                        title=f"Figure {number}: {spec['motion']} on the {spec['road']}", ylabel=ylabel)
        doc.figure(path, f"Figure {number}: {spec['motion']} response to the {spec['road']}, vehicles "
                         + ", ".join(map(str, spec["vehicles"])))
    return [doc.done()]


#: The actuator values the thesis's text and chapter 7 speak of, added to each sweep's grid.
KEY_POINTS = {"tau": (0.01, 0.1, 1.0), "omega": (0.5, 1.0, 2.0, 10.0, 20.0)}


def with_key_points(grid, keys) -> np.ndarray:
    """The log-spaced ``grid`` with the ``keys`` put in, each replacing the grid points nearer to it than
    0.6 of a grid step (so that no two markers sit on top of each other, as 1.0 and 1.045 Hz would)."""
    grid, keys = np.asarray(grid, dtype=float), np.asarray(keys, dtype=float)
    near = 0.6 * float(np.min(np.diff(np.log(grid))))
    keep = [g for g in grid if np.min(np.abs(np.log(g / keys))) >= near]
    return np.unique(np.concatenate([keep, keys]))


def stage_actuators(ctx):
    """Chapter 5: the actuator sweeps, Figures 5.2-5.11 and the text's claims about them."""
    results = {}
    for kind in ("tau", "omega"):
        results[kind] = sweeps.run_sweep(kind, with_key_points(sweeps.sweep_values(kind), KEY_POINTS[kind]),
                                         gains=ctx.gains)
    drawn = []
    for number in sorted(sweeps.FREQUENCY_FIGURES, key=lambda n: float(n.split(".")[1])):
        path = ctx.draw("frequency_response", number,
                        **figures.thesis_figure_data(number, loop=sweeps.figure_loop(number, gains=ctx.gains)))
        kind, value = sweeps.FREQUENCY_FIGURES[number]
        what = f"τ_h = {value:g} s" if kind == "tau" else f"ω_n = {value:g} Hz"
        drawn.append((path, f"Figure {number}: bounce frequency response of vehicle 4 with actuators, {what}"))
    for number in sorted(sweeps.SWEEP_FIGURES, key=lambda n: float(n.split(".")[1])):
        kind = sweeps.SWEEP_FIGURES[number][0]
        path = ctx.draw("sweep", number, **figures.thesis_sweep_data(number, results[kind]))
        what = "the roll, pitch and bounce peaks" if sweeps.SWEEP_FIGURES[number][1] == sweeps.PEAK_QUANTITIES \
            else "the cost integrals"
        drawn.append((path, f"Figure {number}: % of the ideal improvement in {what} against the actuator "
                            + ("time constant" if kind == "tau" else "natural frequency")))
    return [actuators_section(results, drawn)]


def actuators_section(results: dict, drawn):
    """The actuator section for the two sweeps (``{"tau": SweepResult, "omega": ...}``) and the drawn ``(path, caption)``."""
    doc = SectionBuilder("Actuator dynamics (chapter 5)")
    doc.para("The observer vehicle 4 with first-order actuators (eq 5.26) and second-order ones (eq 5.27, which "
             "must read s²/ω_n², not ω_n² s²; ζ = 1), the actuator states not fed back. Each point is one compiled "
             "simulation on the bump, all of a sweep in one batch on both cores. Percent of the ideal improvement = "
             "100 (passive − actuated)/(passive − ideal), passive = vehicle 1, ideal = vehicle 4.")
    for path, caption in drawn:
        doc.figure(path, caption)
    for kind, label in (("tau", "τ_h (s)"), ("omega", "ω_n (Hz)")):
        res = results[kind]
        rows = [[f"{p['value']:g}"] + [p[q] for q in sweeps.QUANTITIES] for p in (res.at(v) for v in KEY_POINTS[kind])]
        doc.table([label] + list(sweeps.QUANTITIES), rows,
                  caption=f"Vehicle 4 with a {'first' if kind == 'tau' else 'second'}-order actuator on the slanted "
                          f"bump: % of the ideal improvement at the {label.split(' ')[0]} the text speaks of (above "
                          "100: better than with the ideal actuator, see the note under Figures 5.6 and 5.11)")
    tau, omega = results["tau"], results["omega"]

    def change(res, a, b, q):
        return res.at(b)[q] - res.at(a)[q]

    claims = [
        ("τ_h: little change below 0.1 s (total, 0.01 → 0.1 s)", change(tau, 0.01, 0.1, "total"), "small"),
        ("τ_h: the same for peak bounce", change(tau, 0.01, 0.1, "peak bounce"), "small"),
        ("τ_h: the same for peak roll", change(tau, 0.01, 0.1, "peak roll"), "small"),
        ("τ_h: steep loss above 0.1 s (total, 0.1 → 1 s)", change(tau, 0.1, 1.0, "total"), "loss"),
        ("ω_n: little improvement below 1 Hz (total at 0.5 Hz)", omega.at(0.5)["total"], "small"),
        ("ω_n: the same for peak pitch at 0.5 Hz", omega.at(0.5)["peak pitch"], "small"),
        ("ω_n: little further gain above 10 Hz (total, 10 → 20 Hz)", change(omega, 10.0, 20.0, "total"), "small"),
    ]
    verdicts = [fd.sweep_claim_holds(value, kind) for _, value, kind in claims]
    doc.table(["claim of chapter 5 and 7", "ours (points or %)", "verdict"],
              [[text, value, "holds" if ok else "does not hold"] for (text, value, _), ok in zip(claims, verdicts)],
              flags=[not ok for ok in verdicts], legend="the claim does not hold on the computed curves",
              caption=f"The thesis's claims about the sweeps, on the computed curves (little: less than "
                      f"{fd.SWEEP_CLAIM_POINTS:g} points; steep: a loss of more)")
    doc.para(fd.flattening_sentence({q: change(tau, 0.01, 0.1, q) for q in sweeps.QUANTITIES}, 0.01, 0.1,
                                    omega.at(0.5)["peak pitch"], 0.5, figures.STATED_MODES_HZ["pitch"]))
    return doc.done()


#: Relative tolerance of the implicit integrator in the hydraulic comparison; agreement within it is exact.
HYDRAULIC_RTOL = 1e-6


def _coefficient_ratios():
    """Derived over printed coefficients of eqs 5.15-5.17 and 5.22 (``p_0 = 0`` as the thesis assumes)."""
    lin, printed = load_pressure_linearisation(), thesis_coefficients()
    h = {name: HYDRAULICS.symbol(name) for name in ("p_0", "V_1")}
    thesis_sump = {h["p_0"]: 0}
    one, total = {V_0: h["V_1"]}, {V_0: 2 * h["V_1"]}    # equal chambers, as the reduction needs

    def ratio(derived, stated, volume=None):
        stated = stated.xreplace(volume) if volume else stated
        return sp.simplify((derived / stated).xreplace(thesis_sump))

    return {"k_1": ratio(lin.k_1, printed["k_1"]), "k_2": ratio(lin.k_2, printed["k_2"]),
            "k_3_one_chamber": ratio(lin.k_3, printed["k_3"], one),
            "k_3_total": ratio(lin.k_3, printed["k_3"], total),
            "tau_h_total": ratio(lin.tau_h, printed["tau_h"], total)}


def stage_hydraulics(ctx):
    """The nonlinear servo-valve in vehicle 4 against its first-order linearisation."""
    cmp = compare_with_linearisation("bump", ctx.gains, rtol=HYDRAULIC_RTOL)
    return [hydraulics_section(_coefficient_ratios(), linear_coefficients()["tau_h"], cmp, HYDRAULICS.defaults())]


def hydraulics_section(ratios: dict, tau_h: float, cmp: dict, params):
    """The hydraulics section for the coefficient ratios, ``tau_h`` (s), the comparison and the hydraulic parameters."""
    doc = SectionBuilder("The nonlinear servo-valve in the full vehicle")
    doc.para(fd.coefficient_sentence(ratios, tau_h))
    rows = [[q.replace("_", " "), cmp["measures"]["nonlinear"][q], cmp["measures"]["linearised"][q],
             100 * cmp["relative"][q]]
            for q in cmp["measures"]["nonlinear"]]
    doc.table(["quantity", "nonlinear hydraulics", "first-order linearisation", "nonlinear / linearised − 1 (%)"], rows,
              caption="Vehicle 4 with four servo-valve actuators on the bump (compiled, Radau with the generated "
                      "Jacobian), against its first-order linearisation")
    doc.para(fd.pressure_sentence(cmp["pressures"]["min"], cmp["pressures"]["max"], params["p_0"], params["p_s"],
                                  cmp["valve_opening_max"], cmp["cost"]["nonlinear"]) + " "
             + fd.agreement_sentence(cmp["relative"], HYDRAULIC_RTOL))
    return doc.done()


_RMS_COLUMNS = ("zdd", "thdd", "phidd", "defl_a", "defl_b", "F_t1", "F_t2")


def _static_tyre_loads(params):
    """Static load on a front and a rear tyre (N): the sprung mass shared by the axles, plus the wheel."""
    a, b, ms = params["a"], params["b"], params["M_s"]
    return {"F_t1": GRAVITY * (ms * b / (2 * (a + b)) + params["M_1"]),
            "F_t2": GRAVITY * (ms * a / (2 * (a + b)) + params["M_2"])}


def stage_random(ctx):
    """Stationary RMS responses of vehicles 1-4 on ISO 8608 roads (beyond the thesis)."""
    rms = []
    for n in (1, 2, 3, 4):
        loop = closed_loop(vehicle(n, ctx.gains, ctx.params), outputs=tuple(RANDOM_ROAD_OUTPUTS))
        for cls, res in rms_by_class(loop, classes=("A", "C", "E")).items():
            rms.append((n, cls, res.as_dict()))
    return [random_section(rms, _static_tyre_loads(ctx.params))]


def random_section(rms, static: dict):
    """The random-road section for ``(vehicle, class, {output: rms})`` rows and the static tyre loads (N)."""
    doc = SectionBuilder("Beyond the thesis: random roads (ISO 8608)")
    doc.para(f"Stationary RMS responses from the Lyapunov equation (no simulation) at {SPEED} m/s, rear wheels "
             "following the front ones by wheelbase/speed (Padé delay of order 8), left and right tracks "
             "independent above 0.01 cycles/m. Body acceleration, suspension travel and dynamic tyre load. "
             + fd.tyre_lift_sentence([(n, cls, {k: d.get(k) for k in static}) for n, cls, d in rms], static))
    rows = [[n, cls] + [d.get(k) for k in _RMS_COLUMNS] for n, cls, d in rms]
    doc.table(["vehicle", "class", "bounce acc (m/s²)", "pitch acc (rad/s²)", "roll acc (rad/s²)",
               "travel lf (m)", "travel lr (m)", "tyre load lf (N)", "tyre load lr (N)"], rows,
              flags=[any(d.get(k) is not None and d[k] >= static[k] for k in static) for _, _, d in rms],
              caption="RMS responses on ISO 8608 roads", legend="an RMS dynamic tyre load at or above the static load")
    return doc.done()


def stage_questions(ctx):
    """Issue 15's three open questions: the observer's measurement, how the peaks were read, vehicle 2's step J1."""
    return [questions_section(questions.measurement_question(ctx.gains, ctx.params),
                              questions.peak_question(ctx.gains, ctx.params),
                              questions.switching_question(ctx.gains, ctx.params),
                              questions.vehicle2_question(ctx.gains, ctx.params), ctx.gains)]


#: The stages of the study, in order: (name, function).
STAGES = [
    ("vehicles", stage_vehicles),
    ("build", stage_build),
    ("cross-check", stage_crosscheck),
    ("gains", stage_gains),
    ("roads", stage_roads),
    ("tables", stage_tables),
    ("three open questions", stage_questions),
    ("frequency responses", stage_frequency),
    ("time responses", stage_time),
    ("actuator dynamics", stage_actuators),
    ("hydraulics", stage_hydraulics),
    ("random roads", stage_random),
    ("passive design", stage_design),
]

#: The stages that read only the context's folder, parameters and gains and draw no figure: the report
#: runs them in a worker process beside the others, handed over once :data:`GAIN_SOURCE_STAGE` has run.
APART = (stage_questions, stage_hydraulics)
#: The stage that chooses the gain source (``Context.gains``) when none is given.
GAIN_SOURCE_STAGE = stage_gains
