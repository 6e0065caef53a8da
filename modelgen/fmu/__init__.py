"""FMI 2.0 export: a model as a Functional Mock-up Unit (Model Exchange and Co-Simulation) that other tools run.

:data:`KINDS` is defined here and the rest imported on first use (PEP 562), so
that the command line can offer the kinds without importing sympy and jinja2.
"""

import importlib

__all__ = ["KINDS", "FMUExport", "export_fmu"]

#: The kinds of unit: Model Exchange, Co-Simulation, or one unit that is both.
KINDS = ("me", "cs", "both")


def __getattr__(name):
    if name in ("export", "variables"):       # the submodules, as ``modelgen.fmu.export`` reached them before
        return importlib.import_module(f"{__name__}.{name}")
    if name not in ("FMUExport", "export_fmu"):
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    value = getattr(importlib.import_module(f"{__name__}.export"), name)
    globals()[name] = value      # later lookups do not come back here
    return value


def __dir__():
    return sorted(set(globals()) | set(__all__))
