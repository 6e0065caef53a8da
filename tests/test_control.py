"""Control design: the cost of eq 3.25, the tracking LQR, the Kalman-Bucy observer, and Appendix B."""

import numpy as np
import pytest

from modelgen.thesis import transcription as thesis
from modelgen.linear.control import (care_residual, cost_matrices, design, kalman_bucy, lqr, observer_noise,
                              shifted_tracking_lqr, tracking_lqr)
from modelgen.errors import ParameterError
from modelgen.thesis.gaincompare import KE_TOLERANCE, compare_gains, inverse_optimality, mirror_asymmetry
from modelgen.parameters import APPENDIX_A
from modelgen.symbolic.vehicle7dof import INPUTS, MEASUREMENTS, REGULATOR_STATES
from modelgen.thesis.vehicles import thesis_gains, vehicle

NAMES = [str(s) for s in REGULATOR_STATES]


@pytest.fixture(scope="module")
def d():
    return design()


def _pi_by_hand(x, p):
    """Eq 3.25 without the force term, written out term by term from the printed equations."""
    s = dict(zip(NAMES, x))
    a, b, tf, tr = p["a"], p["b"], p["t_f"], p["t_r"]
    corner = {"a": s["z'"] + tf / 2 * s["phi'"] - a * s["theta'"],          # eqs 3.26-3.29
              "b": s["z'"] + tr / 2 * s["phi'"] + b * s["theta'"],
              "c": s["z'"] - tf / 2 * s["phi'"] - a * s["theta'"],
              "d": s["z'"] - tr / 2 * s["phi'"] + b * s["theta'"]}
    rate = {"a": s["zd"] + tf / 2 * s["phid"] - a * s["thd"], "b": s["zd"] + tr / 2 * s["phid"] + b * s["thd"],
            "c": s["zd"] - tf / 2 * s["phid"] - a * s["thd"], "d": s["zd"] - tr / 2 * s["phid"] + b * s["thd"]}
    k = {"a": p["k_f"], "b": p["k_r"], "c": p["k_f"], "d": p["k_r"]}
    c = {"a": p["c_f"], "b": p["c_r"], "c": p["c_f"], "d": p["c_r"]}
    wheel = dict(zip("abcd", (1, 2, 3, 4)))
    pi = p["q_1"] * (s["phi'"] ** 2 + s["theta'"] ** 2 + s["z'"] ** 2)
    pi += p["q_2"] * (s["phid"] ** 2 + s["thd"] ** 2 + s["zd"] ** 2)
    pi += p["q_3"] * sum(s[f"z{i}'"] ** 2 for i in range(1, 5))
    pi += p["q_4"] * sum((k[j] * (s[f"z{wheel[j]}'"] - corner[j])) ** 2 for j in "abcd")
    pi += p["q_5"] * sum((c[j] * (s[f"z{wheel[j]}d"] - rate[j])) ** 2 for j in "abcd")
    return pi


def test_Q_is_the_quadratic_form_of_eq_3_25():
    p = APPENDIX_A.defaults()
    Q, R = cost_matrices(p)
    rng = np.random.default_rng(1)
    for _ in range(5):
        x = rng.normal(size=18)
        assert x @ Q @ x == pytest.approx(_pi_by_hand(x, p), rel=1e-12)
    assert np.allclose(Q, Q.T)
    assert np.all(Q[14:] == 0) and np.all(Q[:, 14:] == 0)      # no term in the road heights
    assert np.min(np.linalg.eigvalsh(Q)) > -1e-9 * np.max(np.abs(Q))
    assert np.array_equal(R, p["q_6"] * np.eye(4))


def test_cost_matrices_follow_the_parameters():
    p = APPENDIX_A.defaults().replace(q_1=20.0, q_6=1e-6)
    Q, R = cost_matrices(p)
    Q0, _ = cost_matrices()
    i = NAMES.index("phi'")
    assert Q[i, i] - Q0[i, i] == pytest.approx(10.0)
    assert R[0, 0] == 1e-6


def test_riccati_residuals_are_round_off(d):
    assert d.lqr.residual11 < 1e-10
    assert d.lqr.residual12 < 1e-10
    assert d.kalman_residual < 1e-10
    n = 14
    assert care_residual(d.A[:n, :n], d.B1[:n], d.Q[:n, :n], d.R, d.lqr.P11) < 1e-10


def test_14_state_gain_is_the_vehicle_block_of_the_18_state_gain(d):
    K14, _ = lqr(d.A[:14, :14], d.B1[:14], d.Q[:14, :14], d.R)
    assert np.allclose(K14, d.K_r[:, :14], rtol=1e-10, atol=1e-8)
    assert np.array_equal(d.K_r_14, d.K_r[:, :14])


def test_exact_road_gains_agree_with_a_general_solver_on_the_shifted_problem(d):
    # Independent route: a general Riccati solver works once the road integrators are shifted to -s;
    # the gain then differs from the exact one by O(s).
    for s in (1e-3, 1e-5):
        K = shifted_tracking_lqr(d.A, d.B1, d.Q, d.R, s)
        err = np.max(np.abs(K - d.K_r)) / np.max(np.abs(d.K_r))
        assert err < 100 * s


