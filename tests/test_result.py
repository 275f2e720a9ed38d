"""SimulationResult: the NPZ round trip, named signals, the pandas table and the figures."""

from __future__ import annotations

import dataclasses
import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import armcontrol as ac
from armcontrol.controllers import make_controller
from armcontrol.controllers.base import StaticController
from armcontrol.errors import (
    DependencyNotInstalled,
    InvalidParameterError,
    ResultFileError,
    SignalNotLoggedError,
)
from armcontrol.simulation import Plant, SimulationResult, simulate

ARRAYS = ("t", "q", "dq", "q_ref", "dq_ref", "ddq_ref", "tau", "disturbance", "controller_time")


@pytest.fixture(scope="module")
def model() -> ac.models.Manipulator:
    return ac.models.two_link_arm()


@pytest.fixture(scope="module")
def reference() -> ac.references.Reference:
    return ac.references.Ramp([0.0, 0.0], [0.5, -0.3], duration=0.15)


@pytest.fixture(scope="module")
def aidlc(model, reference) -> SimulationResult:  # type: ignore[no-untyped-def]
    ctrl = make_controller("aidlc", model, lam=[8.0, 12.0], adaptation_rate=[40.0, 60.0])
    noise = ac.disturbances.BandLimitedNoise.relative_to_nominal(model, reference, 0.2, level=0.2)
    return simulate(Plant(model), ctrl, reference, duration=0.2, disturbance=noise, seed=3)


@pytest.fixture(scope="module")
def idc(model, reference) -> SimulationResult:  # type: ignore[no-untyped-def]
    return simulate(Plant(model), make_controller("idc", model), reference, duration=0.1)


def assert_same(a: SimulationResult, b: SimulationResult) -> None:
    for name in ARRAYS:
        x, y = getattr(a, name), getattr(b, name)
        assert x.dtype == y.dtype and x.shape == y.shape, name
        assert np.array_equal(x, y), name
    assert a.signals.keys() == b.signals.keys()
    for key in a.signals:
        assert np.array_equal(a.signals[key], b.signals[key]), key
    assert a.sample_time == b.sample_time and a.completed == b.completed


# -- the file -----------------------------------------------------------------------------------
@pytest.mark.parametrize("which", ["aidlc", "idc"])
def test_npz_round_trip_is_exact(which: str, request, tmp_path: Path) -> None:  # type: ignore[no-untyped-def]
    result = request.getfixturevalue(which)
    path = tmp_path / "run.npz"
    result.to_npz(str(path))
    back = SimulationResult.from_npz(path)
    assert_same(result, back)
    # info as JSON (arrays as lists): the same plain data, so titles and units survive
    assert back.info == json.loads(json.dumps(result.info, default=lambda x: x.tolist()))
    assert back.info["controller"] == which and back.info["signal_units"]
    assert back.controller_state.keys() == result.controller_state.keys()
    for key, value in result.controller_state.items():
        assert np.array_equal(back.controller_state[key], value), key
    assert back.plot().axes[0].get_title() == result.plot().axes[0].get_title()
    # a run that stopped early keeps its flag
    stopped = dataclasses.replace(result, completed=False, sample_time=0.5e-3)
    stopped.to_npz(str(path))
    assert_same(stopped, SimulationResult.from_npz(str(path)))


def test_a_file_that_is_not_a_result_gets_a_named_error(aidlc, tmp_path: Path) -> None:  # type: ignore[no-untyped-def]
    text = tmp_path / "notes.npz"
    text.write_text("not an archive")
    with pytest.raises(ResultFileError, match=r"notes\.npz"):
        SimulationResult.from_npz(text)
    single = tmp_path / "q.npy"
    np.save(single, aidlc.q)
    with pytest.raises(ResultFileError, match=r"single \.npy"):
        SimulationResult.from_npz(single)
    other = tmp_path / "other.npz"
    np.savez(other, t=aidlc.t, weights=np.ones(3))
    with pytest.raises(ResultFileError, match=r"other\.npz.*missing.*'q'"):
        SimulationResult.from_npz(other)
    arrays = {name: getattr(aidlc, name) for name in ARRAYS}
    np.savez(other, sample_time=1e-3, completed=True, extra=1.0, **arrays)
    with pytest.raises(ResultFileError, match=r"unknown key.*extra"):
        SimulationResult.from_npz(other)
    np.savez(other, sample_time=1e-3, completed=True, **{**arrays, "tau": aidlc.tau[:-1]})
    with pytest.raises(ResultFileError, match="'tau'"):
        SimulationResult.from_npz(other)
    np.savez(other, sample_time=1e-3, completed=True, signal_theta=np.ones(2), **arrays)
    with pytest.raises(ResultFileError, match="signal_theta"):
        SimulationResult.from_npz(other)
    np.savez(other, sample_time=1e-3, completed=True, info="{not json", **arrays)
    with pytest.raises(ResultFileError, match="'info' is not valid JSON"):
        SimulationResult.from_npz(other)
    np.savez(other, sample_time=1e-3, completed=True, info="[1, 2]", **arrays)
    with pytest.raises(ResultFileError, match="'info' must be a JSON object"):
        SimulationResult.from_npz(other)
    # a file written before info and the state were saved loads with them empty
    np.savez(other, sample_time=1e-3, completed=True, **arrays)
    old = SimulationResult.from_npz(other)
    assert old.info == {} and old.controller_state == {}
    with pytest.raises(FileNotFoundError):
        SimulationResult.from_npz(tmp_path / "missing.npz")


