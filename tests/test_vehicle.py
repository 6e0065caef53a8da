"""The 7-DOF model: its linearisation against finite differences, energy, symmetry and frequencies."""

import numpy as np
import pytest
import sympy as sp
from hypothesis import given, settings, strategies as st

from _numerics import central_jacobian
from modelgen.thesis.crosscheck import stated_frequencies
from modelgen.symbolic.modes import MODE_NAMES, vehicle_modes
from modelgen.parameters import APPENDIX_A, ParameterSet
from modelgen.symbolic.vehicle7dof import CORNERS, REGULATOR_STATES, TRACKING_STATES, Vehicle7DOF, vehicle7dof


@pytest.fixture(scope="module")
def vehicle():
    return vehicle7dof()


@pytest.fixture(scope="module")
def rhs_jacobian(vehicle):
    """df/dx of the nonlinear model, differentiated and lambdified once (not once an example)."""
    return sp.lambdify([list(vehicle.states), list(vehicle.inputs), list(vehicle.road_inputs), list(vehicle.parameters)],
                       vehicle.rhs.jacobian(list(vehicle.states)), "numpy")


def random_params(seed):
    rng = np.random.default_rng(seed)
    return ParameterSet(APPENDIX_A, {n: s.value * rng.uniform(0.5, 2.0) for n, s in APPENDIX_A.items()})


@settings(max_examples=15, deadline=None)
@given(st.integers(0, 2**31 - 1))
def test_linearisation_is_the_jacobian_at_equilibrium(vehicle, seed):
    """A_tilde, B1_tilde, B2_tilde equal central differences of the nonlinear f at rest."""
    p = random_params(seed)
    A, B1, B2 = (m.numeric(p) for m in vehicle.tracking)
    x0, u0, w0 = np.zeros(18), np.zeros(4), np.zeros(4)
    fx = central_jacobian(lambda x: vehicle.evaluate_rhs(0, x, u0, w0, p), x0, np.full(18, 1e-6))
    fu = central_jacobian(lambda u: vehicle.evaluate_rhs(0, x0, u, w0, p), u0, np.full(4, 1.0))
    fw = central_jacobian(lambda w: vehicle.evaluate_rhs(0, x0, u0, w, p), w0, np.full(4, 1.0))
    scale = np.abs(A).max()
    assert np.allclose(A, fx, rtol=1e-6, atol=1e-7 * scale)
    assert np.allclose(B1, fu, rtol=1e-9, atol=1e-12)
    assert np.allclose(B2, fw, rtol=1e-9, atol=1e-12)


@settings(max_examples=15, deadline=None)
@given(st.integers(0, 2**31 - 1))
def test_symbolic_jacobian_matches_finite_differences_away_from_rest(vehicle, rhs_jacobian, seed):
    """The same machinery at random states (angles up to 0.3 rad), where the model is nonlinear."""
    p = random_params(seed)
    rng = np.random.default_rng(seed)
    x = rng.normal(scale=0.1, size=18)
    x[2:4] = rng.uniform(-0.3, 0.3, 2)
    u, w = rng.normal(scale=100, size=4), rng.normal(scale=0.1, size=4)
    J = np.array(rhs_jacobian(x, u, w, p.vector(vehicle.parameters)), dtype=float)
    fd = central_jacobian(lambda xx: vehicle.evaluate_rhs(0, xx, u, w, p), x, np.full(18, 1e-6))
    assert np.allclose(J, fd, rtol=1e-5, atol=1e-5 * np.abs(J).max())
    # and away from rest the model is not its linearisation: the angles matter
    A = vehicle.tracking[0].numeric(p)
    assert not np.allclose(J, A, rtol=1e-3, atol=1e-3)


def test_linearisation_error_is_third_order(vehicle):
    """f(eps x) - eps A x shrinks like eps^3: the kinematics are exact, not typed small-angle.

    The rigid-body terms (sin phi cos theta, their chain rule) are odd in the
    state, so the first terms linearisation drops are cubic.
    """
    rng = np.random.default_rng(1)
    x = rng.normal(size=18)
    A = vehicle.tracking[0].numeric()
    errs = []
    for eps in (1e-2, 1e-3):
        errs.append(np.linalg.norm(vehicle.evaluate_rhs(0, eps * x, np.zeros(4), np.zeros(4)) - eps * A @ x))
    assert errs[0] > 1e-6
    assert 500 < errs[0] / errs[1] < 2000


def test_model_uses_sines_not_small_angles(vehicle):
    assert vehicle.rhs.has(sp.sin) and vehicle.rhs.has(sp.cos)
    assert not vehicle.tracking[0].expr.has(sp.sin)


