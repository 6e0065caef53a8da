"""A nonlinear quarter car of your own: progressive spring, bump stop and asymmetric damper, in C and against scipy.

The body falls onto its suspension from 6 cm above equilibrium at 0.8 m/s,
hard enough to close the 4 cm gap to the bump stop. The compiled C
(fixed-step RK4) is compared with ``scipy.integrate.solve_ivp`` (DOP853,
rtol 1e-10) on the very same right-hand side.

Run: python examples/nonlinear_quarter_car.py
"""

import numpy as np
import sympy as sp
from scipy.integrate import solve_ivp

import modelgen
from modelgen import Catalogue, Model, ParameterSpec

params = Catalogue("nonlinear quarter car", [
    ParameterSpec("m_s", 283.0, "kg", "positive", "sprung mass"),
    ParameterSpec("m_u", 40.0, "kg", "positive", "unsprung mass"),
    ParameterSpec("k_s", 12000.0, "N/m", "positive", "linear spring rate"),
    ParameterSpec("k_3", 2.0e6, "N/m^3", "nonnegative", "cubic (progressive) spring rate"),
    ParameterSpec("k_b", 2.0e5, "N/m", "positive", "bump stop rate"),
    ParameterSpec("gap", 0.04, "m", "positive", "travel before the bump stop"),
    ParameterSpec("c_c", 800.0, "N s/m", "positive", "damping in compression"),
    ParameterSpec("c_r", 2400.0, "N s/m", "positive", "damping in rebound"),
    ParameterSpec("k_t", 180000.0, "N/m", "positive", "tyre stiffness"),
])
p = {name: params.symbol(name) for name in params}
z_s, v_s, z_u, v_u, z_r = sp.symbols("z_s v_s z_u v_u z_r", real=True)
compression, rate = z_u - z_s, v_u - v_s            # > 0 when the suspension closes
spring = p["k_s"] * compression + p["k_3"] * compression**3
bump_stop = sp.Piecewise((p["k_b"] * (compression - p["gap"]), compression > p["gap"]), (0, True))
damper = sp.Piecewise((p["c_c"] * rate, rate > 0), (p["c_r"] * rate, True))
suspension = spring + bump_stop + damper             # pushes the body up and the wheel down
tyre = p["k_t"] * (z_r - z_u)
model = Model("nonlinear_quarter_car", (z_s, v_s, z_u, v_u), (), (z_r,),
              [v_s, suspension / p["m_s"], v_u, (tyre - suspension) / p["m_u"]], params,
              outputs={"bump_stop": bump_stop, "damper": damper})

x0 = [0.06, -0.8, 0.0, 0.0]
t_end, dt = 1.0, 2e-5
compiled = modelgen.simulate(model, None, t_end, dt=dt, method="rk4", x0=x0)

reference = solve_ivp(lambda t, x: model.evaluate_rhs(t, x, [], [0.0]), (0.0, t_end), x0, method="DOP853",
                      rtol=1e-10, atol=1e-12, t_eval=compiled.t, dense_output=False)
assert reference.success, reference.message
worst = 0.0
for i, name in enumerate(model.state_names):
    c, r = compiled.states[name], reference.y[i]
    worst = max(worst, np.max(np.abs(c - r)) / np.max(np.abs(r)))
print(f"bump stop engaged: peak force {np.max(compiled.outputs['bump_stop']):.0f} N")
print(f"C (RK4, dt = {dt:g} s) against solve_ivp (DOP853, rtol 1e-10): worst state error {worst:.2e} of its peak")
assert np.max(compiled.outputs["bump_stop"]) > 0, "the example should reach the bump stop"
assert worst < 1e-6, worst
