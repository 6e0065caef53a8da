"""LQR and Kalman-Bucy on any linearisation: closed forms, duality, the thesis's design, the separation principle, bad input."""

import numpy as np
import pytest
import sympy as sp

import modelgen
from modelgen import Catalogue, Model, ParameterError, ParameterSpec
from modelgen.linear.control import design
from modelgen.linear.system import closed_loop, linear_plant
from modelgen.symbolic.vehicle7dof import VEHICLE_STATES, vehicle7dof


def double_integrator():
    """x'' = u / m + w: a mass pushed by a force."""
    cat = Catalogue("mass", [ParameterSpec("m", 2.0, "kg", "positive", "mass")])
    x, v, u, w = sp.symbols("x v u w", real=True)
    return Model("mass", (x, v), (u,), (w,), [v, u / cat.symbol("m") + w], cat, outputs={"x_out": x})


def test_lqr_of_a_double_integrator_is_the_closed_form():
    q1, q2, r = 9.0, 4.0, 0.25
    res = modelgen.lqr(double_integrator(), {"x": q1, "v": q2}, r)
    # with m = 2: x'' = u/2 = u' for u = 2 u', weighted 4 r; the closed form for u' is doubled for u
    rp = 4 * r
    k1, k2 = np.sqrt(q1 / rp), np.sqrt(q2 / rp + 2 * np.sqrt(q1 / rp))
    np.testing.assert_allclose(res.K, [[2 * k1, 2 * k2]], rtol=1e-12)
    K, P, poles = res                                     # python-control's (K, S, E)
    np.testing.assert_allclose(np.sort_complex(poles), np.sort_complex(np.linalg.eigvals(res.A - res.B @ K)))
    assert res.residual < 1e-13 and np.allclose(P, P.T)
    assert res.gains() == {"u": {"x": pytest.approx(2 * k1), "v": pytest.approx(2 * k2)}}
    assert "Riccati residual" in res.report() and "closed-loop pole" in res.report()


def test_kalman_bucy_of_a_scalar_system_is_the_closed_form_and_the_dual_of_lqr():
    a, v11, v22 = 0.7, 3.0, 0.5                       # an unstable state measured in noise
    est = modelgen.kalman_bucy(([[a]], [[1.0]]), [[1.0]], [[v11]], [[v22]])
    P = v22 * (a + np.sqrt(a * a + v11 / v22))        # 0 = 2 a P + V11 - P^2 / V22
    np.testing.assert_allclose(est.P, [[P]], rtol=1e-12)
    np.testing.assert_allclose(est.K_e, [[P / v22]], rtol=1e-12)
    assert est.poles.real.max() < 0 and est.residual < 1e-13
    rng = np.random.default_rng(1)
    A, C = rng.normal(size=(5, 5)), rng.normal(size=(2, 5))
    G = rng.normal(size=(5, 5))
    V11, V22 = G @ G.T, np.diag([0.3, 2.0])
    est = modelgen.kalman_bucy((A, np.zeros((5, 1))), C, V11, V22)
    dual = modelgen.lqr((A.T, C.T), V11, V22)
    np.testing.assert_allclose(est.K_e, dual.K.T, rtol=1e-9, atol=1e-12)


def test_the_generic_designs_reproduce_the_thesis_designs_on_its_vehicle():
    d = design()
    A11 = d.A[VEHICLE_STATES, VEHICLE_STATES]
    B11 = d.B1[VEHICLE_STATES]
    reg = modelgen.lqr((A11, B11), d.Q[VEHICLE_STATES, VEHICLE_STATES], d.R)
    np.testing.assert_allclose(reg.K, d.lqr.K1, rtol=1e-8, atol=1e-10 * np.abs(d.lqr.K1).max())
    est = modelgen.kalman_bucy((A11, B11), d.C, d.V11, d.V22)
    np.testing.assert_allclose(est.K_e, d.K_e, rtol=1e-8, atol=1e-10 * np.abs(d.K_e).max())
    # the 18-state regulator system has four road integrators no input reaches: named, and pointed elsewhere
    with pytest.raises(ParameterError, match=r"4 mode\(s\) that are not stable are not controllable: .*tracking_lqr"):
        modelgen.lqr((d.A, d.B1), d.Q, d.R)


def test_observer_controller_of_any_model_obeys_the_separation_principle_and_runs_in_c():
    model = double_integrator()
    reg = modelgen.lqr(model, {"x": 100.0, "v": 1.0}, 0.01)
    est = modelgen.kalman_bucy(model, ["x"], {"v": 1.0}, {"x": 1e-4})
    controller = est.controller(reg)
    loop = closed_loop(linear_plant(model), controller)
    expected = np.concatenate([reg.poles, est.poles])
    np.testing.assert_allclose(np.sort_complex(loop.poles()), np.sort_complex(expected), rtol=1e-9, atol=1e-9)
    run = modelgen.simulate(model, None, 3.0, dt=1e-3, x0=[0.1, 0.0], controller=controller)
    assert run.stats.backend == "c"
    assert abs(run["x"][-1]) < 1e-3 * 0.1 and np.max(np.abs(run["x"])) <= 0.1 + 1e-12
    # the controller states start at zero: the estimate converges to the state
    assert run["x_hat"][-1] == pytest.approx(run["x"][-1], abs=1e-5)


