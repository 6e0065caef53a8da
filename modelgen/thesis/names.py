"""The study's vehicles, gain sources, roads and actuator sweeps by name, for the command line: no sympy, no scipy."""

__all__ = ["VEHICLES", "SEMIACTIVE_DESCRIPTIONS", "ALL_VEHICLES", "LINEAR_VEHICLES", "SEMIACTIVE_VEHICLES",
           "GAIN_SOURCES", "DESIGN_VEHICLES", "ROADS", "SWEEPS", "DEFAULT_POINTS"]

#: The vehicles of chapters 3 and 4, by number.
VEHICLES = {
    1: "passive suspension",
    2: "ideal active: full-state LQR tracking feedback, road heights included (18 states)",
    3: "active, road height removed from the state vector (14-state LQR)",
    4: "active with an optimal observer measuring suspension deflections and their rates",
}
#: The semi-active vehicles of chapter 6, by number.
SEMIACTIVE_DESCRIPTIONS = {
    5: "on/off dampers, baseline damping (section 6.1)",
    6: "passive, twice the damping (section 6.1)",
    7: "on/off dampers, twice the damping (section 6.1)",
    8: "active dampers following vehicle 4's observer-based control force, passive dampers kept (section 6.2)",
}
#: Every vehicle of the thesis (what ``--vehicles`` lists may name).
ALL_VEHICLES = {**VEHICLES, **SEMIACTIVE_DESCRIPTIONS}
#: The vehicles that :func:`~modelgen.thesis.vehicles.vehicle` builds (linear models, simulated by
#: :mod:`modelgen.simulation.linear`).
LINEAR_VEHICLES = (1, 2, 3, 4)
#: The vehicles of chapter 6, built by :func:`~modelgen.thesis.vehicles.semiactive_vehicle` and simulated on the
#: compiled path.
SEMIACTIVE_VEHICLES = (5, 6, 7, 8)
#: Where the gains can come from.
GAIN_SOURCES = ("computed", "thesis")
#: The vehicles a design can start from: the linear ones (1-4) and the passive car with twice the damping (6),
#: all on the compiled 7-DOF model with their gains held fixed.
DESIGN_VEHICLES = (1, 2, 3, 4, 6)
#: The roads of the study and the table that gives vehicle 1's response to each.
ROADS = {"bump": "3.1", "step": "3.2"}

#: The two sweeps of section 5.2: the range the thesis sweeps, its unit and what the value is.
SWEEPS = {
    "tau": {"range": (0.01, 1.0), "unit": "s", "order": "first",
            "label": "first-order actuator time constant τ_h (s)",
            "description": "first-order actuator F_out/F_des = 1/(tau_h s + 1) (eq 5.26), tau_h from 0.01 to 1 s"},
    "omega": {"range": (0.5, 20.0), "unit": "Hz", "order": "second", "zeta": 1.0,
              "label": "second-order actuator natural frequency ω_n (Hz), ζ = 1",
              "description": "second-order actuator 1/(s^2/w_n^2 + 2 zeta s/w_n + 1) (eq 5.27 corrected), "
                             "omega_n from 0.5 to 20 Hz, zeta = 1 (critical)"},
}
#: Points of the default sweep (logarithmically spaced over the thesis's range).
DEFAULT_POINTS = 21
