"""Figures of an experiment, drawn in a worker process from plain data (a
:class:`~.records.FigureTask`) with Matplotlib's Agg canvas."""

from __future__ import annotations

import numpy as np

from .._io import atomic_open
from .records import FigureTask

__all__ = ["render_figure"]


def render_figure(task: FigureTask) -> None:
    """Draw one figure of the report with Matplotlib's Agg canvas and save it as PNG.

    The file is written atomically (:func:`armcontrol._io.atomic_open`): a worker killed while
    it saves leaves no truncated PNG.

    Parameters
    ----------
    task : FigureTask
        What to draw and where.
    """
    from matplotlib.figure import Figure

    from .. import plotting

    fig: Figure
    if task.kind == "tracking":
        fig = plotting.plot_tracking(dict(task.runs), title=task.title)
    elif task.kind == "error":
        fig = plotting.plot_error(dict(task.runs), title=task.title)
    elif task.kind == "torque":
        fig = plotting.plot_torque(dict(task.runs), title=task.title)
    elif task.kind == "signals":
        (result,) = task.runs.values()
        fig = plotting.plot_signals(result, ["theta", "lyapunov"], title=task.title)
        # θ has a panel per joint; V, not per joint, is the last axes
        fig.get_axes()[-1].set_ylabel(f"V (θ* = 0) [{result.signal_unit('lyapunov')}]")
    elif task.kind == "sweeps":
        sweeps = task.data["sweeps"]
        fig = Figure(figsize=(4.2 * len(sweeps), 3.6), constrained_layout=True)
        grid = np.atleast_1d(fig.subplots(1, len(sweeps)))
        for ax, sw in zip(grid, sweeps, strict=True):
            for label, ys in sw["iae"].items():
                ax.plot(sw["values"], ys, "o-", lw=1.2, label=label)
            ax.set_yscale("log")
            ax.set_xlabel(sw["parameter"])
            ax.set_title(sw["name"])
            ax.grid(alpha=0.3, which="both")
        grid[0].set_ylabel("total IAE [rad·s]")
        grid[0].legend(fontsize=8)
        fig.suptitle(task.title)
    elif task.kind == "drift":
        fig = Figure(figsize=(8, 3.6), constrained_layout=True)
        ax = fig.subplots()
        for name, tr in task.data["traces"].items():
            if tr:
                ax.plot(tr["t"], tr["theta_max_abs"], lw=1.0, label=name)
        ax.set_xlabel("t [s]")
        ax.set_ylabel("max |θ| [N·m]")
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8)
        fig.suptitle(task.title)
    else:
        raise ValueError(f"unknown figure kind {task.kind!r}")
    with atomic_open(task.path, "wb") as fh:
        fig.savefig(fh, format="png", dpi=task.dpi)
