"""The thesis's Tables 3.1-6.6 and the values its text states, exactly as printed."""

from __future__ import annotations


__all__ = ["QUANTITIES", "TABLES", "STATED"]

# Reference data, as the appendices: nothing here is corrected, and nothing may enter a computation.

#: The five table rows, in printed order: peak force, then the four cost integrals.
QUANTITIES = ("peak_force", "J1", "J2", "J3", "J4")

_PEAK_NEWTONS = "Peak Force Transmitted (Newtons)"
_PEAK_N = "Peak Force Transmitted (N)"
_J1_PRIMED = r"$\int_0^t q_1(\phi'^2 + \theta'^2 + z'^2)dt$"
_J1_DOTTED = r"$\int_0^t q_1(\dot{\phi}^2 + \dot{\theta}^2 + \dot{z}^2)dt$"
_J1_DOTTED_PRIMED = r"$\int_0^t q_1(\dot{\phi}'^2 + \dot{\theta}'^2 + \dot{z}'^2)dt$"
_J2 = r"$\int_0^t q_2(\dot{\phi}^2 + \dot{\theta}^2 + \dot{z}^2)dt$"
_J3 = r"$\int_0^t q_3(z_1'^2 + z_2'^2 + z_3'^2 + z_4'^2)dt$"
_J4 = r"$\int_0^t (q_4 F_s^2 + q_5 F_{\text{damp}}^2 + q_6 F_{\text{act}}^2)dt$"

_J1_DOTTED_NOTE = (
    "The J1 row label prints dotted variables, q_1(\\dot{\\phi}^2 + \\dot{\\theta}^2 + "
    "\\dot{z}^2), the same as J2; Tables 3.2 and 6.3 print the relative positions "
    "q_1(\\phi'^2 + \\theta'^2 + z'^2), and the values are the same, so the label is a misprint."
)
_J1_DOTTED_PRIMED_NOTE = (
    "The J1 row label prints dotted primed variables, q_1(\\dot{\\phi}'^2 + \\dot{\\theta}'^2 + "
    "\\dot{z}'^2); Tables 3.2 and 6.3 print the relative positions q_1(\\phi'^2 + \\theta'^2 + "
    "z'^2), and the vehicle-1 values agree, so the label is a misprint."
)
_NO_V2_VALUES = (
    "Only the % Improvement of vehicle 2 is printed, not its values; they are in Table {table}."
)


def _row(*values):
    return dict(zip(QUANTITIES, values))


