"""The ride measures of Tables 3.1-4.4 and of the text, each defined once, from a simulation result."""

from __future__ import annotations

from functools import lru_cache

import numpy as np
import sympy as sp

from ..linear.control import COST_GROUPS, cost_terms
from ..errors import ParameterError
from ..parameters import APPENDIX_A
from ..symbolic.vehicle7dof import CORNERS, INPUTS, REGULATOR_STATES

__all__ = [
    "QUANTITIES",
    "PEAK_FORCE_DEFINITIONS",
    "PEAK_FORCE_DEFINITION",
    "PRINT_INTERVAL",
    "printed_times",
    "J4_DEFINITIONS",
    "J4_DEFINITION",
    "cost_integrands",
    "cost_integrals",
    "peak_force",
    "table_entries",
    "total_cost",
    "improvement",
    "RESPONSES",
    "response_peak",
    "settling_time",
]

#: The rows of Tables 3.1-4.4, in order.
QUANTITIES = ("peak_force", "J1", "J2", "J3", "J4")

#: Ways to read "Peak Force Transmitted" (the tables do not say which).
PEAK_FORCE_DEFINITIONS = {
    "corner": "largest |F_a|, |F_b|, |F_c|, |F_d| over time: suspension force (spring + damper + actuator) "
              "at any one corner",
    "total": "largest |F_a + F_b + F_c + F_d| over time: the net vertical force on the sprung mass",
}
#: The definition the study uses, decided by fitting the roads to vehicle 1's columns: with
#: "corner" both roads fit all five entries to 0.2%; with "total" the best fits leave the step's peak
#: 50% and the bump's 9% off (see :data:`modelgen.thesis.roadfit.FITTED`).
PEAK_FORCE_DEFINITION = "corner"


#: How the tables' peaks are read, s: from the output printed every ``PRINT_INTERVAL`` s from t = 0, as a
#: program of 1988 integrating at 2 ms would print it, rather than from every step (``None``). Chosen by
#: the evidence of :func:`modelgen.thesis.questions.peak_question` (issue 15, question 2): of the print
#: intervals that are multiples of the 2 ms step and their offsets, this one from t = 0 puts every printed
#: peak of the sixteen vehicle columns within tolerance with the smallest deviation, where the dense peak
#: misses vehicle 7's step (a short rebound spike that falls between two printed lines).
PRINT_INTERVAL = 0.02


def printed_times(t, interval: float, start: float = 0.0) -> np.ndarray:
    """Indices of the samples of ``t`` at the printed times ``start, start + interval, ...`` up to ``t[-1]``.

    Raises
    ------
    ParameterError
        If ``interval`` is not positive, ``start`` is negative, or ``t`` does not hold every printed
        time (a result recorded more coarsely than ``interval``, or on another grid).
    """
    t = np.asarray(t, dtype=float)
    if isinstance(interval, bool) or not isinstance(interval, (int, float, np.floating)) or not interval > 0 \
            or not np.isfinite(interval):
        raise ParameterError(f"`print_interval` must be a positive number of seconds (got {interval!r})")
    if not (isinstance(start, (int, float, np.floating)) and np.isfinite(start) and start >= 0):
        raise ParameterError(f"`start` must be a non-negative number of seconds (got {start!r})")
    # the runs of a sweep (and of a study) share their grid: its indices are kept, and used again only for
    # times equal value by value
    key = (t.size, float(t[0]), float(t[-1]), float(interval), float(start)) if t.size else None
    hit = _PRINTED.get(key)
    if hit is not None and np.array_equal(hit[0], t):
        return hit[1].copy()
    idx = _printed_search(t, interval, start)
    if len(_PRINTED) >= 16:
        _PRINTED.clear()
    _PRINTED[key] = (t.copy(), idx.copy())
    return idx


#: :func:`printed_times` of the grids seen last: ``{(size, first, last, interval, start): (times, indices)}``.
_PRINTED = {}


def _printed_search(t, interval, start) -> np.ndarray:
    """:func:`printed_times` of checked arguments, searched for."""
    k = np.round((t - start) / interval)
    hit = np.flatnonzero((np.abs(t - start - k * interval) <= 1e-9 * max(1.0, interval)) & (k >= 0))
    wanted = int(np.floor((t[-1] - start) / interval * (1 + 1e-12))) + 1 if t.size and t[-1] >= start else 0
    if np.unique(k[hit]).size != wanted:
        raise ParameterError(f"the result is not recorded at every multiple of `print_interval` = {interval!r} s "
                             f"(found {np.unique(k[hit]).size} of {wanted}): record it at a step that divides it")
    _, first = np.unique(k[hit], return_index=True)
    return hit[first]


