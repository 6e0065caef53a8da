"""``python -m modelgen crosscheck``: every printed entry of Appendix C that differs from the derived one."""

from __future__ import annotations

from ..errors import ParameterError
from ._common import emit_json, format_table, wrap

__all__ = ["NAME", "HELP", "add_arguments", "run"]

NAME = "crosscheck"
HELP = "compare the derived matrices with the thesis's printed ones and explain every difference"


def _seed(text):
    """A seed numpy takes: an integer from 0 to 2**63 - 1 (a negative one is a usage error, not a traceback)."""
    import argparse
    try:
        n = int(text)
    except ValueError:
        n = -1
    if not 0 <= n < 2 ** 63:
        raise argparse.ArgumentTypeError(f"must be an integer from 0 to 2**63 - 1 (got {text!r})")
    return n


def add_arguments(parser):
    parser.add_argument("--format", choices=("text", "json"), default="text",
                        help="text table (default) or a JSON list of records")
    parser.add_argument("--seed", type=_seed, default=0, help="seed of the random parameter sets (default 0)")
    parser.add_argument("--model", metavar="MODEL", default=None,
                        help="check your own model instead of the thesis's: FILE.py:FACTORY or package.module:FACTORY "
                             "(or a registered name); needs --printed")
    parser.add_argument("--printed", metavar="FILE", default=None,
                        help="with --model: a JSON or TOML file of the matrices to compare ({name: rows}), entries "
                             "numbers or sympy strings in the model's parameter names")


def run(args) -> int:
    if args.model is not None or args.printed is not None:
        return _run_own(args)
    from ..thesis.crosscheck import crosscheck     # here, not at the top: parsing the command needs no sympy

    result = crosscheck(seed=args.seed)
    if args.format == "json":
        emit_json(result.records())
        return 0
    print(render_text(result))
    return 0


def _run_own(args) -> int:
    if args.model is None or args.printed is None:
        raise ParameterError("--model and --printed go together: the model to linearise and the file of matrices "
                             "to compare it with")
    from ..linear.crosscheck import crosscheck as check_matrices
    from ..symbolic.factories import model_from_spec

    model = model_from_spec(args.model)
    result = check_matrices(model.linearise(), args.printed, seed=args.seed)
    if args.format == "json":
        emit_json([d.record() for d in result.differences])
    else:
        print(render_own(result, model.name, args.printed))
    return 0 if result.agrees else 1


def render_own(result, name, printed) -> str:
    """The cross-check report of a user's model against their matrices: the thesis's layout."""
    out = [wrap(f"Cross-check of the linearisation of {name} against {printed}"), ""]
    total = sum(result.compared.values())
    out.append(f"{total} printed entries compared, {len(result.differences)} differ:")
    for matrix, n in result.compared.items():
        out.append(f"  {matrix:<9} {n:4d} compared, {sum(d.matrix == matrix for d in result.differences):2d} differ")
    out += _differences(result.differences)
    if result.frequencies:
        out += ["", wrap("Natural frequencies of the derived A (|lambda|/2pi, Hz): "
                         + ", ".join(f"{f:.4g}" for f in result.frequencies))]
    return "\n".join(out)


def _differences(differences) -> list[str]:
    """The table of differing entries and their evidence, as both reports print them."""
    if not differences:
        return []
    out = ["", format_table(["entry", "labels", "printed", "derived", "verdict"],
                            [[_entry(d), f"{d.row_label}, {d.col_label}", _cut(d.printed, 28), _cut(d.derived, 28),
                              d.verdict] for d in differences], labels=2), "", "Evidence"]
    for d in differences:
        where = f"{_entry(d)} [{d.row_label}, {d.col_label}]"
        out.append(wrap(f"{where}: {d.verdict}", indent="* "))
        out += [wrap(e, indent="    - ") for e in d.evidence]
    return out


def render_text(result) -> str:
    """The human-readable cross-check report."""
    from ..thesis.crosscheck import MATRICES

    out = ["Cross-check of the derived matrices against Appendix C of the thesis", ""]
    total = sum(result.compared.values())
    out.append(f"{total} printed entries compared, {len(result.differences)} differ:")
    for name in MATRICES:
        n = len(result.by_matrix(name))
        out.append(f"  {name:<9} {result.compared[name]:4d} compared, {n:2d} differ")
    out += _differences(result.differences)
    out.append("")
    out.append("Natural frequencies (Hz): stated in section 3.3 / chapter 5, and computed")
    rows = []
    for row in result.frequencies:
        printed = row["printed_undamped_hz"]
        printed = "no such mode" if printed != printed else f"{printed:.3f}"
        rows.append([row["mode"], f"{row['stated_hz']:.2f}", f"{row['derived_undamped_hz']:.3f}",
                     f"{row['derived_damped_hz']:.3f}", printed])
    out.append(format_table(["mode", "stated", "derived |lambda|", "derived Im(lambda)", "printed A_tilde"], rows,
                            indent="  "))
    out.append(wrap("The stated values are undamped natural frequencies |lambda|/2pi; the damped ones "
                    "Im(lambda)/2pi differ by up to 0.03 Hz.", indent="  "))
    out.append(wrap("With the printed A_tilde as a whole, wheel 4 has no stiffness of its own (row 14), and no "
                    "mode is bounce-dominated.", indent="  "))
    out.append("")
    obs = result.observer
    out.append(wrap(f"Observer gain K_e (eqs 4.28-4.29) from the derived A_tilde and C: all {obs['entries']} "
                    f"entries within {obs['max_abs_deviation_from_appendix_B']:.4f} of Appendix B."))
    out.append("")
    out.append("Other findings")
    out += [wrap(note, indent="* ") for note in result.notes]
    return "\n".join(out)


def _entry(d):
    return f"{d.matrix}({d.row},{'-' if d.col is None else d.col})"


def _cut(text, n):
    return text if len(text) <= n else text[: n - 1] + "~"
