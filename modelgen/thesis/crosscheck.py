"""The cross-check: derived matrices against the thesis's printed ones, entry by entry, with a verdict and its evidence."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import sympy as sp

from . import transcription
from ..linear.crosscheck import (MISPRINT, MODEL_DIFFERENCE, UNDECIDED, Difference, row_denominator_evidence,
                               structure_evidence, verdict)
from ..symbolic.modes import MODE_NAMES, vehicle_modes
from ..parameters import APPENDIX_A, ParameterSet
from ..symbolic.vehicle7dof import VEHICLE_STATES, Vehicle7DOF, vehicle7dof

__all__ = ["Difference", "CrossCheck", "crosscheck", "observer_gain", "stated_frequencies", "MATRICES",
           "MISPRINT", "MODEL_DIFFERENCE", "UNDECIDED"]

#: The matrices the thesis prints (Appendix C), in the order they are checked.
MATRICES = ("A_tilde", "B1_tilde", "B2_tilde", "D", "C")

_INERTIAS = {APPENDIX_A.symbol(n) for n in ("I_x", "I_y", "M_s", "M_1", "M_2", "M_3", "M_4")}


@dataclass
class CrossCheck:
    """The result of :func:`crosscheck`."""

    differences: list[Difference]
    compared: dict                       # matrix -> number of printed entries compared
    frequencies: list[dict]              # per stated mode: stated, derived and printed frequencies
    observer: dict                       # K_e reproduction with the derived matrices
    notes: list[str] = field(default_factory=list)

    def by_matrix(self, name) -> list[Difference]:
        return [d for d in self.differences if d.matrix == name]

    def records(self) -> list[dict]:
        return [d.record() for d in self.differences]


def observer_gain(A11: np.ndarray, C: np.ndarray, params: ParameterSet | None = None) -> np.ndarray:
    """The Kalman-Bucy gain ``K_e`` of eqs 4.28-4.29 for a 14-state ``A11`` and ``C``.

    The noise intensities are those of eqs 4.35-4.36 (:func:`modelgen.linear.control.observer_noise`,
    which also explains the reading of the printed 15-entry ``diag``).
    """
    from ..linear.control import kalman_bucy, observer_noise
    V11, V22 = observer_noise(params)
    return kalman_bucy(A11, C, V11, V22)[0]


def crosscheck(vehicle: Vehicle7DOF | None = None, *, seed: int = 0, n_random: int = 4) -> CrossCheck:
    """Compare every printed entry of Appendix C with the derived one.

    Each entry is compared symbolically (``simplify(derived - printed) == 0``)
    and numerically at Appendix A and at ``n_random`` seeded random parameter
    sets. Each differing entry gets a verdict from evidence the tool computes:

    * the thesis's own numbers: the natural frequencies of section 3.3 and
      the observer gain ``K_e`` of Appendix B, computed with the derived
      matrix and with the printed entry put in its place;
    * left/right symmetry: the printed mirror-image entry, mirrored;
    * consistency within the equation: the masses and inertias the other
      printed entries of the same row use;
    * the defining equations in the text (eqs 3.13-3.19 for ``D``).

    The printed entry is a misprint when the evidence shows the thesis itself
    computed with the derived value or the printed value breaks its own
    symmetry; a model difference when the printed value reproduces the
    thesis's numbers and the derived one does not; undecided otherwise.
    """
    vehicle = vehicle or vehicle7dof()
    derived = vehicle.matrices()
    defaults = APPENDIX_A.defaults()
    rng = np.random.default_rng(seed)
    samples = [defaults] + [_random_params(rng) for _ in range(n_random)]
    ctx = _Context(vehicle, derived, defaults)

    differences, compared = [], {}
    for name in MATRICES:
        printed = transcription.PRINTED[name]
        found, n = _compare(name, derived[name], printed, samples, ctx)
        differences += found
        compared[name] = n
    notes = _definition_notes(vehicle)
    notes.append("D: the thesis prints columns 15-18 only; columns 1-14 are derived as the identity.")
    return CrossCheck(differences, compared, ctx.frequency_table(), ctx.observer_summary(), notes)


# --------------------------------------------------------------------------
class _Context:
    """What the evidence is computed from: derived numbers and the thesis's own results."""

    def __init__(self, vehicle, derived, params):
        self.vehicle = vehicle
        self.derived = derived
        self.params = params
        self.A_tilde = derived["A_tilde"].numeric(params)
        self.C = derived["C"].numeric(params)
        self.K_e_derived = observer_gain(self.A_tilde[VEHICLE_STATES, VEHICLE_STATES], self.C, params)
        self.ke_derived_error = float(np.max(np.abs(self.K_e_derived - transcription.K_E)))
        self.modes_derived = _mode_table(vehicle_modes(self.A_tilde, params))

    def stated(self):
        return stated_frequencies()

    def frequency_effect(self, i, j, value):
        """How the five stated frequencies fare with A_tilde[i, j] replaced by ``value``."""
        A = self.A_tilde.copy()
        A[i, j] = value
        return _mode_table(vehicle_modes(A, self.params))

    def ke_error(self, A11=None, C=None):
        try:
            K = observer_gain(self.A_tilde[VEHICLE_STATES, VEHICLE_STATES] if A11 is None else A11,
                              self.C if C is None else C, self.params)
        except (np.linalg.LinAlgError, ValueError):
            return float("inf")
        return float(np.max(np.abs(K - transcription.K_E)))

    def frequency_table(self):
        printed = transcription.PRINTED["A_tilde"]
        A_printed = _evaluate(printed.entries, self.params)
        modes_printed = _mode_table(vehicle_modes(A_printed, self.params))
        rows = []
        for name in MODE_NAMES:
            stated = self.stated()[name]
            rows.append({
                "mode": name,
                "stated_hz": stated,
                "derived_undamped_hz": self.modes_derived[name],
                "derived_damped_hz": self.modes_derived[name + " (damped)"],
                "printed_undamped_hz": modes_printed[name],
            })
        return rows

    def observer_summary(self):
        return {"max_abs_deviation_from_appendix_B": self.ke_derived_error,
                "entries": int(transcription.K_E.size)}


