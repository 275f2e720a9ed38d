"""The figures, read as Matplotlib objects (not pixels): every compared run has a line of its
own look, the reference lies thin and behind, every axis is labelled with a unit, the legends
cover no data, the V(t) figure says why V rises, and the report's figure sizes are the drawn
ones. Short runs of the two-link arm."""

from __future__ import annotations

import re
from collections.abc import Iterator

import numpy as np
import pytest
from matplotlib.axes import Axes
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.colors import to_hex
from matplotlib.figure import Figure
from matplotlib.lines import Line2D

from armcontrol import plotting
from armcontrol.controllers import make_controller
from armcontrol.disturbances import BandLimitedNoise
from armcontrol.errors import InvalidParameterError, InvalidTypeError
from armcontrol.experiments.figures import (
    SWEEP_LABELS,
    lyapunov_note,
    make_figure,
    report_figure_sizes,
    sweep_label,
)
from armcontrol.experiments.records import FigureTask
from armcontrol.models import two_link_arm
from armcontrol.references import Ramp
from armcontrol.simulation import Plant, SimulationResult, simulate

#: A unit: something in brackets or parentheses ("[rad]", "(× the model's)").
UNIT = re.compile(r"[\[(][^\])]+[\])]")

MODEL = two_link_arm()
REFERENCE = Ramp([0.0, 0.0], [0.5, -0.3], duration=0.2)
DURATION = 0.3


def _run(name: str, noise: bool = True, **params: float) -> SimulationResult:
    plant = Plant(MODEL.perturbed(mass_scale=1.2))
    dist = (
        BandLimitedNoise.relative_to_nominal(MODEL, REFERENCE, DURATION, level=0.4)
        if noise
        else None
    )
    ctrl = make_controller(name, MODEL, **params)
    return simulate(plant, ctrl, REFERENCE, duration=DURATION, disturbance=dist, seed=5)


@pytest.fixture(scope="module")
def runs() -> dict[str, SimulationResult]:
    """Four controllers on the same noisy, uncertain run (two of them nearly alike)."""
    return {
        "IDC": _run("idc", kp=400.0, kv=40.0),
        "IDC stiff": _run("idc", kp=420.0, kv=41.0),  # lies on IDC's line almost everywhere
        "SMC": _run("smc"),
        "AIDLC": _run("aidlc", adaptation_rate=200.0),
    }


@pytest.fixture(scope="module")
def aidlc_clean() -> SimulationResult:
    return _run("aidlc", noise=False, adaptation_rate=200.0)


def _draw(fig: Figure) -> FigureCanvasAgg:
    canvas = FigureCanvasAgg(fig)
    canvas.draw()
    return canvas


def _dashes(line: Line2D) -> tuple[object, ...]:
    # get_linestyle() reports every custom dash pattern as "--"; the pattern itself tells them
    # apart (Matplotlib keeps it unscaled by the line width here)
    offset, pattern = line._unscaled_dash_pattern  # type: ignore[attr-defined]
    return (float(offset), tuple(pattern) if pattern else None)


def _look(line: Line2D) -> tuple[object, ...]:
    return (to_hex(line.get_color()), line.get_linestyle(), _dashes(line))


def _lines(ax: Axes, label: str) -> list[Line2D]:
    return [ln for ln in ax.get_lines() if ln.get_label() == label]


def _data_axes(fig: Figure) -> list[Axes]:
    return [ax for ax in fig.get_axes() if ax.axison]


def _check_axis_labels(fig: Figure) -> None:
    """Every axis whose tick labels show has a label in words with a unit."""
    _draw(fig)
    for ax in _data_axes(fig):
        for axis, text in ((ax.xaxis, ax.get_xlabel()), (ax.yaxis, ax.get_ylabel())):
            shown = [t for t in axis.get_ticklabels() if t.get_visible() and t.get_text()]
            if shown:
                assert text.strip(), f"an axis of {ax.get_title()!r} has ticks but no label"
                assert UNIT.search(text), f"no unit in the axis label {text!r}"
                assert "_scale" not in text and "mass_inertia" not in text, text


# -- styles ---------------------------------------------------------------------------------------
def test_line_styles_are_distinct_pairs_and_checked() -> None:
    looks = [plotting.line_style(i) for i in range(64)]
    pairs = {(s["color"], str(s["linestyle"])) for s in looks}
    assert len(pairs) == 64
    first = looks[:8]  # a comparison of up to 8 runs differs in colour and in dash
    assert len({s["color"] for s in first}) == len({str(s["linestyle"]) for s in first}) == 8
    with pytest.raises(InvalidParameterError, match="index"):
        plotting.line_style(-1)
    with pytest.raises(InvalidTypeError, match="index"):
        plotting.line_style(1.5)  # type: ignore[arg-type]


