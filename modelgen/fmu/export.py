"""Writing the FMU: render the model's C and its FMI 2.0 wrapper, compile them, and zip them atomically into a .fmu."""

from __future__ import annotations

import importlib.util
import json
import os
import platform
import sys
import tempfile
import time
import zipfile
from dataclasses import dataclass
from pathlib import Path
from xml.sax.saxutils import escape

from ..codegen.build import CFLAGS, find_compiler, model_sources, run_compiler
from ..codegen.paths import TEMPLATES
from ..codegen.render import template_environment
from ..codegen.rendercache import rendered
from ..errors import BuildError
from ..parameters import MAX_MAGNITUDE, MIN_POSITIVE
from ..symbolic.model import Model
from ..symbolic.registry import MODELS, model_factory
from .variables import SOLVER_METHODS, FMUVariables, fmu_variables
from . import KINDS        # defined with the package, so that the command line has it without sympy

__all__ = ["KINDS", "FMUExport", "export_fmu", "fmi_headers", "platform_folder", "fmu_files"]

#: The DefaultExperiment of every exported unit: a second, recorded every millisecond.
STOP_TIME, OUTPUT_STEP = 1.0, 1e-3
#: A Model Exchange unit refuses to go on (an error, not a crawl) after this many events within this many seconds:
#: a switching law that slides. Far beyond a switch per integrator step of any ride model.
CHATTER_EVENTS, CHATTER_SPAN = 64, 1e-6

# FMUs of Model objects in this process, by identity (the model is kept, so that its id is not reused).
_VARIABLES: dict = {}


@dataclass(frozen=True)
class FMUExport:
    """What :func:`export_fmu` wrote: the file, its kind, GUID, contents and the sizes of its interface."""

    path: Path
    model: str
    kind: str
    guid: str
    files: tuple
    parameters: int
    states: int
    inputs: int
    outputs: int
    event_indicators: int
    seconds: float

    def as_dict(self) -> dict:
        return {"path": str(self.path), "model": self.model, "kind": self.kind, "guid": self.guid,
                "files": list(self.files), "parameters": self.parameters, "states": self.states,
                "inputs": self.inputs, "outputs": self.outputs, "event_indicators": self.event_indicators,
                "seconds": self.seconds}


def fmi_headers() -> Path:
    """The folder of the FMI 2.0 headers that fmpy ships (``fmi2Functions.h`` ...), found without importing fmpy.

    Raises
    ------
    BuildError
        If fmpy is not installed (``pip install modelgen[fmi]``) or has no headers.
    """
    spec = importlib.util.find_spec("fmpy")
    locations = list(spec.submodule_search_locations or []) if spec is not None else []
    for location in locations:
        folder = Path(location) / "c-code"
        if (folder / "fmi2Functions.h").is_file():
            return folder
    if spec is None:
        raise BuildError("the FMI 2.0 headers come from fmpy, which is not installed: "
                         "`pip install modelgen[fmi]` (or `pip install fmpy`)")
    raise BuildError(f"fmpy is installed ({', '.join(locations)}) but has no c-code/fmi2Functions.h")


def platform_folder() -> str:
    """The FMI 2.0 name of this platform's binaries folder (``linux64``, ``darwin64``, ``win64``).

    Raises
    ------
    BuildError
        On a platform FMI 2.0 has no folder name for.
    """
    bits = "64" if sys.maxsize > 2 ** 32 else "32"
    system = {"linux": "linux", "darwin": "darwin", "win32": "win"}.get(
        "linux" if sys.platform.startswith("linux") else sys.platform)
    if system is None:
        raise BuildError(f"FMI 2.0 names no binaries folder for the platform {sys.platform!r} ({platform.machine()})")
    return system + bits


def _variables(model: Model) -> FMUVariables:
    key = id(model)
    hit = _VARIABLES.get(key)
    if hit is None or hit[0] is not model:
        hit = _VARIABLES[key] = (model, fmu_variables(model))
    return hit[1]


def _environment():
    env = template_environment(TEMPLATES)
    env.filters["xml"] = lambda v: escape(str(v), {'"': "&quot;"})
    env.filters["real"] = lambda v: repr(float(v))
    env.filters["cstring"] = lambda v: json.dumps(str(v))
    return env


