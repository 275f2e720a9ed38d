"""Figures of an experiment, drawn in a worker process from plain data (a
:class:`~.records.FigureTask`) with Matplotlib's Agg canvas.

A controller keeps one look (:func:`armcontrol.plotting.line_style`) in every figure: its
index is ``task.data["styles"][label]``, its position in the experiment file. Legends sit
outside the axes; axis labels are words with their units.
"""

from __future__ import annotations

import textwrap
from typing import TYPE_CHECKING, Any

import numpy as np

from .._io import atomic_open
from .records import FigureTask

if TYPE_CHECKING:
    from matplotlib.axes import Axes
    from matplotlib.figure import Figure

    from ..simulation import SimulationResult

__all__ = [
    "SWEEP_LABELS",
    "lyapunov_note",
    "make_figure",
    "render_figure",
    "report_figure_sizes",
    "sweep_label",
]

#: Axis label of each sweep parameter (``definition.SWEEP_PARAMETERS``): the quantity in words
#: and its unit (a factor says what it multiplies).
SWEEP_LABELS = {
    "mass_scale": "plant link masses (× the model's)",
    "inertia_scale": "plant link inertias (× the model's)",
    "mass_inertia_scale": "plant masses and inertias (× the model's)",
    "payload_mass": "payload at the tool [kg]",
    "friction_scale": "joint friction (× published PUMA 560)",
    "amplitude": "move amplitude (× the test scenarios' move)",
    "disturbance_level": "noise std (× RMS of the nominal torque)",
}


def sweep_label(parameter: str) -> str:
    """The axis label of a sweep over ``parameter``: :data:`SWEEP_LABELS`, else its name in
    words with "(value in the experiment file)".

    Parameters
    ----------
    parameter : str
        The sweep's ``parameter`` key.
    """
    return SWEEP_LABELS.get(parameter) or (
        f"{parameter.replace('_', ' ')} (value in the experiment file)"
    )


def render_figure(task: FigureTask) -> None:
    """Draw one figure of the report with Matplotlib's Agg canvas and save it as PNG.

    The figure is drawn once, its layout computed in that draw (``Figure.savefig`` would draw
    it twice when a layout engine is set: a first pass only to lay it out; nor do the
    ``savefig.*`` rcParams apply). The file is written atomically (:func:`armcontrol._io.atomic_open`): a worker killed while it saves
    leaves no truncated PNG.

    Parameters
    ----------
    task : FigureTask
        What to draw and where.
    """
    from matplotlib.backends.backend_agg import FigureCanvasAgg

    fig = make_figure(task)
    fig.set_dpi(task.dpi)
    with atomic_open(task.path, "wb") as fh:
        FigureCanvasAgg(fig).print_png(fh)


def make_figure(task: FigureTask) -> Figure:
    """The figure of ``task``, not saved (:func:`render_figure` saves it).

    Parameters
    ----------
    task : FigureTask
        What to draw: ``kind`` is one of "tracking", "error", "torque" (the runs of
        ``task.runs``), "signals" (θ and V of an adaptive run), "sweeps", "tradeoff" or
        "drift" (from ``task.data``).

    Returns
    -------
    matplotlib.figure.Figure
    """
    from .. import plotting

    styles = task.data.get("styles")
    if task.kind == "tracking":
        return plotting.plot_tracking(dict(task.runs), title=task.title, error=True, styles=styles)
    if task.kind == "error":
        return plotting.plot_error(dict(task.runs), title=task.title, styles=styles)
    if task.kind == "torque":
        return plotting.plot_torque(dict(task.runs), title=task.title, styles=styles)
    if task.kind == "signals":
        return _theta_lyapunov(task)
    if task.kind == "sweeps":
        return _sweeps(task)
    if task.kind == "tradeoff":
        return _tradeoff(task)
    if task.kind == "drift":
        return _drift(task)
    raise ValueError(f"unknown figure kind {task.kind!r}")


def _style(task: FigureTask, label: str, position: int) -> dict[str, Any]:
    from ..plotting import line_style

    return line_style(task.data.get("styles", {}).get(label, position))


def _legend_below(fig: Figure, ax: Axes, ncols: int = 6) -> None:
    """The legend of ``ax`` for the whole figure, outside the axes below them."""
    handles, labels = ax.get_legend_handles_labels()
    if handles:
        fig.legend(
            handles,
            labels,
            loc="outside lower center",
            ncols=min(len(handles), ncols),
            fontsize=8,
            frameon=False,
        )


