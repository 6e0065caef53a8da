"""The 2-DOF quarter car through the public path: compiled, its natural frequencies, a bump in C and in numpy.

Run: python examples/quarter_car.py
"""

import numpy as np

import modelgen

qc = modelgen.quarter_car()
compiled = modelgen.load(qc)                         # rendered and compiled on first use, cached after
print(compiled)

# Natural frequencies without damping: the linearisation against the closed form of the two-mass chain,
# omega^2 = (q -+ sqrt(q^2 - 4 k_s k_t / (m_s m_u))) / 2 with q = k_s/m_s + (k_s + k_t)/m_u.
undamped = qc.catalogue.defaults().replace(c_s=0.0)
v = {name: undamped[name] for name in ("m_s", "m_u", "k_s", "k_t")}
q = v["k_s"] / v["m_s"] + (v["k_s"] + v["k_t"]) / v["m_u"]
disc = np.sqrt(q * q - 4 * v["k_s"] * v["k_t"] / (v["m_s"] * v["m_u"]))
closed_form = np.sqrt([(q - disc) / 2, (q + disc) / 2]) / (2 * np.pi)
lam = np.linalg.eigvals(qc.linearise().A.numeric(undamped)[:4, :4])
from_model = np.sort(lam.imag[lam.imag > 0]) / (2 * np.pi)
print("natural frequencies, closed form (Hz):       ", closed_form)
print("natural frequencies, from the linearisation: ", from_model)
assert np.allclose(from_model, closed_form, rtol=1e-9)

# A 5 cm slanted bump, passive (no controller): the compiled C against the numpy reference backend.
bump = modelgen.SlantedBump(height=0.05)
in_c = modelgen.simulate(qc, bump, 1.0, dt=1e-3)
in_numpy = modelgen.simulate(qc, bump, 1.0, dt=1e-3, backend="numpy")
worst = max(np.max(np.abs(in_c.states[n] - in_numpy.states[n])) for n in qc.state_names)
print(f"peak body travel {np.max(np.abs(in_c.states['z_s'])) * 1000:.2f} mm; "
      f"C against numpy, largest state difference {worst:.1e}")
assert worst < 1e-12, worst
