"""Mutation testing of armcontrol, one module at a time (docs/testing.md).

Usage, from the repository root with the project's venv::

    .venv/bin/python tools/mutation.py metrics            # one module
    .venv/bin/python tools/mutation.py metrics tuning     # several, one after the other
    .venv/bin/python tools/mutation.py --all              # every configured module
    .venv/bin/python tools/mutation.py --report metrics   # only summarise an earlier run
    .venv/bin/python tools/mutation.py --list             # the modules and their tests

The modules and the test files that cover each are ``[tool.armcontrol.mutation.<module>]`` in
pyproject.toml; the settings shared by all are ``[tool.mutmut]`` there. For each module this
script lays out a workspace ``.mutation/<module>/`` (links to ``src``, ``tests`` and ``docs``, and a
pyproject.toml whose ``[tool.mutmut]`` mutates only that module and runs only its tests), runs
``mutmut run --max-children N`` in it (N = 1 by default: one test process at a time), and
writes ``.mutation/<module>/summary.json`` and ``survivors.txt`` (the diff of every mutant
that no test killed). A workspace keeps mutmut's cache, so a second run only re-tests mutants
of functions that changed; ``--fresh`` starts over.

Numba's threading layer is set to ``workqueue`` for these runs: mutmut forks each mutant's
test process, and a child forked from a process that has used GNU OpenMP is terminated when
it runs a parallel compiled loop.

Score = detected / (detected + survived + no tests), where detected counts mutants that made a
test fail, time out or crash; "no tests" (no selected test reaches the function) counts as a
survivor. Mutants mutmut did not check, and "suspicious" ones (an unexpected exit code), are
reported, not scored; the next run re-tests them together with the survivors.
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import subprocess
import sys
import time
import tomllib
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parent.parent
WORK = ROOT / ".mutation"

DETECTED = {"killed", "timeout", "segfault", "caught by type check"}
MISSED = {"survived", "no tests"}
# an unexpected exit code: no verdict, re-tested next run
UNSURE = {"suspicious"}

# mutmut's exit codes (mutmut.stats.status_by_exit_code, mutmut 3.8); anything else is
# "suspicious" there
STATUS_BY_EXIT_CODE: dict[int | None, str] = {
    1: "killed",
    3: "killed",
    0: "survived",
    5: "no tests",
    2: "check was interrupted by user",
    None: "not checked",
    33: "no tests",
    34: "skipped",
    35: "suspicious",
    36: "timeout",
    37: "caught by type check",
    -24: "timeout",
    24: "timeout",
    152: "timeout",
    255: "timeout",
    -11: "segfault",
    -9: "segfault",
}


def load_config() -> tuple[dict[str, Any], dict[str, dict[str, list[str]]]]:
    """``[tool.mutmut]`` and ``[tool.armcontrol.mutation]`` of the root pyproject.toml."""
    data = tomllib.loads((ROOT / "pyproject.toml").read_text("utf-8"))
    tool = data.get("tool", {})
    common = dict(tool.get("mutmut", {}))
    modules = tool.get("armcontrol", {}).get("mutation", {})
    if not modules:
        sys.exit("pyproject.toml has no [tool.armcontrol.mutation.<module>] tables")
    for name, spec in modules.items():
        for key in ("mutate", "tests"):
            if not spec.get(key):
                sys.exit(f"[tool.armcontrol.mutation.{name}] needs a non-empty {key!r} list")
        for test in spec["tests"]:
            if not (ROOT / test.split("::")[0]).exists():
                sys.exit(f"[tool.armcontrol.mutation.{name}] tests: {test!r} does not exist")
    return common, modules


def _toml_value(value: Any) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, int | float):
        return repr(value)
    if isinstance(value, str):
        return json.dumps(value)
    if isinstance(value, list):
        return "[" + ", ".join(_toml_value(v) for v in value) + "]"
    raise TypeError(f"cannot write {value!r} to TOML")


def prepare(name: str, spec: dict[str, list[str]], common: dict[str, Any], fresh: bool) -> Path:
    """Lay out ``.mutation/<name>/`` and return it."""
    ws = WORK / name
    if fresh and ws.exists():
        shutil.rmtree(ws)
    ws.mkdir(parents=True, exist_ok=True)
    for link in ("src", "tests", "docs"):  # some tests check the docs against the code
        target = ws / link
        if not target.exists():
            target.symlink_to(ROOT / link, target_is_directory=True)
    settings = {
        **common,
        "only_mutate": spec["mutate"],
        "also_copy": ["docs"],
        "pytest_add_cli_args_test_selection": spec["tests"],
    }
    lines = [
        f"# Written by tools/mutation.py for the module {name!r}; edit pyproject.toml instead.",
        "[tool.mutmut]",
        *(f"{key} = {_toml_value(value)}" for key, value in settings.items()),
        "",
        "[tool.pytest.ini_options]",
        'testpaths = ["tests"]',
        "",
    ]
    text = "\n".join(lines)
    path = ws / "pyproject.toml"
    if not path.exists() or path.read_text("utf-8") != text:
        path.write_text(text, "utf-8")
    return ws


def mutmut_executable() -> str:
    exe = Path(sys.executable).parent / "mutmut"
    if not exe.exists():
        sys.exit(f"mutmut is not installed next to {sys.executable}: pip install -e '.[mutation]'")
    return str(exe)


def retest_survivors(ws: Path) -> int:
    """Mark the earlier survivors unchecked, so that tests added since are tried on them
    (mutmut keeps a verdict until the mutated function changes)."""
    count = 0
    for meta_path in _meta_files(ws):
        meta = json.loads(meta_path.read_text("utf-8"))
        codes = meta["exit_code_by_key"]
        reset = [
            k
            for k, c in codes.items()
            if STATUS_BY_EXIT_CODE.get(c, "suspicious") in MISSED | UNSURE
        ]
        for key in reset:
            codes[key] = None
        if reset:
            meta_path.write_text(json.dumps(meta, indent=4), "utf-8")
            count += len(reset)
    return count


def run(name: str, ws: Path, max_children: int) -> float:
    """``mutmut run`` in the workspace; returns the wall-clock time in s."""
    again = retest_survivors(ws)
    if again:
        print(f"{name}: re-testing {again} earlier survivors")
    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "MUTANT_UNDER_TEST")}
    # mutmut forks every mutant's test process from one that has already run the tests once;
    # Numba's default OpenMP threading layer is not fork-safe (GNU OpenMP terminates a forked
    # child that runs a parallel loop: exit -15, counted "suspicious"); its workqueue layer is.
    env["NUMBA_THREADING_LAYER"] = "workqueue"
    start = time.monotonic()
    proc = subprocess.run(
        [mutmut_executable(), "run", "--max-children", str(max_children)],
        cwd=ws,
        env=env,
        check=False,
    )
    elapsed = time.monotonic() - start
    if proc.returncode != 0:
        print(f"mutmut run for {name!r} exited with {proc.returncode}", file=sys.stderr)
    return elapsed


def _meta_files(ws: Path) -> list[Path]:
    return sorted((ws / "mutants").rglob("*.py.meta"))


_SHOW_DIFFS = """
import sys
from mutmut.mutation.diff_apply import get_diff_for_mutant
for key in sys.argv[1:]:
    print(f"# {key}")
    print(get_diff_for_mutant(key).strip())
    print()