def _sweeps(task: FigureTask) -> Figure:
    """Total IAE against each sweep's parameter, a panel per sweep, one legend below them."""
    from matplotlib.figure import Figure

    from ..plotting import TITLE_SIZE

    sweeps = task.data["sweeps"]
    fig = Figure(figsize=(round(4.2 * len(sweeps), 2), 4.0), layout="constrained")
    grid = np.atleast_1d(fig.subplots(1, len(sweeps)))
    for ax, sw in zip(grid, sweeps, strict=True):
        for i, (label, ys) in enumerate(sw["iae"].items()):
            st = _style(task, label, i)
            ax.plot(
                sw["values"],
                [np.nan if y is None else y for y in ys],
                color=st["color"],
                linestyle=st["linestyle"],
                marker=st["marker"],
                markersize=7 - 0.5 * min(i, 4),  # hollow and of different sizes: a point
                markerfacecolor="none",  # on another one shows both outlines
                markeredgewidth=1.2,
                lw=1.2,
                label=label,
            )
        ax.set_yscale("log")
        ax.set_xticks(sw["values"])  # the swept values, no more
        ax.set_xlabel(sweep_label(sw["parameter"]))
        where = [f"{sw['plant']} plant" if sw.get("plant") else ""]
        if "disturbance" in sw:
            where.append("with noise" if sw["disturbance"] else "no noise")
        heading = sw["name"].replace("_", " ")
        text = ", ".join(w for w in where if w)
        ax.set_title(f"{heading}: {text}" if text else heading, fontsize=10)
        ax.set_ylabel("total IAE [rad·s]")  # each panel has a scale of its own
        ax.grid(alpha=0.3, which="both")
    _legend_below(fig, grid[0])
    fig.suptitle(task.title, fontsize=TITLE_SIZE)
    return fig


def _drift(task: FigureTask) -> Figure:
    """max |θ|(t) of each drift variant (its safeguard in the legend)."""
    from matplotlib.figure import Figure

    from ..plotting import TITLE_SIZE

    fig = Figure(figsize=(8, 4.0), layout="constrained")
    ax = fig.subplots()
    labels = task.data.get("labels", {})
    for i, (name, tr) in enumerate(task.data["traces"].items()):
        if tr:
            st = _style(task, name, i)
            ax.plot(
                tr["t"],
                tr["theta_max_abs"],
                color=st["color"],
                linestyle=st["linestyle"],
                lw=1.1,
                label=labels.get(name, name),
            )
    ax.set_xlabel("t [s]")
    ax.set_ylabel("max |θ| over joints, sets [N·m]")
    ax.grid(alpha=0.3)
    _legend_below(fig, ax, ncols=2)
    fig.suptitle(task.title, fontsize=TITLE_SIZE)
    return fig


def lyapunov_note(result: SimulationResult, plant_is_model: bool) -> str:
    """Why the logged V(t) of an adaptive run need not fall, in words from the run's settings.

    Parameters
    ----------
    result : SimulationResult
        An AIDLC run (its ``info`` gives N̂_base, θ* and the disturbance).
    plant_is_model : bool
        Whether the plant is the controller's nominal model.
    """
    params = result.info.get("controller_parameters") or {}
    base = params.get("base")
    star = params.get("theta_star")
    noisy = bool(result.info.get("disturbance"))
    text = (
        "The proof's V̇ ≤ −SᵀAS ≤ 0 (eq. 61–64) holds only if the fuzzy term can match the model "
        "error exactly (e_m = 0: the exact model, N̂_base = model, no disturbance) and V is "
        "taken about that ideal θ*; otherwise V̇ = Σ S_j e_mj − SᵀAS, negative only outside "
        "|S_j| ≤ |e_mj|/a_j. "
    )
    here = []
    if star is None:
        here.append("V is logged about θ* = 0, so its θ part Σ|θ_j|²/(2γ_j) grows with |θ|")
    else:
        here.append("V is logged about the given θ*")
    causes = []
    if base is not None and base != "model":
        causes.append(f"N̂_base = {base}")
    if not plant_is_model:
        causes.append("a plant unlike the model")
    if causes:
        here.append(f"θ learns the model error ({', '.join(causes)})")
    if noisy:
        here.append("under the persistent noise the plain law keeps adapting: θ drifts")
    return text + "Here " + "; ".join(here) + "."


