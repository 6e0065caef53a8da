"""The reproduction report: every check, table and figure of the study in one self-contained HTML page (and Markdown)."""

from __future__ import annotations

import html
import os
import shutil
import sys
import tempfile
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..errors import ModelgenError, ParameterError

__all__ = ["Section", "build_report", "STAGES", "MARKER"]

#: The file that marks a folder as a modelgen report (so that --out never replaces anything else).
MARKER = ".modelgen-report"


@dataclass
class Section:
    """One part of the report: its title, HTML body, Markdown body and the figures it shows."""

    title: str
    html: str = ""
    markdown: str = ""
    figures: list = field(default_factory=list)


class _Doc:
    """Builds the HTML and the Markdown of a section side by side."""

    def __init__(self, title):
        self.section = Section(title)
        self._h, self._m = [], []

    def para(self, text):
        self._h.append(f"<p>{html.escape(text)}</p>")
        self._m.append(text + "\n")

    def bullets(self, items):
        self._h.append("<ul>" + "".join(f"<li>{html.escape(i)}</li>" for i in items) + "</ul>")
        self._m.append("\n".join(f"- {i}" for i in items) + "\n")

    def heading(self, text):
        self._h.append(f"<h3>{html.escape(text)}</h3>")
        self._m.append(f"### {text}\n")

    def table(self, header, rows, flags=None, caption=""):
        """``flags[i]`` true marks row ``i`` as beyond tolerance (highlighted)."""
        flags = flags or [False] * len(rows)
        cap = f"<caption>{html.escape(caption)}</caption>" if caption else ""
        head = "".join(f"<th>{html.escape(str(h))}</th>" for h in header)
        miss = ' class="miss"'
        body = "".join(
            f"<tr{miss if bad else ''}>" + "".join(f"<td>{html.escape(_cell(c))}</td>" for c in row) + "</tr>"
            for row, bad in zip(rows, flags))
        self._h.append(f"<table>{cap}<thead><tr>{head}</tr></thead><tbody>{body}</tbody></table>")
        md = ([f"*{caption}*", ""] if caption else []) + ["| " + " | ".join(map(str, header)) + " |",
                                                         "|" + "---|" * len(header)]
        for row, bad in zip(rows, flags):
            cells = [_cell(c) for c in row]
            if bad:
                cells = [f"**{c}**" for c in cells]
            md.append("| " + " | ".join(cells) + " |")
        self._m.append("\n".join(md) + "\n")

    def figure(self, path: Path, caption):
        rel = f"figures/{path.name}"
        self._h.append(f'<figure><img src="{rel}" alt="{html.escape(caption)}">'
                       f"<figcaption>{html.escape(caption)}</figcaption></figure>")
        self._m.append(f"![{caption}]({rel})\n")
        self.section.figures.append(rel)

    def done(self) -> Section:
        self.section.html = "\n".join(self._h)
        self.section.markdown = "\n".join(self._m)
        return self.section


def _cell(c):
    if c is None:
        return "-"
    if isinstance(c, float):
        if not np.isfinite(c):
            return "-"
        return f"{c:.4g}" if abs(c) < 1e5 else f"{c:.6g}"
    return str(c)


# -----------------------------------------------------------------------------------------------
# Stages. Each takes the shared context and returns one or more sections.

class _Context:
    def __init__(self, figures_dir: Path, gains: str | None):
        from ..parameters import APPENDIX_A
        self.figures_dir = figures_dir
        self.params = APPENDIX_A.defaults()
        self.gains = gains
        self.cache = {}

    def figure_path(self, name):
        return self.figures_dir / f"{name}.png"


def stage_build(ctx):
    """Generate and compile the C code (instant with a warm cache)."""
    from ..codegen import build
    from ..simulation.simulate import load
    diff = build.check(cached=True)   # `build --check` (CI) derives afresh; here the render cache will do
    doc = _Doc("Generated code")
    if diff:
        raise ModelgenError("generated/ is out of date; run `python -m modelgen build`:\n" + diff[:2000])
    names = []
    for name in build.MODELS:
        load(name, verbose=False)
        names.append(name)
    doc.para(f"generated/ is up to date with the templates and the models; compiled and loaded: {', '.join(names)}.")
    return [doc.done()]


