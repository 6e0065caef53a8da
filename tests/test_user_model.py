"""Any Model through the public path: load, simulate, build to a folder of the user's, cache keyed by content."""

import numpy as np
import pytest
import sympy as sp

import modelgen
from modelgen import Catalogue, Model, ParameterSpec
from modelgen.codegen.build import CFLAGS, build, check, model_sources


def decay(rate_expr_power=1, a=2.0, name="toy"):
    """x' = -a x**power + w, y = 3 x: a one-state model whose name is shared by its variants."""
    cat = Catalogue(f"{name} parameters", [ParameterSpec("a", a, "1/s", "positive", "decay rate")])
    x, w = sp.symbols("x w", real=True)
    return Model(name, (x,), (), (w,), [-cat.symbol("a") * x ** rate_expr_power + w], cat,
                 outputs={"y": 3 * x})


@pytest.fixture()
def cache_dir(tmp_path, monkeypatch):
    monkeypatch.setenv("MODELGEN_CACHE", str(tmp_path / "cache"))
    return tmp_path / "cache"


def test_two_models_with_one_name_load_side_by_side(cache_dir):
    linear, cubic = decay(1), decay(3)
    m1, m2 = modelgen.load(linear, verbose=False), modelgen.load(cubic, verbose=False)
    assert m1.name == m2.name == "toy"
    assert m1.rhs(0.0, [2.0]) == pytest.approx([-4.0])
    assert m2.rhs(0.0, [2.0]) == pytest.approx([-16.0])
    r1 = modelgen.simulate(linear, None, 0.5, dt=1e-3, x0=[1.0])
    r2 = modelgen.simulate(cubic, None, 0.5, dt=1e-3, x0=[1.0])
    assert r1.states["x"][-1] == pytest.approx(np.exp(-1.0), rel=1e-9)
    assert r2.states["x"][-1] == pytest.approx(1 / np.sqrt(1 + 4 * 0.5), rel=1e-9)   # x' = -2 x^3
    # a different default is a different build too
    m3 = modelgen.load(decay(1, a=5.0), verbose=False)
    assert m3.rhs(0.0, [1.0]) == pytest.approx([-5.0])
    assert len([p for p in cache_dir.iterdir() if p.name.startswith("toy-")]) == 3


def test_load_of_a_model_writes_nothing_to_generated(cache_dir):
    from modelgen.codegen.paths import GENERATED
    modelgen.load(decay(1, name="toy_nowrite"), verbose=False)
    assert not (GENERATED / "toy_nowrite").exists()


def test_build_to_a_folder_of_ones_own_and_check(tmp_path):
    model = decay(1, name="toy_out")
    written = build(model, out=tmp_path / "gen")
    assert all(written.values()) and len(written) == 5
    assert build(model, out=tmp_path / "gen", check_only=True) == ""
    header = tmp_path / "gen" / "toy_out" / "toy_out.h"
    header.write_text(header.read_text() + "/* edited */\n")
    report = check([model], tmp_path / "gen")
    assert "edited" in report
    assert set(model_sources(model)) == {"toy_out.h", "toy_out_model.c", "toy_out_simulate.c", "toy_out_lanes.c",
                                          "toy_out.json"}


def test_load_refuses_what_is_not_a_model():
    with pytest.raises(modelgen.ParameterError, match="`model` must be"):
        modelgen.load(3.0)
    with pytest.raises(modelgen.BuildError, match="`model` must be"):
        build(object())


FACTORY_FILE = '''
import sympy as sp
from modelgen import Catalogue, Model, ParameterSpec


def make():
    cat = Catalogue("seat", [ParameterSpec("k", 4.0, "N/m", "positive", "stiffness")])
    x, v, w = sp.symbols("x v w", real=True)
    return Model("seat", (x, v), (), (w,), [v, -cat.symbol("k") * x + w], cat, outputs={"acc": -cat.symbol("k") * x})


def broken():
    raise RuntimeError("no seat today")


def not_a_model():
    return 42
'''


def _cli(cwd, *args):
    import os
    import subprocess
    import sys
    from pathlib import Path
    env = dict(os.environ, PYTHONPATH=str(Path(__file__).resolve().parents[1]), MODELGEN_CACHE=str(cwd / "cache"))
    return subprocess.run([sys.executable, "-m", "modelgen", *args], capture_output=True, text=True, cwd=cwd,
                          env=env)


def test_cli_builds_and_checks_a_model_from_a_file_in_a_fresh_folder(tmp_path):
    (tmp_path / "seat.py").write_text(FACTORY_FILE)
    built = _cli(tmp_path, "build", "--model", "seat.py:make", "--out", "out")
    assert built.returncode == 0, built.stderr
    assert sorted(p.name for p in (tmp_path / "out" / "seat").iterdir()) == [
        "seat.h", "seat.json", "seat_lanes.c", "seat_model.c", "seat_simulate.c"]
    assert "seat: compiled" in built.stdout
    checked = _cli(tmp_path, "build", "--model", "seat.py:make", "--out", "out", "--check")
    assert checked.returncode == 0, checked.stderr
    assert "up to date (seat)" in checked.stdout
    (tmp_path / "out" / "seat" / "seat.json").write_text("{}\n")
    stale = _cli(tmp_path, "build", "--model", "seat.py:make", "--out", "out", "--check")
    assert stale.returncode != 0 and "out of date" in stale.stderr


@pytest.mark.parametrize("spec, message", [
    ("missing.py:make", "no such file 'missing.py'"),
    ("seat.py:broken", "broken() raised RuntimeError: no seat today"),
    ("seat.py:not_a_model", "not_a_model() returned an int, not a modelgen.Model"),
    ("seat.py:absent", "has no callable 'absent'"),
    ("no_such_package.mod:make", "cannot import module 'no_such_package.mod'"),
    ("nonsense", "not a registered model"),
])
def test_cli_names_a_bad_model_and_writes_nothing(tmp_path, spec, message):
    (tmp_path / "seat.py").write_text(FACTORY_FILE)
    result = _cli(tmp_path, "build", "--model", spec, "--out", "out")
    assert result.returncode != 0
    assert message in result.stderr
    assert not (tmp_path / "out").exists() and not (tmp_path / "cache").exists()