# -- named signals ------------------------------------------------------------------------------
def test_named_signals_have_the_documented_shapes_and_values(aidlc, model) -> None:  # type: ignore[no-untyped-def]
    n_steps, n = aidlc.tau.shape
    theta = aidlc.adaptive_parameters
    assert theta.shape == (n_steps, n, aidlc.info["controller_parameters"]["n_sets"])
    # S = ė + Λe from the logged states (no sensor noise: the law read the true state)
    lam = np.array(aidlc.info["controller_parameters"]["lam"])
    k = slice(0, n_steps)
    s_expected = aidlc.error_rate[k] + lam * aidlc.error[k]
    np.testing.assert_allclose(aidlc.sliding_surface, s_expected, rtol=1e-12, atol=1e-12)
    # V = ½ Sᵀ M̂(q) S + Σ θ²/(2γ) (θ* = 0), with M̂ from Pinocchio
    gamma = np.array(aidlc.info["controller_parameters"]["adaptation_rate"])
    for i in (0, n_steps // 2, n_steps - 1):
        s = aidlc.sliding_surface[i]
        v = 0.5 * s @ model.mass_matrix(aidlc.q[i]) @ s + np.sum(
            theta[i] ** 2 / (2 * gamma[:, None])
        )
        assert aidlc.lyapunov[i] == pytest.approx(v, rel=1e-10)
    # units: the ones the controller declared
    for name in ("theta", "sliding_surface", "lyapunov"):
        assert aidlc.signal_unit(name) == aidlc.info["signal_units"][name]


def test_accessors_raise_when_the_signal_was_not_logged(idc, model, reference) -> None:  # type: ignore[no-untyped-def]
    for accessor in ("adaptive_parameters", "sliding_surface", "lyapunov"):
        with pytest.raises(SignalNotLoggedError, match="'idc' logged error"):
            getattr(idc, accessor)
    with pytest.raises(LookupError, match="not_logged"):
        idc.signal("not_logged")
    quiet = simulate(
        Plant(model), make_controller("aidlc", model), reference, duration=0.01, log_signals=False
    )
    with pytest.raises(SignalNotLoggedError, match="log_signals=False"):
        _ = quiet.lyapunov


def test_the_run_is_described_as_plain_data_on_both_loops(aidlc, model, reference) -> None:  # type: ignore[no-untyped-def]
    class Hold(StaticController):
        name = "hold"

        def torque(self, t, q, dq, q_d, dq_d, ddq_d):  # type: ignore[no-untyped-def]
            return self.model.gravity_torque(q)

    plant = Plant(model.perturbed(mass_scale=1.1))
    python_loop = simulate(plant, Hold(model), reference, duration=0.01)
    assert python_loop.info["robot"] == model.name
    assert python_loop.info["plant"] == plant.model.name != model.name
    assert python_loop.info["reference"] == "ramp"
    assert python_loop.title == f"HOLD on {model.name}: ramp reference, plant {plant.model.name}"
    assert aidlc.info["disturbance"] == "BandLimitedNoise"
    assert aidlc.title.startswith(f"AIDLC on {model.name}: ramp reference")
    aidlc_scenario = dataclasses.replace(aidlc, info={**aidlc.info, "scenario": "uncertain"})
    assert aidlc_scenario.title == f"AIDLC on {model.name}: uncertain"


# -- the table ----------------------------------------------------------------------------------
def test_to_pandas_wide_columns_equal_the_arrays(aidlc) -> None:  # type: ignore[no-untyped-def]
    df = aidlc.to_pandas()
    n_steps, n = aidlc.tau.shape
    assert df.index.name == "t [s]" and np.array_equal(df.index.to_numpy(), aidlc.t)
    for j in range(n):
        assert np.array_equal(df[f"q_{j + 1} [rad]"].to_numpy(), aidlc.q[:, j])
        assert np.array_equal(df[f"dq_ref_{j + 1} [rad/s]"].to_numpy(), aidlc.dq_ref[:, j])
        assert np.array_equal(df[f"ddq_ref_{j + 1} [rad/s²]"].to_numpy(), aidlc.ddq_ref[:, j])
        tau = df[f"tau_{j + 1} [N·m]"].to_numpy()
        assert np.array_equal(tau[:n_steps], aidlc.tau[:, j]) and np.isnan(tau[-1])
        assert np.array_equal(
            df[f"sliding_surface_{j + 1} [rad/s]"].to_numpy()[:n_steps], aidlc.sliding_surface[:, j]
        )
        m = aidlc.adaptive_parameters.shape[2]
        for i in range(m):
            col = df[f"theta_{j + 1}_{i + 1} [N·m]"].to_numpy()[:n_steps]
            assert np.array_equal(col, aidlc.adaptive_parameters[:, j, i])
    assert np.array_equal(df["lyapunov [J]"].to_numpy()[:n_steps], aidlc.lyapunov)
    # every component of every array is a column, each with its unit
    per_instant = sum(getattr(aidlc, k)[0].size for k in ARRAYS[1:])
    signals = sum(v[0].size for v in aidlc.signals.values())
    assert df.shape == (n_steps + 1, per_instant + signals)
    assert all(c.endswith("]") for c in df.columns)
    assert df.attrs["units"]["theta_1_1"] == "N·m" and df.attrs["info"]["controller"] == "aidlc"


def test_to_pandas_long_has_one_row_per_value(aidlc) -> None:  # type: ignore[no-untyped-def]
    long = aidlc.to_pandas("long")
    assert list(long.columns) == ["t [s]", "variable", "unit", "value"]
    total = sum(getattr(aidlc, k)[..., None].size for k in ARRAYS[1:]) + sum(
        v.size for v in aidlc.signals.values()
    )
    assert len(long) == total
    tau2 = long[long["variable"] == "tau_2"]
    assert np.array_equal(tau2["value"].to_numpy(), aidlc.tau[:, 1])
    assert np.array_equal(tau2["t [s]"].to_numpy(), aidlc.t_control)
    assert set(tau2["unit"]) == {"N·m"}
    with pytest.raises(InvalidParameterError, match="form"):
        aidlc.to_pandas("tall")


def test_to_pandas_without_pandas_says_how_to_install_it(aidlc, monkeypatch) -> None:  # type: ignore[no-untyped-def]
    monkeypatch.setitem(sys.modules, "pandas", None)  # import pandas now fails
    with pytest.raises(DependencyNotInstalled, match=r"armcontrol\[pandas\]"):
        aidlc.to_pandas()


# -- figures ------------------------------------------------------------------------------------
def test_overview_has_a_panel_per_joint_and_signal_with_units(aidlc) -> None:  # type: ignore[no-untyped-def]
    fig = aidlc.plot()
    n = aidlc.n_joints
    per_joint = [k for k in aidlc.signals if aidlc.signals[k].ndim >= 2]  # S, θ, K
    axes = fig.get_axes()
    assert len(axes) == n * (3 + len(per_joint)) + 1  # + V
    title = fig.get_suptitle()
    assert "AIDLC" in title and "two-link" in title and "ramp" in title
    labels = [ax.get_ylabel() for ax in axes]
    assert all(label.endswith("]") for label in labels), labels
    for j in range(n):
        assert f"q{j + 1} [rad]" in labels and f"τ{j + 1} [N·m]" in labels
    # θ grouped by joint: panel j holds joint j's M consequents
    theta_axes = [ax for ax in axes if ax.get_ylabel().startswith("θ")]
    assert [ax.get_ylabel() for ax in theta_axes] == [f"θ{j + 1} [N·m]" for j in range(n)]
    for j, ax in enumerate(theta_axes):
        lines = ax.get_lines()
        assert len(lines) == aidlc.adaptive_parameters.shape[2]
        for i, line in enumerate(lines):
            assert np.array_equal(line.get_ydata(), aidlc.adaptive_parameters[:, j, i])
    assert axes[-1].get_ylabel() == "V [J]"
    assert np.array_equal(axes[-1].get_lines()[0].get_ydata(), aidlc.lyapunov)


def test_each_plot_kind_is_titled_and_labelled(aidlc, idc) -> None:  # type: ignore[no-untyped-def]
    n = idc.n_joints
    assert len(idc.plot().get_axes()) == 3 * n  # IDC's "error" log is the e column already
    for kind, label in (("tracking", "q"), ("error", "e"), ("torque", "τ")):
        fig = aidlc.plot(kind)
        assert fig.get_suptitle().endswith(aidlc.title)
        assert [ax.get_ylabel()[0] for ax in fig.get_axes()] == [label] * n
        assert all(ax.get_ylabel().endswith("]") for ax in fig.get_axes())
    signals = aidlc.plot("signals")
    assert signals.get_suptitle() == f"Controller signals: {aidlc.title}"
    assert [ax.get_ylabel() for ax in signals.get_axes()][: 2 * n] == [
        f"S{j + 1} [rad/s]" for j in range(n)
    ] + [f"θ{j + 1} [N·m]" for j in range(n)]
    with pytest.raises(InvalidParameterError, match="kind"):
        aidlc.plot("bode")


def test_plotting_is_reachable_but_not_imported_with_the_package() -> None:
    code = (
        "import sys, armcontrol\n"
        "assert 'matplotlib' not in sys.modules, 'imported with the package'\n"
        "assert 'plotting' in dir(armcontrol)\n"
        "assert armcontrol.plotting.plot_overview\n"
        "assert 'matplotlib' in sys.modules\n"
    )
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert done.returncode == 0, done.stderr
