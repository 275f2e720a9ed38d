"""The command line's discoverability: list, describe, --help, --version and name suggestions.

Every command runs in-process through ``main([...])`` with its output captured.
"""

from __future__ import annotations

import inspect
import re
import tomllib
from pathlib import Path

import numpy as np
import pytest

from armcontrol import cli
from armcontrol.controllers import CONTROLLERS, make_controller
from armcontrol.errors import InvalidParameterError, UnknownParameterError
from armcontrol.models import ROBOTS, load_robot, two_link_arm
from armcontrol.references import REFERENCES, make_reference
from armcontrol.simulation import PLANT_ENGINES, SimulationResult, make_plant

REGISTRIES = {
    "robots": ROBOTS,
    "controllers": CONTROLLERS,
    "references": REFERENCES,
    "plants": PLANT_ENGINES,
}


def run(argv: list[str], capsys: pytest.CaptureFixture[str]) -> tuple[int, str, str]:
    """``main(argv)``: (exit code, stdout, stderr); argparse's exits count as exit codes."""
    try:
        code = cli.main(argv)
    except SystemExit as exc:
        code = int(exc.code or 0)
    out, err = capsys.readouterr()
    return code, out, err


def listed(text: str) -> list[str]:
    """The names a ``list`` block shows (first word of each indented row)."""
    return re.findall(r"^  (\S+)  ", text, flags=re.MULTILINE)


# -- list -------------------------------------------------------------------------------------
def test_list_shows_every_registered_name(capsys: pytest.CaptureFixture[str]) -> None:
    code, out, _ = run(["list"], capsys)
    assert code == 0
    expected = [name for registry in REGISTRIES.values() for name in registry]
    assert listed(out) == expected
    # the robots' joint counts are the models'
    for name in ROBOTS:
        row = re.search(rf"^  {re.escape(name)}\s+(\d+) joints", out, flags=re.MULTILINE)
        assert row is not None and int(row[1]) == load_robot(name).n_joints


@pytest.mark.parametrize("kind", sorted(REGISTRIES))
def test_list_one_kind(kind: str, capsys: pytest.CaptureFixture[str]) -> None:
    code, out, _ = run(["list", kind], capsys)
    assert code == 0 and listed(out) == list(REGISTRIES[kind])


# -- describe ---------------------------------------------------------------------------------
def described(text: str) -> dict[str, tuple[str, str, list[str]]]:
    """Parameter name -> (default, unit, the lines below it) from ``describe``'s output."""
    out: dict[str, tuple[str, str, list[str]]] = {}
    blocks = re.split(r"^  (?=\w+ = )", text, flags=re.MULTILINE)[1:]
    for block in blocks:
        head, *body = block.strip("\n").splitlines()
        match = re.fullmatch(r"(\w+) = (.*?)(?:  \[(.+)\])?", head)
        assert match is not None, head
        out[match[1]] = (match[2], match[3] or "", [line.strip() for line in body if line.strip()])
    return out


@pytest.mark.parametrize("name", sorted(CONTROLLERS))
def test_describe_shows_every_constructor_parameter(
    name: str, capsys: pytest.CaptureFixture[str]
) -> None:
    """Read against the constructor's signature, so a new parameter cannot escape it."""
    code, out, _ = run(["describe", name], capsys)
    assert code == 0
    shown = described(out)
    signature = inspect.signature(CONTROLLERS[name].__init__).parameters
    expected = [p for p in signature if p not in ("self", "model")]
    assert list(shown) == expected
    for param, (default, unit, body) in shown.items():
        assert default == repr(signature[param].default), param
        assert len(body) >= 2 and body[0] != "(not documented)", param  # type, meaning
        type_line = body[0]
        if type_line.startswith("float") or isinstance(signature[param].default, float):
            assert unit, f"{name}.{param} is a float but its docstring gives no unit"


def test_describe_forwarded_options_come_from_the_estimator(
    capsys: pytest.CaptureFixture[str],
) -> None:
    _, out, _ = run(["describe", "fidlc"], capsys)
    shown = described(out)
    assert shown["q_range"][1] == "rad" and shown["dq_range"][1] == "rad/s"
    assert "Passed to" not in out


def test_describe_an_unknown_controller_suggests_the_closest(
    capsys: pytest.CaptureFixture[str],
) -> None:
    code, _, err = run(["describe", "aidcl"], capsys)
    assert code == 2 and "did you mean 'aidlc'" in err
    assert all(name in err for name in CONTROLLERS)


# -- --help and --version ---------------------------------------------------------------------
@pytest.mark.parametrize("command", ["simulate", "reproduce", "list", "describe"])
def test_help_shows_every_default(command: str, capsys: pytest.CaptureFixture[str]) -> None:
    code, out, _ = run([command, "--help"], capsys)
    assert code == 0
    text = " ".join(out.split())
    sub = next(a for a in cli._parser()._actions if a.dest == "command").choices[command]  # type: ignore[attr-defined]
    for action in sub._actions:
        default = action.default
        if default is None or default is False or default == [] or action.dest == "help":
            continue
        if "default" in (action.help or ""):
            continue  # the help says it in words
        assert f"(default: {default})" in text, action.dest


