"""The step check's closed-loop matrix from the generated C, and a batch's runs prepared once per road and controller."""

import dataclasses

import numpy as np
import pytest
import sympy as sp
from _codegen_support import HAVE_COMPILER

import modelgen
from modelgen import Catalogue, Model, ParameterSpec
from modelgen.errors import ParameterError
from modelgen.simulation.lanes import LANES, _loop_matrices, _system
from modelgen.simulation.methods import loop_matrix_c, loop_matrix_numpy, n_loop
from modelgen.simulation.roads import SampledInput, SampledRoad, SlantedBump, Step
from modelgen.simulation.simulate import _Prepared, _problem, simulate_batch

pytestmark = [pytest.mark.compiler,
              pytest.mark.skipif(not HAVE_COMPILER, reason="no C compiler found (install gcc; CI has one)")]


@pytest.fixture(scope="module")
def passive():
    return modelgen.load("vehicle7dof", verbose=False)


def _q(model, road, params=None, controller=None, x0=None, dt=1e-3):
    return _problem(model, road, 0.5, dt=dt, method="rk4", controller=controller, params=params, x0=x0, xc0=None,
                    outputs=None, backend=None, options={})


def _same(c_matrix, numpy_matrix):
    assert c_matrix.shape == numpy_matrix.shape
    scale = max(np.max(np.abs(numpy_matrix), initial=0.0), 1e-300)
    assert np.max(np.abs(c_matrix - numpy_matrix), initial=0.0) <= 1e-13 * scale


def _cases(passive):
    from modelgen.thesis.vehicles import vehicle
    v4 = vehicle(4)
    # a road already up at t = 0 (its heights go into the road states before the Jacobian is taken), a start
    # away from rest, and the observer's 14 controller states
    raised = SampledRoad(t=[0.0, 1.0], heights_table=np.array([[0.03, 0.0], [0.01, 0.0], [0.02, 0.0], [0.0, 0.0]]))
    x0 = np.zeros(passive.n_x)
    x0[passive.state_names.index("theta")] = 0.05
    x0[passive.state_names.index("zd")] = 0.3
    return [("passive", _q(passive, SlantedBump(height=0.05))),
            ("raised road, tilted start", _q(passive, raised, x0=x0)),
            ("observer", _q(passive, Step(height=0.02), params=v4.params, controller=v4.controller, dt=5e-4))]


def test_the_c_loop_matrix_is_the_numpy_one(passive):
    for name, q in _cases(passive):
        A = loop_matrix_c(q)
        assert A.shape == (n_loop(q), n_loop(q)), name
        _same(A, loop_matrix_numpy(q))


def test_the_c_loop_matrix_of_switching_and_hydraulic_vehicles(passive):
    from modelgen.symbolic.hydraulics import hydraulic_vehicle
    from modelgen.thesis.hydraulic import MODEL_NAME, widen
    from modelgen.thesis.vehicles import vehicle
    onoff = modelgen.load("vehicle7dof_onoff", verbose=False)
    _same(loop_matrix_c(_q(onoff, SlantedBump(height=0.05))), loop_matrix_numpy(_q(onoff, SlantedBump(height=0.05))))
    model = hydraulic_vehicle()
    cm = modelgen.load(MODEL_NAME, verbose=False)
    c = widen(vehicle(2, "thesis").controller, len(model.states))
    q = _q(cm, SlantedBump(height=0.05), controller=c, x0=model.rest_state())
    A = loop_matrix_c(q)
    _same(A, loop_matrix_numpy(q))
    assert np.any(A[:, -1] != 0)                 # the hydraulic states are in it


def test_a_model_driven_by_its_inputs_directly(tmp_path, monkeypatch):
    """No road states; the disturbance w enters f, and f depends on u nonlinearly: d f/d u by differences."""
    monkeypatch.setenv("MODELGEN_CACHE", str(tmp_path / "cache"))
    cat = Catalogue("drive", [ParameterSpec("k", 4.0, "1/s2", "positive", "stiffness"),
                              ParameterSpec("g", 0.5, "1/s", "positive", "gain")])
    x, v, u, w = sp.symbols("x v u w", real=True)
    k, g = cat.symbol("k"), cat.symbol("g")
    model = Model("drive", (x, v), (u,), (w,), [v, -k * sp.sin(x) - g * v * sp.cosh(u) + w], cat)
    m = modelgen.load(model, verbose=False)
    from modelgen.linear.controllers import LinearController
    ctrl = LinearController.state_feedback([[0.7, 0.2]])
    road = SampledInput(t=[0.0, 1.0], values=np.array([[0.4, 0.0]]))
    q = _q(m, road, controller=ctrl, x0=[0.3, -0.2])
    _same(loop_matrix_c(q), loop_matrix_numpy(q))


