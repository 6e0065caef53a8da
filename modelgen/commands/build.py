"""``python -m modelgen build``: render the C of every model into generated/ and compile it."""

from __future__ import annotations

import sys
from pathlib import Path

from ..codegen import build as _build
from ..errors import BuildError
from ..symbolic.factories import model_from_spec

__all__ = ["NAME", "HELP", "add_arguments", "run"]

NAME = "build"
HELP = "generate the C code of the models into generated/ and compile it with cffi (cached)"


def add_arguments(parser):
    parser.add_argument("--check", action="store_true",
                        help="regenerate into a temporary folder and fail with a diff if generated/ is out of date "
                             "(writes nothing, compiles nothing)")
    parser.add_argument("--model", action="append", metavar="MODEL",
                        help=f"only this model (repeatable): a registered name ({', '.join(_build.MODELS)}; "
                             f"default all), or your own, FILE.py:FACTORY or package.module:FACTORY, where "
                             f"FACTORY() returns a modelgen.Model")
    parser.add_argument("--output", "--out", dest="output", metavar="DIR", default=None,
                        help="where the generated sources go (default: generated/ in a source checkout; "
                             "required when modelgen is installed)")
    parser.add_argument("--cache-dir", metavar="DIR", default=None,
                        help="where compiled extensions are cached (default: $MODELGEN_CACHE, else .cache/modelgen "
                             "in a source checkout, else $XDG_CACHE_HOME/modelgen or ~/.cache/modelgen)")
    parser.add_argument("--no-compile", action="store_true", help="only generate the sources")
    parser.add_argument("--verbose", action="store_true", help="print the compiler command")


def run(args) -> int:
    models = [spec if spec in _build.MODELS else model_from_spec(spec) for spec in args.model or _build.MODELS]
    labels = [getattr(m, "name", m) for m in models]
    output = Path(args.output) if args.output else _build.GENERATED
    if args.check:
        report = _build.check(models, output)
        if report:
            sys.stdout.write(report)
            raise BuildError(f"{output} is out of date with the models and templates "
                             f"(problems and diff above); run `python -m modelgen build` to update it")
        print(f"{output}: up to date ({', '.join(labels)})")
        return 0
    # generate() gets None for the default, so that an installed package refuses to write into itself
    for path, changed in _build.generate(models, args.output, cache_dir=args.cache_dir).items():
        if changed:
            print(f"wrote {path}")
    if args.no_compile:
        return 0
    for name in labels:
        folder, module, compiled = _build.compile_model(name, output, args.cache_dir, verbose=args.verbose)
        print(f"{name}: {'compiled' if compiled else 'up to date'} ({folder})")
    return 0