def stage_crosscheck(ctx):
    from ..thesis.crosscheck import crosscheck
    res = crosscheck()
    doc = _Doc("Cross-check of the derived matrices against Appendix C")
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
              flags=[abs(r["derived_undamped_hz"] - r["stated_hz"]) > 0.01 for r in res.frequencies],
              caption="Natural frequencies: the stated values are the undamped ones")
    doc.bullets(res.notes)
    ctx.cache["crosscheck"] = res
    return [doc.done()]


def stage_gains(ctx):
    from ..thesis.gaincompare import compare_gains
    from ..thesis.study import table_records
    cmp = compare_gains()
    doc = _Doc("Gains: computed against Appendix B")
    ke, kr, kr14, f = cmp["K_e"], cmp["K_r"], cmp["K_r_14"], cmp["findings"]
    trunc = f["K_e_truncated_not_rounded"]
    doc.para(f"K_e (14x8, eqs 4.28-4.29) from the derived A and C: largest absolute difference from Appendix B "
             f"{ke['max_absolute']:.4f}; within the printed digits: {f['K_e_matches_printed_digits']}. "
             f"{100 * trunc['fraction_truncated']:.0f}% of the printed entries are the computed value truncated to "
             f"three decimals, {100 * trunc['fraction_rounded']:.0f}% the rounded one: the thesis truncated.")
    doc.para(f"K_r (18x4): largest relative difference {kr['max_relative']:.3f}, largest absolute "
             f"{kr['max_absolute']:.1f}; 14-state K_r: {kr14['max_relative']:.3f}. Mirror asymmetry (0 for an exact "
             f"gain of this symmetric car): computed {kr['asymmetry_computed']:.1e}, printed {kr['asymmetry_thesis']:.3f}; "
             f"printed K_e {ke['asymmetry_thesis']:.1e}. The printed 14-state K_r is the first 14 rows of the 18-state "
             f"one: {f['K_r_14_equals_first_rows_of_K_r']} (the exact block structure predicts it).")
    inv_t, inv_c = f["inverse_optimality_thesis"], f["inverse_optimality_computed_rounded"]
    doc.para(f"Is the printed K_r optimal for some cost of the shape of eq 3.25 (18 free weights) on this plant? "
             f"Least-squares residual {inv_t['residual']:.1e} for the printed gain against {inv_c['residual']:.1e} for "
             f"our gain rounded to three decimals: no such cost exists, so the printed K_r was computed with a different "
             f"plant input matrix or cost than the thesis states. K_e, which shares A and C, is reproduced, so the "
             f"difference is on the LQR side. q_7 is most likely a small shift that makes the road integrators stable "
             f"for a general Riccati solver; shifting them by s changes the gain by "
             + ", ".join(f"{v:.1e} (s = {k:g})" for k, v in f["q7_shift_relative_gain_change"].items())
             + ", so it cannot explain the difference.")
    counts = {}
    for source in ("thesis", "computed"):
        recs = table_records((1, 2, 3, 4), source, ctx.params)
        counts[source] = (sum(1 for r in recs if r.within is False), sum(1 for r in recs if r.within is not None))
    best = min(counts, key=lambda s: counts[s][0])
    ctx.gains = ctx.gains or best
    doc.table(["gain source", "entries of Tables 3.1-4.4 outside tolerance"],
              [[s, f"{m} of {n}"] for s, (m, n) in counts.items()],
              caption="Which gains the thesis's tables were made with")
    doc.para(f"Recommended and used below: gains = {ctx.gains!r}.")
    rows = []
    for i, r in enumerate(kr["rows"]):
        for j, c in enumerate(kr["cols"]):
            rows.append([r, c, kr["computed"][i, j], kr["thesis"][i, j], kr["relative"][i, j]])
    doc.table(["state", "force", "computed", "Appendix B", "relative difference"], rows,
              flags=[abs(x[4]) > 0.05 if np.isfinite(x[4]) else False for x in rows],
              caption="K_r (18x4), entry by entry")
    return [doc.done()]