def test_energy_balance(vehicle):
    """dE/dt equals damper dissipation plus actuator and road power, at random states.

    E is the kinetic energy plus the spring and tyre energies with the exact
    corner heights; this checks that the generalised forces are consistent
    with the kinematics (virtual work) in the nonlinear model.
    """
    from modelgen.symbolic import vehicle7dof as vmod
    P = {n: APPENDIX_A.symbol(n) for n in APPENDIX_A}
    s = {str(v): v for v in TRACKING_STATES}
    kinetic = (P["I_x"] * s["phid"] ** 2 + P["I_y"] * s["thd"] ** 2 + P["M_s"] * s["zd"] ** 2) / 2
    potential = 0
    for c in CORNERS:
        kinetic += c.mass * c.wheel_rate ** 2 / 2
        potential += c.k * (c.wheel - vmod.corner_height(c)) ** 2 / 2 + P["k_t"] * (c.road - c.wheel) ** 2 / 2
    energy = kinetic + potential
    dE = sum(sp.diff(energy, x) * f for x, f in zip(vehicle.states, vehicle.rhs))
    outs = vehicle.outputs
    expected = 0
    for c in CORNERS:
        # damper and actuator push the body up and the wheel down: power = force * (corner - wheel rate)
        expected += outs[f"F_damp_{c.label}"] * outs[f"defl_rate_{c.label}"]         # <= 0: dissipated
        expected += c.force * outs[f"defl_rate_{c.label}"]                            # actuator power
        expected += P["k_t"] * (c.road - c.wheel) * vehicle.road_inputs[c.index - 1]  # road pushes the tyre
    args = [list(vehicle.states), list(vehicle.inputs), list(vehicle.road_inputs), list(vehicle.parameters)]
    f_dE, f_exp = sp.lambdify(args, dE), sp.lambdify(args, expected)
    rng = np.random.default_rng(7)
    for _ in range(20):
        x = rng.normal(scale=0.2, size=18)
        u, w = rng.normal(scale=200, size=4), rng.normal(scale=0.3, size=4)
        p = random_params(int(rng.integers(1 << 30))).vector(vehicle.parameters)
        a, b = f_dE(x, u, w, p), f_exp(x, u, w, p)
        assert a == pytest.approx(b, rel=1e-9, abs=1e-9)


def test_left_right_mirror_symmetry(vehicle):
    """Swapping left and right (and the wheel masses) maps every derived matrix onto itself."""
    labels, swap = Vehicle7DOF.mirror()
    for name, m in vehicle.matrices().items():
        M = sp.Matrix(m.expr)
        for i, r in enumerate(m.rows):
            for j, c in enumerate(m.cols):
                (mr, sr), (mc, sc) = labels[r], labels[c]
                mirrored = (sr * sc * M[m.rows.index(mr), m.cols.index(mc)]).xreplace(swap)
                assert sp.simplify(mirrored - M[i, j]) == 0, (name, r, c)


def test_each_wheel_has_its_own_mass(vehicle):
    """Eqs 3.5-3.7 print M_1 for every wheel; the model gives each wheel its mass."""
    B1 = vehicle.tracking[1]
    for c in CORNERS:
        assert B1.entry(str(c.wheel_rate), str(c.force)) == -1 / c.mass


def test_regulator_matrices(vehicle):
    A_t, B1_t, B2_t = (m.numeric() for m in vehicle.tracking)
    D = vehicle.D.numeric()
    A, B1, B2 = (m.numeric() for m in vehicle.regulator)
    assert np.allclose(A, D @ A_t @ np.linalg.inv(D))
    assert np.allclose(B1, D @ B1_t) and np.allclose(B2, D @ B2_t)
    assert np.allclose(D[:14, :14], np.eye(14)) and np.allclose(D[14:], np.eye(18)[14:])
    # the road heights are uncontrollable integrators of the regulator system
    assert np.allclose(A[14:], 0) and np.allclose(B1[14:], 0) and np.allclose(B2[14:], np.eye(4))
    assert vehicle.D.rows == tuple(map(str, REGULATOR_STATES))


def test_measurement_matrix(vehicle):
    C = vehicle.C.numeric()
    assert C.shape == (8, 14)
    # each deflection row sums the corner height and subtracts one wheel
    for k, c in enumerate(CORNERS):
        assert C[2 * k, 6 + 2 * k] == -1 and C[2 * k + 1, 7 + 2 * k] == -1
        assert C[2 * k, 4] == 1 and C[2 * k + 1, 5] == 1


def test_stated_frequencies_are_undamped_natural_frequencies(vehicle):
    """Section 3.3's 1.38, 0.91, 1.31 Hz and chapter 5's 6.46, 8.71 Hz are |lambda|/2pi of A_tilde.

    The issue asked for the damped frequencies; those do not match (bounce
    1.354 Hz, roll 1.294 Hz), the undamped ones match to 0.01 Hz.
    """
    stated = stated_frequencies()
    modes = vehicle_modes(vehicle.tracking[0].numeric())
    for name in MODE_NAMES:
        kind = [m for m in modes if m.name == name]
        assert kind, name
        assert min(abs(m.undamped_hz - stated[name]) for m in kind) < 0.01, name
    bounce = next(m for m in modes if m.name == "bounce")
    assert abs(bounce.damped_hz - stated["bounce"]) > 0.02
    # two wheel-hop modes per axle (in phase and anti-phase); the rear in-phase one sits 0.02 Hz lower
    rear = sorted(m.undamped_hz for m in modes if m.name == "rear wheel hop")
    assert len(rear) == 2 and rear[1] - rear[0] == pytest.approx(0.020, abs=0.002)


def test_rest_pose_shows_the_sign_of_eq_3_14(vehicle):
    rest = vehicle.rest_pose_residuals()
    T = sp.Symbol("T", real=True)
    assert rest["theta'"] == 2 * T
    assert all(v == 0 for k, v in rest.items() if k != "theta'")
