"""The thesis's five ride measures (peak suspension force, J1-J4) registered as the default metrics of a sweep.

Importing this module fills :data:`modelgen.simulation.sweep.METRICS` with
``peak_force``, ``J1``, ``J2``, ``J3`` and ``J4`` (the rows of Tables
3.1-4.4, :func:`modelgen.thesis.metrics.table_entries`) and makes them
:data:`~modelgen.simulation.sweep.DEFAULT_METRICS`. They are computed
together, once per run, with the run's own parameters: the cost weights
``q_1`` .. ``q_6`` and, through the model's force outputs, the swept
springs and dampers.
"""

from __future__ import annotations

from ..parameters import APPENDIX_A
from ..simulation.sweep import Reduction, register_metrics
from ..symbolic.vehicle7dof import CORNERS, INPUTS, REGULATOR_STATES
from .metrics import QUANTITIES, table_entries

__all__ = ["THESIS_METRICS", "OUTPUTS", "thesis_measures"]

#: What the five read: the regulator states and control inputs of eq 3.25, and every corner's forces.
OUTPUTS = tuple(str(s) for s in REGULATOR_STATES + tuple(INPUTS)) + tuple(
    f"F_{part}{c.label}" for c in CORNERS for part in ("", "spring_", "damp_", "act_"))


def thesis_measures(result, params) -> dict:
    """``peak_force`` and ``J1`` .. ``J4`` of one run, with the Appendix A values among the run's ``params`` (which
    the sweep has checked against the catalogue's rules before the run, so they are not checked again here)."""
    return table_entries(result, {n: params[n] for n in APPENDIX_A})


#: The registered reduction: the five, by name, the default of :func:`modelgen.simulation.sweep.sweep`.
THESIS_METRICS = register_metrics(
    Reduction(QUANTITIES, thesis_measures, outputs=OUTPUTS, with_params=True,
              description="peak suspension force at any corner (N) and the cost integrals J1-J4 (Tables 3.1-4.4)",
              units={"peak_force": "N"}),
    default=True)
