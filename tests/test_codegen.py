"""The C generator: printing, CSE, templates, determinism, and generated C against numpy."""

from __future__ import annotations

import json
import os
import subprocess
import sys

import jinja2
import numpy as np
import pytest
import sympy as sp

from _codegen_support import copy_templates, needs_compiler, toy_model
from modelgen.codegen import build
from modelgen.codegen import constants
from modelgen.codegen import render as codegen
from modelgen.codegen.paths import SOURCE_TREE
from modelgen.codegen.blocks import CodeBlock, CPrinter, cse_block, shared_cse
from modelgen.codegen.render import count_flops, describe, function_body, lane_form, render, small_angle_test
from modelgen.symbolic.semiactive import onoff_vehicle
from modelgen.symbolic.vehicle7dof import TRACKING_STATES, vehicle7dof

x, y = sp.symbols("x y", real=True)
SLOTS = {x: "x[0]", y: "x[1]"}


def c(expr):
    return CPrinter(SLOTS).doprint(expr)


@pytest.mark.parametrize("expr, text", [
    (x ** 2, "(x[0]*x[0])"),
    (x ** -1, "(1.0/x[0])"),
    (x ** -2, "(1.0/(x[0]*x[0]))"),
    (sp.sqrt(x), "sqrt(x[0])"),
    (1 / sp.sqrt(x), "(1.0/sqrt(x[0]))"),
    (sp.Abs(x), "fabs(x[0])"),
    (sp.Max(x, y), "fmax(x[0], x[1])"),
    (sp.Min(x, y), "fmin(x[0], x[1])"),
    (sp.sign(x), "((double)((x[0] > 0) - (x[0] < 0)))"),
    (sp.Piecewise((x, x > 0), (y, True)), "((x[0] > 0) ? (x[0]) : (x[1]))"),
    (sp.Piecewise((x, x > 0)), "((x[0] > 0) ? (x[0]) : NAN)"),
])
def test_printer_constructs(expr, text):
    assert c(expr) == text


def test_cse_refuses_symbols_without_a_slot():
    z = sp.Symbol("z_unknown")
    with pytest.raises(ValueError, match="z_unknown"):
        cse_block([x + z], SLOTS)


def test_cse_shares_subexpressions():
    block = cse_block([sp.sin(x) * y + sp.sin(x), sp.sin(x) ** 2], SLOTS)
    text = "\n".join(block.lines("out"))
    assert text.count("sin(") == 1


def test_each_angle_whose_sine_and_cosine_both_occur_is_one_sincos_call():
    block = cse_block([sp.sin(x) * y + sp.cos(x), sp.sin(y), sp.cos(x + y) * sp.sin(x + y),
                       sp.sin(sp.sin(x)) + sp.cos(sp.sin(x))], SLOTS)
    lines = block.lines("out")
    text = "\n".join(lines)
    assert lines[:4] == ["double tmp_sin0, tmp_cos0;", "mg_sincos(x[0], &tmp_sin0, &tmp_cos0);",   # ahead of all
                         "double tmp_sin1, tmp_cos1;", "mg_sincos(x[0] + x[1], &tmp_sin1, &tmp_cos1);"]
    assert text.count("mg_sincos(") == 2
    assert text.count("mg_sin(x[1])") == 1 and "mg_cos(x[1])" not in text     # a lone sine stays alone
    # an angle holding a sine is the pair's own sine, computed ahead: its own calls read it
    assert "mg_sin(tmp_sin0)" in text and "mg_cos(tmp_sin0)" in text
    assert "sin(x[0])" not in text.replace("mg_sincos(x[0]", "")


def test_a_model_symbol_named_like_a_pair_s_sine_keeps_its_slot():
    clash = sp.Symbol("tmp_sin0", real=True)
    lines = cse_block([sp.sin(x) * clash + sp.cos(x)], {x: "x[0]", clash: "x[1]"}).lines("out")
    assert lines[1] == "mg_sincos(x[0], &tmp_sin1, &tmp_cos0);"
    assert lines[-1] == "out[0] = tmp_cos0 + x[1]*tmp_sin1;"