@lru_cache(maxsize=None)
def _integrand_functions():
    x = list(REGULATOR_STATES)
    u = list(INPUTS)
    p = list(APPENDIX_A.symbols)
    funcs = {}
    for group, terms in COST_GROUPS.items():
        expr = 0
        for term in terms:
            weight, residuals = cost_terms()[term]
            expr += weight * sum(r ** 2 for r in residuals)
        funcs[group] = sp.lambdify([x, u, p], expr, modules="numpy")
    return funcs


#: Ways to read the fourth integral, ``q4 F_s^2 + q5 F_damp^2 + q6 F_act^2``.
J4_DEFINITIONS = {
    "physical": "the spring and damper forces of Appendix C, F_s = k (z_1 - z_a), F_damp = c (z1d - za_d), "
                "in absolute variables, summed over the corners",
    "cost": "the q4 and q5 terms of eq 3.25, k (z'_1 - z'_a) and c (z1d - za_d), in the regulator variables "
            "(the spring term is then measured from the road average of eqs 3.13-3.15, not from rest)",
}
#: The definition the study uses; chosen by the fit to vehicle 1's columns (see :mod:`modelgen.thesis.roadfit`).
J4_DEFINITION = "physical"


@lru_cache(maxsize=None)
def _names() -> tuple:
    """The names the integrands read, as strings (a sympy symbol's ``str`` goes through its printer, at every run
    of a sweep): the regulator states, the control inputs, Appendix A's parameters in catalogue order, and each
    corner's spring, damper and actuator forces."""
    return (tuple(str(s) for s in REGULATOR_STATES), tuple(str(s) for s in INPUTS), tuple(APPENDIX_A),
            tuple((f"F_spring_{c.label}", f"F_damp_{c.label}", f"F_act_{c.label}") for c in CORNERS))


def cost_integrands(result, params=None, j4: str = J4_DEFINITION) -> dict:
    """The integrands of J1-J4 over time: the grouped terms of eq 3.25.

    ``J1 = q1 (phi'^2 + theta'^2 + z'^2)``, ``J2 = q2 (phid^2 + thd^2 +
    zd^2)``, ``J3 = q3 sum z_i'^2``, ``J4 = q4 sum (k (z_i' - z'_corner))^2 +
    q5 sum (c (zd_i - zd_corner))^2 + q6 sum F_i^2`` (eqs 3.25-3.29), summed
    over the four corners, in the regulator variables of eq 3.20 - exactly
    the terms whose weighted sum the LQR minimises (eq 3.30). For the
    passive car the actuator forces are zero.

    ``params``: the Appendix A values, a :class:`~modelgen.parameters.ParameterSet` or any mapping of every
    Appendix A name to its (checked) value; ``None``: the defaults.
    """
    if j4 not in J4_DEFINITIONS:
        raise ParameterError(f"unknown J4 definition {j4!r}: use one of {', '.join(J4_DEFINITIONS)}")
    params = params or APPENDIX_A.defaults()
    x_names, u_names, p_names, forces = _names()
    missing = [n for n in p_names if n not in params]
    if missing:
        raise ParameterError(f"`params` lacks the Appendix A parameter(s) {', '.join(map(repr, missing))}")
    # the columns as they are (a compiled run's are strided views of its record: copying the 22 into one array
    # would cost more than the integrands, which read 10 of them)
    x = [np.asarray(result[n], dtype=float) for n in x_names]
    u = [np.asarray(result[n], dtype=float) for n in u_names]
    pv = np.array([params[n] for n in p_names], dtype=float)
    shape = result.t.shape
    out = {g: np.broadcast_to(f(x, u, pv), shape).astype(float) for g, f in _integrand_functions().items()
           if g != "J4" or j4 == "cost"}
    if j4 == "physical":
        q4, q5, q6 = params["q_4"], params["q_5"], params["q_6"]
        j4_sum = 0
        for spring, damp, act in forces:
            j4_sum = j4_sum + (q4 * np.asarray(result[spring]) ** 2 + q5 * np.asarray(result[damp]) ** 2
                               + q6 * np.asarray(result[act]) ** 2)
        out["J4"] = j4_sum
    return out