def test_cli_build_of_two_models_of_one_name_is_refused_and_writes_nothing(tmp_path, capsys):
    """Each model's sources go to a folder of its name: the second overwrote the first, silently."""
    from modelgen.cli import main
    (tmp_path / "two.py").write_text(FACTORY_FILE + "\n\ndef stiffer():\n    m = make()\n"
                                     "    return type(m)(m.name, m.states, m.inputs, m.road_inputs, 2 * m.rhs, m.catalogue)\n")
    code = main(["build", "--model", f"{tmp_path / 'two.py'}:make", "--model", f"{tmp_path / 'two.py'}:stiffer",
                 "--out", str(tmp_path / "out")])
    err = capsys.readouterr().err
    assert code == 2 and "'seat' named by more than one model" in err and not (tmp_path / "out").exists()
    code = main(["build", "--model", f"{tmp_path / 'two.py'}:make", "--model", f"{tmp_path / 'two.py'}:make",
                 "--out", str(tmp_path / "out")])
    assert code == 2 and "given twice" in capsys.readouterr().err and not (tmp_path / "out").exists()


def test_cli_build_of_one_s_own_model_without_out_writes_nothing_into_generated(tmp_path):
    """generated/ holds the registered models only: a folder of another there failed `reproduce` for good (its
    advice, `build`, did not remove it). The build is refused, naming --out, and nothing is written."""
    from modelgen.codegen.paths import GENERATED
    (tmp_path / "seat.py").write_text(FACTORY_FILE)
    try:
        result = _cli(tmp_path, "build", "--model", "seat.py:make")
        assert result.returncode == 2 and len(result.stderr.strip().splitlines()) == 1, result.stderr
        assert "'seat': not a registered model" in result.stderr and "--out DIR" in result.stderr
        assert not (GENERATED / "seat").exists()
        result = _cli(tmp_path, "build", "--model", "seat.py:make", "--out", str(GENERATED))
        assert result.returncode == 2 and not (GENERATED / "seat").exists()
    finally:
        import shutil
        shutil.rmtree(GENERATED / "seat", ignore_errors=True)


def test_cli_check_of_every_model_reports_a_stray_folder_beside_them(tmp_path, monkeypatch, capsys):
    """`build --check` of all the models in generated/ reports what `reproduce` refuses (a folder that is no
    model's); of one model, only that model's folder. (generated/ is a copy here, the command run in-process.)"""
    import shutil

    from modelgen.cli import main
    from modelgen.codegen import build as B
    folder = tmp_path / "generated"
    shutil.copytree(B.GENERATED, folder)
    monkeypatch.setattr(B, "GENERATED", folder)
    assert main(["build", "--check"]) == 0
    (folder / "my_model").mkdir()
    assert main(["build", "--check"]) == 2
    out = capsys.readouterr()
    assert "generated/my_model: stray folder, not a registered model; remove it" in out.out
    assert "removed by hand" in out.err
    assert main(["build", "--check", "--model", "vehicle7dof"]) == 0


def switching():
    """Every discontinuous function the printer must emit, in the right-hand side and the outputs."""
    cat = Catalogue("switching", [ParameterSpec("k", 4.0, "N/m", "positive", "stiffness"),
                                  ParameterSpec("g", 0.1, "m", "positive", "gap")])
    x, v, w = sp.symbols("x v w", real=True)
    k, g = cat.symbol("k"), cat.symbol("g")
    f = (-k * x - sp.Piecewise((10 * k * (x - g), x > g), (0, True)) - sp.Heaviside(-v) * v
         - sp.Abs(v) * v / 10 + sp.Min(x, g) - sp.Max(x, -g) + sp.sign(v) / 100 + w)
    return Model("switching", (x, v), (), (w,), [v, f], cat, outputs={"a": f, "s": sp.sign(x) * sp.Abs(v)})


def constructs():
    """What C prints otherwise than sympy means it, each once (an audit's findings): a floored Mod (C's fmod takes
    the dividend's sign), an integer of 2**64 or more (a C integer literal wraps), E (C99 has no M_E), the Abs of
    an integer-valued expression (C's int abs()), a condition that reads another Piecewise (sympy's ITE, printed
    true/false), and an exponent that is a parameter."""
    cat = Catalogue("constructs", [ParameterSpec("P", 1.0, "s", "positive", "period"),
                                   ParameterSpec("eps", 1e-10, "-", "positive", "small"),
                                   ParameterSpec("n", 1.5, "-", "positive", "damping exponent"),
                                   ParameterSpec("c", 2.0, "N s/m", "positive", "damping")])
    P, eps, n, c = cat.symbols
    x, v, y, phase_state = sp.symbols("x v y phase_state", real=True)
    phase = sp.Mod(modelgen.TIME - 0.75, P)
    rate = sp.Integer(10) ** 20 * eps ** 2                     # = 1 at the defaults
    stop = sp.Piecewise((x - 0.005, x > 0.005), (0, True))
    damper = sp.Piecewise((4 * c * v, sp.And(stop > 0, v > 0)), (c * v, True))
    dv = -100 * x - c * sp.Abs(v) ** n * sp.sign(v) - damper + sp.E * sp.Abs(sp.sign(x - 0.005)) / 100
    return Model("constructs", (x, v, y, phase_state), (), (), [v, dv, -rate * y, phase], cat,
                 outputs={"phase": phase, "rate": rate, "e": sp.E + 0 * x, "engaged": sp.Abs(sp.sign(stop))})


def test_c_prints_modulo_large_integers_e_integer_abs_nested_conditions_and_parameter_exponents_as_sympy_means(
        cache_dir):
    model = constructs()
    c = modelgen.simulate(model, None, 1.0, dt=1e-3, x0={"x": 0.02, "y": 1.0})
    t = c.t
    np.testing.assert_allclose(c["phase"], np.mod(t - 0.75, 1.0), rtol=0, atol=1e-15)      # [0.25, 0.251, ...]
    assert (c["rate"] == 1.0).all() and (c["e"] == np.e).all()
    np.testing.assert_allclose(c["y"], np.exp(-t), rtol=1e-12)
    assert set(np.unique(c["engaged"])) == {0.0, 1.0}                 # the stop engaged and not, in the run
    ref = modelgen.simulate(model, None, 1.0, dt=1e-3, x0={"x": 0.02, "y": 1.0}, backend="numpy")
    for name in ("x", "v", "phase_state"):
        np.testing.assert_allclose(c[name], ref[name], rtol=1e-12, atol=1e-15)


