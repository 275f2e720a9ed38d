"""Package-wide API checks: documented parameters, CLI behaviour, examples."""

from __future__ import annotations

import ast
import importlib
import importlib.util
import inspect
import json
import pkgutil
import runpy
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import armcontrol as ac
from armcontrol import cli
from armcontrol.controllers import CONTROLLERS

ROOT = Path(__file__).resolve().parents[1]


def _public_callables() -> dict[str, object]:
    """Every class and function in the ``__all__`` of every public module of the package, and
    the public methods of those classes (found by walking the package, not listed by hand)."""
    found: dict[str, object] = {}
    names = ["armcontrol"] + [
        m.name
        for m in pkgutil.walk_packages(ac.__path__, "armcontrol.")
        if not any(part.startswith("_") for part in m.name.split("."))
    ]
    for name in names:
        module = importlib.import_module(name)
        for attr in getattr(module, "__all__", []):
            obj = getattr(module, attr)
            if not (inspect.isclass(obj) or inspect.isfunction(obj)):
                continue
            found.setdefault(f"{obj.__module__}.{obj.__qualname__}", obj)
            if inspect.isclass(obj):
                for mname, member in vars(obj).items():
                    f = getattr(member, "__func__", member)
                    if not mname.startswith("_") and inspect.isfunction(f):
                        found.setdefault(f"{obj.__module__}.{obj.__qualname__}.{mname}", f)
    return found


PUBLIC = _public_callables()


def test_the_walk_finds_the_registered_controllers_and_the_main_entry_points() -> None:
    names = set(PUBLIC)
    for cls in CONTROLLERS.values():
        assert f"{cls.__module__}.{cls.__qualname__}" in names
    assert "armcontrol.simulation.simulator.simulate" in names
    assert "armcontrol.simulation.batch.simulate_batch" in names


@pytest.mark.parametrize("name", sorted(PUBLIC))
def test_every_public_callable_has_a_docstring(name: str) -> None:
    obj = PUBLIC[name]
    doc = inspect.getdoc(obj) or ""
    if not doc.strip() and inspect.isfunction(obj):
        # an override documented by the method it overrides
        owner = name.rsplit(".", 2)
        cls = getattr(importlib.import_module(obj.__module__), owner[-2], None)
        for base in getattr(cls, "__mro__", ())[1:]:
            doc = inspect.getdoc(getattr(base, owner[-1], None)) or doc
    assert doc.strip(), f"{name} has no docstring"


def _documented(obj: object) -> str:
    doc = inspect.getdoc(obj) or ""
    if inspect.isclass(obj):
        doc += inspect.getdoc(obj.__init__) or ""  # type: ignore[misc]
    return doc


@pytest.mark.parametrize("name", sorted(PUBLIC))
def test_every_parameter_is_documented(name: str) -> None:
    obj = PUBLIC[name]
    target = obj.__init__ if inspect.isclass(obj) else obj  # type: ignore[misc]
    try:
        signature = inspect.signature(target)
    except (TypeError, ValueError):
        pytest.skip("no signature")
    skip = ("self", "cls", "args", "kwargs")
    params = [p for p in signature.parameters if p not in skip]
    doc = _documented(obj)
    missing = [p for p in params if p not in doc]
    assert not missing, f"{name}: parameters not in the docstring: {missing}"


@pytest.mark.parametrize("name", sorted(CONTROLLERS))
def test_unknown_keyword_is_a_type_error(name: str) -> None:
    with pytest.raises(TypeError, match="not_a_parameter"):
        CONTROLLERS[name](ac.models.two_link_arm(), not_a_parameter=1)


def test_cli_simulate_writes_figures_data_and_settings(tmp_path: Path, capsys) -> None:  # type: ignore[no-untyped-def]
    out = tmp_path / "run"
    code = cli.main(
        [
            "simulate",
            "--robot",
            "two-link",
            "--controller",
            "aidlc",
            "--duration",
            "0.3",
            "--disturbance",
            "0.4",
            "--out",
            str(out),
            "--no-progress",
            "--plot",
        ]
    )
    assert code == 0
    printed = capsys.readouterr().out
    assert "iae" in printed and "rms_error" in printed
    for name in ("tracking.png", "error.png", "torque.png", "signals.png", "run.npz"):
        assert (out / name).stat().st_size > 0, name
    # without --plot: the data only, and Matplotlib is never needed
    bare = tmp_path / "bare"
    assert cli.main(["simulate", "--duration", "0.05", "--out", str(bare), "--no-progress"]) == 0
    assert (bare / "run.npz").is_file() and not list(bare.glob("*.png"))
    settings = json.loads((out / "settings.json").read_text())
    assert settings["controller"] == "aidlc" and settings["disturbance"] == 0.4
    assert len(settings["disturbance_std"]) == 2
    metrics = json.loads((out / "metrics.json").read_text())
    assert metrics["n_joints"] == 2