def _mode_table(modes):
    """The frequency of each stated mode: the closest of its kind (wheel hop has two per axle)."""
    stated = stated_frequencies()
    table = {}
    for name in MODE_NAMES:
        kind = [m for m in modes if m.name == name]
        if not kind:
            table[name] = table[name + " (damped)"] = float("nan")
            continue
        best = min(kind, key=lambda m: abs(m.undamped_hz - stated[name]))
        table[name] = best.undamped_hz
        table[name + " (damped)"] = best.damped_hz
    return table


def stated_frequencies() -> dict:
    """The natural frequencies the thesis states (section 3.3), keyed by :data:`MODE_NAMES`."""
    stated = transcription.STATED["natural_frequencies_hz"]["value"]
    return {name: float(stated[name.replace(" ", "_")]) for name in MODE_NAMES}


def _random_params(rng):
    values = {}
    for name, spec in APPENDIX_A.items():
        values[name] = spec.value * rng.uniform(0.5, 2.0)
    return ParameterSet(APPENDIX_A, values)


def _evaluate(matrix, params):
    f = sp.lambdify([APPENDIX_A.symbols], sp.Matrix(matrix), modules="numpy")
    return np.array(f(params.vector(APPENDIX_A.symbols)), dtype=float)


def _num(expr, symbol_values: dict):
    """``expr`` at the parameter values ``{symbol: value}``."""
    return float(sp.sympify(expr).xreplace(symbol_values))