def test_floor_mod_and_frac_are_differentiated_where_they_are_smooth(cache_dir):
    """sympy leaves d floor(x)/dx unevaluated, which neither C nor numpy prints (both backends failed to build the
    Jacobian). Between the steps of floor, Mod and frac: C equals numpy, and the sensitivity to k, whose
    equations hold the Jacobian, is the central difference of the runs."""
    cat = Catalogue("quantised", [ParameterSpec("q", 0.01, "m", "positive", "quantum"),
                                  ParameterSpec("k", 3.0, "1/s", "positive", "gain")])
    q, k = cat.symbols
    x, y = sp.symbols("x y", real=True)
    model = Model("quantised", (x, y), (), (), [-k * q * sp.floor(x / q) + sp.frac(modelgen.TIME) - 0.5,
                                                -y + sp.Mod(x, q)], cat)
    kw = dict(dt=1e-3, x0=[0.1, 0.0])
    c, ref = (modelgen.simulate(model, None, 1.0, backend=b, **kw) for b in ("c", "numpy"))
    np.testing.assert_allclose(c["x"], ref["x"], rtol=1e-13)
    np.testing.assert_allclose(c["y"], ref["y"], rtol=1e-12, atol=1e-16)
    assert c.states["x"][-1] < 0.09 and modelgen.load(model, verbose=False).jacobian(0.0, [0.1, 0.0])[0, 0] == 0.0
    sens = modelgen.simulate(model, None, 1.0, sensitivities=["k"], **kw).sensitivities["k"]["x"]
    h = 1e-6
    up, down = (modelgen.simulate(model, None, 1.0, params={"k": 3.0 + d}, **kw)["x"] for d in (h, -h))
    roundoff = 10 * np.finfo(float).eps * np.abs(up).max() / h            # the difference quotient's own error
    np.testing.assert_allclose(sens, (up - down) / (2 * h), rtol=1e-6, atol=roundoff)


def test_a_parameter_named_like_numpy_s_own_names_shadows_nothing_in_the_numpy_backend(cache_dir):
    """A parameter ``pi`` replaced the constant pi in the lambdified functions (``evaluate_rhs``, the README's
    reference, and the linearisation's numbers); one named ``sin``, ``exp`` or ``sqrt`` was called as the function."""
    x = sp.Symbol("x", real=True)
    for name in ("pi", "sin", "exp", "sqrt"):
        cat = Catalogue(f"named {name}", [ParameterSpec(name, 0.5, "-", "positive", "a gain")])
        p = cat.symbol(name)
        model = Model(f"named_{name}", (x,), (), (), [-sp.pi * x + p * sp.sin(x) + sp.exp(-x) * sp.sqrt(1 + x ** 2)],
                      cat, outputs={"o": sp.pi * x + p})
        exact = -np.pi + 0.5 * np.sin(1.0) + np.exp(-1.0) * np.sqrt(2.0)
        assert model.evaluate_rhs(0.0, [1.0], [], [])[0] == pytest.approx(exact, rel=1e-15)
        from modelgen.simulation.backends import numpy_model
        ref = numpy_model(model)
        assert ref.rhs(0.0, [1.0])[0] == pytest.approx(exact, rel=1e-15)
        assert ref.outputs(0.0, [1.0])["o"] == pytest.approx(np.pi + 0.5, rel=1e-15)
        # a labelled matrix's numbers too (the linearisation's, which lqr, the frequency responses and the linear
        # method read)
        from modelgen.symbolic.model import LabelledMatrix
        matrix = LabelledMatrix("M", sp.Matrix([[sp.pi + p, sp.sqrt(p) * sp.exp(sp.pi)]]), ["r"], ["c1", "c2"], cat)
        np.testing.assert_allclose(matrix.numeric(), [[np.pi + 0.5, np.sqrt(0.5) * np.exp(np.pi)]], rtol=1e-15)


@pytest.mark.parametrize("factory", [switching, modelgen.quarter_car, constructs])
def test_generated_c_compiles_warning_free_with_wall_wextra(tmp_path, factory):
    import subprocess
    from modelgen.codegen.build import find_compiler
    model = factory()
    build(model, out=tmp_path)
    folder = tmp_path / model.name
    for source in sorted(folder.glob("*.c")):
        proc = subprocess.run(find_compiler() + ["-std=c99", "-Wall", "-Wextra", "-Werror", f"-I{folder}", "-c",
                                                 str(source), "-o", str(tmp_path / "out.o")],
                              capture_output=True, text=True)
        assert proc.returncode == 0 and not proc.stderr, proc.stderr


def test_discontinuous_physics_in_c_matches_numpy_either_side_of_every_switch(cache_dir):
    model = switching()
    c = modelgen.load(model, verbose=False)
    from modelgen.simulation.backends import numpy_model
    ref = numpy_model(model)
    for point in ([0.2, -0.3], [-0.2, 0.3], [0.05, 0.0], [0.1, 1e-9], [-0.15, -1e-9]):
        assert c.rhs(0.0, point) == pytest.approx(ref.rhs(0.0, point), rel=1e-14, abs=1e-15)
        assert c.jacobian(0.0, point) == pytest.approx(ref.jacobian(0.0, point), rel=1e-14, abs=1e-15)
        assert c.outputs(0.0, point) == pytest.approx(ref.outputs(0.0, point), rel=1e-14, abs=1e-15)
    # the Jacobian drops the DiracDelta of the switches: at x > g, d/dx of -k x, the stop, Min(x, g) = g, -Max(x, -g) = -x
    assert c.jacobian(0.0, [0.2, -0.3])[1, 0] == pytest.approx(-4.0 - 40.0 + 0.0 - 1.0, rel=1e-14)