def stage_roads(ctx):
    from ..thesis.roadfit import FITTED, road_case
    from .figures import time_history_figure
    from ..thesis.study import table_records
    doc = _Doc("Road profiles identified from vehicle 1")
    doc.para("Figures 3.9 and 3.10 are lost. Each road's parameters were fitted to vehicle 1's column of Table 3.1 "
             "(bump) or 3.2 (step) only; every other vehicle's numbers are predictions.")
    rows = [[k, ", ".join(f"{n} = {v:g}" for n, v in vals.items())] for k, vals in FITTED.items()]
    doc.table(["road", "fitted parameters (m, s)"], rows)
    recs = [r for r in table_records((1,), ctx.gains, ctx.params) if r.vehicle == 1 and r.table in ("3.1", "3.2")]
    doc.table(["table", "quantity", "printed", "ours", "residual (%)"],
              [[r.table, r.quantity, r.thesis, r.ours, 100 * r.relative] for r in recs],
              caption="Fit residuals (ours / printed - 1)")
    for kind, number in (("bump", "3.9"), ("step", "3.10")):
        case = road_case(kind)
        t = np.arange(0.0, min(case.t_end, 1.0), 0.001)
        h = case.road.heights(t)
        path = time_history_figure(t, {f"tyre {w}": h[i] for i, w in enumerate(("lf", "lr", "rf", "rr"))},
                                   ctx.figure_path(f"fig_{number.replace('.', '_')}"),
                                   title=f"Figure {number}: {kind} road under the four tyres (identified)",
                                   ylabel="road height (m)")
        doc.figure(Path(path), f"Figure {number}: the {kind} road profile identified from vehicle 1")
    return [doc.done()]


_QUANTITY_LABEL = {"peak_force": "peak force transmitted (N)", "J1": "J1 = ∫q1(φ'²+θ'²+z'²)dt",
                   "J2": "J2 = ∫q2(φ̇²+θ̇²+ż²)dt", "J3": "J3 = ∫q3(z1'²+…+z4'²)dt",
                   "J4": "J4 = ∫(q4Fs²+q5Fdamp²+q6Fact²)dt"}


def stage_tables(ctx):
    from ..thesis import study
    from ..thesis.vehicles import ALL_VEHICLES
    vehicles = tuple(sorted(ALL_VEHICLES))
    records = study.table_records(vehicles, ctx.gains, ctx.params)
    from ..thesis import ledgers
    reasons = {**ledgers.outside_tolerance("outside_tolerance_3_4"), **ledgers.outside_tolerance("outside_tolerance_6")}
    doc = _Doc("Tables: the thesis's values beside ours")
    n_miss = sum(1 for r in records if r.within is False)
    n_all = sum(1 for r in records if r.within is not None)
    doc.para(f"gains = {ctx.gains!r}. Tolerance: 5% of the printed value or 2 units of its last printed digit, "
             f"whichever is larger. {n_miss} of {n_all} entries are outside it (highlighted); each has its reason below.")
    by_table = {}
    for r in records:
        by_table.setdefault(r.table, []).append(r)
    for table, recs in by_table.items():
        rows, flags = [], []
        for r in recs:
            label = _QUANTITY_LABEL.get(r.quantity, r.quantity)
            if r.kind != "value":
                label = f"% improvement, {r.quantity}"
            rows.append([r.vehicle, label, r.thesis, r.ours, r.deviation, r.tolerance])
            flags.append(r.within is False)
        doc.table(["vehicle", "quantity", "thesis", "ours", "deviation", "tolerance"], rows, flags,
                  caption=f"Table {table}")
    misses = [r for r in records if r.within is False]
    if misses:
        doc.heading("Entries outside tolerance and why")
        doc.bullets([f"Table {r.table}, vehicle {r.vehicle}, {r.quantity if r.kind == 'value' else '% ' + r.quantity}: "
                     f"thesis {_cell(r.thesis)}, ours {_cell(r.ours)}. "
                     + reasons.get(r.key, "no reason recorded") for r in misses])
    ch7 = study.chapter7(ctx.gains, ctx.params, tuple(v for v in vehicles if v != 1))
    doc.heading("Chapter 7: improvement of the sum of the four cost integrals on the bump")
    doc.table(["vehicle", "over vehicle", "thesis (%)", "ours (%)", "difference (points)", "from the printed tables (%)"],
              [[v, c["basis"], c["thesis"], c["ours"], None if c["thesis"] is None else c["ours"] - c["thesis"],
                c.get("tables")] for v, c in ch7.items()],
              flags=[c["thesis"] is not None and abs(c["ours"] - c["thesis"]) > 3 for c in ch7.values()])
    if 7 in ch7:
        c = ch7[7]
        doc.para(f"Chapter 7 gives 33.8% for the on/off damper with doubled damping: the printed Table 6.3 shows that "
                 f"this is vehicle 7's improvement over vehicle 6 (passive, doubled damping), not over vehicle 1; "
                 f"over vehicle 1 it is {c['over_vehicle_1']:.1f}% (printed tables: {c['tables_over_vehicle_1']:.1f}%).")
    red = study.response_reductions(ctx.gains, ctx.params, tuple(v for v in (2, 3, 4, 8) if v in vehicles))
    doc.heading("Peak and settling-time reductions stated in the text")
    doc.table(["vehicle", "road", "measure", "motion", "thesis (%)", "ours (%)"],
              [[r["vehicle"], r["road"], r["measure"], r["motion"],
                None if r["thesis"] is None else (">" if r["thesis_more_than"] else "") + f"{r['thesis']:.1f}",
                (">" if r["more_than"] else "") + _cell(r["ours"])] for r in red])
    doc.para("Settling times use a band of 5% of vehicle 1's peak deviation; the thesis does not define its band, "
             "so they are shown, not tested.")
    ctx.cache["records"] = records
    return [doc.done()]


