"""The computed gains beside Appendix B's printed ones: entry by entry, symmetry, and what explains the differences."""

from __future__ import annotations

import numpy as np

from ..linear.control import Design, design, shifted_tracking_lqr
from ..symbolic.vehicle7dof import INPUTS, MEASUREMENTS, N_VEHICLE_STATES, REGULATOR_STATES, VEHICLE_STATES, vehicle7dof
from .vehicles import thesis_gains

__all__ = ["mirror_asymmetry", "compare_gains", "inverse_optimality", "KE_TOLERANCE"]

#: Appendix B's K_e must be matched "to its printed digits": 0.0015 absolute or 0.05% relative.
KE_TOLERANCE = {"absolute": 0.0015, "relative": 5e-4}


def _mirror_matrix(K, rows, cols):
    labels, _ = vehicle7dof().mirror()
    out = np.empty_like(K)
    for i, r in enumerate(rows):
        ri, si = labels[r]
        for j, c in enumerate(cols):
            cj, sj = labels[c]
            out[i, j] = si * sj * K[rows.index(ri), cols.index(cj)]
    return out


def mirror_asymmetry(K, rows, cols) -> float:
    """``max |K - mirror(K)| / max |K|``: zero for a gain that treats left and right alike.

    Mirroring swaps corners a<->c and b<->d (wheels 1<->3, 2<->4, forces
    F_1<->F_3, F_2<->F_4) and reverses roll. The vehicle of Appendix A is
    symmetric (``M_1 = M_3``, ``M_2 = M_4``), so the exact LQR and Kalman
    gains are mirror-symmetric.
    """
    K = np.asarray(K, dtype=float)
    return float(np.max(np.abs(K - _mirror_matrix(K, list(rows), list(cols)))) / np.max(np.abs(K)))


def inverse_optimality(K, d: Design | None = None) -> dict:
    """Is ``K`` (4x14) the LQR gain of *some* cost of the shape of eq 3.25 for our ``A11, B1, R``?

    Each of the 18 squared residuals of eq 3.25 (three positions, three
    rates, four wheels, four springs, four dampers) gets its own free weight;
    with ``P`` symmetric, ``K`` is optimal if ``B1^T P = R K`` and ``A11^T P +
    P A11 - K^T R K + sum w_j Q_j = 0``. Both are linear in ``(P, w)``, so a
    least-squares solve says whether such weights exist. Returns the relative
    residual of that solve and the best weights relative to Appendix A's.
    A gain rounded to printed digits leaves about 1e-7; a residual orders of
    magnitude above that means no cost of this shape produces ``K`` with this
    plant.
    """
    import sympy as sp
    from ..linear.control import cost_terms
    d = d or design()
    n = N_VEHICLE_STATES
    A, B, R = d.A[:n, :n], d.B1[:n], d.R
    subs = d.params.symbol_values()
    pieces, names, nominal = [], [], []
    for name, (weight, residuals) in cost_terms().items():
        if name == "actuator":
            continue
        for j, r in enumerate(residuals):
            g = np.array([float(sp.diff(r, s).xreplace(subs)) for s in REGULATOR_STATES[:n]])
            pieces.append(np.outer(g, g))
            names.append(f"{name}[{j}]")
            nominal.append(float(weight.xreplace(subs)))
    iu = np.triu_indices(n)
    sk = np.abs(R @ K).max()
    sq = np.abs(K.T @ R @ K).max()
    cols = []
    for i, j in zip(*iu):
        E = np.zeros((n, n))
        E[i, j] = E[j, i] = 1.0
        cols.append(np.concatenate([(B.T @ E).ravel() / sk, (A.T @ E + E @ A)[iu] / sq]))
    for Qp in pieces:
        cols.append(np.concatenate([np.zeros(B.shape[1] * n), Qp[iu] / sq]))
    M = np.array(cols).T
    rhs = np.concatenate([(R @ K).ravel() / sk, (K.T @ R @ K)[iu] / sq])
    sol = np.linalg.lstsq(M, rhs, rcond=None)[0]
    w = sol[len(iu[0]):]
    return {"residual": float(np.linalg.norm(M @ sol - rhs) / np.linalg.norm(rhs)),
            "weights_over_appendix_a": dict(zip(names, (float(x) for x in w / np.array(nominal))))}