def test_the_kernel_s_small_angle_loop_tests_every_pair_s_angle_and_skips_the_reduction():
    block = cse_block([sp.sin(x) * y + sp.cos(x), sp.cos(x + y) * sp.sin(x + y) + sp.sin(y)], SLOTS)
    assert small_angle_test(block) == ["const double x_0 = x[0 * NL + l];", "const double x_1 = x[1 * NL + l];",
                                       "const double angle_0 = x_0;", "const double angle_1 = x_0 + x_1;",
                                       "small &= fabs(angle_0) < 0.78;", "small &= fabs(angle_1) < 0.78;"]
    general, small = lane_form(block.lines("out")), lane_form(block.lines("out"), small_angles=True)
    assert sum("K(mg_sincos)(&bad, " in line for line in general) == 2
    assert sum("K(mg_sincos_small)(x_0, " in line or "K(mg_sincos_small)(x_0 + x_1, " in line for line in small) == 2
    assert not any("K(mg_sincos)(" in line for line in small)
    assert sum("K(mg_sin)(&bad, x_1)" in line for line in small) == 1     # a lone sine keeps its range check
    # the generated kernel of the vehicle takes the small loop for its model and its outputs
    kernel = render(describe(vehicle7dof()))["vehicle7dof_lanes.c"]
    assert kernel.count("    if (small) {") == 3 * 3     # rhs, outputs and both in one, in each instruction set's copy


def test_one_cse_of_two_lists_gives_each_its_own_block_and_the_same_statements():
    z = sp.Symbol("z", real=True)
    slots = {**SLOTS, z: "x[2]"}
    shared = sp.exp(x) * y
    first, second, both = shared_cse([[shared + sp.sqrt(z) * x, sp.sqrt(z) + x], [shared + sp.exp(x), sp.sin(y)]],
                                     slots)
    a, b, ab = first.lines("dx"), second.lines("out"), both.lines("dx", "out")
    assert (first.parts, second.parts, both.parts) == ((), (), (2, 2))
    assert ab[-4:] == [line for line in a if line.startswith("dx[")] + [line for line in b if line.startswith("out[")]
    # a block holds the temporaries its entries need and no other; a temporary is one statement everywhere
    temps = lambda lines: [line for line in lines if line.startswith("const double")]
    assert "sqrt" in "".join(a) and "sqrt" not in "".join(b) and "sin" not in "".join(a)
    assert set(temps(a)) | set(temps(b)) == set(temps(ab)) and set(temps(a)) & set(temps(b))
    assert "".join(ab).count("exp(") == 1 and "".join(ab).count("sqrt(") == 1
    with pytest.raises(ValueError, match="2 part"):
        both.lines("dx")
    with pytest.raises(ValueError, match="z_unknown"):
        shared_cse([[x], [sp.Symbol("z_unknown")]], SLOTS)


def test_an_angle_is_a_pair_where_one_list_has_its_sine_and_cosine():
    # split between the lists: each keeps its own call, which may sit in a branch (no cosine computed for nothing)
    first, second, both = shared_cse([[sp.Piecewise((sp.sin(x), y > 0), (0, True))], [sp.cos(x)]], SLOTS)
    assert first.sincos == second.sincos == both.sincos == ()
    assert first.lines("dx") == ["dx[0] = ((x[1] > 0) ? (mg_sin(x[0])) : (0));"]
    assert second.lines("out") == ["out[0] = mg_cos(x[0]);"]
    # paired in one list: the other list's lone sine is the pair's, in its own block too (the same bits)
    first, second, both = shared_cse([[sp.sin(x) * y + sp.cos(x)], [sp.sin(x)]], SLOTS)
    assert first.sincos == second.sincos == both.sincos == (("x[0]", "tmp_sin0", "tmp_cos0"),)
    assert second.lines("out")[-1] == "out[0] = tmp_sin0;"


def test_a_block_of_several_parts_zeroes_each_target():
    block = CodeBlock((), ((1, "x[0]"), (2, "x[1]")), 3, zero_fill=True, parts=(2, 1))
    assert block.lines("a", "b") == ["memset(a, 0, 2 * sizeof(double));", "memset(b, 0, 1 * sizeof(double));",
                                     "a[1] = x[0];", "b[0] = x[1];"]