def stage_frequency(ctx):
    from ..report import figures
    doc = _Doc("Frequency responses")
    doc.para("|H'(jω)| of eq 3.51 (response per metre of road height) for families of phase angles between the "
             "wheels (eq 3.46): front and rear for bounce and pitch, left and right for roll. Thin lines mark the "
             "stated natural frequencies.")
    for number, spec in figures.THESIS_FIGURES.items():
        if spec["kind"] != "frequency_response" or "actuator" in spec:
            continue
        path = figures.thesis_figure(number, ctx.figure_path(f"fig_{number.replace('.', '_')}"))
        doc.figure(Path(path), f"Figure {number}: {spec['family']} frequency response of vehicle {spec['vehicle']}")
    return [doc.done()]


_MOTION_STATE = {"bounce": ("z", "bounce z (m)"), "pitch": ("theta", "pitch θ (rad)"), "roll": ("phi", "roll φ (rad)")}


def stage_time(ctx):
    from ..report import figures
    from ..thesis.study import simulate_vehicle
    doc = _Doc("Time responses on the two roads")
    doc.para("Vehicles 1-4 by the linear model (the tables' path), vehicles 5-8 by the nonlinear model in the "
             "generated C, RK4 at 0.5 ms with the switching laws evaluated at every stage.")

    def run(n, road):
        return simulate_vehicle(n, road, ctx.gains, ctx.params)

    for number, spec in figures.THESIS_FIGURES.items():
        if spec["kind"] != "time_history":
            continue
        state, ylabel = _MOTION_STATE[spec["motion"]]
        series, t = {}, None
        for n in spec["vehicles"]:
            res = run(n, spec["road"])
            t = res.t if t is None else t          # vehicles may record at different steps
            series[f"vehicle {n}"] = np.interp(t, res.t, res[state])
        path = figures.time_history_figure(t, series, ctx.figure_path(f"fig_{number.replace('.', '_')}"),
                                           title=f"Figure {number}: {spec['motion']} on the {spec['road']}",
                                           ylabel=ylabel)
        doc.figure(Path(path), f"Figure {number}: {spec['motion']} response to the {spec['road']}, vehicles "
                               + ", ".join(map(str, spec["vehicles"])))
    return [doc.done()]


def stage_random(ctx):
    from ..linear.frequency import closed_loop
    from ..linear.randomroad import RANDOM_ROAD_OUTPUTS, rms_by_class
    from ..simulation.roads import SPEED
    from ..thesis.vehicles import vehicle
    doc = _Doc("Beyond the thesis: random roads (ISO 8608)")
    doc.para(f"Stationary RMS responses from the Lyapunov equation (no simulation) at {SPEED} m/s, rear wheels "
             "following the front ones by wheelbase/speed (Padé delay of order 8), left and right tracks "
             "independent above 0.01 cycles/m. Body acceleration, suspension travel and dynamic tyre load. The "
             "linear model lets the tyres pull on the road: where the RMS tyre load approaches the static load "
             "(about 4.3 kN front), the real tyre would leave the road.")
    rows = []
    for n in (1, 2, 3, 4):
        loop = closed_loop(vehicle(n, ctx.gains, ctx.params), outputs=tuple(RANDOM_ROAD_OUTPUTS))
        for cls, res in rms_by_class(loop, classes=("A", "C", "E")).items():
            d = res.as_dict()
            rows.append([n, cls] + [d.get(k) for k in ("zdd", "thdd", "phidd", "defl_a", "defl_b", "F_t1", "F_t2")])
    doc.table(["vehicle", "class", "bounce acc (m/s²)", "pitch acc (rad/s²)", "roll acc (rad/s²)",
               "travel lf (m)", "travel lr (m)", "tyre load lf (N)", "tyre load lr (N)"], rows,
              caption="RMS responses on ISO 8608 roads")
    return [doc.done()]


