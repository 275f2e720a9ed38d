"""Figures of a run: functions of a :class:`SimulationResult` that return a Matplotlib figure."""

from __future__ import annotations

from collections.abc import Callable, Sequence

import numpy as np
from matplotlib.axes import Axes
from matplotlib.figure import Figure

from .simulation.result import SimulationResult


def _joint_axes(n: int, title: str) -> tuple[Figure, list[Axes]]:
    fig = Figure(figsize=(8, 2.2 * n + 0.6), constrained_layout=True)
    axes = list(np.atleast_1d(fig.subplots(n, 1, sharex=True)))
    fig.suptitle(title)
    axes[-1].set_xlabel("t [s]")
    return fig, axes


def _runs(results: dict[str, SimulationResult] | SimulationResult) -> dict[str, SimulationResult]:
    return {"": results} if isinstance(results, SimulationResult) else dict(results)


def _per_joint(
    results: dict[str, SimulationResult] | SimulationResult,
    title: str,
    ylabel: str,
    draw: Callable[[Axes, str, SimulationResult, int], object],
    reference: bool = False,
) -> Figure:
    """One panel per joint; ``draw(ax, label, result, j)`` plots one run on joint j."""
    runs = _runs(results)
    first = next(iter(runs.values()))
    fig, axes = _joint_axes(first.n_joints, title)
    for j, ax in enumerate(axes):
        if reference:
            ax.plot(first.t, first.q_ref[:, j], "k--", lw=1.2, label="reference")
        for label, r in runs.items():
            draw(ax, label, r, j)
        ax.set_ylabel(ylabel.format(j=j + 1))
        ax.grid(alpha=0.3)
    if len(runs) > 1 or reference:
        axes[0].legend(loc="best", fontsize=8)
    return fig


def plot_tracking(
    results: dict[str, SimulationResult] | SimulationResult, title: str = "Joint tracking"
) -> Figure:
    """q_j(t) of one or several runs against the reference q_d,j(t), one panel per joint (rad)."""
    return _per_joint(
        results,
        title,
        "q{j} [rad]",
        lambda ax, label, r, j: ax.plot(r.t, r.q[:, j], lw=1.0, label=label or "q"),
        reference=True,
    )


def plot_error(
    results: dict[str, SimulationResult] | SimulationResult, title: str = "Tracking error"
) -> Figure:
    """e_j(t) = q_d,j − q_j of one or several runs, one panel per joint (rad)."""
    return _per_joint(
        results,
        title,
        "e{j} [rad]",
        lambda ax, label, r, j: ax.plot(r.t, r.error[:, j], lw=1.0, label=label),
    )


def plot_torque(
    results: dict[str, SimulationResult] | SimulationResult, title: str = "Joint torque"
) -> Figure:
    """Held torque τ_j(t) (step plot, zero-order hold), one panel per joint (N·m)."""
    return _per_joint(
        results,
        title,
        "τ{j} [N·m]",
        lambda ax, label, r, j: ax.step(
            r.t_control, r.tau[:, j], where="post", lw=0.8, label=label
        ),
    )


def plot_signals(
    result: SimulationResult, names: Sequence[str] | None = None, title: str = "Controller signals"
) -> Figure:
    """Signals logged by the controller (e.g. θ(t), S(t), V(t)), one panel per signal."""
    names = [k for k in result.signals if k != "error"] if names is None else list(names)
    fig = Figure(figsize=(8, 2.4 * max(len(names), 1) + 0.6), constrained_layout=True)
    axes = list(np.atleast_1d(fig.subplots(max(len(names), 1), 1, sharex=True)))
    fig.suptitle(title)
    for ax, name in zip(axes, names, strict=False):
        y = result.signals[name]
        ax.plot(result.t_control, y.reshape(len(y), -1), lw=0.8)
        ax.set_ylabel(name)
        ax.grid(alpha=0.3)
    axes[-1].set_xlabel("t [s]")
    return fig
