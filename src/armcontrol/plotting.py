"""Figures of a run: functions of a :class:`SimulationResult` that return a Matplotlib figure.

Every figure is a plain :class:`matplotlib.figure.Figure` (no pyplot state): save it with
``fig.savefig(path)``; in a Jupyter notebook it shows inline when it is a cell's last
expression. Titles name the controller, robot and scenario of the run
(:attr:`SimulationResult.title`) and every axis label carries its unit.
:meth:`SimulationResult.plot` draws the same figures.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence

import numpy as np
from matplotlib.axes import Axes
from matplotlib.figure import Figure

from .simulation.result import NAMED_SIGNALS, SimulationResult

#: A column of a per-joint grid: (heading, y label with ``{j}`` for the joint, draw(ax, j)).
_Column = tuple[str, str, Callable[[Axes, int], object]]


def show_inline_in_notebooks() -> None:
    """In IPython (Jupyter), show a returned Figure as a PNG, as ``%matplotlib inline`` does.

    The figures are drawn without pyplot (no global state, no backend), so IPython does not
    know how to show one; this registers the PNG formatter for :class:`Figure` once. Outside
    IPython it does nothing.
    """
    import sys

    if "IPython" not in sys.modules:
        return
    from IPython import get_ipython  # type: ignore[attr-defined]
    from IPython.core.pylabtools import print_figure

    shell = get_ipython()
    if shell is None:
        return
    png = shell.display_formatter.formatters["image/png"]
    if Figure not in png.type_printers:
        png.for_type(Figure, lambda fig: print_figure(fig, "png", bbox_inches="tight"))


def _joint_axes(n: int, title: str) -> tuple[Figure, list[Axes]]:
    fig = Figure(figsize=(8, 2.2 * n + 0.6), constrained_layout=True)
    axes = list(np.atleast_1d(fig.subplots(n, 1, sharex=True)))
    fig.suptitle(title)
    axes[-1].set_xlabel("t [s]")
    return fig, axes


def _runs(results: dict[str, SimulationResult] | SimulationResult) -> dict[str, SimulationResult]:
    return {"": results} if isinstance(results, SimulationResult) else dict(results)


def _title(results: dict[str, SimulationResult] | SimulationResult, what: str) -> str:
    """``what`` and, for a single run, its controller, robot and scenario."""
    if isinstance(results, SimulationResult):
        return f"{what}: {results.title}"
    return what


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
    results: dict[str, SimulationResult] | SimulationResult, title: str | None = None
) -> Figure:
    """q_j(t) of one or several runs against the reference q_d,j(t), one panel per joint (rad).

    ``results`` is one result or several by label; ``title`` defaults to "Joint tracking" and,
    for one run, its controller, robot and scenario.
    """
    return _per_joint(
        results,
        title or _title(results, "Joint tracking"),
        "q{j} [rad]",
        lambda ax, label, r, j: ax.plot(r.t, r.q[:, j], lw=1.0, label=label or "q"),
        reference=True,
    )


def plot_error(
    results: dict[str, SimulationResult] | SimulationResult, title: str | None = None
) -> Figure:
    """e_j(t) = q_d,j − q_j of one or several runs, one panel per joint (rad).

    ``results`` is one result or several by label; ``title`` defaults to "Tracking error" and,
    for one run, its controller, robot and scenario.
    """
    return _per_joint(
        results,
        title or _title(results, "Tracking error"),
        "e{j} [rad]",
        lambda ax, label, r, j: ax.plot(r.t, r.error[:, j], lw=1.0, label=label),
    )


def plot_torque(
    results: dict[str, SimulationResult] | SimulationResult, title: str | None = None
) -> Figure:
    """Held torque τ_j(t) (step plot, zero-order hold), one panel per joint (N·m).

    ``results`` is one result or several by label; ``title`` defaults to "Joint torque" and,
    for one run, its controller, robot and scenario.
    """
    return _per_joint(
        results,
        title or _title(results, "Joint torque"),
        "τ{j} [N·m]",
        lambda ax, label, r, j: ax.step(
            r.t_control, r.tau[:, j], where="post", lw=0.8, label=label
        ),
    )


def _symbol(name: str) -> str:
    return NAMED_SIGNALS[name][1] if name in NAMED_SIGNALS else name


def _unit_label(text: str, unit: str) -> str:
    return f"{text} [{unit}]" if unit else text


def _signal_columns(
    result: SimulationResult, names: Sequence[str]
) -> tuple[list[_Column], list[str]]:
    """The per-joint signals among ``names`` as grid columns, and the others (e.g. V)."""
    n = result.n_joints
    columns: list[_Column] = []
    others: list[str] = []
    for name in names:
        y = result.signal(name)
        if y.ndim < 2 or y.shape[1] != n:
            others.append(name)
            continue
        sym, unit = _symbol(name), result.signal_unit(name)
        joint = sym + "{j}" if len(sym) <= 2 else sym + " {j}"
        heading = sym if y.ndim == 2 else f"{sym} ({int(np.prod(y.shape[2:]))} per joint)"

        def draw(ax: Axes, j: int, y: np.ndarray = y) -> object:
            return ax.plot(result.t_control, y[:, j].reshape(len(y), -1), lw=0.8)

        columns.append((heading, _unit_label(joint, unit), draw))
    return columns, others


def _grid(
    result: SimulationResult, columns: list[_Column], others: list[str], title: str
) -> Figure:
    """One row per joint and one column per entry of ``columns``; the signals ``others`` (not
    per joint, e.g. V) side by side in a last row."""
    n = result.n_joints
    rows = n + (1 if others else 0)
    ncol = max(len(columns), 1)
    fig = Figure(figsize=(3.4 * ncol + 0.6, 1.9 * rows + 0.9), constrained_layout=True)
    grid = fig.add_gridspec(rows, ncol)
    shared: Axes | None = None
    for c, (heading, ylabel, draw) in enumerate(columns):
        for j in range(n):
            ax = fig.add_subplot(grid[j, c], sharex=shared)
            shared = shared or ax
            draw(ax, j)
            ax.set_ylabel(ylabel.format(j=j + 1))
            ax.grid(alpha=0.3)
            if j == 0:
                ax.set_title(heading, fontsize=10)
            if j == n - 1 and not others:
                ax.set_xlabel("t [s]")
            else:
                ax.tick_params(labelbottom=False)
    if others:
        row = grid[rows - 1, :].subgridspec(1, len(others))
        for i, name in enumerate(others):
            ax = fig.add_subplot(row[0, i], sharex=shared)
            shared = shared or ax
            y = result.signal(name)
            ax.plot(result.t_control, y.reshape(len(y), -1), lw=0.8)
            ax.set_ylabel(_unit_label(_symbol(name), result.signal_unit(name)))
            ax.set_xlabel("t [s]")
            ax.grid(alpha=0.3)
    fig.suptitle(title)
    return fig


def _logged(result: SimulationResult, names: Sequence[str] | None) -> list[str]:
    # "error" (IDC's log) is e, drawn from the states already
    return [k for k in result.signals if k != "error"] if names is None else list(names)


def plot_signals(
    result: SimulationResult, names: Sequence[str] | None = None, title: str | None = None
) -> Figure:
    """Signals logged by the controller (e.g. S(t), θ(t), V(t)), with their units.

    A per-joint signal is a column with one panel per joint (θ: joint j's M consequents in
    its panel); a signal that is not per joint (V) is a panel in a last row. ``names`` default
    to every logged signal but IDC's ``error`` (the tracking error); ``title`` to "Controller
    signals" and the run's controller, robot and scenario.
    """
    names = _logged(result, names)
    columns, others = _signal_columns(result, names)
    return _grid(result, columns, others, title or _title(result, "Controller signals"))


def plot_overview(result: SimulationResult, title: str | None = None) -> Figure:
    """Tracking, error, torque and the logged signals of one run in one figure.

    One row per joint with the columns q_j and q_d,j (rad), e_j (rad), τ_j (N·m) and each
    per-joint signal (S_j, θ_j, ...); signals that are not per joint (V) in a last row.
    ``title`` defaults to the run's controller, robot and scenario.
    """
    columns: list[_Column] = [
        ("q (solid), q_d (dashed)", "q{j} [rad]", lambda ax, j: _tracking(ax, result, j)),
        ("e = q_d − q", "e{j} [rad]", lambda ax, j: ax.plot(result.t, result.error[:, j], lw=1.0)),
        (
            "τ (held)",
            "τ{j} [N·m]",
            lambda ax, j: ax.step(result.t_control, result.tau[:, j], where="post", lw=0.8),
        ),
    ]
    signal_columns, others = _signal_columns(result, _logged(result, None))
    return _grid(result, columns + signal_columns, others, title or result.title)


def _tracking(ax: Axes, result: SimulationResult, j: int) -> None:
    ax.plot(result.t, result.q_ref[:, j], "k--", lw=1.2)
    ax.plot(result.t, result.q[:, j], lw=1.0)