def _theta_lyapunov(task: FigureTask) -> Figure:
    """θ_j(t) of the first run (a panel per joint) and V(t) of every run, with a note on why
    V is not monotone."""
    from matplotlib.figure import Figure

    from ..plotting import TITLE_SIZE

    runs: dict[str, SimulationResult] = dict(task.runs)
    first_label, first = next(iter(runs.items()))
    theta = first.adaptive_parameters
    n, m = theta.shape[1], theta.shape[2]
    fig = Figure(figsize=(11.0, round(2.0 * n + 1.4, 2)), layout="constrained")
    outer = fig.add_gridspec(1, 2, width_ratios=[1.0, 1.15])
    left = outer[0, 0].subgridspec(n, 1)
    right = outer[0, 1].subgridspec(2, 1, height_ratios=[2.2, 1.0])
    shared: Axes | None = None
    colors = [_set_color(i, m) for i in range(m)]
    for j in range(n):
        ax = fig.add_subplot(left[j, 0], sharex=shared)
        shared = shared or ax
        for i in range(m):
            ax.plot(first.t_control, theta[:, j, i], color=colors[i], lw=0.8)
        ax.set_ylabel(f"θ{j + 1} [N·m]")
        ax.grid(alpha=0.3)
        if j == 0:
            ax.set_title(
                f"θ_j of {first_label}: {m} consequents per joint\n"
                "(purple: the set at the most negative S, green: the most positive)",
                fontsize=9,
            )
        if j < n - 1:
            ax.tick_params(labelbottom=False)
        else:
            ax.set_xlabel("t [s]")
    ax_v = fig.add_subplot(right[0, 0], sharex=shared)
    unit = first.signal_unit("lyapunov") or "J"
    for i, (label, r) in enumerate(runs.items()):
        st = _style(task, label, i)
        ax_v.plot(
            r.t_control,
            r.lyapunov,
            color=st["color"],
            linestyle=st["linestyle"],
            lw=1.1,
            label=label,
        )
    star = (first.info.get("controller_parameters") or {}).get("theta_star")
    ax_v.set_ylabel(f"V [{unit}]")
    ax_v.set_xlabel("t [s]")
    ax_v.set_title(
        "V = ½SᵀM̂S + Σ_j |θ_j − θ*_j|²/(2γ_j)" + (", logged with θ* = 0" if star is None else ""),
        fontsize=9,
    )
    ax_v.grid(alpha=0.3)
    # the legend and the note below the V axes: they cover no data
    note = fig.add_subplot(right[1, 0])
    note.axis("off")
    note.legend(*ax_v.get_legend_handles_labels(), loc="upper left", ncols=2, fontsize=8)
    text = "Why V rises. " + lyapunov_note(first, bool(task.data.get("plant_is_model")))
    note.text(0.0, 0.76, textwrap.fill(text, 82), va="top", ha="left", fontsize=8)
    fig.suptitle(task.title, fontsize=TITLE_SIZE)
    return fig


def _set_color(i: int, m: int) -> Any:
    """Set i of m, from S < 0 to S > 0, on viridis (a colour-blind-safe sequential map)."""
    from matplotlib import colormaps

    return colormaps["viridis"](0.8 * i / max(m - 1, 1))


def _tradeoff(task: FigureTask) -> Figure:
    """Each controller's tuning: every evaluated point (objective against peak torque; hollow
    if outside the budget), its trade-off front as a step line, its winner as a star, and the
    peak-torque limit as a vertical line."""
    from matplotlib.figure import Figure

    from ..plotting import TITLE_SIZE

    fig: Figure = Figure(figsize=(8, 5.2), layout="constrained")
    ax = fig.subplots()
    for i, c in enumerate(task.data["controllers"]):
        st = _style(task, c["label"], i)
        color = st["color"]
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
            ax.step(
                peak[front],
                obj[front],
                where="post",
                color=color,
                linestyle=st["linestyle"],
                lw=1.4,
                label=c["label"],
            )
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
    ax.set_ylabel(f"total {task.data.get('objective', 'IAE')} on the tuning scenario [rad·s]")
    ax.grid(alpha=0.3, which="both")
    _legend_below(fig, ax)
    ax.set_title("filled: within the budget; hollow: outside it; ★: the winner", fontsize=9)
    fig.suptitle(task.title, fontsize=TITLE_SIZE)
    return fig


def report_figure_sizes(
    n_joints: int, n_compared: int, n_sweeps: int
) -> dict[str, tuple[float, float]]:
    """Size (width, height) in inches of each kind of figure of the report, without drawing
    and without Matplotlib (the experiment file's dpi check runs before any import of it;
    ``tests/test_figures.py`` checks these against the drawn figures).

    Parameters
    ----------
    n_joints : int
        Joints of the robot.
    n_compared : int
        Controllers in the comparison figures (Figs. 6–8, torque).
    n_sweeps : int
        Sensitivity sweeps (0: no sweep figure).
    """
    rows = 2.0 * n_joints + 1.4  # the rows of a comparison, its title and legend
    sizes = {
        "tracking": (10.0, rows),
        "error": (8.0, 2.2 * n_joints + 1.1),
        "torque": (max(8.0, 2.6 * max(n_compared, 2) + 0.8), rows),
        "signals": (11.0, rows),
        "tradeoff": (8.0, 5.2),
        "drift": (8.0, 4.0),
    }
    if n_sweeps:
        sizes["sweeps"] = (4.2 * n_sweeps, 4.0)
    return {k: (round(w, 2), round(h, 2)) for k, (w, h) in sizes.items()}