def _one_state(name="x", rhs=None, outputs=None, model="bad"):
    cat = Catalogue("bad", [ParameterSpec("k", 4.0, "N/m", "positive", "k")])
    x = sp.Symbol(name, real=True)
    return Model(model, (x,), (), (), [(-cat.symbol("k") * x) if rhs is None else rhs(x)], cat, outputs=outputs)


_S = sp.Symbol("s")


@pytest.mark.parametrize("make, message", [
    (lambda: _one_state("int"), "state name 'int' of model 'bad' is a C keyword"),
    (lambda: _one_state("t"), "state name 't' of model 'bad' is the generated name of time"),
    (lambda: _one_state("a*/b"), r"state name 'a\*/b' of model 'bad' is not a C identifier"),
    (lambda: _one_state(model="2fast"), "model name '2fast' is not a C identifier"),
    (lambda: _one_state(rhs=lambda x: sp.Integral(x * _S, (_S, 0, 1))),
     r"rhs\[0\] \(dx/dt\) of model 'bad' contains Integral\(s\*x, \(s, 0, 1\)\), which has no C form"),
    (lambda: _one_state(outputs={"y": sp.Function("f")(sp.Symbol("x", real=True))}),
     "output 'y' of model 'bad' contains f\\(x\\), which has no C form"),
    (lambda: _one_state(rhs=lambda x: -sp.besselj(0, x)),
     r"rhs\[0\] \(dx/dt\) of model 'bad' contains besselj\(0, x\): the C printer has no form for besselj"),
])
def test_a_model_that_cannot_be_emitted_is_named_and_nothing_is_written(tmp_path, cache_dir, make, message):
    model = make()
    with pytest.raises(ValueError, match=message):
        build(model, out=tmp_path / "out")
    with pytest.raises(ValueError, match=message):
        modelgen.load(model, verbose=False)
    assert not (tmp_path / "out").exists() and not cache_dir.exists()


def test_a_model_is_refused_at_construction_for_unknown_symbols_and_a_wrong_count():
    x, y = sp.symbols("x y", real=True)
    cat = Catalogue("bad", [ParameterSpec("k", 4.0, "N/m", "positive", "k")])
    with pytest.raises(ValueError, match=r"rhs of model 'bad' uses unknown symbols: \['y'\]"):
        Model("bad", (x,), (), (), [y], cat)
    with pytest.raises(ValueError, match="`rhs` has 2 entries for 1 states"):
        Model("bad", (x,), (), (), [x, x], cat)


def test_the_readme_own_model_section_runs_in_a_fresh_folder_and_is_short(tmp_path):
    import os
    import re
    import subprocess
    import sys
    from pathlib import Path
    root = Path(__file__).resolve().parents[1]
    section = (root / "README.md").read_text().split("## Your own model", 1)[1].split("\n## ", 1)[0]
    code = re.search(r"```python\n(.*?)```", section, re.S).group(1)
    assert len(code.splitlines()) <= 40
    (tmp_path / "own.py").write_text(code)
    env = dict(os.environ, PYTHONPATH=str(root), MODELGEN_CACHE=str(tmp_path / "cache"), MPLBACKEND="Agg")
    proc = subprocess.run([sys.executable, "own.py"], cwd=tmp_path, capture_output=True, text=True, env=env)
    assert proc.returncode == 0, proc.stderr
    from test_readme import check_prints
    check_prints(code, proc.stdout)                     # it prints what its comments show
    assert (tmp_path / "seat.png").stat().st_size > 0
    assert sorted(f.name for f in (tmp_path / "my_generated" / "seat").iterdir()) == [
        "seat.h", "seat.json", "seat_lanes.c", "seat_model.c", "seat_simulate.c"]


def test_crosscheck_of_a_user_linearisation_against_a_hand_derivation_in_json_and_toml(tmp_path):
    import json
    crosscheck = modelgen.crosscheck
    lin = modelgen.quarter_car().linearise()
    A = [[str(e) for e in row] for row in lin.A.expr.tolist()]
    assert crosscheck(lin, {"A": A}).agrees
    A[1][0] = "-k_s/m_u"                                   # a slip of the pen: the wrong mass
    (tmp_path / "hand.json").write_text(json.dumps({"A": A}))
    result = crosscheck(lin, tmp_path / "hand.json")
    assert result.compared == {"A": 25}
    [d] = result.differences
    assert (d.matrix, d.row, d.col, d.row_label, d.col_label) == ("A", 2, 1, "z_sd", "z_s")
    assert "A[2,1] (z_sd, z_s): printed -k_s/m_u" in result.report()
    # the thesis's verdicts and evidence: the wrong mass is exchanged, and the rest of its row divides by m_s
    assert d.verdict == "misprint"
    assert "m_s and m_u exchanged" in "; ".join(d.evidence)
    assert "divides by m_u where every other printed entry of row 2 uses m_s" in "; ".join(d.evidence)
    B2 = "B2 = [[0], [0], [0], [0], [1]]\n"
    (tmp_path / "hand.toml").write_text(B2)
    assert crosscheck(lin, tmp_path / "hand.toml").agrees
    with pytest.raises(modelgen.ParameterError, match=r"matrices \['Q'\] that the linearisation has not"):
        crosscheck(lin, {"Q": [[1]]})
    with pytest.raises(modelgen.ShapeError, match="printed B2 is 1x1"):
        crosscheck(lin, {"B2": [[1]]})
    with pytest.raises(modelgen.ParameterError, match=r"B2\[5,1\] = 'm_x' uses 'm_x', which is not a parameter"):
        crosscheck(lin, {"B2": [[0], [0], [0], [0], ["m_x"]]})


