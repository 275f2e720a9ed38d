"""Figures of an experiment, drawn in a worker process from plain data (a
:class:`~.records.FigureTask`) with Matplotlib's Agg canvas."""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from .._io import atomic_open
from .records import FigureTask

if TYPE_CHECKING:
    from matplotlib.figure import Figure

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
    elif task.kind == "tradeoff":
        fig = _tradeoff(task)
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


def _tradeoff(task: FigureTask) -> Figure:
    """Each controller's tuning: every evaluated point (objective against peak torque; hollow
    if outside the budget), its trade-off front as a step line, its winner as a star, and the
    peak-torque limit as a vertical line."""
    from matplotlib.figure import Figure

    fig: Figure = Figure(figsize=(8, 4.8), constrained_layout=True)
    ax = fig.subplots()
    colors = [f"C{i}" for i in range(10)]
    for i, c in enumerate(task.data["controllers"]):
        color = colors[i % len(colors)]
        peak = np.asarray(c["peak_torque"], dtype=float)
        obj = np.asarray(c["objective"], dtype=float)
        feas = np.asarray(c["feasible"], dtype=bool)
        ok = np.isfinite(obj) & np.isfinite(peak)
        ax.scatter(peak[ok & feas], obj[ok & feas], s=12, color=color, alpha=0.45, lw=0)
        ax.scatter(
            peak[ok & ~feas], obj[ok & ~feas], s=12, facecolors="none", edgecolors=color, alpha=0.45
        )
        front = list(c["front"])
        if front:
            ax.step(peak[front], obj[front], where="post", color=color, lw=1.4, label=c["label"])
        b = c["best"]
        ax.scatter([peak[b]], [obj[b]], marker="*", s=140, color=color, edgecolors="k", zorder=5)
    limit = task.data.get("peak_limit")
    ax.set_xscale("log")
    if limit is not None:
        ax.axvline(limit, color="k", ls="--", lw=1.0, label=f"budget: peak |τ| ≤ {limit:g} N·m")
        # the trade-off near the budget is what matters; far beyond it only the tail
        ax.set_xlim(right=min(ax.get_xlim()[1], 20 * limit))
    ax.set_yscale("log")
    ax.set_xlabel("peak |τ| on the tuning scenario [N·m]")
    ax.set_ylabel(f"total {task.data.get('objective', 'IAE')} [rad·s]")
    ax.grid(alpha=0.3, which="both")
    ax.legend(fontsize=8)
    ax.set_title("filled: within the budget; hollow: outside it; ★: the winner", fontsize=9)
    fig.suptitle(task.title)
    return fig
