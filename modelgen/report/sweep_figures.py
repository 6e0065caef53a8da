"""A parameter sweep's table as a figure in one call: a heat map over a 2-D grid, a line over a 1-D one, a pair plot of samples."""

from __future__ import annotations

import numpy as np

from ..errors import ParameterError
from .figures import _output_path, _pyplot, _save, _wrap

__all__ = ["sweep_figure", "MAX_PAIR_PARAMETERS", "MAX_ANNOTATED_CELLS"]

#: The most parameters a pair plot draws (a k x k grid of panels).
MAX_PAIR_PARAMETERS = 6
#: Heat maps with at most this many cells print each cell's value.
MAX_ANNOTATED_CELLS = 120

_FAILED = "0.82"          # the grey of a run that failed


def _parameters(frame, metric, parameters):
    if parameters is not None:
        names = [parameters] if isinstance(parameters, str) else list(parameters)
    elif "parameters" in frame.attrs:
        names = list(frame.attrs["parameters"])
    else:
        raise ParameterError("the table does not say which columns are parameters (its `attrs` are gone): "
                             "pass `parameters=`")
    missing = [n for n in names if n not in frame.columns]
    if missing or not names:
        raise ParameterError(f"`parameters` {missing or names} are not columns of the table "
                             f"(columns: {', '.join(map(str, frame.columns))})")
    if metric in names:
        raise ParameterError(f"`metric` {metric!r} is a parameter of the sweep, not a metric")
    return names


def _label(frame, name) -> str:
    unit = frame.attrs.get("units", {}).get(name)
    return f"{name} ({unit})" if unit else name


def _is_grid(frame, names) -> bool:
    if frame.attrs.get("design") not in (None, "grid"):
        return False
    sizes = [frame[n].nunique() for n in names]
    return int(np.prod(sizes)) == len(frame) and not frame.duplicated(subset=names).any()


def _title(frame, metric, title):
    if title:
        return title
    a = frame.attrs
    what = f"vehicle {a['vehicle']} on the {a.get('road_case')}" if "vehicle" in a else a.get("model", "")
    how = ", ".join(str(x) for x in (what, a.get("description")) if x)
    return f"{metric}" + (f": {how}" if how else "")


def _failed_note(fig, n_failed, how):
    if n_failed:
        fig.text(0.99, 0.005, f"{n_failed} failed run{'s' if n_failed > 1 else ''} ({how}, no metric)",
                 ha="right", va="bottom", fontsize=7, color="0.25")


def _edges(v):
    """Cell edges around sorted centres ``v``: midpoints inside, half a step beyond the ends."""
    if v.size == 1:
        return np.array([v[0] - 0.5, v[0] + 0.5]) if v[0] == 0 else v[0] * np.array([0.95, 1.05])
    mid = (v[1:] + v[:-1]) / 2
    return np.concatenate([[v[0] - (mid[0] - v[0])], mid, [v[-1] + (v[-1] - mid[-1])]])


def _heat_map(plt, frame, metric, x, y, title):
    table = frame.pivot(index=y, columns=x, values=metric)
    xs, ys = table.columns.to_numpy(float), table.index.to_numpy(float)
    z = np.ma.masked_invalid(table.to_numpy(float))
    fig, ax = plt.subplots(figsize=(7.2, 5.2))
    cmap = plt.get_cmap("viridis").with_extremes(bad=_FAILED)
    mesh = ax.pcolormesh(_edges(xs), _edges(ys), z, cmap=cmap, shading="flat")
    fig.colorbar(mesh, ax=ax, label=_label(frame, metric))
    for values, axis in ((xs, ax.xaxis), (ys, ax.yaxis)):
        if values.size <= 12:                           # a tick at every value of a small grid
            axis.set_ticks(values, [f"{v:g}" for v in values])
    if z.size <= MAX_ANNOTATED_CELLS and z.count():
        lo, hi = float(z.min()), float(z.max())
        for i, yv in enumerate(ys):
            for j, xv in enumerate(xs):
                if z.mask is not np.ma.nomask and z.mask[i, j]:
                    ax.text(xv, yv, "failed", ha="center", va="center", fontsize=6, color="0.3")
                    continue
                light = hi > lo and (z[i, j] - lo) / (hi - lo) > 0.6
                ax.text(xv, yv, f"{z[i, j]:.4g}", ha="center", va="center", fontsize=6,
                        color="black" if light else "white")
    ax.set_xlabel(_label(frame, x))
    ax.set_ylabel(_label(frame, y))
    ax.set_title(_wrap(title, 70), fontsize=10)
    _failed_note(fig, int(np.ma.count_masked(z)), "grey")
    return fig


def _line(plt, frame, metric, x, title):
    data = frame.sort_values(x)
    ok = np.isfinite(data[metric].to_numpy(float))
    fig, ax = plt.subplots(figsize=(7.2, 4.2))
    ax.plot(data[x], data[metric], marker="o", ms=4, lw=1.4)       # the line breaks at a failed run
    for xv in data[x][~ok]:                             # a failed run has no value: mark where it was
        ax.axvline(xv, color="crimson", lw=0.8, ls=":")
    if (~ok).any():
        ax.plot([], [], color="crimson", lw=0.8, ls=":", label="failed run")
        ax.legend(fontsize=8)
    ax.set_xlabel(_label(frame, x))
    ax.set_ylabel(_label(frame, metric))
    ax.set_title(_wrap(title, 80), fontsize=10)
    ax.grid(True, lw=0.3, alpha=0.6)
    return fig


