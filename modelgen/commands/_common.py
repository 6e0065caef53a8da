"""Arguments shared by several commands."""

from __future__ import annotations

import json
import sys

from ..parameters import APPENDIX_A, ParameterSet

__all__ = ["add_params_argument", "add_format_argument", "load_params", "emit_json"]


def emit_json(obj) -> None:
    """Write ``obj`` as JSON to stdout (the ``--format json`` of every command)."""
    json.dump(obj, sys.stdout, indent=1)
    sys.stdout.write("\n")


def add_params_argument(parser):
    parser.add_argument("--params", metavar="FILE",
                        help="TOML or JSON file of parameter values that differ from Appendix A")


def add_format_argument(parser):
    parser.add_argument("--format", choices=("text", "json"), default="text",
                        help="output format (default: text)")


def load_params(args) -> ParameterSet:
    """The parameter set the command line asks for (Appendix A unless ``--params`` is given)."""
    if getattr(args, "params", None):
        return ParameterSet.from_file(args.params, APPENDIX_A)
    return APPENDIX_A.defaults()
