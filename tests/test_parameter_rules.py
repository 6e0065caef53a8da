"""The parameter rules on every path: the compiled backend's catalogue, dicts and arrays passed to simulate, and integer options."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from _codegen_support import needs_compiler
from modelgen.errors import ParameterError, ShapeError
from modelgen.parameters import Catalogue, ParameterSet, ParameterSpec
from modelgen.simulation import load, simulate, simulate_batch
from modelgen.simulation.backends import compiled_catalogue
from modelgen.simulation.roads import SlantedBump
from modelgen.symbolic.registry import MODELS
from modelgen.validation import MAX_INT

GENERATED = Path(__file__).resolve().parents[1] / "generated"
BUMP = SlantedBump(height=0.05, lr_delay=0.02)


@pytest.mark.parametrize("name", sorted(MODELS))
def test_compiled_catalogue_has_the_rules_of_the_sympy_model(name):
    """Read from the checked-in metadata alone, the rules, defaults and units are the model's own."""
    meta = json.loads((GENERATED / name / f"{name}.json").read_text())
    compiled = compiled_catalogue(meta)
    model = MODELS[name]().catalogue
    assert list(compiled) == [str(s) for s in MODELS[name]().parameters]
    for n, spec in compiled.items():
        assert (spec.rule, spec.value, spec.unit) == (model[n].rule, model[n].value, model[n].unit), n


def test_compiled_catalogue_uses_the_rules_of_the_metadata_and_only_finite_for_an_unknown_model():
    meta = {"name": "not_registered", "parameters": ["M_s", "k"], "defaults": [876.0, 3.0]}
    free = compiled_catalogue(meta)
    assert [s.rule for s in free.values()] == ["finite", "finite"]     # no guessing from the names
    assert free.defaults().replace(M_s=-1.0)["M_s"] == -1.0
    with pytest.raises(ParameterError, match="'k' must be at most 1e\\+12"):
        free.defaults().replace(k=1e13)
    ruled = compiled_catalogue({**meta, "rules": ["positive", "nonnegative"]})
    with pytest.raises(ParameterError, match="'M_s' must be positive"):
        ruled.defaults().replace(M_s=-1.0)


@pytest.fixture(scope="module")
def cm():
    return load("vehicle7dof", verbose=False)


@needs_compiler
@pytest.mark.parametrize("method", ["rk4", "kutta-merson-adaptive", "radau"])
def test_negative_mass_is_refused_on_the_compiled_path_before_running(cm, method):
    with pytest.raises(ParameterError, match="parameter 'M_s' must be positive \\(got -876.0\\)"):
        simulate(cm, BUMP, 1.0, dt=0.002, method=method, params={"M_s": -876.0})


@needs_compiler
def test_arrays_and_foreign_sets_meet_the_same_rules(cm):
    bad = np.array(cm.defaults)
    bad[cm.parameter_names.index("I_x")] = 5e-324
    with pytest.raises(ParameterError, match="'I_x' must be at least 1e-12"):
        simulate(cm, BUMP, 0.01, dt=0.002, params=bad)
    loose = Catalogue("loose", [ParameterSpec(n, v, "", "finite", "") for n, v in zip(cm.parameter_names, cm.defaults)])
    with pytest.raises(ParameterError, match="'M_1' must be positive"):
        simulate(cm, BUMP, 0.01, dt=0.002, params=ParameterSet(loose, {"M_1": -1.0}))
    with pytest.raises(ParameterError, match="'k_f' must be at most 1e\\+12"):
        simulate_batch(cm, BUMP, 0.01, dt=0.002, params=[{"k_f": 1.7e308}])


@needs_compiler
def test_an_integer_parameter_array_is_used_as_float_after_the_same_checks(cm):
    """Integers are accepted (numpy's promise for a float argument) and checked like any value."""
    whole = np.maximum(np.round(np.array(cm.defaults)), 1.0)
    as_int = simulate(cm, BUMP, 0.1, dt=0.002, params=whole.astype(np.int64), outputs=())
    as_float = simulate(cm, BUMP, 0.1, dt=0.002, params=whole, outputs=())
    np.testing.assert_array_equal(as_int["z"], as_float["z"])
    truncated = np.array(cm.defaults).astype(np.int64)          # a = 0.945 -> 0
    with pytest.raises(ParameterError, match="parameter 'a' must be positive \\(got 0.0\\)"):
        simulate(cm, BUMP, 0.1, dt=0.002, params=truncated)
    with pytest.raises(ShapeError, match="must be a real numeric array \\(got dtype object\\)"):
        simulate(cm, BUMP, 0.1, dt=0.002, params=[2 ** 70] * cm.n_p)


