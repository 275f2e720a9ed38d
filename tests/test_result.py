"""SimulationResult: the NPZ round trip, named signals, the pandas table and the figures."""

from __future__ import annotations

import dataclasses
import json
import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pandas as pd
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
    # info is one JSON text: not a number, nor an array of texts
    for info, got in (
        (np.float64(1.0), "float64 of shape ()"),
        (np.array(["{}", "{}"]), "<U2 of shape (2,)"),
    ):
        np.savez(other, sample_time=1e-3, completed=True, info=info, **arrays)
        want = f"{other}: key 'info' must be a JSON text scalar, got {got}"
        with pytest.raises(ResultFileError, match="^" + re.escape(want) + "$"):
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
    assert long.index.equals(pd.RangeIndex(len(long)))  # one row number per value
    with pytest.raises(InvalidParameterError) as info:
        aidlc.to_pandas("tall")
    assert str(info.value) == "form must be 'wide' or 'long', got 'tall'"


def test_to_pandas_keeps_a_signal_whose_name_is_taken_apart(aidlc) -> None:  # type: ignore[no-untyped-def]
    """A logged signal named like one of the arrays (``q``) or the time (``t``) gets a
    ``signal_`` column of its own instead of overwriting the array's."""
    clash = dataclasses.replace(
        aidlc, signals={"q": aidlc.signals["sliding_surface"], "t": aidlc.signals["lyapunov"]}
    )
    wide = clash.to_pandas()
    assert np.array_equal(wide["q_1 [rad]"].to_numpy(), aidlc.q[:, 0])
    assert np.array_equal(
        wide["signal_q_2"].to_numpy()[:-1], aidlc.signals["sliding_surface"][:, 1]
    )
    assert np.array_equal(wide["signal_t"].to_numpy()[:-1], aidlc.signals["lyapunov"])


def test_to_pandas_without_pandas_says_how_to_install_it(aidlc, monkeypatch) -> None:  # type: ignore[no-untyped-def]
    monkeypatch.setitem(sys.modules, "pandas", None)  # import pandas now fails
    with pytest.raises(DependencyNotInstalled) as info:
        aidlc.to_pandas()
    assert str(info.value) == (
        "SimulationResult.to_pandas needs pandas: pip install 'armcontrol[pandas]'"
    )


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


def _corrupted(aidlc: SimulationResult, tmp_path: Path, **changes: object) -> Path:
    """``aidlc`` saved with the arrays in ``changes`` replaced (None: left out)."""
    path = tmp_path / "run.npz"
    aidlc.to_npz(str(path))
    with np.load(path) as data:
        arrays = {k: data[k] for k in data.files}
    for key, value in changes.items():
        if value is None:
            arrays.pop(key)
        else:
            arrays[key] = value
    np.savez(path, **arrays)  # type: ignore[arg-type]
    return path


@pytest.mark.parametrize(
    ("change", "message"),
    [
        (
            {"t": np.zeros((3, 1))},
            "key 't' must be a float array of shape (N + 1,), got float64 of shape (3, 1)",
        ),
        (
            {"t": np.zeros(0)},
            "key 't' must be a float array of shape (N + 1,), got float64 of shape (0,)",
        ),
        (
            {"t": np.arange(201)},
            "key 't' must be a float array of shape (N + 1,), got int64 of shape (201,)",
        ),
        (
            {"q": np.zeros(201)},
            "key 'q' must be a float array of shape (N + 1, n), got float64 of shape (201,)",
        ),
        (
            {"dq": np.zeros((201, 3))},
            "key 'dq' must be a float array of shape (201, 2), got float64 of shape (201, 3)",
        ),
        (
            {"tau": np.zeros((201, 2))},
            "key 'tau' must be a float array of shape (200, 2), got float64 of shape (201, 2)",
        ),
        (
            {"tau": np.zeros((200, 2), dtype=np.int64)},
            "key 'tau' must be a float array of shape (200, 2), got int64 of shape (200, 2)",
        ),
        (
            {"controller_time": np.zeros((200, 2))},
            "key 'controller_time' must be a float array of shape (200,), got float64 of shape (200, 2)",
        ),
        (
            {"signal_sliding_surface": np.zeros((201, 2))},
            "key 'signal_sliding_surface' must be an array with 200 rows, got float64 of shape (201, 2)",
        ),
        (
            {"signal_sliding_surface": np.float64(1.0)},
            "key 'signal_sliding_surface' must be an array with 200 rows, got float64 of shape ()",
        ),
        (
            {"sample_time": np.ones(1) * 1e-3},
            "key 'sample_time' must be a float scalar, got float64 of shape (1,)",
        ),
        (
            {"sample_time": np.int64(1)},
            "key 'sample_time' must be a float scalar, got int64 of shape ()",
        ),
        (
            {"completed": np.ones(1, dtype=bool)},
            "key 'completed' must be a boolean scalar, got bool of shape (1,)",
        ),
        (
            {"completed": np.float64(1.0)},
            "key 'completed' must be a boolean scalar, got float64 of shape ()",
        ),
    ],
)
def test_a_malformed_key_is_named_with_what_was_expected(
    aidlc, tmp_path: Path, change, message
) -> None:  # type: ignore[no-untyped-def]
    """Every key is checked for its shape and kind, and the message names the file, the key,
    the expected shape (N = 200 intervals of the 0.2 s run at 1 ms, n = 2 joints) and what the
    file holds."""
    assert aidlc.t.shape == (201,) and "sliding_surface" in aidlc.signals
    path = _corrupted(aidlc, tmp_path, **change)
    with pytest.raises(ResultFileError) as info:
        SimulationResult.from_npz(path)
    assert str(info.value) == f"{path}: {message}"