def test_simulate_help_names_the_registered_choices(capsys: pytest.CaptureFixture[str]) -> None:
    _, out, _ = run(["simulate", "--help"], capsys)
    text = " ".join(out.split())
    for registry in (ROBOTS, CONTROLLERS, REFERENCES):
        assert all(name in text for name in registry)
    assert "(default: puma560-3dof)" in text and "(default: 0.001)" in text


def test_version_is_the_package_version(capsys: pytest.CaptureFixture[str]) -> None:
    pyproject = Path(__file__).parents[1] / "pyproject.toml"
    version = tomllib.loads(pyproject.read_text())["project"]["version"]
    code, out, _ = run(["--version"], capsys)
    assert code == 0 and out.strip() == f"armcontrol {version}"


def test_the_console_script_runs_main_then_freezes_the_heap(
    monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    import gc

    pyproject = Path(__file__).parents[1] / "pyproject.toml"
    scripts = tomllib.loads(pyproject.read_text())["project"]["scripts"]
    assert scripts == {"armcontrol": "armcontrol.cli:console_main"}
    monkeypatch.setattr("sys.argv", ["armcontrol", "list", "robots"])
    gc.unfreeze()
    try:
        assert cli.console_main() == 0
        assert gc.get_freeze_count() > 0  # the exit then skips the collector's passes
    finally:
        gc.unfreeze()  # this process goes on
    assert "puma560-3dof" in capsys.readouterr().out
    # argparse's exit for a wrong name passes through, the heap frozen all the same
    monkeypatch.setattr("sys.argv", ["armcontrol", "describe", "no-such-controller"])
    try:
        with pytest.raises(SystemExit, match="2"):
            cli.console_main()
        assert gc.get_freeze_count() > 0
    finally:
        gc.unfreeze()


# -- wrong names ------------------------------------------------------------------------------
@pytest.mark.parametrize(
    ("argv", "closest"),
    [
        (["--robot", "puma560-3dfo"], "puma560-3dof"),
        (["--controller", "aidcl"], "aidlc"),
        (["--reference", "quintik"], "quintic"),
        (["--plant", "mujuco"], "mujoco"),
        (["-p", "kpp=3"], "kp"),
        (["--controller", "smc", "-p", "boundary=0.1"], "boundary_layer"),
    ],
)
def test_a_wrong_name_lists_the_valid_ones_and_suggests_one(
    argv: list[str], closest: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "run"
    code, _, err = run(["simulate", "--no-progress", "--out", str(out), *argv], capsys)
    assert code == 2
    assert f"did you mean '{closest}'" in err
    assert "valid: " in err
    assert not out.exists()  # refused before any work


def test_unknown_parameter_lists_every_parameter(capsys: pytest.CaptureFixture[str]) -> None:
    code, _, err = run(["simulate", "--controller", "aidlc", "-p", "foo=1"], capsys)
    assert code == 2 and "foo" in err and "describe aidlc" in err
    signature = inspect.signature(CONTROLLERS["aidlc"].__init__).parameters
    assert all(p in err for p in signature if p not in ("self", "model"))


@pytest.mark.parametrize("name", sorted(CONTROLLERS))
def test_python_api_unknown_keyword_names_the_valid_ones(name: str) -> None:
    model = two_link_arm()
    valid = [p for p in inspect.signature(CONTROLLERS[name].__init__).parameters][2:]
    misspelt = valid[0] + "x"
    for build in (CONTROLLERS[name], lambda m, **kw: make_controller(name, m, **kw)):
        with pytest.raises(UnknownParameterError, match=f"did you mean '{valid[0]}'") as info:
            build(model, **{misspelt: 1.0})
        assert isinstance(info.value, TypeError)
        assert all(p in str(info.value) for p in valid)


def test_python_api_wrong_names_suggest_the_closest() -> None:
    with pytest.raises(InvalidParameterError, match="did you mean 'two-link'"):
        load_robot("two_link")
    with pytest.raises(InvalidParameterError, match="did you mean 'smc'"):
        make_controller("smcc", two_link_arm())
    with pytest.raises(InvalidParameterError, match="did you mean 'sinusoid'"):
        make_reference("sinusiod", [0.0], [1.0])
    with pytest.raises(InvalidParameterError, match="did you mean 'builtin'"):
        make_plant(two_link_arm(), engine="built-in")


# -- a run's figures know what it was ---------------------------------------------------------
def test_simulate_writes_a_result_that_loads_back(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "run"
    argv = ["simulate", "--robot", "two-link", "--controller", "smc", "--duration", "0.05"]
    code, _, err = run([*argv, "--mass-scale", "1.2", "--out", str(out), "--no-progress"], capsys)
    assert code == 0, err
    result = SimulationResult.from_npz(out / "run.npz")
    assert result.completed and result.tau.shape == (50, 2)
    assert np.all(np.isfinite(result.sliding_surface))
    assert cli._scenario(cli._parser().parse_args([*argv, "--mass-scale", "1.2"])) == (
        "ramp over 2 s; plant: masses ×1.2"
    )
