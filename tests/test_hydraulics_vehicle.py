"""The vehicle with four servo-valve actuators: its linearisation is the vehicle with eq 5.26, and so is its bump response."""

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from modelgen.errors import ParameterError
from modelgen.linear import actuators as act
from modelgen.linear.system import closed_loop
from modelgen.symbolic import hydraulics as hy
from modelgen.thesis.hydraulic import simulate_hydraulic
from modelgen.simulation.roads import SlantedBump
from modelgen.thesis.vehicles import vehicle


def _force_coordinates(A, B, A_p):
    """Pressures (p_1, p_2) of each corner to (F_out = A_p (p_1 - p_2), p_1 + p_2)."""
    T = np.eye(A.shape[0])
    for i in range(4):
        j = 18 + 2 * i
        T[j, j], T[j, j + 1], T[j + 1, j], T[j + 1, j + 1] = A_p, -A_p, 1.0, 1.0
    return T @ A @ np.linalg.inv(T), T @ B


def _vehicle_with_first_order_actuators(tau):
    d = vehicle(1).design
    A = np.zeros((26, 26))
    B = np.zeros((26, 4))
    A[:18, :18] = d.A_tilde
    for i in range(4):
        A[:18, 18 + 2 * i] = d.B1_tilde[:, i]
        A[18 + 2 * i, 18 + 2 * i] = -1 / tau
        B[18 + 2 * i, i] = 1 / tau
    return A, B


def test_vehicle_exposes_the_piston_velocities():
    model = hy.hydraulic_vehicle()
    assert model.state_names[18:] == ("p_1a", "p_2a", "p_1b", "p_2b", "p_1c", "p_2c", "p_1d", "p_2d")
    assert model.input_names == ("F_des_1", "F_des_2", "F_des_3", "F_des_4")
    base = model.base.outputs
    for lab in "abcd":
        assert model.outputs[f"v_p_{lab}"] == base[f"defl_rate_{lab}"]


@pytest.mark.parametrize("compensation", ["flow", "linear"])
def test_linearisation_at_rest_is_the_vehicle_with_first_order_actuators(compensation):
    """Eq 5.26 with tau_h of eq 5.22 (derived), and the mean pressures left as integrators."""
    model = hy.hydraulic_vehicle(compensation=compensation)
    A, B = model.numeric_linearisation()
    A_F, B_F = _force_coordinates(A, B, model.catalogue.defaults()["A_p"])
    A_exp, B_exp = _vehicle_with_first_order_actuators(hy.linear_coefficients()["tau_h"])
    assert np.allclose(A_F, A_exp, rtol=1e-9, atol=1e-9 * np.abs(A_exp).max())
    assert np.allclose(B_F, B_exp, rtol=1e-9, atol=1e-12)


def test_without_compensation_the_piston_flow_is_a_huge_parallel_damper():
    """The -A_p y_p' term of eq 5.14 left in: F' = (F_des - F)/tau_h - k_3 A_p^2 y_p'."""
    model = hy.hydraulic_vehicle(compensation="none")
    A, B = model.numeric_linearisation()
    A_F, _ = _force_coordinates(A, B, model.catalogue.defaults()["A_p"])
    A_exp, _ = _vehicle_with_first_order_actuators(hy.linear_coefficients()["tau_h"])
    k = hy.linear_coefficients()
    A_p = model.catalogue.defaults()["A_p"]
    names = model.state_names
    # corner a: y_p' = zd_a - z1d; its F_out row picks up -k_3 A_p^2 times that rate
    extra = A_F[18] - A_exp[18]
    assert extra[names.index("z1d")] == pytest.approx(k["k_3"] * A_p ** 2, rel=1e-9)
    assert extra[names.index("zd")] == pytest.approx(-k["k_3"] * A_p ** 2, rel=1e-9)
    damper = A_p ** 2 / k["k_2"]
    assert damper > 1000 * model.catalogue.defaults()["c_f"]


def test_bump_response_agrees_with_the_linear_vehicle_4_with_first_order_actuators():
    """Flow-compensated force control on a 5 cm slanted bump: Radau on the nonlinear model vs the linear loop."""
    v4 = vehicle(4)
    road = SlantedBump(height=0.05, lr_delay=0.05)
    r = simulate_hydraulic(road, 2.0, v4.controller, dt=0.01, rtol=1e-6, backend="numpy")
    t = r.t
    assert t.size == 201
    loop = closed_loop(v4.plant, act.with_actuator(v4.controller, act.hydraulic_first_order()), outputs=())
    h = loop.height_input_form()
    F, G = h.A, h.B
    lin = solve_ivp(lambda s, z: F @ z + G @ road.heights(s), (0, 2.0), np.zeros(F.shape[0]), method="Radau",
                    jac=lambda s, z: F, t_eval=t, rtol=1e-10, atol=1e-13)
    names = h.state_names
    for state in ("z", "phi", "theta", "zd", "z1"):
        ref = lin.y[names.index(state)]
        assert np.abs(r[state] - ref).max() <= 1e-3 * np.abs(ref).max(), state
    ref = lin.y[names.index("F_1_applied")]
    assert np.abs(r["F_out_a"] - ref).max() <= 1e-3 * np.abs(ref).max()
    assert r.info["segments"] > 1


def test_bad_arguments_are_refused():
    with pytest.raises(ParameterError, match="unknown valve command"):
        hy.HydraulicVehicle(command="bang-bang")
    with pytest.raises(ParameterError, match="unknown flow compensation"):
        hy.HydraulicVehicle(compensation="exact")
    with pytest.raises(ParameterError, match="compensation='none'"):
        hy.HydraulicVehicle(command="valve")
    model = hy.hydraulic_vehicle()
    with pytest.raises(ParameterError, match="no valid operating point"):
        model.numeric_linearisation(model.catalogue.defaults().replace(p_L0=2e7))
    with pytest.raises(ParameterError, match="t_end"):
        simulate_hydraulic(SlantedBump(height=0.01), -1.0, backend="numpy")
