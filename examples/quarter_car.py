"""A second model through the same machinery: the 2-DOF quarter car.

Run: python examples/quarter_car.py
"""

import numpy as np

from modelgen.symbolic.quarter_car import natural_frequencies_closed_form, quarter_car

qc = quarter_car()
lin = qc.linearise()
print("states:", qc.state_names)
print("A =", lin.A.expr)
undamped = qc.catalogue.defaults().replace(c_s=0.0)
lam = np.linalg.eigvals(lin.A.numeric(undamped)[:4, :4])
print("natural frequencies without damping, closed form (Hz):", natural_frequencies_closed_form(undamped))
print("the same from the automatic linearisation (Hz):      ", np.sort(lam.imag[lam.imag > 0]) / (2 * np.pi))
lam = np.linalg.eigvals(lin.A.numeric()[:4, :4])
print("with c_s = 348 N s/m, |lambda|/2pi (Hz):", np.sort(np.abs(lam[lam.imag > 0])) / (2 * np.pi))