def test_a_matrix_printed_as_numbers_is_compared_at_the_defaults_to_the_digits_printed(tmp_path):
    """Numbers pasted from a paper mean the entries at the defaults, rounded: they agree when within half a unit of
    their last digit (before, every number was also compared at random parameter sets and found to differ), and
    an entry off by more is a difference whose evidence is the defaults alone."""
    import json
    lin = modelgen.quarter_car().linearise()
    A = lin.A.numeric()
    rounded = [[float(f"{e:.5g}") for e in row] for row in A]           # five digits, as a table prints them
    assert any(r != e for r, e in zip(np.ravel(rounded), A.ravel()))    # (some entries really rounded)
    assert modelgen.crosscheck(lin, {"A": rounded}).agrees
    (tmp_path / "numbers.json").write_text(json.dumps({"A": [[f"{e:.5g}" for e in row] for row in A]}))
    assert modelgen.crosscheck(lin, tmp_path / "numbers.json").agrees   # strings of numbers too
    off = [row[:] for row in rounded]
    i, j = next((i, j) for i in range(5) for j in range(5) if A[i, j] != 0)
    off[i][j] = float(f"{A[i, j] * 1.001:.5g}")                         # beyond the printed digits
    [d] = modelgen.crosscheck(lin, {"A": off}).differences
    assert (d.row, d.col) == (i + 1, j + 1) and "unequal at 1 of 1 parameter sets" in d.evidence[0]
    with pytest.raises(modelgen.ParameterError, match=r"printed A\[1,1\] = True is a truth value, not a number"):
        modelgen.crosscheck(lin, {"A": [[True] + row[1:] for row in rounded[:1]] + rounded[1:]})
    # an integer as written is exact: a structural zero typed as 0 still shows a lost term; sympy entries (a bare
    # parameter symbol among them) are expressions, not truth values
    k, zero = next((k, (i, j)) for k in lin.A.catalogue.symbols for (i, j), e in np.ndenumerate(np.array(
        lin.A.expr.tolist(), dtype=object)) if e == 0)
    lost = lin.A.expr.tolist()
    lost[zero[0]][zero[1]] = k                                     # the derived entry 0, printed as a parameter
    [d] = modelgen.crosscheck(lin, {"A": sp.Matrix(lost)}).differences
    assert (d.row, d.col) == (zero[0] + 1, zero[1] + 1)
    exact = [[float(f"{e:.5g}") for e in row] for row in A]
    i, j = next((i, j) for i in range(5) for j in range(5) if 0 < abs(A[i, j] - round(A[i, j])) < 0.5)
    exact[i][j] = int(round(A[i, j]))                              # within 0.5, but an integer is exact
    assert [(d.row, d.col) for d in modelgen.crosscheck(lin, {"A": exact}).differences] == [(i + 1, j + 1)]


def test_stated_frequencies_decide_an_entry_the_structure_does_not():
    """A stiffness off by a factor: the measured natural frequencies say which side is right."""
    from modelgen.linear.crosscheck import MISPRINT, MODEL_DIFFERENCE, UNDECIDED, undamped_frequencies
    from modelgen.thesis.crosscheck import Difference as ThesisDifference
    lin = modelgen.quarter_car().linearise()
    A = [[str(e) for e in row] for row in lin.A.expr.tolist()]
    A[3][2] = "-(k_s + 2*k_t)/m_u"                         # twice the tyre stiffness in one entry
    [alone] = modelgen.crosscheck(lin, {"A": A}).differences
    assert alone.verdict == UNDECIDED and "natural frequencies become" in "; ".join(alone.evidence)
    derived = undamped_frequencies(lin.A.numeric())
    A_printed = lin.A.numeric().copy()
    cat = lin.A.catalogue
    A_printed[3, 2] = float(sp.sympify(A[3][2], locals={str(s): s for s in cat.symbols})
                            .xreplace(cat.defaults().symbol_values()))
    printed = undamped_frequencies(A_printed)
    assert not np.allclose(derived, printed, rtol=0.01)
    [d] = modelgen.crosscheck(lin, {"A": A}, stated_frequencies=derived).differences
    assert d.verdict == MISPRINT
    [p] = modelgen.crosscheck(lin, {"A": A, "stated_frequencies": list(printed)}).differences
    assert p.verdict == MODEL_DIFFERENCE and isinstance(p, ThesisDifference)
    with pytest.raises(modelgen.ParameterError, match="`stated_frequencies` must be positive"):
        modelgen.crosscheck(lin, {"A": A}, stated_frequencies=[-1.0])


def test_cli_crosscheck_of_a_model_from_a_file_against_printed_matrices(tmp_path):
    import json
    (tmp_path / "seat.py").write_text(FACTORY_FILE)
    (tmp_path / "good.json").write_text(json.dumps({"A": [[0, 1], ["-k", 0]], "B2": [[0], [1]]}))
    (tmp_path / "bad.toml").write_text('A = [[0, 1], ["-2*k", 0]]\n')
    good = _cli(tmp_path, "crosscheck", "--model", "seat.py:make", "--printed", "good.json")
    assert good.returncode == 0, good.stderr
    assert "6 printed entries compared, 0 differ" in good.stdout
    assert "  A            4 compared,  0 differ" in good.stdout and "  B2           2 compared,  0 differ" in good.stdout
    bad = _cli(tmp_path, "crosscheck", "--model", "seat.py:make", "--printed", "bad.toml")
    assert bad.returncode == 1
    assert "A(2,1)  v, x    -2*k     -k       undecided" in bad.stdout
    assert "the printed entry is 2 times the derived one" in bad.stdout
    assert max(map(len, bad.stdout.splitlines())) <= 100
    alone = _cli(tmp_path, "crosscheck", "--model", "seat.py:make")
    assert alone.returncode != 0 and "--model and --printed go together" in alone.stderr


def test_cli_matrices_of_a_model_from_a_file(tmp_path):
    import json
    (tmp_path / "seat.py").write_text(FACTORY_FILE)
    result = _cli(tmp_path, "matrices", "--model", "seat.py:make", "--format", "json")
    assert result.returncode == 0, result.stderr
    data = json.loads(result.stdout)
    assert data["A"] == [[0.0, 1.0], [-4.0, 0.0]] and data["B2"] == [[0.0], [1.0]] and data["states"] == ["x", "v"]
    text = _cli(tmp_path, "matrices", "--model", "seat.py:make")
    assert text.returncode == 0 and "A (2x2)" in text.stdout and "B1 (2x0)" in text.stdout


