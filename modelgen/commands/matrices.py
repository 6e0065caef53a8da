"""``python -m modelgen matrices``: the numeric matrices of the linearised model, with their labels."""

from __future__ import annotations

import numpy as np

from ..errors import ParameterError
from ._common import add_format_argument, add_params_argument, emit_json, format_table, load_params, require_finite

__all__ = ["NAME", "HELP", "add_arguments", "run"]

NAME = "matrices"
HELP = "print the linearised matrices (A_tilde, B1_tilde, B2_tilde, D, A, B1, B2, C) with their labels"


def add_arguments(parser):
    add_params_argument(parser)
    add_format_argument(parser)
    parser.add_argument("--model", metavar="MODEL", default=None,
                        help="your own model instead of the thesis's: FILE.py:FACTORY or package.module:FACTORY; "
                             "prints its A, B1, B2 at its equilibrium and default parameters (--params not used)")


def numeric_matrices(params) -> dict:
    """Every matrix of the foundation evaluated at ``params``, with the label lists."""
    from ..symbolic.vehicle7dof import MEASUREMENTS, vehicle7dof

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
    from ..symbolic.vehicle7dof import vehicle7dof     # here, not at the top: parsing the command needs no sympy

    return {name: m.numeric(params) for name, m in vehicle7dof().matrices().items()}


def _run_own(args) -> int:
    if getattr(args, "params", None):
        raise ParameterError("--params applies to the thesis's vehicle; a model of your own uses its catalogue's "
                             "defaults here")
    from ..symbolic.factories import model_from_spec

    model = model_from_spec(args.model)
    lin = model.linearise()
    mats = {m.name: m for m in (lin.A, lin.B1, lin.B2)}
    values = {n: m.numeric() for n, m in mats.items()}
    require_finite("matrices", values, model.catalogue.defaults())
    if args.format == "json":
        emit_json({**{n: v.tolist() for n, v in values.items()}, "states": list(model.state_names),
                   "inputs": list(model.input_names), "road_inputs": list(model.road_input_names)})
        return 0
    for name, matrix in mats.items():
        if matrix.shape[1] == 0:
            print(f"{name} ({matrix.shape[0]}x0): the model has no such inputs")
        else:
            print(format_matrix(name, values[name], matrix.rows, matrix.cols))
        print()
    return 0


def run(args) -> int:
    if getattr(args, "model", None) is not None:
        return _run_own(args)
    params = load_params(args)
    values = _values(params)
    require_finite("matrices", values, params, evaluate=_values)
    if args.format == "json":
        emit_json(numeric_matrices(params))
        return 0
    from ..symbolic.vehicle7dof import vehicle7dof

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