def test_the_lanes_matrices_are_each_runs(passive):
    from modelgen.thesis.vehicles import vehicle
    v4 = vehicle(4)
    rng = np.random.default_rng(3)
    controllers = [dataclasses.replace(v4.controller, Cc=v4.controller.Cc * f) for f in rng.uniform(0.8, 1.2, 5)]
    problems = [_q(passive, SlantedBump(height=h), params=v4.params, controller=c, dt=5e-4)
                for h, c in zip(rng.uniform(0.02, 0.08, 5), controllers)]
    keep = []
    sys_, y0 = _system(problems, None, keep)
    A = _loop_matrices(problems, sys_, y0)
    assert A.shape == (5, n_loop(problems[0]), n_loop(problems[0]))
    for a, q in zip(A, problems):
        _same(a, loop_matrix_numpy(q))
    assert not np.allclose(A[0], A[1])           # each lane its own controller


def test_the_c_refuses_matrix_sizes_it_was_not_given_and_writes_nothing(passive):
    q = _q(passive, SlantedBump(height=0.05))
    keep = []
    sys_ = passive._system(q, keep)
    n = n_loop(q)
    ffi, f = passive._ffi, passive._f
    for n_y0, n_A in ((q.y0.size, n * n - 1), (q.y0.size + 1, n * n), (q.y0.size - 1, n * n)):
        A = np.full(n * n + 4, 7.0)
        y0 = np.zeros(q.y0.size + 1)
        code = f["loop_matrix"](sys_, ffi.from_buffer("double[]", y0), n_y0, ffi.from_buffer("double[]", A), n_A)
        assert code == 7 and np.all(A == 7.0), (n_y0, n_A)
    lanes, y0 = _system([q] * 3, None, keep)
    A = np.full(3 * n * n, 7.0)
    code = f["loop_matrices_lanes"](lanes, y0, q.y0.size + 1, ffi.from_buffer("double[]", A), n * n)
    assert code == 7 and np.all(A == 7.0)


def test_an_unstable_step_is_refused_with_the_c_matrix_as_with_numpys(passive):
    """The refusal's message names the same largest stable step whichever computed the matrix."""
    from modelgen.thesis.vehicles import vehicle
    c = vehicle(4).controller
    with pytest.raises(ParameterError, match=r"largest stable step is 0\.00124 s"):
        modelgen.simulate(passive, SlantedBump(height=0.05), 0.024, dt=0.002, controller=c)
    q = _q(passive, SlantedBump(height=0.05), controller=c, dt=0.002)
    lam_c = np.sort_complex(np.linalg.eigvals(loop_matrix_c(q)))
    lam_numpy = np.sort_complex(np.linalg.eigvals(loop_matrix_numpy(q)))
    assert np.allclose(lam_c, lam_numpy, rtol=1e-9)


# --- a batch's runs prepared once per road and controller ---------------------------------------------

def _fields(q):
    return {f.name: getattr(q, f.name) for f in dataclasses.fields(q)}


def test_prepared_runs_are_the_problems_prepare_makes(passive):
    road, other = SlantedBump(height=0.05), Step(height=0.02)
    prepared = _Prepared(passive, 0.5, dt=1e-3, method="rk4", outputs=("F_a", "z_a"), options={"record_every": 2})
    rng = np.random.default_rng(0)
    for r in (road, road, other, road, other):
        p = {"k_f": float(rng.uniform(15000, 25000)), "c_r": float(rng.uniform(1000, 2000))}
        got = prepared.problem(p, None, r, None, None)
        ref = _problem(passive, r, 0.5, dt=1e-3, method="rk4", controller=None, params=p, x0=None, xc0=None,
                       outputs=("F_a", "z_a"), backend=None, options={"record_every": 2})
        a, b = _fields(got), _fields(ref)
        assert a.keys() == b.keys()
        for name in a:
            if isinstance(a[name], np.ndarray):
                assert np.array_equal(a[name], b[name]) and not a[name].flags.writeable, name
            elif name not in ("model", "method"):
                assert a[name] == b[name], name
    assert len(prepared._made) == 2               # one preparation per road


def test_a_batch_refuses_a_later_runs_parameters_as_a_single_run_would(passive):
    params = [None, {"k_f": 18000.0}, {"k_f": -1.0}]
    with pytest.raises(ParameterError) as batch:
        simulate_batch(passive, SlantedBump(height=0.05), 0.2, dt=1e-3, params=params)
    with pytest.raises(ParameterError) as single:
        modelgen.simulate(passive, SlantedBump(height=0.05), 0.2, dt=1e-3, params={"k_f": -1.0})
    assert str(batch.value) == str(single.value)


def test_a_batch_of_shared_roads_gives_what_separate_runs_give(passive):
    road = SlantedBump(height=0.05, lr_delay=0.02)
    params = [{"k_f": k} for k in np.linspace(15000, 25000, LANES + 2)]
    batch = simulate_batch(passive, road, 0.3, dt=1e-3, params=params, outputs=["F_a"])
    for p, r in zip(params, batch):
        alone = modelgen.simulate(passive, road, 0.3, dt=1e-3, params=p, outputs=["F_a"])
        assert np.allclose(r["F_a"], alone["F_a"], rtol=1e-12, atol=1e-12 * np.abs(alone["F_a"]).max())
