"""``python -m modelgen reproduce``: the whole study, written as one report (the main job)."""

from __future__ import annotations

from ..thesis.names import GAIN_SOURCES
from ._common import add_format_argument, emit_json

__all__ = ["NAME", "HELP", "add_arguments", "run"]

NAME = "reproduce"
HELP = "run the whole study and write the reproduction report (HTML with PNG figures, and Markdown)"


def add_arguments(parser):
    parser.add_argument("--out", default="report", metavar="DIR",
                        help="folder of the report (default: report); it must be new, empty or an unchanged report "
                             "written by this command: a folder holding anything else is never replaced")
    parser.add_argument("--gains", default=None, choices=GAIN_SOURCES,
                        help="where the gains come from: Appendix B's printed ones or computed from the model "
                             "(default: the source that reproduces the tables better)")
    parser.add_argument("--no-progress", action="store_true", help="no progress bar (there is none unless stderr "
                                                                   "is a terminal)")
    parser.add_argument("--no-figure-cache", action="store_true",
                        help="draw every figure, instead of copying those whose data did not change from the "
                             "figure cache (beside the build cache, MODELGEN_CACHE)")
    add_format_argument(parser)


def run(args) -> int:
    from ..report.document import build_report     # here, not at the top: parsing the command needs no study

    summary = build_report(args.out, gains=args.gains, progress=not args.no_progress,
                           figure_cache=not args.no_figure_cache)
    if args.format == "json":
        emit_json(summary.as_dict())
        return 0
    print(f"report: {summary.index}")
    return 0
