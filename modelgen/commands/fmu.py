"""``python -m modelgen fmu``: export a model as an FMI 2.0 FMU (Model Exchange, Co-Simulation or both)."""

from __future__ import annotations

from pathlib import Path

from ..errors import BuildError
from ..fmu import KINDS
from ..symbolic.registry import MODELS
from ._common import add_format_argument, emit_json, wrap

__all__ = ["NAME", "HELP", "add_arguments", "run"]

NAME = "fmu"
HELP = "export a model as an FMI 2.0 FMU (sources and a binary for this platform) that other tools run"


def add_arguments(parser):
    parser.add_argument("name", nargs="?", metavar="MODEL", default=None,
                        help=f"a registered model ({', '.join(MODELS)})")
    parser.add_argument("--model", metavar="FILE.py:FACTORY", default=None,
                        help="your own model instead: FILE.py:FACTORY or package.module:FACTORY, where FACTORY() "
                             "returns a modelgen.Model")
    parser.add_argument("--kind", choices=KINDS, default="both",
                        help="Model Exchange, Co-Simulation, or one unit with both (default: both)")
    parser.add_argument("--out", metavar="FILE.fmu", default=None,
                        help="the FMU to write (default: <model name>.fmu in the current folder)")
    parser.add_argument("--verbose", action="store_true", help="print the compiler command")
    add_format_argument(parser)


def run(args) -> int:
    if (args.name is None) == (args.model is None):
        raise BuildError(f"name one model: MODEL ({', '.join(MODELS)}) or --model FILE.py:FACTORY"
                         + (", not both" if args.name is not None else ""))
    if args.name is not None and args.name not in MODELS:
        raise BuildError(f"unknown model {args.name!r} (known: {', '.join(MODELS)}; a model of your own: "
                         f"--model FILE.py:FACTORY)")
    from ..fmu.export import export_fmu       # here, not at the top: parsing the command needs no sympy or jinja2
    from ..symbolic.factories import model_from_spec

    model = MODELS[args.name]() if args.name is not None else model_from_spec(args.model)
    out = Path(args.out) if args.out else Path(f"{model.name}.fmu")
    result = export_fmu(model, out, args.kind, verbose=args.verbose)
    if args.format == "json":
        emit_json(result.as_dict())
        return 0
    kinds = {"me": "Model Exchange", "cs": "Co-Simulation", "both": "Model Exchange and Co-Simulation"}
    print(f"wrote {result.path}")
    print(wrap(f"{result.model}: FMI 2.0, {kinds[result.kind]}; {result.parameters} parameters, {result.states} "
               f"states, {result.inputs} inputs, {result.outputs} outputs, {result.event_indicators} event "
               f"indicators ({result.seconds:.1f} s)"))
    for name in result.files:
        print(f"  {name}")
    return 0
