"""Helpers shared by the code-generation, build and simulation tests (not a test module)."""

from __future__ import annotations

import os
import shutil

import pytest
import sympy as sp

from modelgen.errors import BuildError
from modelgen.symbolic.model import Model
from modelgen.parameters import Catalogue, ParameterSpec


def _have_compiler() -> bool:
    from modelgen.codegen.build import find_compiler
    try:
        find_compiler()
        return True
    except BuildError:
        return False


HAVE_COMPILER = _have_compiler()
if os.environ.get("MODELGEN_REQUIRE_COMPILER") and not HAVE_COMPILER:
    raise RuntimeError("MODELGEN_REQUIRE_COMPILER is set (as in CI) but no C compiler was found")


def needs_compiler(test):
    """Mark a test that needs a C compiler: skipped, saying why, where there is none."""
    test = pytest.mark.skipif(not HAVE_COMPILER, reason="no C compiler found (install gcc; CI has one)")(test)
    return pytest.mark.compiler(test)


def toy_model(name="toy", scale=1.0) -> Model:
    """A small model that uses every construct the C printer must handle.

    Piecewise (with and without a default), sign, Abs, sqrt, Max, Min,
    integer and fractional powers, explicit time, and a road-height state.
    """
    x1, x2, zr = sp.symbols("x1 x2 zr", real=True)
    F = sp.Symbol("F", real=True)
    wr = sp.Symbol("wr", real=True)
    t = sp.Symbol("t", real=True)
    cat = Catalogue(f"{name} parameters", [
        ParameterSpec("k", 4.0 * scale, "N/m", "positive", "stiffness"),
        ParameterSpec("c", 0.3, "N s/m", "nonnegative", "damping"),
        ParameterSpec("g", 1.5, "-", "finite", "gain"),
    ])
    k, c, g = cat.symbols
    damp = sp.Piecewise((c * x2, x2 * (x1 - zr) < 0), (c * x2 / 10, True))
    rhs = [
        x2,
        -k * (x1 - zr) - damp + F + g * sp.sign(x2) * sp.Min(sp.Abs(x2), 1) / 10
        + sp.sqrt(1 + x1 ** 2) - 1 + sp.Max(x1, 0, x2) ** 3 / 7 - sp.sin(t) * sp.Abs(x1) ** sp.Rational(3, 2) / 50
        + 1 / (2 + x2 ** 2) ** 2,
        wr,
    ]
    outputs = {"spring": k * (x1 - zr), "damper": damp, "limited": sp.Max(sp.Min(x1, 0.5), -0.5),
               "positive_part": sp.Piecewise((x1, x1 > 0))}
    return Model(name, [x1, x2, zr], [F], [wr], rhs, cat, outputs=outputs, description="toy model for the generator")


def copy_templates(tmp_path):
    from modelgen.codegen.render import TEMPLATES
    target = tmp_path / "templates"
    shutil.copytree(TEMPLATES, target)
    return target