#: The actuator values the thesis's text and chapter 7 speak of, added to each sweep's grid.
_KEY_POINTS = {"tau": (0.01, 0.1, 1.0), "omega": (0.5, 1.0, 2.0, 10.0, 20.0)}


def stage_actuators(ctx):
    from ..report import figures
    from ..thesis import sweeps
    doc = _Doc("Actuator dynamics (chapter 5)")
    doc.para("The observer vehicle 4 with first-order actuators (eq 5.26) and second-order ones (eq 5.27, which "
             "must read s²/ω_n², not ω_n² s²; ζ = 1), the actuator states not fed back. Each point is one compiled "
             "simulation on the bump, all of a sweep in one batch on both cores. Percent of the ideal improvement = "
             "100 (passive − actuated)/(passive − ideal), passive = vehicle 1, ideal = vehicle 4.")
    results = {}
    for kind in ("tau", "omega"):
        values = np.unique(np.concatenate([sweeps.sweep_values(kind), _KEY_POINTS[kind]]))
        results[kind] = sweeps.run_sweep(kind, values, gains=ctx.gains)
    for number in sorted(sweeps.FREQUENCY_FIGURES, key=lambda n: float(n.split(".")[1])):
        path = figures.thesis_figure(number, ctx.figure_path(f"fig_{number.replace('.', '_')}"),
                                     loop=sweeps.figure_loop(number, gains=ctx.gains))
        kind, value = sweeps.FREQUENCY_FIGURES[number]
        what = f"τ_h = {value:g} s" if kind == "tau" else f"ω_n = {value:g} Hz"
        doc.figure(Path(path), f"Figure {number}: bounce frequency response of vehicle 4 with actuators, {what}")
    for number in sorted(sweeps.SWEEP_FIGURES, key=lambda n: float(n.split(".")[1])):
        kind = sweeps.SWEEP_FIGURES[number][0]
        path = figures.thesis_sweep_figure(number, ctx.figure_path(f"fig_{number.replace('.', '_')}"), results[kind])
        doc.figure(Path(path), f"Figure {number}: percent of the ideal improvement against the actuator "
                               + ("time constant" if kind == "tau" else "natural frequency"))
    for kind, label in (("tau", "τ_h (s)"), ("omega", "ω_n (Hz)")):
        res = results[kind]
        rows = [[p["value"]] + [p[q] for q in sweeps.QUANTITIES] for p in (res.at(v) for v in _KEY_POINTS[kind])]
        doc.table([label] + list(sweeps.QUANTITIES), rows, caption=f"Percent of the ideal improvement ({kind} sweep)")
    tau, omega = results["tau"], results["omega"]

    def change(res, a, b, q):
        return res.at(b)[q] - res.at(a)[q]

    claims = [
        ["τ_h: little change below 0.1 s (total, 0.01 → 0.1 s)", change(tau, 0.01, 0.1, "total")],
        ["τ_h: the same for peak bounce", change(tau, 0.01, 0.1, "peak bounce")],
        ["τ_h: the same for peak roll", change(tau, 0.01, 0.1, "peak roll")],
        ["τ_h: steep loss above 0.1 s (total, 0.1 → 1 s)", change(tau, 0.1, 1.0, "total")],
        ["ω_n: little improvement below 1 Hz (total at 0.5 Hz)", omega.at(0.5)["total"]],
        ["ω_n: the same for peak pitch at 0.5 Hz", omega.at(0.5)["peak pitch"]],
        ["ω_n: little further gain above 10 Hz (total, 10 → 20 Hz)", change(omega, 10.0, 20.0, "total")],
    ]
    doc.table(["claim of chapter 5 and 7", "ours (points or %)"], claims,
              caption="The thesis's claims about the sweeps, on the computed curves")
    doc.para("The flattening below 0.1 s holds for the cost integrals, their total and peak pitch, but not for peak "
             "bounce, peak roll and the tyre-deflection integral J3, which still lose tens of points between 0.01 and "
             "0.1 s; at 0.5 Hz peak pitch keeps a third of the ideal improvement (the pitch mode is at 0.91 Hz).")
    return [doc.done()]