@needs_compiler
@pytest.mark.parametrize("method, option, value", [
    ("rk4", "record_every", 2 ** 70),
    ("rk4", "record_every", MAX_INT + 1),
    ("rk4", "max_steps", 2 ** 70),
    ("kutta-merson-adaptive", "max_steps", 2 ** 63),
    ("radau", "max_steps", 2 ** 70),
    ("rk4", "max_steps", np.uint64(2 ** 64 - 1)),
])
def test_integers_beyond_int64_are_refused_before_c(cm, method, option, value):
    with pytest.raises(ParameterError, match=f"`{option}` must be at most {MAX_INT}"):
        simulate(cm, BUMP, 0.01, dt=0.002, method=method, **{option: value})


@needs_compiler
def test_largest_integer_options_are_accepted(cm):
    res = simulate(cm, BUMP, 0.01, dt=0.002, record_every=MAX_INT, max_steps=MAX_INT, outputs=())
    assert res.t.tolist() == [0.0, 0.01]


@needs_compiler
def test_workers_and_the_output_grid_of_an_implicit_run(cm):
    with pytest.raises(ParameterError, match="`workers` must be a positive integer \\(got -1\\)"):
        simulate_batch(cm, [BUMP, BUMP], 0.01, dt=0.002, workers=-1)
    assert len(simulate_batch(cm, [BUMP, BUMP], 0.01, dt=0.002, workers=np.int64(2))) == 2
    # dt is the output interval of an implicit method: the same memory estimate as a fixed-step run
    with pytest.raises(ParameterError, match="recording 10000000000001 rows"):
        simulate(cm, BUMP, 1e4, dt=1e-9, method="radau")


def test_outputs_must_be_names_on_every_method():
    from modelgen.simulation import numpy_model
    nm = numpy_model("vehicle7dof")
    for outputs, match in (([1, 2], "got 1 \\(int\\)"), (5, "got int"), ("z", "not one string")):
        with pytest.raises(ParameterError, match=match):
            simulate(nm, BUMP, 0.01, dt=0.002, method="linear", outputs=outputs)


@needs_compiler
@pytest.mark.parametrize("atol", ["", "x", [1e-9, "a"], 1j, [[1e-9]], -1e-9])
def test_implicit_atol_that_is_not_positive_numbers_is_refused(cm, atol):
    with pytest.raises(ParameterError, match="`atol` must be a positive number or a 1-D array of them"):
        simulate(cm, BUMP, 0.01, dt=0.002, method="radau", atol=atol)


@needs_compiler
@pytest.mark.parametrize("method", ["radau", "bdf"])
def test_implicit_run_that_overflows_is_a_simulation_error(cm, method):
    """A start so large that the Newton system overflows: scipy's ValueError becomes a SimulationError with the time."""
    from modelgen.errors import SimulationError
    with pytest.raises(SimulationError, match="failed at t = .* blew up"):
        simulate(cm, BUMP, 0.02, dt=0.004, method=method, x0=np.r_[np.full(14, 1e308), np.zeros(4)], max_steps=200)


@needs_compiler
def test_adaptive_output_interval_beyond_t_end_and_the_h_min_message(cm):
    """dt = 2**70 is one output interval of t_end (h_min was 1e-9 dt, larger than the run: a TypeError in the message)."""
    from modelgen.errors import SimulationError
    huge = simulate(cm, BUMP, 0.05, dt=2 ** 70, method="kutta-merson-adaptive", outputs=())
    one = simulate(cm, BUMP, 0.05, dt=0.05, method="kutta-merson-adaptive", outputs=())
    np.testing.assert_array_equal(huge["z"], one["z"])
    with pytest.raises(SimulationError, match="the adaptive step fell below h_min = 0.001 s at t = 0 s"):
        simulate(cm, BUMP, 0.05, dt=0.01, method="kutta-merson-adaptive", h_min=1e-3, rtol=1e-12, atol=1e-15)