def _compare(name, derived, printed, samples, ctx):
    """Differences of one printed matrix from the derived one, and how many entries were compared."""
    cols = [c - 1 for c in printed.cols]
    sub = sp.Matrix(derived.expr)[:, cols]
    found = []
    row_map = list(range(len(printed.rows)))  # printed row index -> derived row index
    P = sp.Matrix(printed.entries)
    if P.rows == sub.rows + 1:
        extra, row_map = _extra_row(sub, P)
        found.append(Difference(
            name, printed.rows[extra], None, "(none)", "(all)",
            "[" + ", ".join(map(str, P.row(extra))) + "]", "(no such row)", MISPRINT,
            (f"the printed {name} has {P.rows} rows for the {sub.rows} states of eq 3.9",
             f"without printed row {printed.rows[extra]} every remaining printed entry equals the derived one"
             + _ambiguous_rows(P, extra))))
    elif P.rows != sub.rows:
        raise ValueError(f"printed {name} has {P.rows} rows; derived has {sub.rows}")
    at = [s.symbol_values() for s in samples]      # once, not for each of the entries
    n = 0
    for pi, di in enumerate(row_map):
        if di is None:
            continue
        for pj, dj in enumerate(cols):
            n += 1
            d_expr, p_expr = sub[di, pj], P[pi, pj]
            difference = d_expr - p_expr
            equal = difference == 0 or sp.simplify(difference) == 0     # most entries are equal as written
            values = [(_num(d_expr, v), _num(p_expr, v)) for v in at]
            num_equal = [np.isclose(a, b, rtol=1e-12, atol=1e-15) for a, b in values]
            if equal:
                if not all(num_equal):
                    raise AssertionError(f"{name}[{pi + 1},{dj + 1}]: symbolically equal but numerically not")
                continue
            found.append(_judge(name, derived, printed, P, pi, pj, di, dj, values, num_equal, ctx))
    return found, n


def _extra_row(sub, P):
    best = None
    for k in range(P.rows):
        rest = P[[i for i in range(P.rows) if i != k], :]
        mismatches = sum(sp.simplify(a - b) != 0 for a, b in zip(rest, sub))
        if best is None or mismatches < best[0]:
            best = (mismatches, k)
    k = best[1]
    # Several identical rows (zeros) may qualify: report the last of the run before the rest.
    while k + 1 < P.rows and P.row(k + 1) == P.row(k):
        k += 1
    row_map = [i if i < k else i - 1 for i in range(P.rows)]
    row_map[k] = None
    return k, row_map


def _ambiguous_rows(P, k):
    same = [i for i in range(P.rows) if P.row(i) == P.row(k)]
    if len(same) > 1:
        return f" (any one of the identical printed rows {same[0] + 1}-{same[-1] + 1} could be the extra one)"
    return ""


def _labels(name, derived, di, dj):
    return derived.rows[di], derived.cols[dj]


def _judge(name, derived, printed, P, pi, pj, di, dj, values, num_equal, ctx):
    row_label, col_label = _labels(name, derived, di, dj)
    d_expr, p_expr = derived.expr[di, dj], P[pi, pj]
    prow, pcol = printed.rows[pi], printed.cols[pj]
    evidence, support_derived, support_printed = [], False, False

    d0, p0 = values[0]
    if num_equal[0]:
        evidence.append(f"same value at Appendix A ({d0:.6g}), different at random parameter sets")
    else:
        evidence.append(f"at Appendix A printed {p0:.6g}, derived {d0:.6g}")
    evidence += structure_evidence(d_expr, p_expr)

    mirror = _mirror_evidence(name, derived, printed, P, di, dj, d_expr)
    if mirror:
        text, supports = mirror
        evidence.append(text)
        support_derived |= supports

    inertia = _inertia_evidence(name, printed, pi, pj, p_expr, d_expr)
    if inertia:
        evidence.append(inertia)
        support_derived = True

    if name == "A_tilde" and di < 14 and dj < 14:
        stated = ctx.stated()
        with_printed = ctx.frequency_effect(di, dj, p0)
        moved = [m for m in MODE_NAMES if abs(with_printed[m] - ctx.modes_derived[m]) > 0.005]
        if moved:
            parts = [f"{m} {with_printed[m]:.3f} Hz (stated {stated[m]:.2f}, derived {ctx.modes_derived[m]:.3f})"
                     for m in moved]
            evidence.append("with the printed entry the natural frequencies become " + ", ".join(parts))
            derived_ok = all(abs(ctx.modes_derived[m] - stated[m]) <= 0.01 for m in moved)
            printed_ok = all(abs(with_printed[m] - stated[m]) <= 0.01 for m in moved)
            support_derived |= derived_ok and not printed_ok
            support_printed |= printed_ok and not derived_ok
        A11 = ctx.A_tilde[VEHICLE_STATES, VEHICLE_STATES].copy()
        A11[di, dj] = p0
        err = ctx.ke_error(A11=A11)
        evidence.append(_ke_text(err, ctx.ke_derived_error))
        support_derived |= err > 0.0015 >= ctx.ke_derived_error
        support_printed |= ctx.ke_derived_error > 0.0015 >= err
    if name == "C":
        C = ctx.C.copy()
        C[di, dj] = p0
        err = ctx.ke_error(C=C)
        evidence.append(_ke_text(err, ctx.ke_derived_error))
        support_derived |= err > 0.0015 >= ctx.ke_derived_error
        support_printed |= ctx.ke_derived_error > 0.0015 >= err
    if name == "D":
        evidence.append(f"the definition of {row_label} in the text (eqs 3.13-3.19) gives {d_expr} "
                        f"for {col_label}; the printed matrix contradicts it")
        if row_label == "z'":
            evidence.append("-1/4 is what eq 3.15 gives only for a = b (here a = 0.945, b = 1.718 m); "
                            "D does not enter K_e, so Appendix B cannot tell which one the thesis computed with")
        support_derived = True

    return Difference(name, prow, pcol, row_label, col_label, str(p_expr), str(d_expr),
                      verdict(support_derived, support_printed), tuple(evidence))


