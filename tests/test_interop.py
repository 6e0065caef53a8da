"""python-control conversion: names survive and the frequency responses agree with ours."""

import numpy as np
import pytest

control = pytest.importorskip("control")

from modelgen.errors import ParameterError  # noqa: E402
from modelgen.linear.system import closed_loop  # noqa: E402
from modelgen.linear.interop import to_statespace  # noqa: E402
from modelgen.thesis.vehicles import vehicle  # noqa: E402

F_HZ = np.array([0.3, 0.91, 1.38, 6.46, 15.0])


@pytest.mark.parametrize("number", [1, 4])
def test_height_input_statespace_reproduces_H_prime(number):
    loop = closed_loop(vehicle(number), outputs=("z", "theta", "phi", "F_t1", "zdd"))
    sys = to_statespace(loop)
    assert list(sys.input_labels) == ["z_lf", "z_lr", "z_rf", "z_rr"]
    assert list(sys.output_labels) == ["z", "theta", "phi", "F_t1", "zdd"]
    resp = control.frequency_response(sys, 2 * np.pi * F_HZ)
    np.testing.assert_allclose(resp.complex, loop.height_response(F_HZ), rtol=1e-9, atol=1e-12)


def test_rate_input_statespace_is_eq_3_52_with_named_states():
    loop = closed_loop(vehicle(2), outputs=("z", "theta", "phi"))
    sys = to_statespace(loop, inputs="rate")
    assert list(sys.input_labels) == ["zd_lf", "zd_lr", "zd_rf", "zd_rr"]
    assert list(sys.state_labels)[:6] == ["phid", "thd", "phi", "theta", "z", "zd"]
    resp = control.frequency_response(sys, 2 * np.pi * F_HZ)
    np.testing.assert_allclose(resp.complex, loop.response(F_HZ), rtol=1e-9)
    # the named subsystem works as in python-control
    assert sys["z", "zd_lf"].ninputs == 1


def test_a_vehicle_converts_directly_and_bad_forms_are_refused():
    sys = to_statespace(vehicle(1), outputs=("z",))
    assert sys.noutputs == 1 and sys.nstates == 14
    assert np.all(control.poles(sys).real < 0)
    with pytest.raises(ParameterError, match="unknown input form"):
        to_statespace(vehicle(1), inputs="force")


def test_a_model_of_one_s_own_converts_with_its_own_outputs_and_a_height_input_is_named():
    """The body outputs z, theta, phi were the default for any model ("unknown output 'z'" for a quarter car); a
    model's own outputs are now, and the frequency response is ours. A model whose input is the height itself has
    no road-height states to take out: inputs='height' says so and what to use."""
    import sympy as sp
    from modelgen import Catalogue, Model, ParameterSpec
    from modelgen.symbolic.quarter_car import quarter_car

    qc = quarter_car()
    sys = to_statespace(qc)
    loop = closed_loop(qc)
    assert list(sys.output_labels) == list(loop.output_names) and "z" not in sys.output_labels
    H = control.frequency_response(sys, 2 * np.pi * F_HZ).complex
    np.testing.assert_allclose(H, loop.height_input_form().response(F_HZ), rtol=1e-10)
    cat = Catalogue("on heights", [ParameterSpec("m", 300.0, "kg", "positive", "mass"),
                                   ParameterSpec("k", 2e4, "N/m", "positive", "spring")])
    m, k = cat.symbols
    z, v, w = sp.symbols("z v w", real=True)
    on_heights = Model("on_heights", (z, v), (), (w,), [v, k * (w - z) / m], cat, outputs={"acc": k * (w - z) / m})
    with pytest.raises(ParameterError, match=r"'on_heights' has none such \(its disturbance inputs: w\): "
                                             r"inputs='rate' gives the system with its inputs as they are"):
        to_statespace(on_heights)
    assert list(to_statespace(on_heights, inputs="rate").input_labels) == ["w"]