def test_the_generated_sine_and_cosine_count_as_calls():
    counts = count_flops("double s0, c0;\nmg_sincos(x[2], &s0, &c0);\nout[0] = mg_sin(x[1]) * s0 + c0;")
    assert counts["calls"] == {"sin": 1, "sincos": 1}
    assert (counts["mul"], counts["add"]) == (1, 1)


def test_count_flops():
    counts = count_flops("const double tmp0 = -x[0]*x[1] + 2.5e-3/x[2] - (x[3] - -x[4]);\n"
                         "out[0] = sin(tmp0) + fmax(tmp0, 1.0);")
    assert (counts["mul"], counts["div"], counts["add"]) == (1, 1, 4)
    assert counts["calls"] == {"fmax": 1, "sin": 1}


def test_meta_flops_are_the_generated_rhs_counted():
    files = render(describe(vehicle7dof()))
    body = function_body(files["vehicle7dof_model.c"], "vehicle7dof_rhs")
    meta = json.loads(files["vehicle7dof.json"])
    assert meta["rhs_flops"] == count_flops(body)
    assert meta["rhs_flops"]["flops"] > 50
    both = count_flops(function_body(files["vehicle7dof_model.c"], "vehicle7dof_rhs_outputs"))
    alone = count_flops(function_body(files["vehicle7dof_model.c"], "vehicle7dof_outputs"))
    assert meta["rhs_outputs_flops"] == both
    # the outputs' share with the right-hand side computed once: fewer than the two alone, more than either
    flops = meta["rhs_flops"]["flops"]
    assert max(alone["flops"], flops) < both["flops"] < alone["flops"] + flops
    assert both["calls"]["sincos"] == 2 < alone["calls"]["sincos"] + meta["rhs_flops"]["calls"]["sincos"]


def test_headers_and_argument_comments():
    files = render(vehicle7dof())
    for name, text in files.items():
        head = text[:400]
        assert "templates/" in head and ("DO NOT EDIT" in head or "do not edit" in head), name
    source = files["vehicle7dof_model.c"]
    states = ", ".join(str(s) for s in TRACKING_STATES)
    assert f"/* x[18]: {states} */" in source
    assert "/* u[4]: F_1, F_2, F_3, F_4 */" in source
    assert "/* w[4]: zd_lf, zd_lr, zd_rf, zd_rr */" in source


def test_road_states_are_found():
    assert codegen.road_state_indices(vehicle7dof()) == (14, 15, 16, 17)
    assert codegen.road_state_indices(toy_model()) == (2,)


def test_render_is_deterministic_in_process():
    m = onoff_vehicle()
    assert render(m) == render(m)


def test_generated_folder_is_current_under_another_hash_seed():
    """`build --check` in a fresh process with a different hash seed: generated/ is byte-for-byte stable."""
    env = dict(os.environ, PYTHONHASHSEED="12345")
    proc = subprocess.run([sys.executable, "-m", "modelgen", "build", "--check"], capture_output=True,
                          text=True, env=env, cwd=SOURCE_TREE)
    assert proc.returncode == 0, proc.stdout[-4000:] + proc.stderr[-2000:]
    assert "up to date" in proc.stdout


def test_strict_undefined(tmp_path):
    templates = copy_templates(tmp_path)
    (templates / "model.c.j2").write_text((templates / "model.c.j2").read_text() + "{{ no_such_thing }}\n")
    with pytest.raises(jinja2.UndefinedError):
        render(toy_model(), templates)


def test_c_constants_come_from_python(monkeypatch):
    """The enums and MAX_CONTROLLER of the generated C are rendered from modelgen.codegen.constants."""
    monkeypatch.setattr(codegen, "MAX_CONTROLLER", 77)
    monkeypatch.setattr(codegen, "ROAD_KINDS", {"bump": 0, "step": 1, "sampled": 2, "washboard": 3})
    files = render(toy_model())
    assert "#define MAX_CONTROLLER 77\n" in files["toy_simulate.c"]
    assert "#define TOY_ROAD_WASHBOARD 3\n" in files["toy.h"]
    monkeypatch.setattr(codegen, "STATUS", {"bad_input": 0, "ok": 1})
    with pytest.raises(ValueError, match="'ok' status must be 0"):
        render(toy_model())
    monkeypatch.setattr(codegen, "STATUS", constants.STATUS)
    monkeypatch.setattr(codegen, "METHOD_CODES", {"rk4": 0, "kutta-merson": 2})
    with pytest.raises(ValueError, match="METHOD_CODES must be numbered 0..1"):
        render(toy_model())


