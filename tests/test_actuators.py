"""Linear actuator blocks of section 5.2 and the closed loop with actuator states that are not fed back."""

import numpy as np
import pytest
from scipy.optimize import linear_sum_assignment

from modelgen.errors import ParameterError
from modelgen.linear import actuators as act
from modelgen.linear.system import closed_loop
from modelgen.thesis.vehicles import vehicle

from _numerics import actuated_loop_by_hand

F_HZ = np.array([0.05, 0.3, 2.0, 9.0, 55.0, 400.0])
OMEGA = 2 * np.pi * F_HZ


@pytest.fixture(scope="module")
def v4():
    return vehicle(4)


def _loop(v, actuator=None):
    """The vehicle's loop with ``actuator`` folded into its controller, road heights as inputs."""
    c = v.controller if actuator is None else act.with_actuator(v.controller, actuator)
    return closed_loop(v.plant, c, outputs=()).height_input_form()


def test_first_order_block_is_eq_5_26():
    tau = 0.07
    H = act.first_order_actuator(tau).frequency_response(F_HZ)
    expected = 1 / (tau * 1j * OMEGA + 1)
    assert np.allclose(H, np.eye(4)[:, :, None] * expected, rtol=1e-12, atol=1e-14)


def test_second_order_block_is_eq_5_27_as_corrected():
    wn, zeta = 2 * np.pi * 3.0, 0.4
    H = act.second_order_actuator(wn, zeta).frequency_response(F_HZ)
    s = 1j * OMEGA
    expected = 1 / (s ** 2 / wn ** 2 + 2 * zeta * s / wn + 1)
    assert np.allclose(H, np.eye(4)[:, :, None] * expected, rtol=1e-12, atol=1e-14)


def test_thesis_eq_5_27_as_printed_is_not_the_second_order_actuator():
    """Printed: 1/(omega_n^2 s^2 + 2 zeta s/omega_n + 1); its resonance is not at omega_n."""
    wn, zeta = 2 * np.pi * 3.0, 1.0
    s = 1j * OMEGA[1:]
    printed = 1 / (wn ** 2 * s ** 2 + 2 * zeta * s / wn + 1)
    built = act.second_order_actuator(wn, zeta).frequency_response(F_HZ[1:])[0, 0]
    assert not np.allclose(printed, built, rtol=1e-2)


def test_eq_5_25_is_the_series_connection():
    tau, wn, zeta = 0.03, 2 * np.pi * 8, 0.7
    both = act.series(act.second_order_actuator(wn, zeta), act.first_order_actuator(tau))
    s = 1j * OMEGA
    expected = 1 / ((tau * s + 1) * (s ** 2 / wn ** 2 + 2 * zeta * s / wn + 1))
    assert np.allclose(both.frequency_response(F_HZ)[2, 2], expected, rtol=1e-12)
    assert both.n_states == 12 and len(set(both.state_names)) == 12


@pytest.mark.parametrize("block", [act.first_order_actuator(0.2), act.second_order_actuator(5.0, 1.0),
                                   act.second_order_actuator(50.0, 0.0), act.ideal_actuator()])
def test_every_block_has_unit_dc_gain(block):
    assert np.allclose(block.dc_gain(), np.eye(4), atol=1e-14)


@pytest.mark.parametrize("number", [2, 4])
def test_ideal_actuator_gives_the_vehicle_closed_loop(number):
    v = vehicle(number)
    loop = _loop(v, act.ideal_actuator())
    ideal = _loop(v)
    assert np.allclose(loop.A, ideal.A, rtol=1e-13, atol=1e-12)
    assert np.allclose(loop.B, ideal.B, rtol=1e-13, atol=1e-12)
    assert loop.state_names == v.state_names()


def test_actuator_states_are_not_fed_back(v4):
    a = act.second_order_actuator(30.0)
    loop = _loop(v4, a)
    na, nc = a.n_states, v4.controller.n_states
    # the controller (observer) rows never read the actuator states; the plant reads them as the applied force
    controller_rows = slice(14, 14 + nc)
    assert np.all(loop.A[controller_rows, -na:] == 0)
    assert np.any(loop.A[:14, -na:] != 0)
    assert loop.state_names[-na:] == a.state_names


