"""Frequency responses of the closed loops (section 3.3), checked against theory and a time simulation."""

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from modelgen.linear.controllers import LinearController
from modelgen.thesis.crosscheck import stated_frequencies
from modelgen.errors import ParameterError
from modelgen.linear.frequency import (BODY_OUTPUTS, combine_inputs, frequency_grid, input_phases, peak_frequency,
                                       phase_family)
from modelgen.linear.system import closed_loop, frequency_response
from modelgen.symbolic.quarter_car import natural_frequencies_closed_form, quarter_car
from modelgen.symbolic.vehicle7dof import vehicle7dof
from modelgen.thesis.vehicles import vehicle

OUTPUTS = BODY_OUTPUTS + ("z1", "z2", "z1d", "z2d")


@pytest.fixture(scope="module")
def loops():
    return {n: closed_loop(vehicle(n), outputs=OUTPUTS) for n in (1, 2, 3, 4)}


@pytest.fixture(scope="module")
def fine():
    return frequency_grid(0.3, 15.0, 6000)


@pytest.mark.parametrize("number", [1, 2, 3, 4])
def test_tracking_vehicles_follow_the_road_at_low_frequency(loops, number):
    """|H'| -> 1 for bounce with all four wheels in phase: the car follows slow hills."""
    fam = phase_family(loops[number], "bounce", (0.0,), np.array([0.002, 0.005]))
    assert fam.magnitude[0] == pytest.approx(1.0, abs=2e-4)


def test_passive_peaks_sit_at_the_stated_modal_frequencies(loops, fine):
    """Each mode is isolated by the family member and output that excite it and little else.

    Bounce: all wheels in phase, body bounce z. Pitch: rear wheels in
    anti-phase with the front, pitch angle. Roll: right in anti-phase with
    left, roll angle. Wheel hop: the wheels' velocity, left and right in
    anti-phase. The tyre is an undamped spring, so the road drives a wheel
    as a force ``k_t z_road``, and the velocity response of a viscously damped
    oscillator to a force peaks exactly at its undamped frequency (its
    displacement peaks lower, at ``w_n sqrt(1 - 2 zeta^2)``: 8.645 Hz for the
    rear hop with zeta = 0.088, 0.065 Hz from the stated 8.71 Hz).
    """
    stated = stated_frequencies()
    L = loops[1]
    cases = {
        "bounce": ("bounce", 0.0, "z", (1.2, 1.6)),
        "pitch": ("pitch", 180.0, "theta", (0.6, 1.2)),
        "roll": ("roll", 180.0, "phi", (1.0, 1.6)),
        "front wheel hop": ("roll", 180.0, "z1d", (4.0, 12.0)),
        "rear wheel hop": ("roll", 180.0, "z2d", (4.0, 12.0)),
    }
    found = {}
    for mode, (family, sigma, output, band) in cases.items():
        fam = phase_family(L, family, (sigma,), fine, output=output)
        found[mode] = peak_frequency(fine, fam.magnitude[0], band)
    for mode, f in found.items():
        assert abs(f - stated[mode]) < 0.05, (mode, f, stated[mode])
    # measured: bounce 1.364, pitch 0.898, roll 1.284, front hop 6.464, rear hop 8.710 Hz


@pytest.mark.parametrize("number", [2, 3, 4])
@pytest.mark.parametrize("family,sigma", [("bounce", 0.0), ("bounce", 90.0), ("pitch", 180.0), ("roll", 180.0)])
def test_active_peaks_near_the_body_modes_are_lower_than_passive(loops, number, family, sigma):
    """Section 3.3 and 4.2: the active suspensions cut the response around 0.9-1.4 Hz."""
    f = frequency_grid(0.7, 1.6, 200)
    passive = phase_family(loops[1], family, (sigma,), f).magnitude[0].max()
    active = phase_family(loops[number], family, (sigma,), f).magnitude[0].max()
    assert active < 0.75 * passive


def test_batched_response_equals_one_solve_per_frequency(loops):
    L = loops[4]
    f = np.array([0.37, 1.3, 8.1])
    H = L.response(f)
    for k, fk in enumerate(f):
        s = 2j * np.pi * fk
        ref = L.C @ np.linalg.solve(s * np.eye(L.A.shape[0]) - L.A, L.B) + L.D
        np.testing.assert_allclose(H[:, :, k], ref, rtol=1e-12, atol=1e-14)
    np.testing.assert_allclose(L.height_response(f), H * (2j * np.pi * f), rtol=1e-14)