def _ke_text(err, base):
    if err > 0.0015:
        return (f"with the printed entry K_e would differ from Appendix B by up to {err:.4g}; "
                f"with the derived one it agrees to {base:.4f} (printed digits)")
    return f"K_e does not tell (with the printed entry it still agrees with Appendix B to {err:.4f})"


def _mirror_evidence(name, derived, printed, P, di, dj, d_expr):
    labels, swap = Vehicle7DOF.mirror()
    r_label, c_label = derived.rows[di], derived.cols[dj]
    (mr_label, sr), (mc_label, sc) = labels[r_label], labels[c_label]
    if (mr_label, mc_label) == (r_label, c_label):
        return None
    try:
        mdi, mdj = derived.rows.index(mr_label), derived.cols.index(mc_label)
        mpj = list(printed.cols).index(mdj + 1)
        mpi = _printed_row_index(printed, P, derived, mdi)
    except ValueError:
        return None
    mirrored = (sr * sc * P[mpi, mpj]).xreplace(swap)
    where = f"its mirror image ({printed.rows[mpi]},{printed.cols[mpj]}) [{mr_label}, {mc_label}] prints {P[mpi, mpj]}"
    if sp.simplify(mirrored - d_expr) == 0:
        return where + f", which mirrored is {mirrored}, the derived entry: the printed matrix breaks left/right symmetry", True
    return where + ": symmetry does not decide", False


def _printed_row_index(printed, P, derived, di):
    # printed rows are numbered as the thesis prints them; an extra row shifts the later ones
    if P.rows == len(derived.rows):
        return di
    raise ValueError("row numbering of the printed matrix does not follow the derived one")


def _inertia_evidence(name, printed, pi, pj, p_expr, d_expr):
    if name not in ("A_tilde", "B1_tilde"):
        return None
    row_number = printed.rows[pi]
    others = []
    for mname in ("A_tilde", "B1_tilde"):
        pm = transcription.PRINTED[mname]
        if row_number not in pm.rows:
            continue
        r = pm.rows.index(row_number)
        others += [pm.entries[r, j] for j in range(pm.entries.cols) if not (mname == name and r == pi and j == pj)]
    return row_denominator_evidence(p_expr, d_expr, others, _INERTIAS,
                                    f"row {row_number} (the same equation of motion)")


def _definition_notes(vehicle):
    notes = []
    rest = vehicle.rest_pose_residuals()
    wrong = {k: v for k, v in rest.items() if v != 0}
    for key, value in wrong.items():
        notes.append(
            f"eq 3.14 defines {key} with the opposite sign to the pitch convention of Appendix C "
            f"(z_a = z - a theta): a chassis resting exactly on a road pitched by T has {key} = {value}, not 0. "
            "The printed D (row 4) has the same sign as eq 3.14, so the two agree with each other; modelgen "
            "keeps the printed definition to reproduce the thesis. A tracking controller built on it pitches "
            "the car against the slope of the road instead of following it.")
    return notes