@pytest.fixture(scope="module")
def toy_extension(tmp_path_factory):
    folder = tmp_path_factory.mktemp("toy")
    build.generate([toy_model()], folder / "gen")
    return build.load_extension("toy", folder / "gen", folder / "cache", verbose=False)


@pytest.fixture(scope="module")
def toy_compiled(toy_extension):
    from modelgen.simulation.backends import CompiledModel
    return CompiledModel(toy_extension), toy_model()


@needs_compiler
def test_generated_c_equals_lambdify_on_every_construct(toy_compiled):
    from modelgen.simulation.backends import NumpyModel
    cm, model = toy_compiled
    nm = NumpyModel(model)
    rng = np.random.default_rng(7)
    for _ in range(200):
        xs = rng.normal(scale=2.0, size=3)
        u, w = rng.normal(size=1), rng.normal(size=1)
        p = np.array([4.0, 0.3, 1.5]) * rng.uniform(0.5, 2.0, size=3)
        t = rng.uniform(0, 5)
        np.testing.assert_allclose(cm.rhs(t, xs, u, w, p), nm.rhs(t, xs, u, w, p), rtol=1e-13, atol=1e-13)
        np.testing.assert_allclose(cm.jacobian(t, xs, u, w, p), nm.jacobian(t, xs, u, w, p), rtol=1e-12,
                                   atol=1e-12)
        oc, on = cm.outputs(t, xs, u, w, p), nm.outputs(t, xs, u, w, p)
        np.testing.assert_allclose(list(oc.values()), list(on.values()), rtol=1e-13, atol=1e-13, equal_nan=True)
    assert np.isnan(cm.outputs(0.0, [-1.0, 0, 0])["positive_part"])


def _fused(cm, t, x, u, w, p):
    """``<model>_rhs_outputs`` at one point: (dx, out)."""
    dx, out = np.empty(max(cm.n_x, 1)), np.empty(max(len(cm.output_names), 1))
    getattr(cm._lib, f"{cm.name}_rhs_outputs")(t, cm._ptr(x), cm._ptr(u), cm._ptr(w), cm._ptr(p), cm._out(dx),
                                                cm._out(out))
    return dx[:cm.n_x], out[:len(cm.output_names)]


@needs_compiler
@pytest.mark.parametrize("name", ["toy", "vehicle7dof", "vehicle7dof_onoff", "vehicle7dof_hydraulic"])
def test_the_derivatives_and_outputs_in_one_function_are_each_alone_s_bits(toy_compiled, name):
    """The recorded steps' first stage computes both in one (shared_cse): any other bits would make a
    trajectory depend on which steps are recorded."""
    import modelgen
    cm = toy_compiled[0] if name == "toy" else modelgen.load(name, verbose=False)
    rng = np.random.default_rng(3)
    for k in range(300):
        scale = (0.01, 1.0, 30.0)[k % 3]                  # small angles, large ones (the reduction), wild values
        x = rng.normal(scale=scale, size=cm.n_x)
        u, w = rng.normal(scale=1000.0 * scale, size=cm.n_u), rng.normal(scale=scale, size=cm.n_w)
        p = cm.defaults * rng.uniform(0.5, 2.0, size=cm.n_p)
        t = rng.uniform(0, 5)
        dx, out = _fused(cm, t, x, u, w, p)
        assert dx.tobytes() == cm.rhs(t, x, u, w, p).tobytes()
        assert out.tobytes() == np.array(list(cm.outputs(t, x, u, w, p).values())).tobytes()


@needs_compiler
def test_compiled_enums_equal_the_python_constants(toy_extension):
    lib = toy_extension.lib
    for table, prefix in ((constants.METHOD_CODES, "TOY_"), (constants.ROAD_KINDS, "TOY_ROAD_"),
                          (constants.STATUS, "TOY_")):
        for name, code in table.items():
            assert getattr(lib, prefix + name.upper().replace("-", "_")) == code, name
