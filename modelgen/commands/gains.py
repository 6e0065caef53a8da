"""``python -m modelgen gains``: the computed K_r (18 and 14 states) and K_e beside Appendix B's."""

from __future__ import annotations

import numpy as np

from ..errors import ParameterError
from ._common import add_format_argument, add_params_argument, emit_json, format_table, load_params, require_finite, wrap

__all__ = ["NAME", "HELP", "add_arguments", "run"]

NAME = "gains"
HELP = "print the computed LQR gains K_r (18 and 14 states) and observer gain K_e beside Appendix B's"


def add_arguments(parser):
    add_params_argument(parser)
    add_format_argument(parser)


def run(args) -> int:
    from ..linear.control import design           # here, not at the top: parsing the command needs no scipy
    from ..thesis.gaincompare import KE_TOLERANCE, compare_gains

    params = load_params(args)
    d = design(params)
    require_finite("gains", {"K_r": d.K_r, "K_r_14": d.K_r_14, "K_e": d.K_e}, params)
    try:
        # a division by zero or an overflow in the comparison is refused here, before LAPACK is handed a NaN
        with np.errstate(divide="raise", invalid="raise", over="raise"):
            cmp = compare_gains(d)
    except (FloatingPointError, np.linalg.LinAlgError) as exc:
        changed = ", ".join(f"{k} = {v:g}" for k, v in params.changed().items()) or "the defaults"
        raise ParameterError(f"the comparison of the gains with Appendix B is not defined with {changed} "
                             f"({exc}); choose values nearer the defaults") from None
    if args.format == "json":
        emit_json({"K_r": cmp["K_r"]["computed"].tolist(), "K_r_14": cmp["K_r_14"]["computed"].tolist(),
                   "K_e": cmp["K_e"]["computed"].tolist(),
                   "thesis": {k: cmp[k]["thesis"].tolist() for k in ("K_r", "K_r_14", "K_e")}})
        return 0
    changed = params.changed()
    _say("Feedback gains: computed from the model and eq 3.25 (u = -K x; rows are states, as Appendix B prints them)")
    if changed:
        _say(f"parameters changed from Appendix A: {changed} (Appendix B is for Appendix A)")
    _say(f"Riccati residuals: K_r {d.lqr.residual11:.1e} (14-state Riccati), {d.lqr.residual12:.1e} "
          f"(road-gain Sylvester equation); K_e {d.kalman_residual:.1e}")
    for key, title in (("K_r", "K_r, 18 states (type 2)"), ("K_r_14", "K_r, 14 states (types 3, 4, 9)"),
                       ("K_e", "K_e, optimal observer (14 x 8)")):
        c = cmp[key]
        print()
        _say(f"{title}: largest difference {c['max_absolute']:.4g} absolute; "
              f"mirror asymmetry computed {c['asymmetry_computed']:.1e}, printed {c['asymmetry_thesis']:.1e}")
        print(_side_by_side(c))
    f = cmp["findings"]
    print()
    _say("Findings")
    _say(f"* K_e matches Appendix B to its printed digits (within {KE_TOLERANCE['absolute']} or "
          f"{100 * KE_TOLERANCE['relative']:.2f}%): {f['K_e_matches_printed_digits']}; the printed digits are the "
          f"computed values truncated (not rounded) to 3 decimals in "
          f"{100 * f['K_e_truncated_not_rounded']['fraction_truncated']:.0f}% of the entries "
          f"(rounding would give {100 * f['K_e_truncated_not_rounded']['fraction_rounded']:.0f}%).")
    _say(f"* The printed 14-state K_r is the first 14 rows of the printed 18-state K_r: "
          f"{f['K_r_14_equals_first_rows_of_K_r']} (what the exact block structure predicts).")
    inv = f["inverse_optimality_thesis"]["residual"]
    ref = f["inverse_optimality_computed_rounded"]["residual"]
    _say(f"* No cost of the form of eq 3.25 (18 free weights) makes the printed K_r optimal for this plant: "
          f"least-squares residual {inv:.1e}, against {ref:.1e} for the computed gain rounded to 3 decimals.")
    _say("* The printed K_r is left/right asymmetric while the printed K_e (same A and C) is exactly symmetric: "
          "the thesis's LQR computation differs from its observer computation in its input matrix or cost.")
    shifts = ", ".join(f"{s:g}: {v:.1e}" for s, v in f["q7_shift_relative_gain_change"].items())
    _say(f"* q_7: shifting the road integrators to -s makes a general Riccati solver work; the gain moves by "
          f"O(s) (relative change {shifts}), so q_7 = 1e-10 cannot explain the difference.")
    _say("* Closed-loop spectral abscissa (1/s): " + ", ".join(f"{k} {v:.3f}" for k, v in f["spectral_abscissa"].items()))
    return 0


def _say(text):
    """Print ``text`` wrapped to the terminal's width (a bullet's lines indented under its text)."""
    print(wrap(text[2:], indent="* ") if text.startswith("* ") else wrap(text))


def _side_by_side(c) -> str:
    ours, theirs, rel = c["computed"], c["thesis"], c["relative"]
    rows = []
    for i, label in enumerate(c["rows"]):
        row = [label]
        for j in range(len(c["cols"])):
            rr = rel[i, j]
            row += [f"{ours[i, j]:.3f}", f"{theirs[i, j]:.3f}", f"{100 * rr:+.1f}%" if np.isfinite(rr) else "-"]
        rows.append(row)
    return format_table([""] + ["computed", "printed", "rel"] * len(c["cols"]), rows, group=3,
                        group_names=c["cols"])