def test_the_height_response_of_a_system_whose_inputs_are_no_road_rates_is_refused():
    """A quarter car whose input is the road height itself (no road-height state): jw H would be 6-60 times the
    response to that height (a newcomer's trial). response() is its response; height_response() refuses."""
    import sympy as sp
    from modelgen import Catalogue, Model, ParameterSpec

    cat = Catalogue("height input", [ParameterSpec("m", 300.0, "kg", "positive", "mass"),
                                     ParameterSpec("k", 2e4, "N/m", "positive", "spring"),
                                     ParameterSpec("c", 1500.0, "N s/m", "positive", "damper")])
    m, k, c = cat.symbols
    z, v, w = sp.symbols("z v w", real=True)
    loop = closed_loop(Model("on_heights", (z, v), (), (w,), [v, (k * (w - z) - c * v) / m], cat), None,
                       outputs=["z"])
    f = np.array([1.0, 10.0])
    s = 2j * np.pi * f
    np.testing.assert_allclose(loop.response(f)[0, 0], 2e4 / (300.0 * s ** 2 + 1500.0 * s + 2e4),
                               rtol=1e-12)
    with pytest.raises(ParameterError, match=r"height_response: the disturbance inputs of 'on_heights' \(w\) are "
                                             r"not road rates"):
        loop.height_response(f)


def test_full_state_feedback_is_eq_3_52():
    """``F = A_tilde - B1_tilde K_r D`` for ``u = -K_r D x_tilde``, and the Model path equals the Vehicle path."""
    v = vehicle(2)
    d = v.design
    loop = closed_loop(v.plant, LinearController.state_feedback(d.K_r, d.D), outputs=())
    np.testing.assert_allclose(loop.A, d.A_tilde - d.B1_tilde @ d.K_r @ d.D, rtol=1e-13, atol=1e-9)
    np.testing.assert_array_equal(loop.B, d.B2_tilde)
    via_model = closed_loop(vehicle7dof(), LinearController.state_feedback(d.K_r, d.D), outputs=BODY_OUTPUTS)
    f = np.array([0.5, 1.0, 5.0])
    np.testing.assert_allclose(via_model.height_response(f),
                               closed_loop(v, outputs=BODY_OUTPUTS).height_response(f), rtol=1e-10)


def _height_form_by_hand(v):
    """The loop with the road heights r as inputs, written out: ``x' = A11 x + A12 r + B1 u`` on the 14 vehicle rows."""
    d, c, n = v.design, v.controller, 14
    A_t, B_t = d.A_tilde, d.B1_tilde
    M1, M2 = c.M[:, :n], c.M[:, n:]
    F = np.block([[A_t[:n, :n] - B_t[:n] @ c.Dc @ M1, -B_t[:n] @ c.Cc], [c.Bc @ M1, c.Ac]])
    G = np.vstack([A_t[:n, n:] - B_t[:n] @ c.Dc @ M2, c.Bc @ M2])
    return F, G


def test_height_form_equals_the_loop_written_out(loops):
    """The road heights as inputs: the general algebra against the vehicle's equations written out by hand."""
    h = loops[4].height_input_form()
    F, G = _height_form_by_hand(vehicle(4))
    np.testing.assert_allclose(h.A, F, rtol=1e-12, atol=1e-9)
    np.testing.assert_allclose(h.B, G, rtol=1e-12, atol=1e-9)
    assert h.input_names == ("z_lf", "z_lr", "z_rf", "z_rr")


def _sinusoid_amplitude(t, y, omega):
    """Complex amplitude ``c`` of ``y ~ Re(c e^{j w t}) + offset`` by least squares."""
    X = np.column_stack([np.cos(omega * t), -np.sin(omega * t), np.ones_like(t)])
    (a, b, _), *_ = np.linalg.lstsq(X, y, rcond=None)
    return a + 1j * b


