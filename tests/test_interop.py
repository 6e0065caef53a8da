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
