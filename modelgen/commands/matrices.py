"""``python -m modelgen matrices``: the numeric matrices of the linearised model, with their labels."""

from __future__ import annotations

import numpy as np

from ..symbolic.vehicle7dof import MEASUREMENTS, vehicle7dof
from ._common import add_format_argument, add_params_argument, emit_json, format_table, load_params, require_finite

__all__ = ["NAME", "HELP", "add_arguments", "run"]

NAME = "matrices"
HELP = "print the linearised matrices (A_tilde, B1_tilde, B2_tilde, D, A, B1, B2, C) with their labels"


def add_arguments(parser):
    add_params_argument(parser)
    add_format_argument(parser)


def numeric_matrices(params) -> dict:
    """Every matrix of the foundation evaluated at ``params``, with the label lists."""
    vehicle = vehicle7dof()
    mats = vehicle.matrices()
    out = {name: m.numeric(params).tolist() for name, m in mats.items()}
    out["tracking_states"] = list(vehicle.state_names)
    out["regulator_states"] = list(mats["D"].rows)
    out["inputs"] = list(vehicle.input_names)
    out["road_inputs"] = list(vehicle.road_input_names)
    out["measurements"] = list(MEASUREMENTS)
    return out


def _values(params) -> dict:
    return {name: m.numeric(params) for name, m in vehicle7dof().matrices().items()}


def run(args) -> int:
    params = load_params(args)
    values = _values(params)
    require_finite("matrices", values, params, evaluate=_values)
    if args.format == "json":
        emit_json(numeric_matrices(params))
        return 0
    for name, matrix in vehicle7dof().matrices().items():
        print(format_matrix(name, values[name], matrix.rows, matrix.cols))
        print()
    return 0


def format_matrix(name, values, rows, cols) -> str:
    """A labelled text table of a numeric matrix, in column blocks that fit the terminal's 100 columns."""
    values = np.asarray(values)
    table = format_table([""] + list(cols), [[label] + [_cell(v) for v in row] for label, row in zip(rows, values)])
    return f"{name} ({values.shape[0]}x{values.shape[1]})\n{table}"


def _cell(v):
    return "0" if v == 0 else f"{v:.5g}"