def test_bad_results_and_styles_are_refused_with_their_names(
    runs: dict[str, SimulationResult],
) -> None:
    with pytest.raises(InvalidParameterError, match="empty"):
        plotting.plot_error({})
    with pytest.raises(InvalidTypeError, match=r"results\['x'\]"):
        plotting.plot_error({"x": 1.0})  # type: ignore[dict-item]
    with pytest.raises(InvalidParameterError, match="SMC"):
        plotting.plot_tracking(runs, styles={"IDC": 0, "IDC stiff": 1, "AIDLC": 3})


@pytest.mark.parametrize("kind", ["tracking", "error", "torque"])
def test_every_run_has_a_line_of_its_own_look_in_every_panel(
    runs: dict[str, SimulationResult], kind: str
) -> None:
    draw = {
        "tracking": plotting.plot_tracking,
        "error": plotting.plot_error,
        "torque": plotting.plot_torque,
    }[kind]
    fig = draw(runs)
    axes = _data_axes(fig)
    n = MODEL.n_joints
    # tracking: q and e per joint; error: e per joint; torque: a column per run
    assert len(axes) == {"tracking": 2 * n, "error": n, "torque": n * len(runs)}[kind]
    looks = {}
    for label, r in runs.items():
        drawn = [ln for ax in axes for ln in _lines(ax, label)]
        assert drawn, f"no line of {label}"
        assert len({_look(ln) for ln in drawn}) == 1, f"{label} changes its look"
        looks[label] = _look(drawn[0])
        if kind != "torque":  # each panel shows each run, with its own numbers
            for ax in axes:
                (ln,) = _lines(ax, label)
                y = np.asarray(ln.get_ydata())
                assert y.shape == r.t.shape
    # any two runs differ in colour and in dash pattern (not only in one of them)
    assert len({c for c, _, _ in looks.values()}) == len(runs), looks
    assert len({(ls, d) for _, ls, d in looks.values()}) == len(runs), looks
    # one legend for the figure, naming every run
    (legend,) = fig.legends
    names = [t.get_text() for t in legend.get_texts()]
    assert set(runs) <= set(names)
    assert fig.get_suptitle()  # titled (with the controllers by default)
    assert all(label in fig.get_suptitle() for label in runs)


def test_the_reference_is_thin_and_behind_and_the_error_column_shows_the_difference(
    runs: dict[str, SimulationResult],
) -> None:
    fig = plotting.plot_tracking(runs)
    axes = np.array(_data_axes(fig)).reshape(MODEL.n_joints, 2)
    for j, (ax_q, ax_e) in enumerate(axes):
        (ref,) = _lines(ax_q, "reference q_d")
        assert np.array_equal(ref.get_ydata(), runs["IDC"].q_ref[:, j])
        for label, r in runs.items():
            (q,) = _lines(ax_q, label)
            (e,) = _lines(ax_e, label)
            assert ref.get_zorder() < q.get_zorder() and ref.get_linewidth() < q.get_linewidth()
            assert np.array_equal(e.get_ydata(), r.q_ref[:, j] - r.q[:, j])
        assert ax_q.get_ylabel() == f"q{j + 1} [rad]" and ax_e.get_ylabel() == f"e{j + 1} [rad]"


def test_runs_on_each_other_are_marked_at_different_instants(
    runs: dict[str, SimulationResult],
) -> None:
    """IDC and the slightly stiffer IDC nearly coincide; their markers never share an instant,
    so each stays visible where one line covers the other."""
    r1, r2 = runs["IDC"], runs["IDC stiff"]
    assert np.max(np.abs(r1.error - r2.error)) < 0.2 * np.max(np.abs(r1.error))
    fig = plotting.plot_error(runs)
    ax = _data_axes(fig)[0]
    marked = []
    for label in runs:
        (ln,) = _lines(ax, label)
        assert ln.get_marker() not in ("None", "", None)
        start, step = ln.get_markevery()  # type: ignore[misc]
        marked.append(set(range(start, len(r1.t), step)))
    for i, a in enumerate(marked):
        for b in marked[i + 1 :]:
            assert not a & b