"""


def summarise(name: str, ws: Path, elapsed: float | None) -> dict[str, Any]:
    """Count the statuses, write summary.json and survivors.txt, return the summary."""
    counts: dict[str, int] = {}
    survivors: list[str] = []
    durations: list[float] = []
    for meta_path in _meta_files(ws):
        meta = json.loads(meta_path.read_text("utf-8"))
        for key, code in meta["exit_code_by_key"].items():
            status = STATUS_BY_EXIT_CODE.get(code, "suspicious")
            counts[status] = counts.get(status, 0) + 1
            if status in MISSED:
                survivors.append(key)
        durations += [float(d) for d in meta.get("durations_by_key", {}).values()]
    detected = sum(counts.get(s, 0) for s in DETECTED)
    missed = sum(counts.get(s, 0) for s in MISSED)
    scored = detected + missed
    summary: dict[str, Any] = {
        "module": name,
        "mutants": sum(counts.values()),
        "counts": counts,
        "score": detected / scored if scored else None,
        "mean_seconds_per_mutant": sum(durations) / len(durations) if durations else None,
        "survivors": sorted(survivors),
    }
    previous = ws / "summary.json"
    if elapsed is not None:
        summary["wall_seconds"] = round(elapsed, 1)
    elif previous.exists():
        summary["wall_seconds"] = json.loads(previous.read_text("utf-8")).get("wall_seconds")
    previous.write_text(json.dumps(summary, indent=2) + "\n", "utf-8")
    # one process for every diff (mutmut show starts mutmut once per mutant)
    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "MUTANT_UNDER_TEST")}
    shown = subprocess.run(
        [sys.executable, "-c", _SHOW_DIFFS, *summary["survivors"]],
        cwd=ws,
        env=env,
        capture_output=True,
        text=True,
        check=False,
    )
    diffs = [shown.stdout.strip()] if shown.returncode == 0 else [f"(no diffs: {shown.stderr})"]
    (ws / "survivors.txt").write_text("\n\n".join(diffs) + "\n", "utf-8")
    return summary


def print_summary(summary: dict[str, Any]) -> None:
    score = summary["score"]
    mean = summary["mean_seconds_per_mutant"]
    counts = ", ".join(f"{k} {v}" for k, v in sorted(summary["counts"].items()))
    print(
        f"{summary['module']}: {summary['mutants']} mutants ({counts}); score "
        + ("n/a" if score is None else f"{100 * score:.1f} %")
        + ("" if mean is None else f"; {mean:.2f} s per mutant")
        + (
            ""
            if summary.get("wall_seconds") is None
            else f"; {summary['wall_seconds']:.0f} s wall-clock"
        )
    )
    for key in summary["survivors"]:
        print(f"    survived: {key}")


def main(argv: list[str] | None = None) -> int:
    """Parse the command line and run or summarise the chosen modules."""
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("modules", nargs="*", help="modules of [tool.armcontrol.mutation]")
    parser.add_argument("--all", action="store_true", help="every configured module")
    parser.add_argument("--list", action="store_true", help="list the modules and exit")
    parser.add_argument("--report", action="store_true", help="summarise without running")
    parser.add_argument("--fresh", action="store_true", help="delete the workspace first")
    parser.add_argument(
        "--max-children", type=int, default=1, help="test processes at once (default 1)"
    )
    args = parser.parse_args(argv)
    common, modules = load_config()
    if args.list:
        for name, spec in modules.items():
            print(f"{name}: mutate {' '.join(spec['mutate'])}; tests {' '.join(spec['tests'])}")
        return 0
    names = list(modules) if args.all else args.modules
    if not names:
        parser.error("name one or more modules, or --all (--list shows them)")
    unknown = [n for n in names if n not in modules]
    if unknown:
        parser.error(f"unknown module(s) {unknown}; configured: {sorted(modules)}")
    if args.max_children < 1:
        parser.error("--max-children must be >= 1")
    for name in names:
        ws = prepare(name, modules[name], common, args.fresh and not args.report)
        elapsed = None if args.report else run(name, ws, args.max_children)
        print_summary(summarise(name, ws, elapsed))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