def _pairs(plt, frame, metric, names, title):
    k = len(names)
    if k > MAX_PAIR_PARAMETERS:
        raise ParameterError(f"a pair plot of {k} parameters is too many panels: choose at most "
                             f"{MAX_PAIR_PARAMETERS} with `parameters=`")
    values = frame[metric].to_numpy(float)
    ok = np.isfinite(values)
    size = 2.6 if k > 1 else 5.0
    fig, axes = plt.subplots(k, k, figsize=(size * k + 1.4, size * k), squeeze=False)
    dot = max(2.0, 30.0 / np.sqrt(max(len(frame), 1)) * 4)
    mappable = None
    lo, hi = (np.min(values[ok]), np.max(values[ok])) if ok.any() else (0.0, 1.0)
    for i, yi in enumerate(names):
        for j, xj in enumerate(names):
            ax = axes[i, j]
            if j > i:
                ax.axis("off")
                continue
            xv = frame[xj].to_numpy(float)
            if i == j:                                   # the metric against this parameter
                ax.scatter(xv[ok], values[ok], s=dot, c=values[ok], cmap="viridis", vmin=lo, vmax=hi,
                           linewidths=0)
            else:
                yv = frame[yi].to_numpy(float)
                mappable = ax.scatter(xv[ok], yv[ok], s=dot, c=values[ok], cmap="viridis", vmin=lo, vmax=hi,
                                      linewidths=0)
                ax.scatter(xv[~ok], yv[~ok], s=dot * 3, marker="x", color="crimson", linewidths=1.0)
                if j == 0:
                    ax.set_ylabel(_label(frame, yi), fontsize=8)
            if i == k - 1:
                ax.set_xlabel(_label(frame, xj), fontsize=8)
            ax.tick_params(labelsize=7)
            ax.grid(True, lw=0.3, alpha=0.5)
    for i in range(k):                                  # the diagonal's axis is the metric's: say so
        axes[i, i].set_ylabel(_label(frame, metric), fontsize=8)
        axes[i, i].yaxis.set_label_position("right")
        axes[i, i].yaxis.tick_right()
    if mappable is not None:                            # in the empty corner above the diagonal
        cax = axes[0, k - 1].inset_axes([0.55, 0.05, 0.08, 0.9])
        fig.colorbar(mappable, cax=cax, label=_label(frame, metric))
    fig.suptitle(_wrap(title, 90), fontsize=10)
    _failed_note(fig, int((~ok).sum()), "red x")
    return fig


def sweep_figure(frame, metric: str, path, *, parameters=None, title: str | None = None):
    """Draw a sweep's ``metric`` (a column of :func:`modelgen.simulation.sweep.sweep`'s table) to ``path``.

    A grid of two parameters is a heat map (failed runs grey, cell values
    printed on small grids), a grid of one a line, samples a pair plot: the
    metric against each parameter on the diagonal, each pair of parameters
    below it with the metric as colour.

    Parameters
    ----------
    frame : pandas.DataFrame
        The sweep's table (its ``attrs`` name the parameters and the design).
    metric : str
    path : str or Path
        The PNG to write.
    parameters : sequence of str, optional
        The parameter columns to draw (by default all the sweep varied); a
        heat map needs one row per pair of values, so fix the others first
        (``frame[frame.k_r == 15000]``).
    title : str, optional

    Returns
    -------
    Path

    Raises
    ------
    ParameterError
        For a metric that is not a column, parameters that are not columns,
        a table with several roads, or a grid of more than two parameters.
    """
    plt = _pyplot()
    path = _output_path(path)
    if not hasattr(frame, "columns") or not hasattr(frame, "pivot"):
        raise ParameterError(f"`frame` must be the DataFrame of a sweep (got {type(frame).__name__})")
    if not isinstance(metric, str) or metric not in frame.columns or metric in ("status", "message", "road"):
        known = frame.attrs.get("metrics") or [c for c in frame.columns if c not in ("status", "message")]
        raise ParameterError(f"unknown `metric` {metric!r} (the table's metrics: {', '.join(map(str, known))})")
    names = _parameters(frame, metric, parameters)
    if "road" in frame.columns and frame["road"].nunique() > 1:
        raise ParameterError("the table holds several roads: draw one, e.g. frame[frame.road == 0]")
    if len(frame) == 0:
        raise ParameterError("`frame` has no rows")
    text = _title(frame, metric, title)
    if _is_grid(frame, names) and len(names) <= 2:
        fig = _heat_map(plt, frame, metric, names[0], names[1], text) if len(names) == 2 else \
            _line(plt, frame, metric, names[0], text)
    elif frame.attrs.get("design") == "grid" and parameters is None and len(names) > 2:
        raise ParameterError(f"a grid of {len(names)} parameters: choose two with `parameters=` and fix the "
                             f"others (frame[frame.{names[-1]} == ...])")
    else:
        fig = _pairs(plt, frame, metric, names, text)
    return _save(fig, path, plt)