#: Tables 3.1-6.6 as printed. ``values[v][q]`` and ``improvement[v][q]`` use vehicle numbers and QUANTITIES.
TABLES: dict[str, dict] = {
    "3.1": {
        "title": "Response characteristics of the vehicle with an active suspension (vehicle 2) "
        "to a slanted bump input compared to that of the passive suspension (vehicle 1)",
        "road": "bump",
        "labels": _row(_PEAK_NEWTONS, _J1_DOTTED, _J2, _J3, _J4),
        "values": {
            1: _row(928.98, 0.0181, 0.9338, 0.0028, 0.4752),
            2: _row(608.03, 0.0037, 0.1187, 0.0024, 0.2255),
        },
        "improvement": {
            2: _row(34.55, 79.56, 87.3, 14.29, 52.55),
        },
        "notes": [
            _J1_DOTTED_NOTE,
            "Vehicle 2's J2 improvement is printed 87.3, with one decimal (87.30 in Tables 4.1, 4.3, "
            "6.1, 6.5); from the printed values it is 87.29.",
            "The % Improvement column has no vehicle sub-heading; it is vehicle 2's.",
        ],
    },
    "3.2": {
        "title": "Response characteristics of the vehicle with an active suspension (vehicle 2) "
        "to a step bump input compared to that of the passive suspension (vehicle 1)",
        "road": "step",
        "labels": _row(_PEAK_NEWTONS, _J1_PRIMED, _J2, _J3, _J4),
        "values": {
            1: _row(2222.9, 0.0072, 0.2800, 0.0607, 0.6724),
            2: _row(1830.0, 0.0021, 0.0725, 0.0526, 0.5606),
        },
        "improvement": {
            2: _row(17.68, 70.83, 74.11, 13.34, 16.63),
        },
        "notes": [
            "Vehicle 1 J3 is printed '..0607' (two dots); read as .0607, the value every other "
            "step table prints.",
            "The % Improvement column has no vehicle sub-heading; it is vehicle 2's.",
            "The caption says 'step bump input'; the other step tables say 'step input' or 'step'.",
        ],
    },
    "4.1": {
        "title": "Response characteristics of the vehicle with road height removed from the state "
        "vector (vehicle 3) to a slanted bump input compared to that of the active (vehicle 2) "
        "and passive (vehicle 1) suspensions",
        "road": "bump",
        "labels": _row(_PEAK_N, _J1_DOTTED, _J2, _J3, _J4),
        "values": {
            1: _row(928.98, 0.0181, 0.9338, 0.0028, 0.4752),
            3: _row(645.17, 0.0039, 0.1192, 0.0023, 0.2172),
        },
        "improvement": {
            2: _row(34.55, 79.56, 87.30, 14.29, 52.55),
            3: _row(31.00, 78.45, 87.23, 17.86, 52.55),
        },
        "notes": [
            _J1_DOTTED_NOTE,
            _NO_V2_VALUES.format(table="3.1"),
            "improvement vehicle 3 peak_force: printed 31.00; from the printed values "
            "(928.98, 645.17) it is 30.55.",
            "improvement vehicle 3 J4: printed 52.55, the same as vehicle 2's; from the printed "
            "values (.4752, .2172) it is 54.29.",
        ],
    },
    "4.2": {
        "title": "Response characteristics of the vehicle with road height removed from the state "
        "vector (vehicle 3) to a step input compared to that of the active (vehicle 2) and "
        "passive (vehicle 1) suspensions",
        "road": "step",
        "labels": _row(_PEAK_N, _J1_DOTTED, _J2, _J3, _J4),
        "values": {
            1: _row(2222.9, 0.0072, 0.2800, 0.0607, 0.6724),
            3: _row(1952.2, 0.0024, 0.0740, 0.0501, 0.5273),
        },
        "improvement": {
            2: _row(17.68, 70.83, 74.11, 13.34, 16.63),
            3: _row(12.18, 66.67, 73.57, 17.46, 21.53),
        },
        "notes": [
            _J1_DOTTED_NOTE,
            _NO_V2_VALUES.format(table="3.2"),
            "improvement vehicle 3 J4: printed 21.53; from the printed values (.6724, .5273) "
            "it is 21.58.",
        ],
    },
    "4.3": {
        "title": "Response characteristics of the vehicle with an optimal observer (vehicle 4) to "
        "a slanted bump input compared to that of the active (vehicle 2) and passive (vehicle 1) "
        "suspensions",
        "road": "bump",
        "labels": _row(_PEAK_N, _J1_DOTTED, _J2, _J3, _J4),
        "values": {
            1: _row(928.98, 0.0181, 0.9338, 0.0028, 0.4752),
            4: _row(753.14, 0.0074, 0.2364, 0.0022, 0.2891),
        },
        "improvement": {
            2: _row(34.55, 79.56, 87.30, 14.29, 52.55),
            4: _row(18.93, 59.12, 74.68, 21.43, 39.16),
        },
        "notes": [_J1_DOTTED_NOTE, _NO_V2_VALUES.format(table="3.1")],
    },
    "4.4": {
        "title": "Response characteristics of the vehicle with an optimal observer (vehicle 4) to "
        "a step input compared to that of the active (vehicle 2) and passive (vehicle 1) "
        "suspensions",
        "road": "step",
        "labels": _row(_PEAK_N, _J1_DOTTED, _J2, _J3, _J4),
        "values": {
            1: _row(2222.9, 0.0072, 0.2800, 0.0607, 0.6724),
            4: _row(2179.4, 0.0038, 0.1273, 0.0475, 0.5392),
        },
        "improvement": {
            2: _row(17.68, 70.83, 74.11, 13.34, 16.63),
            4: _row(1.96, 47.22, 54.54, 21.75, 19.81),
        },
        "notes": [_J1_DOTTED_NOTE, _NO_V2_VALUES.format(table="3.2")],
    },
    "6.1": {
        "title": "Response characteristics of the vehicle with an on/off suspension system "
        "(vehicle 5) to a slanted bump compared to that of the active (vehicle 2) and passive "
        "(vehicle 1) suspensions",
        "road": "bump",
        "labels": _row(_PEAK_N, _J1_DOTTED_PRIMED, _J2, _J3, _J4),
        "values": {
            1: _row(928.98, 0.0181, 0.9338, 0.0028, 0.4752),
            5: _row(822.81, 0.0155, 0.7189, 0.0029, 0.4122),
        },
        "improvement": {
            2: _row(34.55, 79.56, 87.30, 14.29, 52.55),
            5: _row(11.43, 14.36, 23.01, -3.57, 13.26),
        },
        "notes": [
            _J1_DOTTED_PRIMED_NOTE,
            _NO_V2_VALUES.format(table="3.1"),
            "The header reads 'Vehicle 1 5 % Improvement / 2 5' (numbers without 'vehicle').",
        ],
    },
    "6.2": {
        "title": "Response characteristics of the vehicle with an on/off suspension system "
        "(vehicle 5) to a step input compared to that of the active (vehicle 2) and passive "
        "(vehicle 1) suspensions",
        "road": "step",
        "labels": _row(_PEAK_N, _J1_DOTTED, _J2, _J3, _J4),
        "values": {
            1: _row(2222.9, 0.0072, 0.2800, 0.0607, 0.6724),
            5: _row(1347.5, 0.0038, 0.0705, 0.1085, 0.6943),
        },
        "improvement": {
            2: _row(17.68, 70.83, 74.11, 13.34, 16.63),
            5: _row(39.98, 47.22, 74.82, -78.75, -3.26),
        },
        "notes": [
            _J1_DOTTED_NOTE,
            _NO_V2_VALUES.format(table="3.2"),
            "improvement vehicle 5 peak_force: printed 39.98; from the printed values "
            "(2222.9, 1347.5) it is 39.38. Section 6.1 calls it a 40% improvement.",
            "Vehicle 5's J1 (.0038) and its improvement (47.22) are the same as vehicle 4's in "
            "Table 4.4.",
        ],
    },
    "6.3": {
        "title": "Response characteristics of the vehicle with an on/off suspension system having "
        "twice the damping (vehicle 7) to a slanted bump input compared to that of the passive "
        "suspensions (vehicle 1 and vehicle 6, twice damping)",
        "road": "bump",
        "labels": _row(_PEAK_N, _J1_PRIMED, _J2, _J3, _J4),
        "values": {
            1: _row(928.98, 0.0181, 0.9338, 0.0028, 0.4752),
            6: _row(897.72, 0.0083, 0.5130, 0.0022, 0.3495),
            7: _row(773.52, 0.0069, 0.2889, 0.0024, 0.2801),
        },
        "improvement": {
            6: _row(3.36, 54.14, 45.06, 21.42, 26.45),
            7: _row(16.73, 61.88, 69.06, 14.29, 41.06),
        },
        "notes": [
            "The improvements of vehicles 6 and 7 are relative to vehicle 1.",
            "Vehicle 6's J3 improvement is printed 21.42; from the printed values (.0028, .0022) it "
            "is 21.43 (21.428..., truncated rather than rounded; 4.3 prints 21.43 for the same "
            "pair).",
        ],
    },
    "6.4": {
        "title": "Response characteristics of the vehicle with an on/off suspension system having "
        "twice the damping (vehicle 7) to a step input compared to that of the passive "
        "suspensions (vehicle 1 and vehicle 6, twice damping)",
        "road": "step",
        "labels": _row(_PEAK_N, _J1_DOTTED_PRIMED, _J2, _J3, _J4),
        "values": {
            1: _row(2222.9, 0.0072, 0.2800, 0.0607, 0.6742),
            6: _row(3132.0, 0.0042, 0.1931, 0.0321, 0.8401),
            7: _row(1548.2, 0.0051, 0.0374, 0.0673, 1.0233),
        },
        "improvement": {
            6: _row(-40.90, 41.67, 31.04, 47.12, -24.94),
            7: _row(30.75, 29.17, 86.64, -10.87, -52.19),
        },
        "notes": [
            _J1_DOTTED_PRIMED_NOTE,
            "vehicle 1 J4 is printed .6742; every other step table (3.2, 4.2, 4.4, 6.2, 6.6) "
            "prints .6724. The improvements of this row (-24.94, -52.19) follow from .6724, "
            "not from .6742 (-24.61, -51.78), so .6742 is a transposition misprint.",
            "improvement vehicle 6 J4: printed -24.94; from the printed values (.6742, .8401) "
            "it is -24.61 (from .6724 it is -24.94).",
            "improvement vehicle 7 J4: printed -52.19; from the printed values (.6742, 1.0233) "
            "it is -51.78 (from .6724 it is -52.19).",
            "improvement vehicle 7 peak_force: printed 30.75; from the printed values "
            "(2222.9, 1548.2) it is 30.35. Section 6.1 says 31%.",
            "The improvements of vehicles 6 and 7 are relative to vehicle 1.",
        ],
    },
    "6.5": {
        "title": "Response characteristics of the vehicle with an active damper (vehicle 8) "
        "suspension system to a slanted bump input compared to that of the active (vehicle 2) "
        "and passive (vehicle 1) suspensions",
        "road": "bump",
        "labels": _row(_PEAK_N, _J1_DOTTED_PRIMED, _J2, _J3, _J4),
        "values": {
            1: _row(928.98, 0.0181, 0.9338, 0.0028, 0.4752),
            8: _row(792.91, 0.0073, 0.2880, 0.0021, 0.2725),
        },
        "improvement": {
            2: _row(34.55, 79.56, 87.30, 14.29, 52.55),
            8: _row(14.65, 59.67, 69.16, 25.00, 42.66),
        },
        "notes": [_J1_DOTTED_PRIMED_NOTE, _NO_V2_VALUES.format(table="3.1")],
    },
    "6.6": {
        "title": "Response characteristics of the vehicle with an active damper (vehicle 8) "
        "suspension system to a step compared to that of the active (vehicle 2) and passive "
        "(vehicle 1) suspensions",
        "road": "step",
        "labels": _row(_PEAK_N, _J1_DOTTED_PRIMED, _J2, _J3, _J4),
        "values": {
            1: _row(2222.9, 0.0072, 0.2800, 0.0607, 0.6724),
            8: _row(2237.1, 0.0040, 0.1475, 0.0453, 0.5209),
        },
        "improvement": {
            2: _row(17.68, 70.83, 74.11, 13.34, 16.63),
            8: _row(-0.64, 44.44, 47.32, 25.37, 22.53),
        },
        "notes": [
            _J1_DOTTED_PRIMED_NOTE,
            _NO_V2_VALUES.format(table="3.2"),
            "The header starts with a lower-case 'vehicle' (Tables 6.1-6.5: 'Vehicle').",
        ],
    },
}