def test_general_solver_fails_on_the_unshifted_18_state_problem(d):
    with pytest.raises(ParameterError, match="uncontrollable"):
        lqr(d.A, d.B1, d.Q, d.R)


def test_tracking_lqr_refuses_road_states_driven_by_the_vehicle(d):
    A = d.A.copy()
    A[15, 3] = 1.0
    with pytest.raises(ParameterError, match="A21 = 0"):
        tracking_lqr(A, d.B1, d.Q, d.R)


@pytest.mark.parametrize("number", [2, 3, 4])
@pytest.mark.parametrize("gains", ["computed", "thesis"])
def test_closed_loop_poles_in_left_half_plane(number, gains):
    assert np.max(vehicle(number, gains).poles().real) < -0.1


def test_observer_and_regulator_poles_in_left_half_plane(d):
    n = 14
    assert np.max(np.linalg.eigvals(d.A[:n, :n] - d.K_e @ d.C).real) < 0
    assert np.max(np.linalg.eigvals(d.A[:n, :n] - d.B1[:n] @ d.K_r_14).real) < 0


def test_V11_sits_on_the_wheel_rates():
    V11, V22 = observer_noise()
    nonzero = [NAMES[i] for i in np.nonzero(np.diag(V11))[0]]
    assert nonzero == ["z1d", "z2d", "z3d", "z4d"]
    p = APPENDIX_A.defaults()
    assert V11[7, 7] == pytest.approx(p["k_t"] ** 2 * p["zr2"] / p["M_1"] ** 2)
    assert np.array_equal(V22, p["w2"] * np.eye(8))


def test_K_e_equals_appendix_B_to_its_printed_digits(d):
    printed = np.asarray(thesis.K_E, dtype=float)
    diff = np.abs(d.K_e - printed)
    ok = (diff <= KE_TOLERANCE["absolute"]) | (diff <= KE_TOLERANCE["relative"] * np.abs(printed))
    assert printed.shape == (14, 8)
    assert ok.all(), f"{(~ok).sum()} of 112 entries differ: largest {diff.max()}"


def test_appendix_B_K_e_digits_are_truncated_not_rounded(d):
    printed = np.asarray(thesis.K_E, dtype=float)
    assert np.allclose(np.trunc(d.K_e * 1000) / 1000, printed, atol=1e-9)
    assert not np.allclose(np.round(d.K_e, 3), printed, atol=1e-9)


def test_kalman_gain_is_the_dual_lqr(d):
    K_e, P = kalman_bucy(d.A[:14, :14], d.C, d.V11, d.V22)
    Kd, Pd = lqr(d.A[:14, :14].T, d.C.T, d.V11 + 0 * d.V11, d.V22)
    assert np.allclose(K_e, Kd.T, rtol=1e-8, atol=1e-10)


def test_computed_gains_are_mirror_symmetric_and_printed_K_r_is_not(d):
    rows, forces = NAMES, [str(s) for s in INPUTS]
    assert mirror_asymmetry(d.K_r, forces, rows) < 1e-8
    assert mirror_asymmetry(d.K_e, rows[:14], list(MEASUREMENTS)) < 1e-8
    printed = thesis_gains()
    assert mirror_asymmetry(printed["K_e"], rows[:14], list(MEASUREMENTS)) < 1e-12
    # Appendix B's K_r breaks left/right symmetry by 9% of its largest entry (e.g. 2022.396 vs -2021.458):
    assert mirror_asymmetry(printed["K_r"], forces, rows) > 0.05


def test_printed_14_state_gain_is_the_first_rows_of_the_printed_18_state_gain():
    g = thesis_gains()
    assert np.array_equal(g["K_r_14"], g["K_r"][:, :14])


def test_printed_K_r_is_not_optimal_for_any_cost_of_the_form_of_eq_3_25(d):
    rounded = inverse_optimality(np.round(d.K_r_14, 3), d)["residual"]
    printed = inverse_optimality(thesis_gains()["K_r_14"], d)["residual"]
    assert rounded < 1e-6
    assert printed > 100 * rounded


def test_computed_K_r_differs_from_appendix_B(d):
    cmp = compare_gains(d)
    assert cmp["findings"]["K_e_matches_printed_digits"]
    th = NAMES.index("theta'")
    assert cmp["K_r"]["thesis"][th, 0] == -10900.107
    assert abs(cmp["K_r"]["relative"][th, 0]) > 0.4
    assert cmp["K_r"]["max_absolute"] > 1000


def test_a_riccati_equation_scipy_cannot_solve_is_refused_by_name():
    """Parameters whose filter Hamiltonian has eigenvalues on the imaginary axis (a fuzz case of `modelgen tables`:
    a front spring of 1e-12 N/m) give a ParameterError naming the equation, not scipy's LinAlgError."""
    params = APPENDIX_A.defaults().replace(I_y=4041.1517770786704, q_4=2.7494663866280767e-07, q_3=100.0,
                                           k_t=176190.43001496693, k_f=1e-12)
    with pytest.raises(ParameterError, match="filter Riccati equation could not be solved"):
        design(params)