def compare_gains(d: Design | None = None) -> dict:
    """Computed ``K_r`` (18 and 14 states) and ``K_e`` against Appendix B, with the evidence about the differences.

    Returns a dict with, for ``K_r``, ``K_r_14`` and ``K_e``: the computed and
    printed matrices in the printed orientation (states by forces for the
    gains, 14x8 for ``K_e``), the per-entry relative difference, the largest
    one, and the mirror asymmetry of each; and ``findings``, a dict of the
    checks that explain them (see the Notes).

    Notes
    -----
    Findings reported:

    * ``K_e``: every entry within :data:`KE_TOLERANCE` (the check of the
      linearisation, the state order and ``C``).
    * ``K_r_14_equals_first_rows_of_K_r``: the printed 14-state gain is the
      first 14 rows of the printed 18-state gain, as the exact block
      structure predicts (:func:`~modelgen.linear.control.tracking_lqr`).
    * the printed ``K_r`` is left/right asymmetric, which exact arithmetic on
      this symmetric car cannot give, while the printed ``K_e`` is symmetric:
      the error is on the LQR side (its plant input matrix or its cost), not
      in ``A`` or ``C``, which the Kalman gain shares.
    * ``inverse_optimality``: whether any cost of the shape of eq 3.25 (18
      free weights) makes the printed 14-state gain optimal for our plant.
    * ``q7_shift``: the exact gain against a general Riccati solver with the
      road integrators shifted to ``-s`` (what ``q_7`` can be for); the gain
      moves by ``O(s)``, so ``q_7`` cannot explain a visible difference.
    * the closed-loop spectral abscissa with each gain.
    """
    d = d or design()
    printed = thesis_gains()
    rows18 = [str(s) for s in REGULATOR_STATES]
    forces = [str(s) for s in INPUTS]
    out = {}
    for key, ours, theirs, rows, cols in (
            ("K_r", d.K_r.T, printed["K_r"].T, rows18, forces),
            ("K_r_14", d.K_r_14.T, printed["K_r_14"].T, rows18[VEHICLE_STATES], forces),
            ("K_e", d.K_e, printed["K_e"], rows18[VEHICLE_STATES], list(MEASUREMENTS))):
        with np.errstate(divide="ignore", invalid="ignore"):
            rel = np.where(theirs != 0, ours / theirs - 1.0, np.nan)
        out[key] = {"computed": ours, "thesis": theirs, "difference": ours - theirs, "relative": rel,
                    "max_relative": float(np.nanmax(np.abs(rel))),
                    "max_absolute": float(np.max(np.abs(ours - theirs))),
                    "asymmetry_computed": mirror_asymmetry(ours, rows, cols),
                    "asymmetry_thesis": mirror_asymmetry(theirs, rows, cols),
                    "rows": rows, "cols": cols}
    ke = out["K_e"]
    ke_ok = np.all((np.abs(ke["difference"]) <= KE_TOLERANCE["absolute"])
                   | (np.abs(ke["difference"]) <= KE_TOLERANCE["relative"] * np.abs(ke["thesis"])))
    findings = {
        "K_e_matches_printed_digits": bool(ke_ok),
        "K_e_truncated_not_rounded": _truncation_evidence(ke["computed"], ke["thesis"]),
        "K_r_14_equals_first_rows_of_K_r": bool(np.array_equal(printed["K_r_14"], printed["K_r"][:, VEHICLE_STATES])),
        "inverse_optimality_thesis": inverse_optimality(printed["K_r_14"], d),
        "inverse_optimality_computed_rounded": inverse_optimality(np.round(d.K_r_14, 3), d),
    }
    shifts = {}
    for s in (1e-2, 1e-4, 1e-6):
        K = shifted_tracking_lqr(d.A, d.B1, d.Q, d.R, s)
        shifts[s] = float(np.max(np.abs(K - d.K_r)) / np.max(np.abs(d.K_r)))
    findings["q7_shift_relative_gain_change"] = shifts
    from .vehicles import vehicle
    findings["spectral_abscissa"] = {
        f"vehicle {n} {g}": float(np.max(vehicle(n, g, d.params).poles().real))
        for n in (2, 3, 4) for g in ("computed", "thesis")}
    out["findings"] = findings
    return out


def _truncation_evidence(computed, printed) -> dict:
    """How the printed digits relate to the computed values: fraction matching by rounding and by truncation to 3 decimals."""
    c = computed.ravel()
    p = printed.ravel()
    rounded = np.isclose(np.round(c, 3), p, atol=1e-9)
    truncated = np.isclose(np.trunc(c * 1000) / 1000, p, atol=1e-9)
    return {"fraction_rounded": float(np.mean(rounded)), "fraction_truncated": float(np.mean(truncated)),
            "entries": int(c.size)}