def test_one_run_keeps_its_single_panels(runs: dict[str, SimulationResult]) -> None:
    r = runs["AIDLC"]
    for draw in (plotting.plot_tracking, plotting.plot_error, plotting.plot_torque):
        fig = draw(r)
        assert len(fig.get_axes()) == MODEL.n_joints
        assert fig.get_suptitle().endswith(r.title)
    assert len(plotting.plot_tracking(r, error=True).get_axes()) == 2 * MODEL.n_joints


# -- axis labels -----------------------------------------------------------------------------------
def _sweep_task(parameters: list[str]) -> FigureTask:
    # points in the corners of each panel, where a legend inside the axes would sit
    sweeps = [
        {
            "name": f"sweep_{i}",
            "parameter": p,
            "plant": "nominal",
            "disturbance": False,
            "values": [0.5, 1.0, 1.5, 2.0],
            "iae": {
                "IDC": [1e-2, 1e-3, 1e-3, 1e-2],
                "SMC": [1e-3, 1e-2, 1e-2, 1e-3],
                "AIDLC": [5e-3, 5e-3, 2e-3, 2e-3],
            },
        }
        for i, p in enumerate(parameters)
    ]
    return FigureTask(
        key="sensitivity",
        path="unused.png",
        kind="sweeps",
        title="Sensitivity of total IAE: IDC, SMC, AIDLC on two-link",
        data={"sweeps": sweeps, "styles": {"IDC": 0, "SMC": 1, "AIDLC": 2}},
    )


def test_sweep_axes_are_labelled_in_words_from_the_table() -> None:
    task = _sweep_task(["mass_inertia_scale", "amplitude", "friction_scale", "new_knob"])
    fig = make_figure(task)
    axes = fig.get_axes()
    assert [ax.get_xlabel() for ax in axes[:3]] == [
        SWEEP_LABELS["mass_inertia_scale"],
        SWEEP_LABELS["amplitude"],
        SWEEP_LABELS["friction_scale"],
    ]
    assert (
        axes[3].get_xlabel()
        == sweep_label("new_knob")
        == ("new knob (value in the experiment file)")
    )
    assert axes[0].get_ylabel() == "total IAE [rad·s]"
    assert "_" not in axes[0].get_title()  # "sweep 0: nominal plant, no noise"
    _check_axis_labels(fig)


def test_every_axis_of_every_figure_has_a_unit(
    runs: dict[str, SimulationResult], aidlc_clean: SimulationResult
) -> None:
    for fig in (
        plotting.plot_tracking(runs),
        plotting.plot_error(runs),
        plotting.plot_torque(runs),
        plotting.plot_overview(runs["AIDLC"]),
        make_figure(_signals_task(runs["AIDLC"], aidlc_clean)),
        make_figure(_drift_task()),
        make_figure(_tradeoff_task()),
    ):
        _check_axis_labels(fig)


# -- legends -------------------------------------------------------------------------------------
def _display_points(ax: Axes) -> Iterator[np.ndarray]:
    for ln in ax.get_lines():
        xy = np.column_stack([ln.get_xdata(), ln.get_ydata()]).astype(float)
        xy = xy[np.all(np.isfinite(xy), axis=1)]
        if len(xy):
            yield ax.transData.transform(xy)


def test_the_sensitivity_legend_covers_no_point() -> None:
    fig = make_figure(_sweep_task(["mass_inertia_scale", "amplitude", "friction_scale"]))
    canvas = _draw(fig)
    legends = list(fig.legends) + [ax.get_legend() for ax in fig.get_axes() if ax.get_legend()]
    assert len(legends) == 1  # one legend for all panels
    box = legends[0].get_window_extent(canvas.get_renderer())
    names = [t.get_text() for t in legends[0].get_texts()]
    assert names == ["IDC", "SMC", "AIDLC"]
    for ax in fig.get_axes():
        assert not box.overlaps(ax.get_window_extent(canvas.get_renderer()))
        for pts in _display_points(ax):
            inside = (
                (pts[:, 0] >= box.x0)
                & (pts[:, 0] <= box.x1)
                & (pts[:, 1] >= box.y0)
                & (pts[:, 1] <= box.y1)
            )
            assert not inside.any()


# -- V(t) ------------------------------------------------------------------------------------------
def _signals_task(noisy: SimulationResult, clean: SimulationResult) -> FigureTask:
    return FigureTask(
        key="aidlc_theta_lyapunov",
        path="unused.png",
        kind="signals",
        title="AIDLC on two-link: adapted θ(t) and Lyapunov function V(t)",
        runs={"AIDLC, noise": noisy, "AIDLC, no noise": clean},
        data={"plant_is_model": False},
    )