@pytest.mark.parametrize("Q, R, message", [
    ([[1.0, 2.0], [0.0, 1.0]], 1.0, "`Q` must be symmetric"),
    ([[1.0, 0.0], [0.0, -1.0]], 1.0, "`Q` must be positive semi-definite"),
    (np.eye(2), 0.0, "`R` must be positive definite"),
    ({"x": 1.0, "speed": 2.0}, 1.0, r"`Q` names \['speed'\]"),
    (np.eye(2), [[np.nan]], "`R` must be finite"),
])
def test_bad_weights_are_named(Q, R, message):
    with pytest.raises(ParameterError, match=message):
        modelgen.lqr(double_integrator(), Q, R)


def test_a_weight_of_the_wrong_shape_is_named():
    with pytest.raises(modelgen.ShapeError, match=r"`Q`: expected shape \(2, 2\)"):
        modelgen.lqr(double_integrator(), np.eye(3), 1.0)


def test_modes_no_design_can_stabilise_are_named():
    A = np.diag([1.0, -2.0])                                   # the unstable state is not actuated
    with pytest.raises(ParameterError, match=r"1 mode\(s\) that are not stable are not controllable: 1\+0j \(in x1\)"):
        modelgen.lqr((A, [[0.0], [1.0]]), np.eye(2), 1.0)
    modelgen.lqr((np.diag([-1.0, 2.0]), [[0.0], [1.0]]), np.eye(2), 1.0)      # a stable one is fine
    oscillator = np.array([[0.0, 1.0], [-1.0, 0.0]])
    with pytest.raises(ParameterError, match="on the imaginary axis and `Q` does not weight it"):
        modelgen.lqr((oscillator, [[0.0], [1.0]]), np.zeros((2, 2)), 1.0)
    with pytest.raises(ParameterError, match=r"not observable from `C`: 1\+0j \(in x1\)"):
        modelgen.kalman_bucy((A, [[0.0], [1.0]]), [[0.0, 1.0]], np.eye(2), 1.0)
    with pytest.raises(ParameterError, match=r"`C` names \['z'\]"):
        modelgen.kalman_bucy(double_integrator(), ["z"], np.eye(2), 1.0)
    with pytest.raises(ParameterError, match="`system` must be"):
        modelgen.lqr("vehicle", np.eye(2), 1.0)
    with pytest.raises(ParameterError, match="no control inputs"):
        modelgen.lqr(closed_loop(vehicle7dof()), 1.0, 1.0)


def test_reachability_does_not_depend_on_the_inputs_units_and_bad_systems_are_named():
    tiny = modelgen.lqr(([[1.0]], [[1e-10]]), 1.0, 1e-20)             # a force in giga-newtons is still a force
    # P = 1 + sqrt(2) (B R^-1 B^T = 1); the solver meets the scaling of B and R (1e-10, 1e-20) to about
    # 1e-10 of cond * eps, and its own residual says how well it solved
    assert tiny.residual < 1e-8
    assert tiny.P[0, 0] == pytest.approx(1 + np.sqrt(2), rel=1e-8)
    for args, message in [(((np.zeros((0, 0)), np.zeros((0, 1))), 1.0, 1.0), "no states"),
                          ((([[np.nan]], [[1.0]]), 1.0, 1.0), "must be finite"),
                          ((([[1.0]], [[1.0]]), 1 + 1j, 1.0), "`Q` must hold real numbers"),
                          ((([[1.0]], [[1.0]]), 1.0, None), "`R` must hold real numbers")]:
        with pytest.raises(ParameterError, match=message):
            modelgen.lqr(*args)
    with pytest.raises(ParameterError, match="`C` must be a matrix"):
        modelgen.kalman_bucy(([[1.0]], [[1.0]]), 1.0, 1.0, 1.0)
    est = modelgen.kalman_bucy(double_integrator(), ["x"], {"v": 1.0}, {"x": 1e-4})
    with pytest.raises(modelgen.ShapeError, match="`K`"):
        est.controller(np.ones((1, 3)))


def held_mass():
    """A mass an actuator holds up against gravity: at rest at x = 0 with F = m g, its operating point."""
    cat = Catalogue("held mass", [ParameterSpec("m", 10.0, "kg", "positive", "mass"),
                                  ParameterSpec("g", 9.81, "m/s^2", "positive", "gravity")])
    m, g = cat.symbols
    x, v, F, w = sp.symbols("x v F w", real=True)
    return Model("held_mass", (x, v), (F,), (w,), [v, F / m - g + w], cat, equilibrium={"F": m * g})