def stage_hydraulics(ctx):
    from ..simulation.implicit import compare_with_linearisation
    from ..symbolic.hydraulics import linear_coefficients
    doc = _Doc("The nonlinear servo-valve in the full vehicle")
    coeff = linear_coefficients()
    doc.para("Eqs 5.1-5.9 written in sympy (chamber pressures as states, orifice flows sqrt(|Δp|) sign(Δp), the "
             "spool switching the ports), linearised by the same machinery as the vehicle: k_1 and k_2 of eqs "
             "5.15-5.16 come out exactly; k_3 = 2β/V_0 of eq 5.17 (and so τ_h of eq 5.22) holds only if V_0 is the "
             "volume of one chamber: with V_0 = V_1 + V_2 as the text defines it, k_3 = 4β/V_0 and τ_h is half the "
             f"printed formula. With the documented parameter set τ_h = {coeff['tau_h']:.4f} s.")
    cmp = compare_with_linearisation("bump", ctx.gains)
    rows = [[q, cmp["measures"]["nonlinear"][q], cmp["measures"]["linearised"][q], cmp["relative"][q]]
            for q in cmp["measures"]["nonlinear"]]
    doc.table(["quantity", "nonlinear hydraulics", "first-order linearisation", "relative difference"], rows,
              caption="Vehicle 4 with four servo-valve actuators on the bump (compiled, Radau with the generated "
                      "Jacobian), against its first-order linearisation")
    cost = cmp["cost"]
    doc.para(f"Pressures stayed within {cmp['pressures']['min'] / 1e6:.2f}-{cmp['pressures']['max'] / 1e6:.2f} MPa; "
             f"largest valve opening {1e3 * cmp['valve_opening_max']:.2f} mm. Cost: nonlinear "
             f"{cost['nonlinear']['seconds']:.2f} s ({cost['nonlinear']['nfev']} right-hand sides, "
             f"{cost['nonlinear']['njev']} Jacobians). With the flow-compensated force loop the actuator is exactly "
             "first order even in the nonlinear model, so this agreement checks the flow bookkeeping; mass is "
             "conserved in each chamber to round-off (tested).")
    return [doc.done()]


#: The stages of the study, in order: (name, function).
STAGES = [
    ("build", stage_build),
    ("cross-check", stage_crosscheck),
    ("gains", stage_gains),
    ("roads", stage_roads),
    ("tables", stage_tables),
    ("frequency responses", stage_frequency),
    ("time responses", stage_time),
    ("actuator dynamics", stage_actuators),
    ("hydraulics", stage_hydraulics),
    ("random roads", stage_random),
]


# -----------------------------------------------------------------------------------------------

def _check_output_folder(out: Path) -> Path:
    out = Path(out).resolve()
    if out.exists() and not out.is_dir():
        raise ParameterError(f"--out {out} exists and is not a folder")
    if out.exists() and any(out.iterdir()) and not (out / MARKER).exists():
        raise ParameterError(f"--out {out} exists and is not a modelgen report: refusing to replace it")
    parent = out.parent
    if not parent.is_dir():
        raise ParameterError(f"--out {out}: its parent folder {parent} does not exist")
    if not os.access(parent, os.W_OK):
        raise ParameterError(f"--out {out}: cannot write in {parent}")
    return out


def build_report(out, *, gains: str | None = None, stages=None, progress: bool = True) -> Path:
    """Run the whole study and write the report into ``out``; returns the path of ``index.html``.

    The report is built in a temporary folder beside ``out`` and moved into
    place only when every stage has succeeded, so a failed run leaves no
    half-written report (and an earlier report stays as it was).

    Raises
    ------
    ParameterError
        If ``out`` cannot be written or is a folder that is not a modelgen report.
    """
    from ..thesis.vehicles import check_gain_source
    out = _check_output_folder(out)
    if gains is not None:
        check_gain_source(gains)
    stages = STAGES if stages is None else stages
    work = Path(tempfile.mkdtemp(prefix=f".{out.name}.partial-", dir=out.parent))
    work.chmod(0o755)  # mkdtemp makes it private; a report is for reading
    try:
        (work / "figures").mkdir()
        ctx = _Context(work / "figures", gains)
        sections, timings = [], []
        bar = _progress(stages, progress)
        for name, func in bar:
            if hasattr(bar, "set_description"):
                bar.set_description(name)
            start = time.perf_counter()
            sections += func(ctx)
            timings.append((name, time.perf_counter() - start))
        _write(work, sections, timings)
        (work / MARKER).write_text("modelgen reproduction report\n")
        _replace(work, out)
    except BaseException:
        shutil.rmtree(work, ignore_errors=True)
        raise
    return out / "index.html"


