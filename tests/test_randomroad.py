"""Random-road RMS: Lyapunov against the exact-delay spectral integral and a simulated random road."""

import math

import numpy as np
import pytest

from modelgen.errors import ParameterError
from modelgen.linear.system import closed_loop
from modelgen.linear.randomroad import (ISO_CLASSES, RANDOM_ROAD_OUTPUTS, pade_delay, random_road_profile, random_road_rms,
                                 rate_intensity, rms_by_class, spectral_rms)
from modelgen.simulation.random_roads import simulated_rms
from modelgen.thesis.vehicles import vehicle

SPEED = 24.59
OUTPUTS = tuple(RANDOM_ROAD_OUTPUTS)


@pytest.fixture(scope="module")
def loops():
    return {n: closed_loop(vehicle(n), outputs=OUTPUTS + ("z",)) for n in (1, 2, 4)}


@pytest.mark.parametrize("number", [1, 2, 4])
def test_lyapunov_with_pade_matches_the_exact_delay_spectral_integral(loops, number):
    """Two independent paths: Lyapunov (Pade delay, projected integrators) vs the spectral integral with e^{-jw tau}."""
    ly = random_road_rms(loops[number], "C", SPEED)
    ref = spectral_rms(loops[number], "C", SPEED)
    np.testing.assert_allclose(ly.rms, ref.rms, rtol=1e-4)
    # measured: largest relative difference 3e-6 (vehicle 1), 9e-6 (2), 5e-6 (4)


def test_the_pade_order_matters_and_8_is_enough(loops):
    ref = spectral_rms(loops[1], "C", SPEED).rms
    err = {N: np.max(np.abs(random_road_rms(loops[1], "C", SPEED, pade_order=N).rms / ref - 1)) for N in (2, 8)}
    assert err[2] > 1e-2 > 1e-4 > err[8]


@pytest.mark.parametrize("order", [1, 2, 5, 8, 12])
def test_the_pade_realisation_is_scipy_signal_tf2ss_exactly(order):
    from scipy.signal import tf2ss

    from modelgen.linear.randomroad import _tf2ss
    rng = np.random.default_rng(order)
    for num, den in ((rng.normal(size=order + 1), rng.normal(size=order + 1)),
                     (np.r_[0.5, rng.normal(size=order)], np.r_[2.5, rng.normal(size=order)])):
        ours, theirs = _tf2ss(num, den), tf2ss(num, den)
        for a, b in zip(ours, theirs):
            assert a.shape == b.shape and np.array_equal(a, b)


def test_pade_approximant_is_all_pass_and_close_to_the_delay():
    tau = 0.108
    A, B, C, D = pade_delay(tau, 8)
    w = np.array([1e-3, 1.0, 10.0, 30.0, 60.0])
    P = np.array([(C @ np.linalg.solve(1j * x * np.eye(8) - A, B))[0, 0] + D[0, 0] for x in w])
    np.testing.assert_allclose(np.abs(P), 1.0, atol=1e-12)
    assert np.all(np.abs(P - np.exp(-1j * w * tau))[w * tau < 3.5] < 1e-6)
    assert np.max(np.linalg.eigvals(A).real) < 0


@pytest.mark.parametrize("number", [1, 2])
def test_simulated_random_road_agrees_with_lyapunov_within_5_percent(loops, number):
    """A generated class C road at 24.59 m/s, 400 s: sample RMS vs Lyapunov for every output."""
    ly = random_road_rms(loops[number], "C", SPEED, outputs=OUTPUTS)
    sim = simulated_rms(vehicle(number), "C", SPEED, duration=400.0, outputs=OUTPUTS, seed=20240611)
    np.testing.assert_allclose(sim.rms, ly.rms, rtol=0.05)


def test_rms_scales_with_the_square_root_of_roughness(loops):
    by_class = rms_by_class(loops[1], speed=SPEED)
    for c in ISO_CLASSES:
        direct = random_road_rms(loops[1], c, SPEED)
        np.testing.assert_allclose(by_class[c].rms, direct.rms, rtol=1e-10)
        np.testing.assert_allclose(direct.rms / by_class["A"].rms,
                                   math.sqrt(ISO_CLASSES[c] / ISO_CLASSES["A"]), rtol=1e-10)
    a = simulated_rms(vehicle(1), "A", SPEED, duration=30.0, seed=7, outputs=OUTPUTS + ("z",))
    e = simulated_rms(vehicle(1), "E", SPEED, duration=30.0, seed=7, outputs=OUTPUTS + ("z",))
    np.testing.assert_allclose(e.rms / a.rms, 16.0, rtol=1e-9)


def test_identical_tracks_give_no_roll_and_equal_sides(loops):
    r = random_road_rms(loops[1], "C", SPEED, coherence=1.0)
    assert r["phidd"] < 1e-5 * r["zdd"]        # round-off: the variance ratio is ~1e-12
    assert r["defl_a"] == pytest.approx(r["defl_c"], rel=1e-9)
    independent = random_road_rms(loops[1], "C", SPEED, coherence=0.0)
    assert independent["phidd"] > 0.5 * independent["zdd"]


def test_road_rate_intensity_is_the_iso_spectrum():
    """Slope PSD (2 pi n)^2 Gd(n) is flat, 4 pi^2 Gd(n0) n0^2 one-sided; the sampled road has that increment variance."""
    q = rate_intensity("C", SPEED)
    assert q == pytest.approx(2 * math.pi ** 2 * 256e-6 * 0.1 ** 2 * SPEED)
    dx = 0.05
    _, z = random_road_profile("C", 20000.0, dx, seed=3)
    inc = np.diff(z, axis=1)
    qx = q / SPEED
    np.testing.assert_allclose(inc.var(axis=1), qx * dx, rtol=0.03)


def test_absolute_bounce_has_no_stationary_variance(loops):
    with pytest.raises(ParameterError, match="random walk"):
        random_road_rms(loops[1], "C", SPEED, outputs=("z",))


@pytest.mark.parametrize("kwargs,needle", [
    ({"speed": -1.0}, "speed"), ({"speed": 0.0}, "speed"), ({"road_class": "Q"}, "unknown road class"),
    ({"road_class": -1e-6}, "roughness"), ({"coherence": 1.5}, "coherence"),
    ({"crossfall_cutoff": 0.0}, "crossfall_cutoff"), ({"outputs": ()}, "empty"), ({"pade_order": 0}, "order"),
])
def test_bad_input_is_refused(loops, kwargs, needle):
    with pytest.raises(ParameterError, match=needle):
        random_road_rms(loops[1], **kwargs)


def test_simulation_refuses_bad_input(loops):
    with pytest.raises(ParameterError, match="speed"):
        simulated_rms(vehicle(1), "C", -3.0)
    with pytest.raises(ParameterError, match="duration"):
        simulated_rms(vehicle(1), "C", SPEED, duration=5.0, discard=10.0)
    with pytest.raises(ParameterError, match="unknown road class"):
        simulated_rms(vehicle(1), "Z", SPEED)