def test_a_design_about_an_operating_point_that_is_not_zero_gives_no_controller_that_would_hold_it_elsewhere():
    """u = -K x on the absolute state does not hold the mass at the design point: it settles at x = -m g / K_x
    (measured here, by RK4, with the controller made by hand); the design's own controller() refuses, as does the
    observer's, and the linear method refuses the model, whose states would be deviations under their names."""
    model = held_mass()
    d = modelgen.lqr(model, {"x": 100.0, "v": 1.0}, {"F": 1e-2})
    assert d.offsets == {"F": pytest.approx(98.1)}
    with pytest.raises(ParameterError, match=r"designed about the operating point F = 98\.1, not about zero"):
        d.controller()
    kalman = modelgen.kalman_bucy(model, [[1.0, 0.0]], np.eye(2), [[1e-4]])
    with pytest.raises(ParameterError, match="operating point F = 98.1"):
        kalman.controller(d)
    by_hand = modelgen.linear.controllers.LinearController.state_feedback(d.K)
    run = modelgen.simulate(model, None, 20.0, dt=1e-3, controller=by_hand, backend="numpy")
    np.testing.assert_allclose(run.states["x"][-1], -10.0 * 9.81 / d.K[0, 0], rtol=1e-9)
    with pytest.raises(ParameterError, match=r"method 'linear' integrates the deviations from 'held_mass''s "
                                             r"operating point \(F = 98\.1\)"):
        modelgen.simulate(model, None, 1.0, dt=1e-3, method="linear")
    # about zero: the controller, and the linear method, as before (the double integrator, without gravity)
    zero = modelgen.lqr(double_integrator(), {"x": 100.0, "v": 1.0}, 1e-2)
    assert zero.offsets is None
    lin = modelgen.simulate(double_integrator(), None, 1.0, dt=1e-3, method="linear", x0={"x": 0.1},
                            controller=zero.controller())
    rk4 = modelgen.simulate(double_integrator(), None, 1.0, dt=1e-3, x0={"x": 0.1}, controller=zero.controller(),
                            backend="numpy")
    np.testing.assert_allclose(lin.states["x"], rk4.states["x"], atol=1e-12)


def test_a_design_takes_parameter_changes_as_a_dict_as_simulate_does():
    model = double_integrator()
    by_dict = modelgen.lqr(model, {"x": 9.0, "v": 4.0}, 0.25, params={"m": 4.0})
    by_set = modelgen.lqr(model, {"x": 9.0, "v": 4.0}, 0.25, params=model.catalogue.defaults().replace(m=4.0))
    assert np.array_equal(by_dict.K, by_set.K) and not np.allclose(by_dict.K, modelgen.lqr(model, {"x": 9.0, "v": 4.0}, 0.25).K)
    kalman = modelgen.kalman_bucy(model, [[1.0, 0.0]], np.eye(2), [[0.1]], params={"m": 4.0})
    assert np.array_equal(kalman.A, by_dict.A)
    with pytest.raises(ParameterError, match="must be positive"):
        modelgen.lqr(model, 1.0, 1.0, params={"m": -1.0})


def test_an_unobservable_mode_is_named_by_the_states_it_lives_in_once():
    """The observability test runs on A's transpose: its eigenvectors are A's left ones, and named the states C
    does see. A double integrator measured by its velocity hides its position (x1): one mode (a Jordan block), in
    x1; A = [[1, 1], [0, -2]] measured in x2 hides the unstable mode that lives in x1 alone."""
    cases = (([[0.0, 1.0], [0.0, 0.0]], r"1 mode\(s\) .* 0\+0j \(in x1\); the Riccati"),
             ([[1.0, 1.0], [0.0, -2.0]], r"1 mode\(s\) .* 1\+0j \(in x1\); the Riccati"))
    for A, message in cases:
        with pytest.raises(ParameterError, match=message) as info:
            modelgen.kalman_bucy((np.array(A), np.eye(2)), [[0.0, 1.0]], np.eye(2), [[1.0]])
        assert "tracking_lqr" not in str(info.value)
    # two independent modes at one eigenvalue are two, each where it lives; a seen one at that eigenvalue is not
    for A, C, message in ((np.diag([-1.0, 0.0, 0.0]), [[1.0, 0.0, 0.0]], r"2 mode\(s\) .*\(in x3\); 0\+0j \(in x2\)"),
                          (np.zeros((2, 2)), [[1.0, 0.0]], r"1 mode\(s\) .* 0\+0j \(in x2\); the Riccati")):
        with pytest.raises(ParameterError, match=message):
            modelgen.kalman_bucy((A, np.eye(A.shape[0])), C, np.eye(A.shape[0]), [[1.0]])