def _progress(stages, enabled):
    if not enabled:
        return stages
    try:
        from tqdm import tqdm
    except ImportError:  # pragma: no cover - tqdm is a dependency
        return stages
    return tqdm(stages, unit="stage", file=sys.stderr, leave=True)


def _replace(work: Path, out: Path):
    old = None
    if out.exists():
        old = out.parent / f".{out.name}.old-{os.getpid()}"
        out.rename(old)
    work.rename(out)
    if old is not None:
        shutil.rmtree(old, ignore_errors=True)


_CSS = """
body { font-family: sans-serif; max-width: 1100px; margin: 2em auto; padding: 0 1em; color: #222; }
table { border-collapse: collapse; margin: 1em 0; font-size: 0.85em; }
th, td { border: 1px solid #bbb; padding: 0.2em 0.5em; text-align: left; vertical-align: top; }
th { background: #eee; }
tr.miss td { background: #fdd; }
caption { font-weight: bold; text-align: left; padding: 0.3em 0; }
figure { display: inline-block; margin: 0.5em; }
figure img { max-width: 520px; border: 1px solid #ddd; }
figcaption { font-size: 0.8em; max-width: 520px; }
"""

# Marks the page once loaded: how many images loaded and which did not (read by the browser test).
_SCRIPT = """
window.addEventListener('load', function () {
  var imgs = document.images, ok = 0, bad = [];
  for (var i = 0; i < imgs.length; i++) {
    if (imgs[i].complete && imgs[i].naturalWidth > 0) { ok++; } else { bad.push(imgs[i].getAttribute('src')); }
  }
  document.body.setAttribute('data-images-total', imgs.length);
  document.body.setAttribute('data-images-loaded', ok);
  document.body.setAttribute('data-images-broken', bad.join(' '));
  document.body.setAttribute('data-tables', document.getElementsByTagName('table').length);
});
"""


def _write(folder: Path, sections, timings):
    from .. import __version__
    total = sum(t for _, t in timings)
    timing_rows = "".join(f"<tr><td>{html.escape(n)}</td><td>{t:.1f}</td></tr>" for n, t in timings)
    toc = "".join(f'<li><a href="#s{i}">{html.escape(s.title)}</a></li>' for i, s in enumerate(sections))
    body = "\n".join(f'<section id="s{i}"><h2>{html.escape(s.title)}</h2>\n{s.html}</section>'
                     for i, s in enumerate(sections))
    page = (f"<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\">"
            f"<title>modelgen: reproduction of the 1988 active-suspension thesis</title>"
            f"<style>{_CSS}</style><script>{_SCRIPT}</script></head><body>\n"
            f"<h1>Reproduction of <i>Comparison of several active suspension strategies using computer "
            f"simulation</i> (Iowa State, 1988)</h1>\n"
            f"<p>modelgen {__version__}. The whole study took {total:.1f} s.</p>\n"
            f"<table><caption>Time per stage</caption><thead><tr><th>stage</th><th>seconds</th></tr></thead>"
            f"<tbody>{timing_rows}</tbody></table>\n<ol>{toc}</ol>\n{body}\n</body></html>\n")
    (folder / "index.html").write_text(page, encoding="utf-8")
    md = ["# Reproduction of *Comparison of several active suspension strategies using computer simulation*\n",
          f"modelgen {__version__}. The whole study took {total:.1f} s.\n",
          "| stage | seconds |", "|---|---|"]
    md += [f"| {n} | {t:.1f} |" for n, t in timings]
    md.append("")
    for s in sections:
        md += [f"## {s.title}\n", s.markdown]
    (folder / "report.md").write_text("\n".join(md), encoding="utf-8")