def _many_inputs(n_w=6):
    """x_k' = -a_k x_k + w_k, k = 1..n_w: more disturbance inputs than a vehicle's four tyres, none integrated."""
    cat = Catalogue("many", [ParameterSpec(f"a{k}", 1.0 + k, "1/s", "positive", "rate") for k in range(n_w)])
    xs = sp.symbols(f"x0:{n_w}", real=True)
    ws = sp.symbols(f"w0:{n_w}", real=True)
    rhs = [-cat.symbol(f"a{k}") * xs[k] + ws[k] for k in range(n_w)]
    return Model("many_inputs", xs, (), ws, rhs, cat, outputs={"total": sum(xs)})


def _states(run):
    return np.column_stack([run.states[f"x{k}"] for k in range(6)])


@pytest.mark.compiler
def test_sampled_inputs_run_in_the_generated_loops_as_numpy_interp_reads_them(cache_dir):
    """A SampledInput in C: the same trajectory as the numpy backend (np.interp) and as the exact solution."""
    model = _many_inputs()
    t = np.array([0.0, 0.013, 0.05, 0.2, 0.31])
    rng = np.random.default_rng(3)
    values = rng.uniform(-1, 1, (6, t.size))
    road = modelgen.SampledInput(t, values)
    for method in ("rk4", "kutta-merson"):
        c = modelgen.simulate(model, road, 0.4, dt=1e-3, method=method)
        py = modelgen.simulate(model, road, 0.4, dt=1e-3, method=method, backend="numpy")
        assert c.stats.backend == "c"
        np.testing.assert_allclose(_states(c), _states(py), rtol=1e-12, atol=1e-14)
    # the exact response of x' = -a x + w to a w linear between samples (and held after the last)
    fine = modelgen.simulate(model, road, 0.4, dt=1e-4, method="rk4")
    from scipy.integrate import solve_ivp
    a = 1.0 + np.arange(6)
    ref = solve_ivp(lambda s, x: -a * x + np.array([np.interp(s, t, v) for v in values]), (0, 0.4), np.zeros(6),
                    method="DOP853", rtol=1e-12, atol=1e-14, t_eval=fine.t, max_step=1e-3)
    scale = np.max(np.abs(ref.y))
    assert np.max(np.abs(_states(fine).T - ref.y)) <= 1e-6 * scale
    # road=None is every input zero, also for six inputs in the generated loop
    rest = modelgen.simulate(model, None, 0.1, dt=1e-3, x0=np.ones(6))
    np.testing.assert_allclose(_states(rest)[-1], np.exp(-a * 0.1), rtol=1e-9)
    with pytest.raises(modelgen.ShapeError, match="gives 5 disturbance inputs"):
        modelgen.simulate(model, modelgen.SampledInput(t, values[:5]), 0.1, dt=1e-3)


def test_a_printed_entry_is_parsed_only_if_it_is_arithmetic_on_the_parameters(tmp_path):
    """sympify evaluates Python: an entry is read only if it is numbers, parameter names and arithmetic."""
    import json
    lin = modelgen.quarter_car().linearise()
    A = [[str(e) for e in row] for row in lin.A.expr.tolist()]
    marker = tmp_path / "ran"
    for bad, message in [(f"__import__('pathlib').Path('{marker}').touch()", "uses '__import__'"),
                         ("f(k_s)", "uses 'f', which is not a parameter"), ("k_s.real", "is not a number"),
                         ("1/(k_s - k_s)", "is not a finite real number"),
                         ("sqrt(-k_s)", "is not a real number")]:
        A[1][0] = bad
        (tmp_path / "hand.json").write_text(json.dumps({"A": A}))
        with pytest.raises(modelgen.ParameterError, match=message):
            modelgen.crosscheck(lin, tmp_path / "hand.json")
    assert not marker.exists()


def quarter_car_by_height(name="qcar_height"):
    """A quarter car whose road input is the road's height itself (``k_t (z_r - z_u)``), not its rate."""
    cat = Catalogue(f"{name} parameters", [
        ParameterSpec("m_s", 250.0, "kg", "positive", "sprung mass"),
        ParameterSpec("m_u", 35.0, "kg", "positive", "unsprung mass"),
        ParameterSpec("k_s", 16000.0, "N/m", "positive", "spring"),
        ParameterSpec("c_s", 1000.0, "N s/m", "nonnegative", "damper"),
        ParameterSpec("k_t", 160000.0, "N/m", "positive", "tyre")])
    ms, mu, ks, cs, kt = (cat.symbol(n) for n in cat)
    zs, vs, zu, vu, z_r = sp.symbols("z_s v_s z_u v_u z_r", real=True)
    fs = ks * (zu - zs) + cs * (vu - vs)
    return Model(name, (zs, vs, zu, vu), (), (z_r,), [vs, fs / ms, vu, (-fs + kt * (z_r - zu)) / mu], cat,
                 outputs={"acceleration": fs / ms})


@pytest.mark.parametrize("backend", ["c", "numpy"])
def test_a_user_model_s_parameter_rules_hold_on_either_backend(cache_dir, backend):
    """Its catalogue's rules reach the compiled backend through the generated metadata: a negative or zero mass, a
    negative damping are refused naming the parameter, one by one, in a batch's table and in a sweep, as on numpy."""
    from modelgen.errors import ParameterError
    q = quarter_car_by_height()
    b = modelgen.load(q, verbose=False) if backend == "c" else modelgen.simulation.backends.as_backend(q, "numpy")
    assert [b.catalogue[n].rule for n in b.parameter_names] == [q.catalogue[n].rule for n in q.catalogue]
    assert [b.catalogue[n].unit for n in b.parameter_names] == [q.catalogue[n].unit for n in q.catalogue]
    kw = dict(dt=1e-3, x0=[0.02, 0.0, 0.0, 0.0], backend=backend)
    for bad, message in (({"m_s": -250.0}, "parameter 'm_s' must be positive"),
                         ({"m_s": 0.0}, "parameter 'm_s' must be positive"),
                         ({"c_s": -1.0}, "parameter 'c_s' must be non-negative")):
        with pytest.raises(ParameterError, match=message):
            modelgen.simulate(q, None, 0.1, params=bad, **kw)
        vector = b.parameter_vector()
        vector[b.parameter_names.index(next(iter(bad)))] = next(iter(bad.values()))
        with pytest.raises(ParameterError, match=message):
            modelgen.simulate_batch(q, None, 0.1, params=[b.parameter_vector(), vector], **kw)
    pytest.importorskip("pandas")
    frame = modelgen.sweep(q, None, 0.1, dt=1e-3, params={"m_s": [250.0, -250.0]}, x0=[0.02, 0.0, 0.0, 0.0],
                           metrics={"peak": lambda r: float(np.max(np.abs(r.states["z_s"])))}, backend=backend,
                           progress=False)
    assert frame["status"].tolist() == ["ok", "ParameterError"]