def _reductions(where, bump_peak, bump_settling, step_peak, step_settling, more_than=(), notes=()):
    return {
        "where": where,
        "bump": {"peak": bump_peak, "settling": bump_settling},
        "step": {"peak": step_peak, "settling": step_settling},
        "more_than": tuple(more_than),
        "notes": list(notes),
    }


#: Numbers the text states outside the tables, each with where it says so.
STATED: dict[str, dict] = {
    "natural_frequencies_hz": {
        "value": {
            "bounce": 1.38,
            "pitch": 0.91,
            "roll": 1.31,
            "front_wheel_hop": 6.46,
            "rear_wheel_hop": 8.71,
        },
        "where": "section 3.3 (repeated in section 5.2)",
        "notes": ["Bounce, pitch and roll are 'of the sprung mass'; wheel hop is of the unsprung masses."],
    },
    "speed_m_per_s": {
        "value": 24.59,
        "where": "section 3.4",
        "notes": ["Printed '24.59 m/sec (55 mph)'."],
    },
    "step_size_s": {
        "value": 0.002,
        "where": "section 4.2",
        "notes": ["Printed '.002 seconds'."],
    },
    "integration_method": {
        "value": "Kutta-Merson",
        "order": 4,
        "where": "section 4.2",
        "notes": ["Printed 'a fourth order Kutta-Merson integration algorithm'."],
    },
    "weights": {
        "value": {"q_1": 10.0, "q_2": 7.5, "q_3": 50.0, "q_4": 5e-7, "q_5": 5e-7, "q_6": 5e-7},
        "where": "section 3.2",
        "notes": ["The same as Appendix A; q_7 is not mentioned."],
    },
    "observer_noise": {
        "value": {"zr2": 6.375e-7, "w2": 1e-6},
        "where": "section 4.2",
        "notes": ["The text spells the measurement noise \\bar{w}_2^2, Appendix A \\bar{w}^2."],
    },
    "cost_integral_improvement_percent": {
        "value": {2: 75.5, 3: 76.0, 4: 62.6, 5: 19.6, 7: 33.8, 8: 60.1},
        "where": "chapter 7, items 1, 2, 3, 5 and 6",
        "notes": {
            "basis": "Percent improvement in the sum of the four cost integrals for the slanted "
            "bump, over the passive vehicle 1 (chapter 7, first paragraph).",
            7: "The text attributes 33.8% to 'two times the baseline damping ratio (vehicle 6)'; "
            "it belongs to the on/off damper with doubled damping, vehicle 7. From Table 6.3 it "
            "is vehicle 7's improvement over vehicle 6 (.8730 -> .5783, 33.76%), not over "
            "vehicle 1 (59.56%); vehicle 6 over vehicle 1 is 38.95%.",
            2: "Table 3.1 gives 75.50%.",
            3: "Table 4.1 gives 76.04%.",
            4: "Table 4.3 gives 62.58%.",
            5: "Table 6.1 gives 19.61%.",
            8: "Table 6.5 gives 60.14%.",
        },
    },
    "peak_force_percent_section_6_1": {
        "value": {"vehicle 5 step improvement": 40.0, "vehicle 6 step increase": 40.0,
                  "vehicle 7 step decrease": 31.0},
        "where": "section 6.1",
        "notes": [
            "'Note the 40% improvement in peak force transmitted in Table 6.2' (table: 39.98).",
            "Vehicle 6 'gives a peak force 40% higher than the original passive suspension for "
            "the step' (Table 6.4: -40.90).",
            "Vehicle 7 'decreases peak force transmitted by 31%' (Table 6.4: 30.75).",
        ],
    },
    "actuator": {
        "value": {
            "time_constant_threshold_s": 0.1,
            "time_constants_frequency_response_s": (1.0, 0.1, 0.01),
            "time_constant_range_s": (0.01, 1.0),
            "natural_frequency_threshold_hz": 10.0,
            "natural_frequencies_frequency_response_hz": (0.5, 2.0, 10.0),
            "natural_frequency_range_hz": (0.5, 20.0),
        },
        "where": "section 5.2 and chapter 7, item 4",
        "notes": ["The second order actuator is simulated 'with critical damping'."],
    },
    # ``more_than`` lists (road, kind, mode) where the text says "more than".
    "response_reductions_percent": {
        2: _reductions(
            "section 3.4",
            {"bounce": 38.7, "roll": 63.8, "pitch": 48.1},
            {"roll": 66.6, "pitch": 77.8, "bounce": 79.2},
            {"bounce": 90.3, "pitch": 49.2},
            {"bounce": 90.2, "pitch": 85.6},
            notes=["The step peak bounce is 'peak bounce overshoot'."],
        ),
        3: _reductions(
            "section 4.1",
            {"bounce": 37.2, "roll": 63.8, "pitch": 65.4},
            {"roll": 66.7, "pitch": 77.8, "bounce": 80.0},
            {"bounce": 36.7, "pitch": 72.1},
            {"bounce": 90.2, "pitch": 84.4},
            more_than=[("bump", "settling", "pitch"), ("step", "settling", "pitch")],
            notes=["The step peak bounce is 'peak bounce' (not 'overshoot')."],
        ),
        4: _reductions(
            "section 4.2",
            {"bounce": 36.2, "roll": 43.0, "pitch": 55.8},
            {"roll": 38.1, "pitch": 57.8, "bounce": 60.0},
            {"bounce": 16.3, "pitch": 52.5},
            {"bounce": 70.5, "pitch": 66.7},
            more_than=[("bump", "settling", "pitch"), ("step", "settling", "pitch")],
            notes=["The step peak bounce is 'peak bounce' (not 'overshoot')."],
        ),
        8: _reductions(
            "section 6.2",
            {"bounce": 17.3, "roll": 36.2, "pitch": 32.7},
            {"roll": 52.4, "pitch": 71.1, "bounce": 66.2},
            {"bounce": 12.5, "pitch": 52.5},
            {"bounce": 67.2, "pitch": 68.9},
            notes=[
                "The step peak bounce is 'peak bounce overshoot'.",
                "The same paragraph calls the figures 'the responses of the on/off damper'; "
                "they are of the active damper, vehicle 8.",
                "The step peak pitch reduction, 52.5%, is the same number as vehicle 4's.",
            ],
        ),
    },
}
