"""``python -m modelgen build``: render the C of every model into generated/ and compile it."""

from __future__ import annotations

import sys
import time
from pathlib import Path

from ..codegen import build as _build
from ..errors import BuildError
from ..symbolic.factories import model_from_spec
from ._common import add_format_argument, emit_json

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
    add_format_argument(parser)


def run(args) -> int:
    again = sorted({spec for spec in args.model or () if list(args.model).count(spec) > 1})
    if again:
        raise BuildError(f"--model {', '.join(map(repr, again))} given twice")
    models = [spec if spec in _build.MODELS else model_from_spec(spec) for spec in args.model or _build.MODELS]
    labels = [getattr(m, "name", m) for m in models]
    twice = sorted({n for n in labels if labels.count(n) > 1})
    if twice:           # one folder a name: the second would overwrite the first
        raise BuildError(f"--model: {', '.join(map(repr, twice))} named by more than one model; each model's sources "
                         f"go to a folder of its name, so give them different names")
    output = Path(args.output) if args.output else _build.GENERATED
    # --format json: what was written, checked and compiled, and how long each step took, printed at the end
    record = {"models": labels, "output": str(output.resolve()), "check": None, "written": [], "unchanged": [],
              "compiled": {}, "seconds": {}}
    say = print if args.format == "text" else (lambda *a, **k: None)
    start = time.perf_counter()
    if args.check:
        # every model in generated/: stray entries beside them too (a folder of one's own may hold other models)
        every = not args.model and output.resolve() == _build.GENERATED.resolve()
        diff = _build.check(None if every else models, output)
        record["check"] = {"up_to_date": not diff, "diff": diff}
        record["seconds"]["check"] = time.perf_counter() - start
        if args.format == "json":
            emit_json(record)
        if diff:
            if args.format == "text":
                sys.stdout.write(diff)
            raise BuildError(f"{output} is out of date with the models and templates "
                             f"({'problems and diff above' if args.format == 'text' else 'the problems and diff are in the JSON'}); "
                             f"`python -m modelgen build` writes the models' folders again"
                             + ("; a stray entry, not a registered model's, is to be removed by hand"
                                if "stray" in diff else ""))
        say(f"{output}: up to date ({', '.join(labels)})")
        return 0
    # generate() gets None for the default, so that an installed package refuses to write into itself
    for path, changed in _build.generate(models, args.output, cache_dir=args.cache_dir).items():
        record["written" if changed else "unchanged"].append(str(path))
        if changed:
            say(f"wrote {path}")
    record["seconds"]["generate"] = time.perf_counter() - start
    for name in [] if args.no_compile else labels:
        start = time.perf_counter()
        folder, module, compiled = _build.compile_model(name, output, args.cache_dir, verbose=args.verbose)
        record["compiled"][name] = {"cache": str(folder), "module": module, "compiled": compiled,
                                    "seconds": time.perf_counter() - start}
        say(f"{name}: {'compiled' if compiled else 'up to date'} ({folder})")
    if args.format == "json":
        emit_json(record)
    return 0