def _model_code(model: Model, registered: bool) -> dict:
    """The generated header and C of ``model``: a registered model's from the render cache, else rendered here."""
    if registered:
        return rendered(model.name)
    return {name: data.decode("utf-8") for name, data in model_sources(model).items()}


def fmu_files(model: Model, kind: str = "both", *, registered: bool = False) -> dict:
    """The text files of the FMU of ``model``: ``{path inside the FMU: text}`` (no binary), deterministic.

    ``sources/`` holds the generated header and model C (as ``python -m
    modelgen build`` writes them), the FMI 2.0 wrapper and
    ``buildDescription.xml``; ``modelDescription.xml`` is at the top.
    ``registered``: ``model`` is the registered model of its name, whose
    rendering the render cache may hold.
    """
    f = _variables(model)
    m = f.cmodel
    code = _model_code(model, registered)
    header, model_c, wrapper = f"{m.name}.h", f"{m.name}_model.c", f"{m.name}_fmi2.c"
    sources = [model_c, wrapper]
    env = _environment()
    cs = kind in ("cs", "both")
    # the Co-Simulation parameters come last: a Model Exchange unit leaves them out, the others keep their indices
    variables = f.variables if cs else tuple(v for v in f.variables if v not in f.solver)
    context = {"m": m, "f": f, "variables": variables, "sources": sources, "methods": SOLVER_METHODS,
               "me": kind in ("me", "both"), "cs": kind in ("cs", "both"),
               "stop_time": STOP_TIME, "output_step": OUTPUT_STEP, "chatter_events": CHATTER_EVENTS,
               "chatter_span": CHATTER_SPAN, "max_magnitude": MAX_MAGNITUDE, "min_positive": MIN_POSITIVE}
    files = {
        "modelDescription.xml": env.get_template("fmu/modelDescription.xml.j2").render(
            template="templates/fmu/modelDescription.xml.j2", file="modelDescription.xml", **context),
        f"sources/{header}": code[header],
        f"sources/{model_c}": code[model_c],
        f"sources/{wrapper}": env.get_template("fmu/fmi2.c.j2").render(
            template="templates/fmu/fmi2.c.j2", file=wrapper, **context),
        "sources/buildDescription.xml": env.get_template("fmu/buildDescription.xml.j2").render(
            template="templates/fmu/buildDescription.xml.j2", file="buildDescription.xml", **context),
    }
    return files


def _compile(name: str, files: dict, work: Path, verbose: bool) -> bytes:
    """Compile the sources among ``files`` in ``work`` into the shared library an importer loads; its bytes."""
    src = work / "sources"
    src.mkdir()
    for rel, text in files.items():
        if rel.startswith("sources/"):
            (work / rel).write_text(text, encoding="utf-8")
    library = work / f"{name}.so"
    cc = find_compiler()
    cmd = cc + list(CFLAGS) + ["-shared", f"-I{fmi_headers()}", f"-I{src}", str(src / f"{name}_model.c"),
                               str(src / f"{name}_fmi2.c"), "-o", str(library), "-lm"]
    if verbose:
        print("modelgen: " + " ".join(cmd), file=sys.stderr)
    proc = run_compiler(cmd, cc)
    if proc.returncode != 0 or not library.is_file():
        raise BuildError(f"compiling the FMU of {name} failed (exit status {proc.returncode}):\n"
                         f"$ {' '.join(cmd)}\n{proc.stdout}{proc.stderr}")
    return library.read_bytes()


def _resolve_model(model) -> Model:
    if isinstance(model, str):
        return model_factory(model)()
    if isinstance(model, Model):
        return model
    raise BuildError(f"`model` must be a registered model name or a modelgen.Model (got {type(model).__name__})")


def _check_path(path) -> Path:
    if not isinstance(path, (str, os.PathLike)) or not str(path):
        raise BuildError(f"`path` must be the name of the .fmu file to write (got {path!r})")
    path = Path(path)
    if path.suffix.lower() != ".fmu":
        raise BuildError(f"`path` {str(path)!r} must end in .fmu")
    parent = path.parent if str(path.parent) else Path(".")
    if not parent.is_dir():
        raise BuildError(f"cannot write {path}: the folder {parent} does not exist")
    if path.is_dir():
        raise BuildError(f"cannot write {path}: it is a folder")
    if not os.access(parent, os.W_OK | os.X_OK):
        raise BuildError(f"cannot write {path}: the folder {parent} is not writable")
    return path


