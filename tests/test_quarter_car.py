"""The quarter car goes through the same machinery and matches its closed form."""

import numpy as np
import pytest
import sympy as sp

from modelgen.symbolic.quarter_car import QUARTER_CAR, natural_frequencies_closed_form, quarter_car


def test_linearisation_equals_the_hand_derivation():
    qc = quarter_car()
    lin = qc.linearise()
    ms, mu, ks, cs, kt = (QUARTER_CAR.symbol(n) for n in ("m_s", "m_u", "k_s", "c_s", "k_t"))
    hand = sp.Matrix([
        [0, 1, 0, 0, 0],
        [-ks / ms, -cs / ms, ks / ms, cs / ms, 0],
        [0, 0, 0, 1, 0],
        [ks / mu, cs / mu, -(ks + kt) / mu, -cs / mu, kt / mu],
        [0, 0, 0, 0, 0],
    ])
    assert sp.simplify(lin.A.expr - hand) == sp.zeros(5, 5)
    assert sp.simplify(lin.B1.expr - sp.Matrix([0, 1 / ms, 0, -1 / mu, 0])) == sp.zeros(5, 1)
    assert lin.B2.expr == sp.Matrix([0, 0, 0, 0, 1])
    assert lin.A.rows == ("z_s", "z_sd", "z_u", "z_ud", "z_r")


@pytest.mark.parametrize("changes", [{}, {"m_s": 400.0, "k_t": 180000.0}, {"k_s": 30000.0, "m_u": 40.0}])
def test_natural_frequencies_match_the_closed_form(changes):
    params = QUARTER_CAR.defaults().replace(c_s=0.0, **changes)
    A = quarter_car().linearise().A.numeric(params)[:4, :4]
    lam = np.linalg.eigvals(A)
    assert np.allclose(lam.real, 0, atol=1e-9)
    computed = np.sort(np.abs(lam.imag[lam.imag > 0])) / (2 * np.pi)
    assert computed == pytest.approx(natural_frequencies_closed_form(params), rel=1e-10)


def test_default_frequencies_are_body_and_wheel_hop():
    body, hop = natural_frequencies_closed_form()
    assert 1.0 < body < 1.6 and 6 < hop < 7.5
