"""The generic model machinery: coverage checks, equilibrium, labelled matrices, shapes."""

import numpy as np
import pytest
import sympy as sp

from modelgen.errors import ParameterError, ShapeError
from modelgen.symbolic.model import LabelledMatrix, Model
from modelgen.validation import check_shape
from modelgen.parameters import APPENDIX_A, Catalogue, ParameterSpec

CAT = Catalogue("test", [ParameterSpec("k", 2.0, "N/m", "positive", "stiffness"),
                         ParameterSpec("m", 1.0, "kg", "positive", "mass")])
x, v, F, w = sp.symbols("x v F w", real=True)


def test_unknown_symbols_are_listed():
    with pytest.raises(ValueError, match=r"unknown symbols: \['g', 'q'\]"):
        Model("bad", (x, v), (F,), (w,), [v, -CAT.symbol("k") * x + sp.Symbol("g") + sp.Symbol("q")], CAT)


def test_rhs_length_checked():
    with pytest.raises(ValueError, match="1 entries for 2 states"):
        Model("bad", (x, v), (F,), (w,), [v], CAT)


def test_linearise_requires_an_equilibrium():
    k, m = CAT.symbol("k"), CAT.symbol("m")
    model = Model("spring", (x, v), (F,), (w,), [v, (-k * x + F + 1) / m], CAT)
    with pytest.raises(ValueError, match="not an equilibrium"):
        model.linearise()
    lin = model.linearise(about={F: -1})
    assert lin.A.expr == sp.Matrix([[0, 1], [-k / m, 0]])
    assert lin.B1.expr == sp.Matrix([0, 1 / m])


def test_labelled_matrix_evaluates_with_its_catalogue():
    k, m = CAT.symbol("k"), CAT.symbol("m")
    M = LabelledMatrix("K", sp.Matrix([[k / m]]), ["r"], ["c"], CAT)
    assert M.numeric()[0, 0] == 2.0
    assert M.numeric(CAT.defaults().replace(m=4.0))[0, 0] == 0.5
    with pytest.raises(ParameterError, match="ParameterSet of test"):
        M.numeric(APPENDIX_A.defaults())
    with pytest.raises(ShapeError, match=r"expected \(2, 1\)"):
        LabelledMatrix("K", sp.Matrix([[k]]), ["r", "s"], ["c"], CAT)


def test_check_shape_messages():
    with pytest.raises(ShapeError, match=r"`K`: expected shape \(4, 14\) but found \(4, 13\)"):
        check_shape("K", np.zeros((4, 13)), (4, 14))
    with pytest.raises(ShapeError, match="real numeric array"):
        check_shape("x", np.array(["a"]), (1,))
    assert check_shape("x", [1, 2], (None,)).dtype == float