def test_the_lyapunov_figure_says_why_v_rises(
    runs: dict[str, SimulationResult], aidlc_clean: SimulationResult
) -> None:
    noisy = runs["AIDLC"]
    fig = make_figure(_signals_task(noisy, aidlc_clean))
    texts = [t.get_text() for ax in fig.get_axes() for t in ax.texts]
    (note,) = [t for t in texts if t.startswith("Why V rises")]
    flat = " ".join(note.split())
    assert "V̇ ≤ −SᵀAS ≤ 0" in flat and "exact model" in flat  # when the proof's bound holds
    assert "θ* = 0" in flat and "noise" in flat and "N̂_base = model" in flat
    # V of both runs, drawn from their logs; θ of the noisy one, one line per set
    v_axes = [ax for ax in fig.get_axes() if ax.get_ylabel() == "V [J]"]
    (ax_v,) = v_axes
    for label, r in (("AIDLC, noise", noisy), ("AIDLC, no noise", aidlc_clean)):
        (ln,) = _lines(ax_v, label)
        assert np.array_equal(ln.get_ydata(), r.lyapunov)
    theta_axes = [ax for ax in fig.get_axes() if ax.get_ylabel().startswith("θ")]
    assert len(theta_axes) == MODEL.n_joints
    for j, ax in enumerate(theta_axes):
        for i, ln in enumerate(ax.get_lines()):
            assert np.array_equal(ln.get_ydata(), noisy.adaptive_parameters[:, j, i])
    # the note follows the run's settings
    quiet = lyapunov_note(aidlc_clean, plant_is_model=True)
    assert "drifts" not in quiet and "plant unlike the model" not in quiet
    given = _run("aidlc", noise=False, adaptation_rate=200.0, theta_star=1.0)
    assert "about the given θ*" in lyapunov_note(given, plant_is_model=True)


# -- the other report figures ----------------------------------------------------------------------
def _drift_task() -> FigureTask:
    t = list(np.linspace(0.0, 1.0, 21))
    return FigureTask(
        key="drift_theta",
        path="unused.png",
        kind="drift",
        title="Parameter drift of AIDLC on two-link: max |θ|(t) with each safeguard",
        data={
            "traces": {
                "plain": {"t": t, "theta_max_abs": list(np.linspace(0, 3, 21))},
                "sigma": {"t": t, "theta_max_abs": list(np.linspace(0, 1, 21))},
            },
            "labels": {"plain": "plain (no safeguard)", "sigma": "sigma (sigma = 0.1)"},
        },
    )


def _tradeoff_task() -> FigureTask:
    rng = np.random.default_rng(0)
    controllers = []
    for label in ("IDC", "AIDLC"):
        peak = list(rng.uniform(50, 500, 12))
        obj = list(rng.uniform(1e-3, 1e-1, 12))
        controllers.append(
            {
                "label": label,
                "peak_torque": peak,
                "objective": obj,
                "feasible": [p <= 230 for p in peak],
                "front": [int(np.argmin(obj))],
                "best": int(np.argmin(obj)),
            }
        )
    return FigureTask(
        key="tuning_tradeoff",
        path="unused.png",
        kind="tradeoff",
        title="Tuning of IDC, AIDLC on two-link",
        data={"controllers": controllers, "peak_limit": 230.0, "objective": "IAE"},
    )


def test_the_report_figure_sizes_are_the_drawn_ones(
    runs: dict[str, SimulationResult], aidlc_clean: SimulationResult
) -> None:
    n, k = MODEL.n_joints, len(runs)
    sizes = report_figure_sizes(n, k, 3)
    drawn = {
        "tracking": make_figure(FigureTask("f", "u.png", "tracking", "t", runs)),
        "error": make_figure(FigureTask("f", "u.png", "error", "t", runs)),
        "torque": make_figure(FigureTask("f", "u.png", "torque", "t", runs)),
        "signals": make_figure(_signals_task(runs["AIDLC"], aidlc_clean)),
        "sweeps": make_figure(_sweep_task(["amplitude", "friction_scale", "payload_mass"])),
        "tradeoff": make_figure(_tradeoff_task()),
        "drift": make_figure(_drift_task()),
    }
    assert set(drawn) == set(sizes)
    for kind, fig in drawn.items():
        assert tuple(fig.get_size_inches()) == pytest.approx(sizes[kind]), kind