def export_fmu(model, path, kind: str = "both", *, verbose: bool = False) -> FMUExport:
    """Write ``model`` as an FMI 2.0 FMU at ``path``: sources, a binary for this platform, modelDescription.xml.

    Parameters
    ----------
    model : str or Model
        A registered model name (``"vehicle7dof"``) or a :class:`~modelgen.symbolic.model.Model`.
    path : str or path-like
        The ``.fmu`` file to write; its folder must exist. It is written
        through a temporary file in that folder and renamed, so that it is
        either complete or absent (an older file stays until the new one is
        whole).
    kind : {"me", "cs", "both"}
        Model Exchange, Co-Simulation, or one unit offering both.
    verbose : bool
        Print the compiler command on stderr.

    Returns
    -------
    FMUExport

    Notes
    -----
    The unit's variables: every catalogue parameter (tunable, start = the
    default), every state (start 0, settable), ``der(state)``, the control
    and disturbance inputs (a vehicle's disturbance inputs are the road
    height *rates*: the road heights are states the importer integrates),
    the model's outputs, and, in a unit with Co-Simulation, its parameters
    ``solver.step`` and ``solver.method``. Model Exchange evaluates the generated
    right-hand side, Jacobian and outputs; the switching functions of a
    discontinuous model are its event indicators. Co-Simulation splits each
    communication step into equal steps of RK4 or Kutta-Merson no longer
    than ``solver.step``, the inputs held.

    Raises
    ------
    BuildError
        For an unknown model, a ``kind`` not in :data:`KINDS`, a path that
        cannot be written, a name that is not a valid FMI variable name,
        no compiler or no fmpy (for the FMI headers), or a failed compile.
    ValueError
        If the model cannot be emitted as C.
    """
    start = time.perf_counter()
    if kind not in KINDS:
        raise BuildError(f"`kind` must be one of {', '.join(KINDS)} (got {kind!r})")
    path = _check_path(path)
    model = _resolve_model(model)
    fmi_headers()
    folder = platform_folder()
    registered = model.name in MODELS and MODELS[model.name]() is model
    files = fmu_files(model, kind, registered=registered)
    f = _variables(model)
    name = f.cmodel.name
    tmp_file = None
    with tempfile.TemporaryDirectory(prefix="modelgen-fmu-") as work:
        binary = _compile(name, files, Path(work), verbose)
        try:
            fd, tmp_file = tempfile.mkstemp(dir=path.parent if str(path.parent) else ".",
                                            prefix=f".{path.name}.", suffix=".tmp")
            with os.fdopen(fd, "wb") as fh, zipfile.ZipFile(fh, "w", zipfile.ZIP_DEFLATED) as zf:
                for rel, text in files.items():
                    zf.writestr(_entry(rel), text.encode("utf-8"))
                zf.writestr(_entry(f"binaries/{folder}/{name}.so", 0o755), binary)
            os.chmod(tmp_file, 0o644)
            os.replace(tmp_file, path)
        except OSError as exc:
            if tmp_file is not None and os.path.exists(tmp_file):
                os.unlink(tmp_file)
            raise BuildError(f"cannot write {path}: {exc.strerror or exc}") from None
        except BaseException:
            if tmp_file is not None and os.path.exists(tmp_file):
                os.unlink(tmp_file)
            raise
    names = tuple(files) + (f"binaries/{folder}/{name}.so",)
    return FMUExport(path.resolve(), name, kind, f.guid, names, len(f.parameters), len(f.states), len(f.inputs),
                     len(f.outputs), f.n_indicators, time.perf_counter() - start)


def _entry(name: str, mode: int = 0o644) -> zipfile.ZipInfo:
    """A zip entry with a fixed date, so that the FMU's bytes depend on its contents only."""
    info = zipfile.ZipInfo(name, date_time=(1980, 1, 1, 0, 0, 0))
    info.compress_type = zipfile.ZIP_DEFLATED
    info.external_attr = (0o100000 | mode) << 16
    return info