def test_a_result_of_one_instant_loads(aidlc, tmp_path: Path) -> None:  # type: ignore[no-untyped-def]
    """N = 0 intervals (t has one entry) is a valid, empty run."""
    one = dataclasses.replace(
        aidlc,
        **{n: getattr(aidlc, n)[:1] for n in ("t", "q", "dq", "q_ref", "dq_ref", "ddq_ref")},
        **{n: getattr(aidlc, n)[:0] for n in ("tau", "disturbance", "controller_time")},
        signals={k: v[:0] for k, v in aidlc.signals.items()},
    )
    one.to_npz(str(tmp_path / "one.npz"))
    assert_same(one, SimulationResult.from_npz(tmp_path / "one.npz"))


def test_to_npz_appends_the_suffix_and_writes_info_as_json(aidlc, tmp_path: Path) -> None:  # type: ignore[no-untyped-def]
    """``.npz`` is appended as numpy.savez does; NumPy values, tuples and sets in ``info``
    become JSON lists and anything else its repr."""
    odd = dataclasses.replace(
        aidlc,
        info={"a": np.arange(3), "b": np.float32(0.5), "c": (1, 2), "d": {3}, "e": Path("x")},
    )
    odd.to_npz(str(tmp_path / "run"))
    assert not (tmp_path / "run").exists()
    back = SimulationResult.from_npz(tmp_path / "run.npz")
    assert back.info == {"a": [0, 1, 2], "b": 0.5, "c": [1, 2], "d": [3], "e": repr(Path("x"))}
    odd.to_npz(str(tmp_path / "named.npz"))
    assert (tmp_path / "named.npz").exists() and not (tmp_path / "named.npz.npz").exists()


def test_a_missing_signal_names_the_controller_and_what_it_logged(aidlc) -> None:  # type: ignore[no-untyped-def]
    with pytest.raises(SignalNotLoggedError) as info:
        aidlc.signal("gain")
    assert str(info.value) == (
        "signal 'gain' was not logged: 'aidlc' logged compensation, lyapunov, sliding_surface, theta"
    )
    bare = dataclasses.replace(aidlc, signals={}, info={})
    with pytest.raises(SignalNotLoggedError) as info:
        bare.signal("theta")
    assert str(info.value) == (
        "signal 'theta' was not logged: 'the controller' logged none (was the run made with "
        "log_signals=False?)"
    )


def test_signal_units_come_from_the_controller_then_the_accessor(aidlc) -> None:  # type: ignore[no-untyped-def]
    bare = dataclasses.replace(aidlc, info={})
    assert [bare.signal_unit(k) for k in ("theta", "sliding_surface", "lyapunov", "other")] == [
        "N·m",
        "rad/s",
        "J",
        "",
    ]
    declared = dataclasses.replace(aidlc, info={"signal_units": {"theta": "V", "other": "A"}})
    assert declared.signal_unit("theta") == "V" and declared.signal_unit("other") == "A"
