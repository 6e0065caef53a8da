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
