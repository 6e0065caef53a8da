"""The generic model machinery: coverage checks, equilibrium, labelled matrices, shapes."""

import re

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


def test_an_operating_point_is_given_by_symbol_or_by_name_and_an_unknown_key_is_refused():
    """``about={"z": ...}`` is ``about={z: ...}`` (names were ignored before, and the check then found no
    equilibrium); a key that is no state, input or road input, or a symbol of other assumptions, is named."""
    cat = Catalogue("spring", [ParameterSpec("m", 2.0, "kg", "positive", "mass"),
                               ParameterSpec("k", 50.0, "N/m", "positive", "stiffness")])
    m_, k_ = cat.symbol("m"), cat.symbol("k")
    z, v, F = sp.symbols("z v F", real=True)
    model = Model("hanging", (z, v), (F,), (), [v, (-k_ * z + F) / m_ - 9.81], cat)
    by_symbol = model.linearise(about={z: -9.81 * m_ / k_})
    by_name = model.linearise(about={"z": -9.81 * m_ / k_})
    assert by_name.about == by_symbol.about and by_name.A.expr == by_symbol.A.expr
    with pytest.raises(ValueError, match=r"`about` of 'hanging' sets 'q', which is not a state, input or road input "
                                         r"of the model \(they are: z, v, F\)"):
        model.linearise(about={"q": 1.0})
    with pytest.raises(ValueError, match="a symbol z of other assumptions"):
        model.linearise(about={sp.Symbol("z"): 1.0})
    with pytest.raises(ValueError, match="`equilibrium` of 'again' sets 'zz'"):
        Model("again", (z, v), (F,), (), [v, -z], cat, equilibrium={"zz": 0.0})


def test_an_output_named_like_a_state_or_an_input_is_refused():
    """A result reads every signal by name: an output ``F`` would hide the control input ``F`` (recorded under
    its name), an output ``x`` the state."""
    cat = Catalogue("c", [ParameterSpec("k", 1.0, "N/m", "positive", "stiffness")])
    x, v, F, w = sp.symbols("x v F w", real=True)
    rhs = [v, -cat.symbol("k") * x + F + w]
    for outputs, clash in (({"F": 10 * x}, "['F']"), ({"x": 3 * x, "v": x}, "['x', 'v']")):
        with pytest.raises(ParameterError, match=re.escape(f"named like its states or control inputs but not equal to "
                                                          f"them: {clash}")):
            Model("clash", (x, v), (F,), (w,), rhs, cat, outputs=outputs)
    # a parameter's name, a road input's (road inputs are not recorded: the output is the way to read one by name),
    # and an output that is the state or input itself (the hydraulic vehicle's valve openings, commanded as inputs)
    assert Model("clash", (x, v), (F,), (w,), rhs, cat, outputs={"k": x, "w": w, "F": F}).outputs.keys() == \
        {"k", "w", "F"}


def test_unknown_symbols_named_like_the_model_s_own_or_time_get_a_hint():
    cat = Catalogue("c", [ParameterSpec("m", 1.0, "kg", "positive", "mass")])
    x, v = sp.symbols("x v", real=True)
    with pytest.raises(ValueError, match=r"unknown symbols: \['m'\]; 'm' is named as a symbol of the model but has "
                                         r"other assumptions: use the model's own \(a parameter's is catalogue.symbol"):
        Model("a", (x, v), (), (), [v, -x / sp.Symbol("m")], cat)
    with pytest.raises(ValueError, match=r"unknown symbols: \['t'\]; time is modelgen.TIME"):
        Model("a", (x, v), (), (), [v, -x * sp.Symbol("t")], cat)
    import modelgen
    assert Model("a", (x, v), (), (), [v, -x * modelgen.TIME], cat).rhs[1] == -x * sp.Symbol("t", real=True)


def test_a_lambdified_function_is_the_same_arithmetic_whenever_it_is_made():
    """Its arguments become Dummies named in argument order: the eliminated subexpressions, which sympy orders by
    name, and so the bits, do not depend on how many Dummies were made before (unnamed ones sorted by a counter's
    digits: 99 after 100)."""
    import inspect
    from modelgen.symbolic.model import lambdified
    xs = sp.symbols("x0:12", real=True)
    expr = [sum(a * b for a in xs for b in xs[:3]) + sp.sin(xs[0] + xs[1]) * sp.cos(xs[0] + xs[1]) + xs[11] / (1 + xs[10] ** 2)]
    sources = []
    for made_before in (0, 7, 95, 995):
        for _ in range(made_before):
            sp.Dummy()
        src = inspect.getsource(lambdified([list(xs)], expr))
        names = {}
        sources.append(re.sub(r"_?Dummy_\d+", lambda m: names.setdefault(m.group(0), f"D{len(names)}"), src))
    assert len(set(sources)) == 1 and "x0 = " in sources[0]          # one program, with its subexpressions