def test_a_road_is_refused_for_a_model_that_reads_its_road_input_as_a_height(cache_dir):
    """A road gives the rates of the heights under the tyres; a model without a road-height state would read the
    rate as its height (a 5 cm bump lifted this car 27 cm; an ideal step, rate zero, moved nothing): refused, with
    the ways that are right. Its heights as a SampledInput give what solve_ivp gives the same equations."""
    from scipy.integrate import solve_ivp

    from modelgen.errors import ParameterError
    q = quarter_car_by_height()
    bump = modelgen.SlantedBump(height=0.05)
    for road in (bump, modelgen.Step(height=0.05), modelgen.SampledRoad(t=[0.0, 1.0, 2.0],
                                                                      heights_table=np.zeros((4, 3)))):
        for method in ("rk4", "linear"):
            with pytest.raises(ParameterError, match=r"'z_r' are not the rate of a road-height state.*"
                                                     r"SampledInput\(t, road.heights\(t\)\[:1\]\)"):
                modelgen.simulate(q, road, 1.0, dt=1e-3, method=method)
    t = np.linspace(0.0, 1.5, 1501)
    heights = bump.heights(t)[:1]
    run = modelgen.simulate(q, modelgen.SampledInput(t, heights), 1.5, dt=1e-3)
    p = q.catalogue.defaults()
    ms, mu, ks, cs, kt = (p[n] for n in ("m_s", "m_u", "k_s", "c_s", "k_t"))

    def f(time, x):
        fs = ks * (x[2] - x[0]) + cs * (x[3] - x[1])
        return [x[1], fs / ms, x[3], (-fs + kt * (np.interp(time, t, heights[0]) - x[2])) / mu]

    ref = solve_ivp(f, (0.0, 1.5), np.zeros(4), t_eval=run.t, rtol=1e-10, atol=1e-12, max_step=1e-3)
    assert np.max(np.abs(run.states["z_s"] - ref.y[0])) < 1e-6 * np.max(np.abs(ref.y[0]))
    assert 0.005 < np.max(np.abs(run.states["z_s"])) < 0.05          # a 5 cm bump, not 27 cm
    # the bundled quarter car integrates its road height from the rate: the road is its own
    assert modelgen.simulate(modelgen.quarter_car(), bump, 1.0, dt=1e-3).t[-1] == pytest.approx(1.0)
    with pytest.raises(ParameterError, match="has no road inputs"):
        modelgen.simulate(Model("no_road", (sp.Symbol("x", real=True),), (), (), [-sp.Symbol("x", real=True)],
                                Catalogue("none", [])), bump, 0.1, dt=1e-3, x0=[1.0])


def test_the_linear_method_runs_a_user_model_without_a_road(cache_dir):
    """road=None on the linear method (its inputs a zero row per time): the linear model's RK4 steps, as the
    compiled RK4 loop takes them."""
    q = quarter_car_by_height("qcar_linear")
    kw = dict(dt=1e-3, x0=[0.02, 0.0, 0.0, 0.0])
    linear = modelgen.simulate(q, None, 1.0, method="linear", **kw)
    rk4 = modelgen.simulate(q, None, 1.0, method="rk4", **kw)
    assert np.max(np.abs(linear.states["z_s"] - rk4.states["z_s"])) < 1e-12
    assert np.max(np.abs(linear.states["z_s"])) == pytest.approx(0.02)


def test_a_name_that_is_no_model_and_no_folder_is_called_unknown_with_the_closest_name(cache_dir):
    from modelgen.errors import BuildError
    with pytest.raises(BuildError, match=r"unknown model 'vehicle7dof_onof'; did you mean 'vehicle7dof_onoff'\? "
                                         r"\(known: vehicle7dof, "):
        modelgen.load("vehicle7dof_onof", verbose=False)
    with pytest.raises(BuildError, match=r"unknown model 'quartercar' \(known: "):
        modelgen.load("quartercar", verbose=False)


@pytest.mark.parametrize("backend", ["numpy", "c"])
def test_no_road_runs_a_model_with_a_road_height_state_beside_another_disturbance(cache_dir, backend):
    """road=None is every input zero for any model: the zero road made for it is not refused as a caller's road
    would be. z'' = -k/m z from z = 0.01 at rest: 0.01 cos(w t)."""
    cat = Catalogue("mixed", [ParameterSpec("m", 2.0, "kg", "positive", "mass"),
                              ParameterSpec("k", 50.0, "N/m", "positive", "spring")])
    m, k = cat.symbol("m"), cat.symbol("k")
    z, v, z_r, zd_r, F_w = sp.symbols("z v z_r zd_r F_w", real=True)
    model = Model("mixed", (z, v, z_r), (), (zd_r, F_w), [v, (k * (z_r - z) + F_w) / m, zd_r], cat)
    run = modelgen.simulate(model, None, 0.5, dt=1e-3, x0=[0.01, 0.0, 0.0], backend=backend)
    assert np.max(np.abs(run.states["z"] - 0.01 * np.cos(5.0 * run.t))) < 1e-10
    from modelgen.errors import ParameterError
    with pytest.raises(ParameterError, match="'F_w' are not the rate of a road-height state"):
        modelgen.simulate(model, modelgen.SlantedBump(height=0.05), 0.5, dt=1e-3, backend=backend)