@pytest.mark.parametrize("number", [1, 2])
@pytest.mark.parametrize("f_hz", [1.1, 6.5])
def test_response_matches_a_time_simulation(loops, number, f_hz):
    """Simulate the closed loop on sinusoidal road heights (evaluated analytically, rear and right lagging)
    and compare the steady-state amplitude and phase of bounce, pitch and roll with ``sum_k H'_k e^{-j sigma_k}``."""
    F, G = _height_form_by_hand(vehicle(number))    # road heights as inputs, states x_tilde[:14] (+ xc)
    omega = 2 * np.pi * f_hz
    lag = np.array([0.0, 0.9, 0.4, 1.3])           # lf, lr, rf, rr: every motion excited

    def rhs(t, s):
        return F @ s + G @ np.sin(omega * t - lag)

    periods = np.ceil(f_hz * 30.0)                  # long enough for the transient to die out
    t_end = periods / f_hz
    t = np.linspace(t_end - 4 / f_hz, t_end, 400)
    sol = solve_ivp(rhs, (0, t_end), np.zeros(F.shape[0]), method="DOP853", rtol=1e-10, atol=1e-13, t_eval=t)
    assert sol.success
    L = loops[number]
    H = combine_inputs(L.height_response(np.array([f_hz])), lag)[:, 0]
    names = vehicle(number).state_names()
    for out in BODY_OUTPUTS:
        # sin(w t - lag) = Re(-j e^{j w t} e^{-j lag})
        expected = -1j * H[L.output_index(out)]
        got = _sinusoid_amplitude(t, sol.y[names.index(out)], omega)
        assert abs(got - expected) < 2e-5 * abs(expected) + 1e-12, (out, got, expected)


def test_the_quarter_car_goes_through_the_same_machinery():
    """A generic model: the passive quarter car follows the road and resonates near its closed-form frequencies."""
    L = closed_loop(quarter_car(), outputs=("z_s", "z_ud"))
    f = frequency_grid(0.005, 30, 8000)
    Hp = L.height_response(f)
    assert abs(Hp[0, 0, 0]) == pytest.approx(1.0, abs=1e-3)
    f_body, f_wheel = natural_frequencies_closed_form()
    assert abs(peak_frequency(f, np.abs(Hp[1, 0]), (0.5 * f_wheel, 2 * f_wheel)) - f_wheel) < 0.05 * f_wheel


def test_phase_lags_are_applied_to_the_right_wheels():
    np.testing.assert_array_equal(input_phases("bounce", 1.0), [0.0, 1.0, 0.0, 1.0])
    np.testing.assert_array_equal(input_phases("roll", 1.0), [0.0, 0.0, 1.0, 1.0])


def test_roll_is_not_excited_by_symmetric_inputs(loops):
    fam = phase_family(loops[1], "roll", (0.0,), frequency_grid(n=50))
    assert fam.magnitude.max() < 1e-12


def test_phases_from_a_speed(loops):
    """At speed V the rear lag is ``w (a + b) / V``; at very low speed the lag is large, at f -> 0 it vanishes."""
    fam = phase_family(loops[1], "bounce", (), np.array([0.001, 1.0]), speeds=(24.59,))
    assert fam.phases[0][1] == pytest.approx(2 * np.pi * 1.0 * loops[1].wheelbase / 24.59)
    assert fam.magnitude[0, 0] == pytest.approx(1.0, abs=1e-3)


@pytest.mark.parametrize("grid,needle", [([], "empty"), ([1.0, 0.5, 2.0], "increasing"), ([1.0, 1.0], "increasing"),
                                         ([-1.0, 1.0], "positive"), ([[1.0, 2.0]], "1-dimensional"),
                                         ([1.0, np.nan], "finite")])
def test_bad_frequency_grids_are_refused(loops, grid, needle):
    with pytest.raises(ParameterError, match=needle):
        loops[1].response(grid)


def test_bad_names_are_refused(loops):
    with pytest.raises(ParameterError, match="unknown output 'bogus'"):
        closed_loop(vehicle(1), outputs=("bogus",))
    with pytest.raises(ParameterError, match="unknown family"):
        phase_family(loops[1], "yaw")
    with pytest.raises(ParameterError, match="no output named"):
        loops[1].output_index("F_a")


def test_frequency_response_checks_shapes():
    with pytest.raises(Exception, match="expected shape"):
        frequency_response(np.eye(2), np.ones((3, 1)), np.ones((1, 2)), np.zeros((1, 1)), [1.0])
