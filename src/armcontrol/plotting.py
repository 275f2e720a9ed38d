"""Figures of a run: functions of a :class:`SimulationResult` that return a Matplotlib figure.

Every figure is a plain :class:`matplotlib.figure.Figure` (no pyplot state): save it with
``fig.savefig(path)``; in a Jupyter notebook it shows inline when it is a cell's last
expression. Titles name the controller, robot and scenario of the run
(:attr:`SimulationResult.title`) and every axis label carries its unit.
:meth:`SimulationResult.plot` draws the same figures.

Several runs compared in one figure each get a colour, a dash pattern and a marker of their
own (:func:`line_style`), so that a line stays visible where it lies on another one, in
greyscale and for a reader with a colour-vision deficiency; the reference is drawn thin and
behind them, and the legend sits outside the axes, below them.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from typing import Any

import numpy as np
from matplotlib.axes import Axes
from matplotlib.figure import Figure
from matplotlib.lines import Line2D

from ._validation import is_real
from .errors import InvalidParameterError, InvalidTypeError
from .simulation.result import NAMED_SIGNALS, SimulationResult

__all__ = [
    "RUN_COLORS",
    "RUN_DASHES",
    "RUN_MARKERS",
    "TITLE_SIZE",
    "figure_size",
    "line_style",
    "plot_error",
    "plot_overview",
    "plot_signals",
    "plot_torque",
    "plot_tracking",
    "show_inline_in_notebooks",
]

#: Colours of compared runs: the Okabe–Ito palette, told apart with the common colour-vision
#: deficiencies; yellow last (it is faint on white).
RUN_COLORS = (
    "#0072B2",  # blue
    "#D55E00",  # vermillion
    "#009E73",  # bluish green
    "#CC79A7",  # reddish purple
    "#E69F00",  # orange
    "#56B4E9",  # sky blue
    "#000000",  # black
    "#F0E442",  # yellow
)
#: Dash patterns paired with :data:`RUN_COLORS` (Matplotlib linestyles).
RUN_DASHES: tuple[Any, ...] = (
    "solid",
    (0, (5.0, 2.0)),
    (0, (1.0, 1.3)),
    (0, (6.0, 1.5, 1.0, 1.5)),
    (0, (3.0, 1.0, 1.0, 1.0, 1.0, 1.0)),
    (0, (9.0, 2.5)),
    (0, (2.0, 2.5)),
    (0, (8.0, 1.5, 2.0, 1.5)),
)
#: Markers paired with :data:`RUN_COLORS`, a few per line (at staggered instants per run).
RUN_MARKERS = ("o", "s", "^", "D", "v", "P", "X", "*")

#: Font size of a figure's title (two lines of words fit the width of a figure).
TITLE_SIZE = 10.5
#: The reference q_d(t): thin, grey and behind the runs (they are drawn on it).
_REFERENCE: dict[str, Any] = {"color": "0.45", "lw": 0.9, "zorder": 1}
#: Markers per line in a time plot.
_MARKS = 8
#: Width of a figure with one column of panels, and of a two-column comparison (in).
_WIDTH, _WIDE = 8.0, 10.0
#: Height of one joint's row of panels, and what the title and the legend below add (in).
_ROW, _ROW_COMPARED, _FRAME = 2.2, 2.0, 0.6
_LEGEND = 0.5

#: A column of a per-joint grid: (heading, y label with ``{j}`` for the joint, draw(ax, j)).
_Column = tuple[str, str, Callable[[Axes, int], object]]
#: The results a comparison takes: one run, or several by label.
Results = Mapping[str, SimulationResult] | SimulationResult


def line_style(index: int) -> dict[str, Any]:
    """The colour, dash pattern and marker of the ``index``-th run of a comparison.

    Colour ``index mod 8`` of :data:`RUN_COLORS` with dash pattern ``(index + index // 8) mod
    8`` of :data:`RUN_DASHES`: the (colour, dash) pairs of indices 0–63 are all different, and
    those of 0–7 differ in both.

    Parameters
    ----------
    index : int, >= 0
        Position of the run (e.g. of its controller in the experiment file).

    Returns
    -------
    dict
        Matplotlib keyword arguments ``color``, ``linestyle`` and ``marker``.
    """
    if not is_real(index) or int(index) != index:
        raise InvalidTypeError(f"index must be an integer, got {index!r}")
    i = int(index)
    if i < 0:
        raise InvalidParameterError(f"index must be >= 0, got {index!r}")
    k = len(RUN_COLORS)
    return {
        "color": RUN_COLORS[i % k],
        "linestyle": RUN_DASHES[(i + i // k) % k],
        "marker": RUN_MARKERS[(i + i // k) % k],
    }


def figure_size(kind: str, n_joints: int, n_runs: int = 1) -> tuple[float, float]:
    """Size (width, height) in inches of a figure of this module, without drawing it.

    Parameters
    ----------
    kind : {"tracking", "error", "torque"}
        The figure (:func:`plot_tracking`, :func:`plot_error`, :func:`plot_torque`).
    n_joints : int, >= 1
        Joints of the runs (one row of panels each).
    n_runs : int, >= 1
        Runs compared (several: tracking gets an error column, torque a column per run).

    Returns
    -------
    (float, float)
    """
    for name, value in (("n_joints", n_joints), ("n_runs", n_runs)):
        if not is_real(value) or int(value) != value or value < 1:
            raise InvalidParameterError(f"{name} must be an integer >= 1, got {value!r}")
    if kind not in ("tracking", "error", "torque"):
        raise InvalidParameterError(
            f"kind must be one of ['tracking', 'error', 'torque'], got {kind!r}"
        )
    n, several = int(n_joints), n_runs > 1
    legend = _LEGEND if several else 0.0  # one run: the legend fits in the frame
    if kind == "tracking" and several:
        w, h = _WIDE, _ROW_COMPARED * n + _FRAME + legend + 0.3
    elif kind == "torque" and several:
        w, h = max(_WIDTH, 2.6 * n_runs + 0.8), _ROW_COMPARED * n + _FRAME + legend + 0.3
    else:
        w, h = _WIDTH, _ROW * n + _FRAME + legend
    # in hundredths of an inch (no float noise in the size: 7.4, not 7.3999999999999995)
    return round(w, 2), round(h, 2)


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


# -- the runs and their styles -------------------------------------------------------------------
def _runs(results: Results) -> dict[str, SimulationResult]:
    """``results`` as {label: result} ("" for one unlabelled run), checked."""
    if isinstance(results, SimulationResult):
        return {"": results}
    if not isinstance(results, Mapping):
        raise InvalidTypeError(
            "results must be a SimulationResult or a mapping of labels to them, "
            f"got {type(results).__name__}"
        )
    runs = dict(results)
    if not runs:
        raise InvalidParameterError("results is empty: give at least one SimulationResult")
    for label, r in runs.items():
        if not isinstance(r, SimulationResult):
            raise InvalidTypeError(
                f"results[{label!r}] must be a SimulationResult, got {type(r).__name__}"
            )
    joints = {r.n_joints for r in runs.values()}
    if len(joints) > 1:
        raise InvalidParameterError(
            f"results must have the same number of joints, got {sorted(joints)}"
        )
    return runs


def _styles(
    runs: Mapping[str, SimulationResult], styles: Mapping[str, int] | None
) -> dict[str, dict[str, Any]]:
    """The :func:`line_style` of each run: by ``styles[label]``, else by its position."""
    if styles is None:
        return {label: line_style(i) for i, label in enumerate(runs)}
    missing = [label for label in runs if label not in styles]
    if missing:
        raise InvalidParameterError(
            f"styles has no index for {missing}; it maps each label of results to an index "
            "of line_style"
        )
    return {label: line_style(styles[label]) for label in runs}


def _compared(
    results: Results, styles: Mapping[str, int] | None
) -> tuple[dict[str, SimulationResult], int, int, dict[str, dict[str, Any]]]:
    """The runs by label, their joint count n, their number k and each label's line style."""
    runs = _runs(results)
    return runs, next(iter(runs.values())).n_joints, len(runs), _styles(runs, styles)


def _title(results: Results, what: str) -> str:
    """``what`` and the controller(s), robot and scenario of the runs (those they share)."""
    if isinstance(results, SimulationResult):
        return f"{what}: {results.title}"
    runs = _runs(results)
    text = f"{what}: {', '.join(label for label in runs if label)}"
    robots = {r.info.get("robot") for r in runs.values()}
    if len(robots) == 1 and None not in robots:
        text += f" on {robots.pop()}"
    scenarios = {r.scenario for r in runs.values()}
    if len(scenarios) == 1 and "" not in scenarios:
        text += f"; {scenarios.pop()}"
    return text


def _line(
    ax: Axes,
    x: np.ndarray,
    y: np.ndarray,
    style: Mapping[str, Any],
    position: tuple[int, int],
    label: str,
    *,
    step: bool = False,
    marks: bool = True,
    lw: float = 1.1,
) -> Line2D:
    """One run's line in its style; ``position`` = (i, of k): its markers (a few per line) are
    staggered by i so that two runs never mark the same instant."""
    kw: dict[str, Any] = {
        "color": style["color"],
        "linestyle": style["linestyle"],
        "lw": lw,
        "label": label,
        "zorder": 2,
    }
    if step:
        kw["drawstyle"] = "steps-post"  # zero-order hold
    if marks and len(x) > 1:
        i, k = position
        every = max(1, len(x) // _MARKS)
        kw.update(
            marker=style["marker"],
            markevery=(int(every * (i + 0.5) / max(k, 1)), every),
            markersize=4.5,
            markeredgecolor="white",
            markeredgewidth=0.5,
        )
    (line,) = ax.plot(x, y, **kw)
    return line


def _legend(fig: Figure, axes: Sequence[Axes], extra: Sequence[Line2D] = ()) -> None:
    """One legend for the figure, outside the axes below them (it covers no data)."""
    handles: dict[str, Any] = {}
    for ax in axes:
        for h, label in zip(*ax.get_legend_handles_labels(), strict=True):
            handles.setdefault(label, h)
    for h in extra:
        handles.setdefault(str(h.get_label()), h)
    if handles:
        fig.legend(
            list(handles.values()),
            list(handles),
            loc="outside lower center",
            ncols=min(len(handles), 6),
            fontsize=8,
            frameon=False,
        )


def _zero(ax: Axes) -> None:
    ax.axhline(0.0, color="0.6", lw=0.7, zorder=1)


# -- the figures ----------------------------------------------------------------------------------
def _joint_axes(n: int, title: str, size: tuple[float, float]) -> tuple[Figure, list[Axes]]:
    fig = Figure(figsize=size, layout="constrained")
    axes = list(np.atleast_1d(fig.subplots(n, 1, sharex=True)))
    fig.suptitle(title, fontsize=TITLE_SIZE)
    axes[-1].set_xlabel("t [s]")
    for ax in axes:
        ax.grid(alpha=0.3)
    return fig, axes


def plot_tracking(
    results: Results,
    title: str | None = None,
    *,
    error: bool | None = None,
    styles: Mapping[str, int] | None = None,
) -> Figure:
    """q_j(t) of one or several runs against the reference q_d,j(t), one row per joint (rad).

    Runs that track well lie on the reference and on each other; a second column shows where
    they differ, the tracking error e_j = q_d,j − q_j.

    Parameters
    ----------
    results : SimulationResult or mapping of str to SimulationResult
        One run, or several by label (the legend's text).
    title : str, optional
        Default: "Joint tracking" and the controller(s), robot and scenario of the runs.
    error : bool, optional
        Draw the error column; default: when several runs are compared.
    styles : mapping of str to int, optional
        The :func:`line_style` index of each label (e.g. the controller's position in an
        experiment, so that it looks the same in every figure); default: the runs' order.
    """
    runs, n, k, st = _compared(results, styles)
    first = next(iter(runs.values()))
    with_error = k > 1 if error is None else bool(error)
    title = title or _title(results, "Joint tracking")
    if not with_error:
        fig, axes = _joint_axes(n, title, figure_size("tracking", n, k))
        for j, ax in enumerate(axes):
            ax.plot(first.t, first.q_ref[:, j], label="reference q_d", **_REFERENCE)
            for i, (label, r) in enumerate(runs.items()):
                _line(ax, r.t, r.q[:, j], st[label], (i, k), label or "q", marks=k > 1)
            ax.set_ylabel(f"q{j + 1} [rad]")
        _legend(fig, axes[:1])
        return fig
    fig = Figure(figsize=figure_size("tracking", n, max(k, 2)), layout="constrained")
    # the error column wider: it is where the runs differ
    grid = np.asarray(fig.subplots(n, 2, sharex=True, width_ratios=[1.0, 1.4])).reshape(n, 2)
    for j in range(n):
        ax_q, ax_e = grid[j]
        ax_q.plot(first.t, first.q_ref[:, j], label="reference q_d", **_REFERENCE)
        _zero(ax_e)
        for i, (label, r) in enumerate(runs.items()):
            _line(ax_q, r.t, r.q[:, j], st[label], (i, k), label or "q", marks=k > 1)
            _line(ax_e, r.t, r.error[:, j], st[label], (i, k), label or "e", marks=k > 1)
        ax_q.set_ylabel(f"q{j + 1} [rad]")
        ax_e.set_ylabel(f"e{j + 1} [rad]")
        for ax in (ax_q, ax_e):
            ax.grid(alpha=0.3)
    grid[0, 0].set_title("joint angle q_j and the reference q_d,j (grey)", fontsize=10)
    grid[0, 1].set_title("tracking error e_j = q_d,j − q_j", fontsize=10)
    for ax in grid[-1]:
        ax.set_xlabel("t [s]")
    fig.suptitle(title, fontsize=TITLE_SIZE)
    _legend(fig, grid[0])
    return fig


def plot_error(
    results: Results,
    title: str | None = None,
    *,
    styles: Mapping[str, int] | None = None,
) -> Figure:
    """e_j(t) = q_d,j − q_j of one or several runs, one panel per joint (rad).

    Parameters
    ----------
    results : SimulationResult or mapping of str to SimulationResult
        One run, or several by label (the legend's text).
    title : str, optional
        Default: "Tracking error" and the controller(s), robot and scenario of the runs.
    styles : mapping of str to int, optional
        The :func:`line_style` index of each label; default: the runs' order.
    """
    runs, n, k, st = _compared(results, styles)
    fig, axes = _joint_axes(
        n, title or _title(results, "Tracking error"), figure_size("error", n, k)
    )
    for j, ax in enumerate(axes):
        _zero(ax)
        for i, (label, r) in enumerate(runs.items()):
            _line(ax, r.t, r.error[:, j], st[label], (i, k), label, marks=k > 1)
        ax.set_ylabel(f"e{j + 1} [rad]")
    if k > 1:
        _legend(fig, axes[:1])
    return fig


def plot_torque(
    results: Results,
    title: str | None = None,
    *,
    separate: bool | None = None,
    styles: Mapping[str, int] | None = None,
) -> Figure:
    """Held torque τ_j(t) (step plot, zero-order hold), one row of panels per joint (N·m).

    Compared runs need about the same torque to track, so their lines would lie on each other:
    each run then gets a column of its own (same y axis per joint), with the others thin and
    grey behind it.

    Parameters
    ----------
    results : SimulationResult or mapping of str to SimulationResult
        One run, or several by label (the column headings and the legend).
    title : str, optional
        Default: "Joint torque" and the controller(s), robot and scenario of the runs.
    separate : bool, optional
        A column per run; default: when several runs are compared (else they share a panel).
    styles : mapping of str to int, optional
        The :func:`line_style` index of each label; default: the runs' order.
    """
    runs, n, k, st = _compared(results, styles)
    title = title or _title(results, "Joint torque")
    if not (k > 1 if separate is None else separate):
        fig, axes = _joint_axes(n, title, figure_size("torque", n, 1))
        for j, ax in enumerate(axes):
            for i, (label, r) in enumerate(runs.items()):
                _line(
                    ax,
                    r.t_control,
                    r.tau[:, j],
                    st[label],
                    (i, k),
                    label,
                    step=True,
                    marks=k > 1,
                    lw=0.8,
                )
            ax.set_ylabel(f"τ{j + 1} [N·m]")
        if k > 1:
            _legend(fig, axes[:1])
        return fig
    fig = Figure(figsize=figure_size("torque", n, max(k, 2)), layout="constrained")
    grid = np.asarray(fig.subplots(n, k, sharex=True, sharey="row", squeeze=False))
    for c, (label, r) in enumerate(runs.items()):
        for j in range(n):
            ax = grid[j, c]
            for other, o in runs.items():
                if other != label:
                    ax.plot(
                        o.t_control,
                        o.tau[:, j],
                        drawstyle="steps-post",
                        color="0.8",
                        lw=0.6,
                        zorder=1,
                        label="_others",
                    )
            _line(
                ax,
                r.t_control,
                r.tau[:, j],
                st[label],
                (c, k),
                label,
                step=True,
                marks=False,
                lw=0.9,
            )
            ax.grid(alpha=0.3)
            if c == 0:
                ax.set_ylabel(f"τ{j + 1} [N·m]")
        grid[0, c].set_title(label or "run", color=st[label]["color"], fontsize=10)
        grid[-1, c].set_xlabel("t [s]")
    fig.suptitle(title, fontsize=TITLE_SIZE)
    others = Line2D([], [], color="0.8", lw=1.5, label="grey: the others")
    _legend(fig, grid[0], [others])
    return fig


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
    fig.suptitle(title, fontsize=TITLE_SIZE)
    return fig


def _logged(result: SimulationResult, names: Sequence[str] | None) -> list[str]:
    # "error" (IDC's log) is e, drawn from the states already
    return [k for k in result.signals if k != "error"] if names is None else list(names)


def plot_signals(
    result: SimulationResult, names: Sequence[str] | None = None, title: str | None = None
) -> Figure:
    """Signals logged by the controller (e.g. S(t), θ(t), V(t)), with their units.

    A per-joint signal is a column with one panel per joint (θ: joint j's M consequents in
    its panel); a signal that is not per joint (V) is a panel in a last row.

    Parameters
    ----------
    result : SimulationResult
        One run with its logged signals.
    names : sequence of str, optional
        The signals to draw; default every logged signal but IDC's ``error`` (the tracking
        error).
    title : str, optional
        Default: "Controller signals" and the run's controller, robot and scenario.
    """
    names = _logged(result, names)
    columns, others = _signal_columns(result, names)
    return _grid(result, columns, others, title or _title(result, "Controller signals"))


def plot_overview(result: SimulationResult, title: str | None = None) -> Figure:
    """Tracking, error, torque and the logged signals of one run in one figure.

    One row per joint with the columns q_j and q_d,j (rad), e_j (rad), τ_j (N·m) and each
    per-joint signal (S_j, θ_j, ...); signals that are not per joint (V) in a last row.

    Parameters
    ----------
    result : SimulationResult
        One run.
    title : str, optional
        Default: the run's controller, robot and scenario.
    """
    columns: list[_Column] = [
        ("q (blue), q_d (grey)", "q{j} [rad]", lambda ax, j: _tracking(ax, result, j)),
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
    ax.plot(result.t, result.q_ref[:, j], **_REFERENCE)
    ax.plot(result.t, result.q[:, j], color=RUN_COLORS[0], lw=1.0)