def test_a_linear_system_s_road_states_are_one_per_disturbance_input():
    from modelgen.errors import ParameterError
    from modelgen.linear.system import LinearSystem
    args = (np.zeros((3, 3)), np.zeros((3, 2)), np.eye(3), np.zeros((3, 2)), ("a", "b", "c"), ("zd_r", "F_w"),
            ("a", "b", "c"))
    for bad in ((2,), (2, 3), (2, -2)):
        with pytest.raises(ParameterError, match="`road_states` must give each of the 2 disturbance inputs"):
            LinearSystem(*args, road_states=bad)
    assert LinearSystem(*args, road_states=(2, -1)).road_states == (2, -1)


def test_check_of_a_folder_of_one_s_own_compares_the_registered_models_and_leaves_the_others(tmp_path):
    (tmp_path / "seat.py").write_text(FACTORY_FILE)
    assert _cli(tmp_path, "build", "--no-compile", "--out", "gen").returncode == 0
    assert _cli(tmp_path, "build", "--no-compile", "--model", "seat.py:make", "--out", "gen").returncode == 0
    checked = _cli(tmp_path, "build", "--check", "--out", "gen")
    assert checked.returncode == 0, checked.stdout + checked.stderr


def test_generate_takes_models_as_any_iterable_and_a_registered_model_object_into_generated(tmp_path, monkeypatch):
    """A generator of models is rendered (it was used up by the check before); a Model that is a registered one by
    name may go to generated/ (what it writes there, `build --check` compares). generated/ is a copy here: a test
    that wrote into the repository's own would mend a stale folder that the regeneration test must catch."""
    import shutil

    from modelgen.codegen import build as B
    written = B.generate((m for m in [decay(1, name="toy_gen")]), tmp_path / "own")
    assert len(written) == 5
    folder = tmp_path / "generated"
    shutil.copytree(B.GENERATED, folder)
    monkeypatch.setattr(B, "GENERATED", folder)
    from modelgen.errors import BuildError
    with pytest.raises(BuildError, match="'toy_gen': not a registered model"):
        B.generate([decay(1, name="toy_gen")])
    assert B.generate([modelgen.vehicle7dof()]) and B.check(["vehicle7dof"], folder) == ""
    assert not (folder / "toy_gen").exists()


def test_metadata_with_a_rule_or_unit_that_is_not_text_is_refused_by_name():
    from modelgen.errors import ParameterError
    from modelgen.parameters import catalogue_from_names
    with pytest.raises(ParameterError, match=r"unknown rule \['positive'\] for parameter 'a'"):
        catalogue_from_names("tampered", ["a"], [1.0], rules=[["positive"]])
    with pytest.raises(ParameterError, match="the unit of parameter 'a' must be text"):
        catalogue_from_names("tampered", ["a"], [1.0], rules=["positive"], units=[3])


def test_an_operating_point_that_sets_a_state_twice_is_refused():
    q = decay(1, name="twice")
    x = q.states[0]
    with pytest.raises(ValueError, match="`about` of 'twice' sets 'x' twice"):
        q.linearise(about={"x": 0.0, x: 0.0})


def test_a_sweep_of_one_s_own_model_without_metrics_says_the_default_is_not_its(cache_dir):
    """The registered default (the thesis's five, for the 7-DOF vehicle) read what this model has not: the message
    says they were the default, not asked for, and how to give its own."""
    pytest.importorskip("pandas")
    import modelgen.thesis.sweep_metrics  # noqa: F401  (registers the default)
    from modelgen.errors import ParameterError
    q = quarter_car_by_height("qcar_sweep")
    with pytest.raises(ParameterError, match=r"\(38 in all\)'\], which model 'qcar_sweep' does not have; no "
                                             r"`metrics` was given and these are the registered default"):
        modelgen.sweep(q, None, 0.1, dt=1e-3, params={"k_s": [1e4, 2e4]}, progress=False)
    frame = modelgen.sweep(q, None, 0.1, dt=1e-3, params={"k_s": [1e4, 2e4]}, x0={"z_s": 0.02}, progress=False,
                           metrics={"peak": lambda r: float(np.max(np.abs(r["z_s"])))})
    assert frame["peak"].tolist() == [0.02, 0.02]


def test_signal_metrics_of_any_model_against_the_closed_form(cache_dir):
    """``peak:x``, ``rms:y`` and ``final:x`` of x' = -a x from x = 1 (y = 3 x): 1, the root mean square of 3 e^(-a t)
    (the trapezoid rule on the recorded grid, and within its error of the integral's closed form) and e^(-a T)."""
    pytest.importorskip("pandas")
    import pickle

    from modelgen.errors import ParameterError
    from modelgen.simulation.sweep import SignalMetric
    model, T = decay(1, name="toy_signals"), 1.0
    frame = modelgen.sweep(model, None, T, dt=1e-3, params={"a": [1.0, 2.0]}, x0={"x": 1.0}, progress=False,
                           metrics=["peak:x", "rms:y", "final:x"])
    t = np.linspace(0.0, T, 1001)
    for a, row in zip((1.0, 2.0), frame.to_dict(orient="records")):
        assert row["peak:x"] == pytest.approx(1.0, rel=1e-15)
        assert row["final:x"] == pytest.approx(np.exp(-a * T), rel=1e-10)
        sampled = np.sqrt(np.trapezoid((3 * np.exp(-a * t)) ** 2, t) / T)
        assert row["rms:y"] == pytest.approx(sampled, rel=1e-10)
        exact = 3 * np.sqrt((1 - np.exp(-2 * a * T)) / (2 * a * T))
        assert row["rms:y"] == pytest.approx(exact, rel=(2 * a) ** 2 * 1e-6 / 12 + 1e-12)   # the trapezoid's bound
    assert pickle.loads(pickle.dumps(SignalMetric("rms", "y"))) == SignalMetric("rms", "y")
    with pytest.raises(ParameterError, match=r"unknown metric 'max:x' \(known: .*peak:NAME, rms:NAME, final:NAME\)"):
        modelgen.sweep(model, None, T, dt=1e-3, params={"a": [1.0]}, metrics=["max:x"], progress=False)
    with pytest.raises(ParameterError, match=r"metrics \['peak:q'\] read \['q'\], which model 'toy_signals'"):
        modelgen.sweep(model, None, T, dt=1e-3, params={"a": [1.0]}, metrics=["peak:q"], progress=False)