@pytest.mark.parametrize(
    ("argv", "needle"),
    [
        (["--controller", "pid"], "controller"),
        (["-p", "kp=-3"], "kp"),
        (["-p", "kq=3"], "kq"),
        (["-p", "kp"], "--param"),
        (["--goal", "1,2"], "--goal"),
        (["--sample-time", "0"], "sample_time"),
        (["--robot", "nope"], "robot"),
        (["--substeps", "0"], "substeps"),
        (["--disturbance", "nan"], "--disturbance"),
        (["-p", "kp=[1,"], "JSON"),
        (["--out", "/proc/no/such/dir"], "--out"),
    ],
)
def test_cli_bad_arguments_name_the_argument(argv: list[str], needle: str, tmp_path: Path) -> None:
    proc = subprocess.run(
        [
            sys.executable,
            "-m",
            "armcontrol.cli",
            "simulate",
            "--duration",
            "0.01",
            "--out",
            str(tmp_path),
            "--no-progress",
            *argv,
        ],
        capture_output=True,
        text=True,
        check=False,
    )
    assert proc.returncode == 2, proc.stderr
    assert needle in proc.stderr
    assert "Traceback" not in proc.stderr


def test_example_runs() -> None:
    module = runpy.run_path(str(ROOT / "examples" / "quickstart.py"))
    iae = module["main"](0.5)
    assert set(iae) == {"idc", "aidlc"} and all(v > 0 for v in iae.values())


def test_compare_controllers_example_runs() -> None:
    module = runpy.run_path(str(ROOT / "examples" / "compare_controllers.py"))
    rows = module["main"](0.3)
    assert set(rows) >= {"IDC", "SMC", "FIDLC", "AIDLC (model)", "AIDLC (none)"}
    assert rows["FIDLC"]["rules"] == 5**6 and rows["AIDLC (model)"]["rules"] == 21
    assert all(r["iae_clean"] > 0 and r["iae_noisy"] > 0 for r in rows.values())


def test_cli_integer_and_matrix_parameters(tmp_path: Path) -> None:
    code = cli.main(
        [
            "simulate",
            "--controller",
            "fidlc",
            "-p",
            "sets_per_input=3",
            "-p",
            "q_range=[[-0.2,0.8],[-0.2,0.8],[-0.2,0.8]]",
            "-p",
            "dq_range=[[-1,1],[-1,1],[-1,1]]",
            "--duration",
            "0.05",
            "--out",
            str(tmp_path),
            "--no-progress",
        ]
    )
    assert code == 0
    params = json.loads((tmp_path / "settings.json").read_text())["controller_parameters"]
    assert params["sets_per_input"] == 3 and params["q_range"][0] == [-0.2, 0.8]


def test_cli_step_reference_moves(tmp_path: Path) -> None:
    assert (
        cli.main(
            [
                "simulate",
                "--reference",
                "step",
                "--duration",
                "0.5",
                "--out",
                str(tmp_path),
                "--no-progress",
            ]
        )
        == 0
    )
    metrics = json.loads((tmp_path / "metrics.json").read_text())
    assert metrics["total"]["iae"] > 0.01


def test_cli_failed_run_keeps_its_log(tmp_path: Path, capsys) -> None:  # type: ignore[no-untyped-def]
    code = cli.main(
        [
            "simulate",
            "-p",
            "kp=1e6",
            "-p",
            "kv=3e3",
            "--duration",
            "0.5",
            "--out",
            str(tmp_path),
            "--no-progress",
        ]
    )
    assert code == 1
    err = capsys.readouterr().err
    # the diverging loop stops where joint 1 passes twice its stated speed (2 rad/s)
    assert "t = 0.005 s" in err and "joint 1" in err and "velocity limit" in err
    settings = json.loads((tmp_path / "settings.json").read_text())
    assert "simulation failed" in settings["failed"]
    with np.load(tmp_path / "run.npz") as data:
        assert not data["completed"] and data["tau"].shape[0] == 5