def cost_integrals(result, params=None, j4: str = J4_DEFINITION) -> dict:
    """``J1 .. J4`` of the tables: the integrals from 0 to the end of the simulation (eq 3.30), by the trapezoid rule."""
    t = np.asarray(result.t, dtype=float)
    integrands = cost_integrands(result, params, j4)
    # numpy's trapezoid rule, for the four at once (its arithmetic, so the same numbers; one call, not four)
    y = np.array(list(integrands.values()))
    sums = (np.diff(t) * (y[:, 1:] + y[:, :-1]) / 2.0).sum(axis=1)
    return {g: float(v) for g, v in zip(integrands, sums)}


#: The suspension force outputs of the four corners.
_CORNER_FORCES = tuple(f"F_{c.label}" for c in CORNERS)


def peak_force(result, definition: str = PEAK_FORCE_DEFINITION, print_interval: float | None = None) -> float:
    """"Peak Force Transmitted" in N, by one of :data:`PEAK_FORCE_DEFINITIONS`.

    The suspension force of a corner is Appendix C's ``F_a = F_1 + k_f (z_1 -
    z_a) + c_f (z1d - za_d)``: what the suspension transmits to the body.
    Over every recorded sample (``print_interval=None``), or over those at
    the printed times of :func:`printed_times`.
    """
    forces = np.array([result[name] for name in _CORNER_FORCES])
    if print_interval is not None:
        forces = forces[:, printed_times(result.t, print_interval)]
    if definition == "corner":
        return float(np.max(np.abs(forces)))
    if definition == "total":
        return float(np.max(np.abs(forces.sum(axis=0))))
    raise ParameterError(f"unknown peak force definition {definition!r}: use one of {', '.join(PEAK_FORCE_DEFINITIONS)}")


def table_entries(result, params=None, peak: str = PEAK_FORCE_DEFINITION, j4: str = J4_DEFINITION,
                  print_interval: float | None = PRINT_INTERVAL) -> dict:
    """The five rows of a table for one simulation: ``peak_force``, ``J1`` .. ``J4``.

    The peak is read at :data:`PRINT_INTERVAL` (``print_interval=None``: the dense peak over every
    step); the integrals are over every step.
    """
    out = {"peak_force": peak_force(result, peak, print_interval)}
    out.update(cost_integrals(result, params, j4))
    return out


def total_cost(entries: dict) -> float:
    """The sum of the four cost integrals (chapter 7's measure)."""
    return float(sum(entries[g] for g in COST_GROUPS))


def improvement(passive: float, active: float) -> float:
    """Percent improvement ``100 (passive - active) / passive`` (the tables' % Improvement)."""
    return 100.0 * (passive - active) / passive


# --------------------------------------------------------------------------- time responses
#: Body motions the text reports: the absolute tracking states (section 3.3: "the tracking state
#: variables are used since they give the absolute measure of bounce, pitch and roll").
RESPONSES = {"bounce": "z", "pitch": "theta", "roll": "phi"}


def _signal(result, motion):
    if motion not in RESPONSES:
        raise ParameterError(f"unknown motion {motion!r}: use one of {', '.join(RESPONSES)}")
    return np.asarray(result[RESPONSES[motion]])


def _final(result, motion, road):
    """Where the motion comes to rest: the mean road height for bounce, zero for angles."""
    if motion != "bounce":
        return 0.0
    return float(np.mean(road.heights(result.t[-1] + 1e3)))


def response_peak(result, motion: str, road, overshoot: bool = False) -> float:
    """Peak of bounce (m), pitch or roll (rad).

    The peak of ``|s|``; with ``overshoot=True`` (the step's "peak bounce
    overshoot", section 3.4) the largest excursion beyond the final value in
    the direction of the step, ``max(s) - s_final``.
    """
    s = _signal(result, motion)
    if overshoot:
        return float(max(np.max(s) - _final(result, motion, road), 0.0))
    return float(np.max(np.abs(s)))


def settling_time(result, motion: str, road, band: float) -> float:
    """Time from the first tyre's contact with the feature until ``|s - s_final|`` stays within ``band``.

    The thesis reads settling times from its figures without a definition;
    here the band is a fixed amplitude (the study uses 5% of vehicle 1's peak
    deviation, the same band for every vehicle on one road). Returns
    ``inf`` if the motion has not settled by the end of the simulation,
    which is how the text's "more than x% faster" arises.
    """
    s = _signal(result, motion) - _final(result, motion, road)
    outside = np.nonzero(np.abs(s) > band)[0]
    start = float(np.min(road.arrival)) if hasattr(road, "arrival") else 0.0
    if outside.size == 0:
        return 0.0
    last = outside[-1]
    if last == s.size - 1:
        return float("inf")
    return float(result.t[last + 1] - start)
