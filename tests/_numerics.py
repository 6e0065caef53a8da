"""Independent numerical references shared by the tests (not a test module)."""

import numpy as np


def central_jacobian(f, x0, h):
    """The Jacobian of ``f`` at ``x0`` by central differences with steps ``h`` (one per component)."""
    cols = []
    for k in range(x0.size):
        e = np.zeros_like(x0)
        e[k] = h[k]
        cols.append((f(x0 + e) - f(x0 - e)) / (2 * h[k]))
    return np.column_stack(cols)


def actuated_loop_by_hand(v, a):
    """Plant, observer and actuator written out: ``(A, B_w)`` on ``(x, xc, xa)``, the actuator states not fed back."""
    d, c = v.design, v.controller
    nc, na = c.n_states, a.n_states
    Kx, Kc = -c.Dc @ c.M, -c.Cc                       # the commanded force u_des = Kx x + Kc xc
    top = np.hstack([d.A_tilde + d.B1_tilde @ a.D @ Kx, d.B1_tilde @ a.D @ Kc, d.B1_tilde @ a.C])
    mid = np.hstack([c.Bc @ c.M, c.Ac, np.zeros((nc, na))])
    bot = np.hstack([a.B @ Kx, a.B @ Kc, a.A])
    return np.vstack([top, mid, bot]), np.vstack([d.B2_tilde, np.zeros((nc + na, d.B2_tilde.shape[1]))])