def test_readme_python_examples_run(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """The README's Python snippets stay true (each uses the objects of the ones before)."""
    import re

    blocks = re.findall(r"```python\n(.*?)```", (ROOT / "README.md").read_text(), re.S)
    assert len(blocks) == 4
    monkeypatch.chdir(tmp_path)  # the files a snippet writes
    namespace: dict[str, object] = {}
    for block in blocks:
        exec(block, namespace)
    same, result = namespace["same"], namespace["result"]
    assert np.array_equal(same.q, result.q) and (tmp_path / "aidlc.png").stat().st_size > 0  # type: ignore[attr-defined]
    tau = namespace["tau"]
    assert isinstance(tau, np.ndarray) and tau.shape == (3,) and np.all(np.isfinite(tau))
    batch = namespace["batch"]
    assert batch.completed.all() and batch.metrics.totals["iae"].shape == (4,)


# --------------------------------------------------------------------------------------------
# the experiment layer's imports, read from the source with ast
# --------------------------------------------------------------------------------------------

EXPERIMENTS = ROOT / "src" / "armcontrol" / "experiments"
#: The study folders on top of the generic layer.
STUDIES = ("piltan2011", "montecarlo")


def _experiment_imports() -> list[tuple[str, str, str, bool]]:
    """Every ``from X import name`` in ``src/armcontrol/experiments``, X resolved to its
    absolute module: (importing module, X, name, at module level)."""
    found = []
    for path in sorted(EXPERIMENTS.rglob("*.py")):
        parts = list(path.relative_to(ROOT / "src").with_suffix("").parts)
        if parts[-1] == "__init__":  # a package: relative imports start at itself
            parts = parts[:-1]
            package = parts
        else:
            package = parts[:-1]
        module = ".".join(parts)
        tree = ast.parse(path.read_text(encoding="utf-8"))
        top = {id(n) for n in tree.body}
        for node in ast.walk(tree):
            if not isinstance(node, ast.ImportFrom):
                continue
            base = package[: len(package) - node.level + 1] if node.level else []
            target = ".".join(base + ([node.module] if node.module else []))
            for alias in node.names:
                found.append((module, target, alias.name, id(node) in top))
    return found


def test_no_module_of_the_experiments_imports_a_private_name_of_another() -> None:
    imports = _experiment_imports()
    inside = [i for i in imports if i[1].startswith("armcontrol.experiments")]
    assert len(inside) >= 40  # the walk finds the layer's imports (it is not vacuous)
    private = [
        f"{module}: from {target} import {name}"
        for module, target, name, _ in inside
        if name.startswith("_") and not name.startswith("__") and target != module
    ]
    assert not private, private


def test_the_generic_experiment_layer_imports_no_study_and_has_no_cycle() -> None:
    import graphlib

    def study(module: str) -> bool:
        return any(module.startswith(f"armcontrol.experiments.{s}") for s in STUDIES)

    imports = _experiment_imports()
    # the package's __init__ is the facade that names the studies' entry points
    generic = [(m, t) for m, t, _, _ in imports if m != "armcontrol.experiments" and not study(m)]
    assert len(generic) >= 20
    up = [f"{m} imports {t}" for m, t in generic if study(t)]
    assert not up, up
    # module-level imports between the package's modules form no cycle (a submodule named in
    # "from package import submodule" counts as an import of the submodule)
    modules = {m for m, _, _, _ in imports}
    graph: dict[str, set[str]] = {m: set() for m in modules}
    for m, t, name, top in imports:
        if top and f"{t}.{name}" in modules:
            graph[m].add(f"{t}.{name}")
        elif top and t in modules and t != m:
            graph[m].add(t)
    assert sum(len(v) for v in graph.values()) >= 30
    graphlib.TopologicalSorter(graph).prepare()  # raises CycleError on a cycle


def _script_imports() -> list[tuple[str, str, str]]:
    """Every ``from armcontrol... import name`` in the benchmarks, examples and tools:
    (file, module, name)."""
    found = []
    for folder in ("benchmarks", "examples", "tools"):
        for path in sorted((ROOT / folder).glob("*.py")):
            for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
                if isinstance(node, ast.ImportFrom) and (node.module or "").startswith(
                    "armcontrol"
                ):
                    found += [(f"{folder}/{path.name}", node.module, a.name) for a in node.names]
    return found


def _is_submodule(name: str) -> bool:
    try:
        return importlib.util.find_spec(name) is not None
    except ModuleNotFoundError:  # the parent is a module, not a package
        return False


def test_the_scripts_import_only_names_that_exist() -> None:
    # the scripts outside the package are not run by the suite; a renamed or moved name
    # would break them silently
    imports = _script_imports()
    assert len(imports) >= 20
    missing = []
    for where, module, name in imports:
        mod = importlib.import_module(module)
        if not hasattr(mod, name) and not _is_submodule(f"{module}.{name}"):
            missing.append(f"{where}: from {module} import {name}")
    assert not missing, missing