def test_actuated_loop_equals_the_loop_written_out(v4):
    """``with_actuator`` + ``closed_loop`` against the plant, observer and actuator equations assembled by hand."""
    a = act.first_order_actuator(0.05)
    A, B = actuated_loop_by_hand(v4, a)
    loop = closed_loop(v4.plant, act.with_actuator(v4.controller, a), outputs=())
    np.testing.assert_allclose(loop.A, A, rtol=1e-13, atol=1e-9)
    np.testing.assert_array_equal(loop.B, B)



def _eigen_distance(ideal, other):
    D = np.abs(ideal[:, None] - other[None, :]) / np.abs(ideal[:, None])
    rows, cols = linear_sum_assignment(D)
    return D[rows, cols].max()


@pytest.mark.parametrize("number", [2, 4])
def test_eigenvalues_approach_the_ideal_ones_as_the_actuator_gets_fast(number):
    v = vehicle(number)
    ideal = _loop(v).poles()
    first = [_eigen_distance(ideal, _loop(v, act.first_order_actuator(t)).poles()) for t in (1e-3, 1e-4, 1e-5)]
    second = [_eigen_distance(ideal, _loop(v, act.second_order_actuator(w)).poles()) for w in (1e4, 1e5, 1e6)]
    for d in (first, second):
        assert d[0] > d[1] > d[2]
        assert d[2] < 2e-4
        assert d[1] / d[2] == pytest.approx(10, rel=0.2)


def _peak_fraction(v4, actuator, state, pattern):
    """How much of the ideal actuator's reduction of the peak response is lost (0: ideal, 1: passive)."""
    omega = 2 * np.pi * np.linspace(0.3, 3.0, 250)
    road = np.array(pattern, dtype=float)

    def peak(F, G, names):
        C = np.zeros(F.shape[0])
        C[list(names).index(state)] = 1
        eye = np.eye(F.shape[0])
        return max(abs(C @ np.linalg.solve(1j * w * eye - F, G @ road)) for w in omega)

    passive = _loop(vehicle(1))
    p1 = peak(passive.A, passive.B, passive.state_names)
    ideal = _loop(v4)
    pI = peak(ideal.A, ideal.B, ideal.state_names)
    loop = _loop(v4, actuator)
    return (peak(loop.A, loop.B, loop.state_names) - pI) / (p1 - pI)


# road heights under lf, lr, rf, rr
BODY_MODES = {"zd": (1, 1, 1, 1), "thd": (1, -1, 1, -1), "phid": (1, 1, -1, -1)}


@pytest.mark.parametrize("state", BODY_MODES)
def test_tau_1s_is_nearly_passive_and_tau_10ms_nearly_ideal_at_the_body_modes(v4, state):
    slow = _peak_fraction(v4, act.first_order_actuator(1.0), state, BODY_MODES[state])
    fast = _peak_fraction(v4, act.first_order_actuator(0.01), state, BODY_MODES[state])
    assert slow > 0.65
    assert fast < 0.1


@pytest.mark.parametrize("call, message", [
    (lambda: act.first_order_actuator(-0.1), "`tau_h` must be positive"),
    (lambda: act.first_order_actuator(0.0), "ideal_actuator"),
    (lambda: act.first_order_actuator(float("nan")), "finite"),
    (lambda: act.first_order_actuator(True), "number"),
    (lambda: act.second_order_actuator(0.0), "`omega_n` must be positive"),
    (lambda: act.second_order_actuator(10.0, -0.1), "`zeta` must be non-negative"),
    (lambda: act.second_order_actuator(10.0, 1.0, n_channels=0), "n_channels"),
    (lambda: act.series(act.first_order_actuator(1.0, 2), act.first_order_actuator(1.0)), "channels"),
])
def test_bad_actuator_parameters_are_refused(call, message):
    with pytest.raises(ParameterError, match=message):
        call()


def test_actuator_of_the_wrong_size_is_refused(v4):
    with pytest.raises(ParameterError, match="3 channels for 4"):
        act.with_actuator(v4.controller, act.first_order_actuator(0.1, n_channels=3))
