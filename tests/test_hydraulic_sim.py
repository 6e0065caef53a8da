"""The servo-valve vehicle from its generated C on the implicit method, against the numpy backend and its linearisation."""

import numpy as np
import pytest
from _codegen_support import HAVE_COMPILER

from modelgen.thesis import hydraulic as hs
from modelgen.symbolic import hydraulics as hy
from modelgen.errors import ParameterError
from modelgen.simulation.roads import SlantedBump
from modelgen.thesis.vehicles import vehicle

pytestmark = [pytest.mark.compiler,
              pytest.mark.skipif(not HAVE_COMPILER, reason="no C compiler found (install gcc; CI has one)")]


@pytest.fixture(scope="module")
def comparison():
    return hs.compare_with_linearisation("bump", "thesis")


def test_generated_rhs_and_jacobian_equal_the_sympy_model_at_random_points():
    from modelgen.simulation import load
    model = hy.hydraulic_vehicle()
    cm = load(hs.MODEL_NAME, verbose=False)
    assert cm.state_names == model.state_names
    f, Jx, _ = model._numeric
    p = model.catalogue.defaults().vector(model.parameters)
    rng = np.random.default_rng(5)
    for _ in range(5):
        x = model.rest_state() + np.concatenate([rng.normal(0, 0.02, 18), rng.normal(0, 1e6, 8)])
        u, w = rng.normal(0, 500, 4), rng.normal(0, 0.3, 4)
        ref = np.array(f(x, u, w, p), dtype=float)
        assert np.allclose(cm.rhs(0.0, x, u, w, p), ref, rtol=1e-10, atol=1e-10 * np.abs(ref).max())
        J = np.nan_to_num(np.asarray(Jx(x, u, w, p), dtype=float), nan=0.0, posinf=1e30, neginf=-1e30)
        assert np.allclose(cm.jacobian(0.0, x, u, w, p), J, rtol=1e-10, atol=1e-10 * np.abs(J).max())


def test_nonlinear_vehicle_agrees_with_its_first_order_linearisation_on_the_bump(comparison):
    """Flow-compensated force control: the load-pressure loop is exactly first order, so the two agree to the solver."""
    for q, rel in comparison["relative"].items():
        assert abs(rel) < 1e-6, q
    for name, err in comparison["trajectory"].items():
        assert err < 1e-5, name
    # and the valve really moved: the pressures left their rest value by +-2 % of p_s
    assert comparison["pressures"]["max"] - comparison["pressures"]["min"] > 0.01 * 15e6


def test_sweep_path_rk4_agrees_with_the_implicit_integrator(comparison):
    for q, rel in comparison["relative_rk4"].items():
        assert abs(rel) < 1e-3, q


def test_compiled_implicit_matches_the_numpy_backend():
    """The same Radau run on the generated C and on the lambdified sympy model (the reference)."""
    v4 = vehicle(4, "thesis")
    road = SlantedBump(height=0.05, lr_delay=0.2)
    ours = hs.simulate_hydraulic(road, 0.8, v4.controller, dt=0.005, rtol=1e-7)
    ref = hs.simulate_hydraulic(road, 0.8, v4.controller, dt=0.005, rtol=1e-7, backend="numpy")
    assert ours.t.size == ref.t.size == 161
    for name in ("z", "theta", "phi", "z1", "F_out_a", "F_out_d"):
        assert np.max(np.abs(ours[name] - ref[name])) <= 1e-5 * np.max(np.abs(ref[name])), name
    assert ours.stats.method == "radau" and ours.stats.njev >= 1
    assert ours.stats.backend == "c" and ref.stats.backend == "numpy"
    assert np.allclose(ours["F_1"], ours["F_out_a"])


def test_bdf_gives_the_same_answer():
    v4 = vehicle(4, "thesis")
    road = SlantedBump(height=0.05, lr_delay=0.2)
    a = hs.simulate_hydraulic(road, 0.6, v4.controller, dt=0.01, rtol=1e-8)
    b = hs.simulate_hydraulic(road, 0.6, v4.controller, dt=0.01, rtol=1e-8, method="bdf")
    assert np.max(np.abs(a["z"] - b["z"])) <= 1e-5 * np.max(np.abs(a["z"]))


def test_bad_input_is_refused():
    road = SlantedBump(height=0.01)
    with pytest.raises(ParameterError, match="unknown `method`"):
        hs.simulate_hydraulic(road, 1.0, method="RK45")
    with pytest.raises(ParameterError, match="t_end"):
        hs.simulate_hydraulic(road, 0.0)
    params = hy.hydraulic_vehicle().catalogue.defaults().replace(p_L0=2e7)
    with pytest.raises(ParameterError, match="no valid operating point"):
        hs.simulate_hydraulic(road, 1.0, params=params)
