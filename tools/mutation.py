"""Mutation testing of armcontrol, one module at a time (docs/testing.md).

Usage, from the repository root with the project's venv::

    .venv/bin/python tools/mutation.py metrics            # one module
    .venv/bin/python tools/mutation.py metrics tuning     # several, one after the other
    .venv/bin/python tools/mutation.py --all              # every configured module
    .venv/bin/python tools/mutation.py --report metrics   # only summarise an earlier run
    .venv/bin/python tools/mutation.py --list             # the modules and their tests
    .venv/bin/python tools/mutation.py --keep metrics     # keep the run's survivors in docs/
    .venv/bin/python tools/mutation.py --retest models    # re-test only the kept survivors
    .venv/bin/python tools/mutation.py --retest --keep models   # add that to the record
    .venv/bin/python tools/mutation.py --prune            # forget the explanations of the killed
    .venv/bin/python tools/mutation.py --page             # rewrite docs/mutation-survivors.md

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

The survivors are kept in the repository: ``--keep`` copies a run's survivors (each with the line
it changed) and its counts per function to ``docs/mutation/<module>.json``;
``docs/mutation/explained.toml`` says why each is left (equivalent, unobservable, unreachable,
or a gap); ``--page`` writes both out as ``docs/mutation-survivors.md``. ``--retest`` runs only
the kept survivors (and, with ``--whole FUNCTION``, every mutant of a function whose source
changed) in a fresh ``.mutation/<module>-retest/``, and ``--retest --keep`` adds that re-test
to the record; ``--prune`` then drops the explanations of the mutants it killed.
``tests/test_mutation_record.py`` checks that every kept survivor is explained, that every
explanation names a kept survivor and that the page is up to date.
"""

from __future__ import annotations

import argparse
import fnmatch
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
KEPT = ROOT / "docs" / "mutation"
EXPLAINED = KEPT / "explained.toml"
PAGE = ROOT / "docs" / "mutation-survivors.md"
VERDICTS = {
    "equivalent": "behaves as the original for every input the code can receive",
    "unobservable": (
        "changes only what no document or independent truth fixes (an undocumented default, "
        "a display setting, a timing calibration): a test could only copy the code"
    ),
    "unreachable": (
        "the mutated line does not run for any valid input or not in this setup (a branch that "
        "earlier checks exclude, another library version's branch, a model built before the "
        "test processes are forked)"
    ),
    "gap": "a test could kill it and none does yet",
}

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


def prepare(
    name: str,
    spec: dict[str, list[str]],
    common: dict[str, Any],
    fresh: bool,
    workspace: str | None = None,
) -> Path:
    """Lay out ``.mutation/<workspace>/`` (default: ``<name>``) and return it."""
    ws = WORK / (workspace or name)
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


def run(name: str, ws: Path, max_children: int, mutants: list[str] | None = None) -> float:
    """``mutmut run`` in the workspace (only ``mutants`` if given); returns the wall-clock
    time in s."""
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
        [mutmut_executable(), "run", "--max-children", str(max_children), *(mutants or [])],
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


def summarise(
    name: str, ws: Path, elapsed: float | None, retested: list[str] | None = None
) -> dict[str, Any]:
    """Count the statuses (of the ``retested`` mutants only, if given), write summary.json
    and survivors.txt, return the summary."""
    only = None if retested is None else {k for k in retested if "*" not in k}
    patterns = [k for k in retested or [] if "*" in k]
    counts: dict[str, int] = {}
    by_function: dict[str, dict[str, int]] = {}
    survivors: list[str] = []
    seen: list[str] = []
    durations: list[float] = []
    for meta_path in _meta_files(ws):
        meta = json.loads(meta_path.read_text("utf-8"))
        for key, code in meta["exit_code_by_key"].items():
            if only is not None and key not in only:
                if not any(fnmatch.fnmatchcase(key, p) for p in patterns):
                    continue
            seen.append(key)
            status = STATUS_BY_EXIT_CODE.get(code, "suspicious")
            counts[status] = counts.get(status, 0) + 1
            tally = by_function.setdefault(function_of(key), {})
            tally[status] = tally.get(status, 0) + 1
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
        "by_function": dict(sorted(by_function.items())),
    }
    if retested is not None:
        summary["retested"] = sorted(seen)
        summary["whole"] = sorted({function_of(p) for p in patterns})
    previous = ws / "summary.json"
    if elapsed is not None:
        summary["wall_seconds"] = round(elapsed, 1)
        summary["commit"] = head_commit()
    elif previous.exists():
        earlier = json.loads(previous.read_text("utf-8"))
        summary["wall_seconds"] = earlier.get("wall_seconds")
        summary["commit"] = earlier.get("commit")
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


def parse_survivors(text: str) -> list[dict[str, str]]:
    """The mutants of a ``survivors.txt``: key, function and the lines it removed and added."""
    mutants: list[dict[str, str]] = []
    for block in text.split("\n# armcontrol."):
        block = block.strip()
        if not block:
            continue
        header, _, diff = block.partition("\n")
        key = header.removeprefix("# ").strip()
        if not key.startswith("armcontrol."):
            key = "armcontrol." + key
        removed = [
            ln[1:].strip()
            for ln in diff.splitlines()
            if ln.startswith("-") and not ln.startswith("---")
        ]
        added = [
            ln[1:].strip()
            for ln in diff.splitlines()
            if ln.startswith("+") and not ln.startswith("+++")
        ]
        mutants.append(
            {
                "key": key,
                "function": function_of(key),
                "removed": " / ".join(removed),
                "added": " / ".join(added),
            }
        )
    return mutants


def function_of(key: str) -> str:
    """``armcontrol.models.dh.x__check_inertial__mutmut_12`` -> ``models.dh._check_inertial``;
    methods come as ``Class.method``."""
    path, _, name = key.removeprefix("armcontrol.").rpartition(".")
    name = name.rpartition("__mutmut_")[0]
    if name.startswith("x\u01c1"):
        _, cls, method = name.split("\u01c1")
        name = f"{cls}.{method}"
    else:
        name = name.removeprefix("x_")
    return f"{path}.{name}"


def number_of(key: str) -> int:
    return int(key.rpartition("__mutmut_")[2])


def head_commit() -> str:
    """The checkout's commit, with "+changes" when its source or tests differ from it."""
    git = ["git", "-C", str(ROOT)]
    commit = subprocess.run(
        [*git, "rev-parse", "--short", "HEAD"], capture_output=True, text=True, check=False
    ).stdout.strip()
    dirty = subprocess.run(
        [*git, "diff", "--quiet", "HEAD", "--", "src", "tests"], check=False
    ).returncode
    return commit + ("+changes" if dirty else "")


def keep(name: str, ws: Path) -> Path:
    """Copy the last run's survivors of ``name`` to ``docs/mutation/<name>.json``; after a
    re-test (``--retest``), replace the kept survivors by those the re-test left and add the
    re-test's counts to the record."""
    summary = json.loads((ws / "summary.json").read_text("utf-8"))
    mutants = parse_survivors((ws / "survivors.txt").read_text("utf-8"))
    if sorted(m["key"] for m in mutants) != summary["survivors"]:
        sys.exit(f"{ws}: survivors.txt does not list the survivors of summary.json")
    path = KEPT / f"{name}.json"
    if "retested" in summary:
        kept = json.loads(path.read_text("utf-8"))
        whole = set(summary.get("whole", []))
        retested = {k for k in summary["retested"] if function_of(k) not in whole}
        left = [
            m for m in kept["survivors"] if m["key"] not in retested and m["function"] not in whole
        ]
        counts: dict[str, int] = {}
        for function, tally in summary["by_function"].items():
            if function not in whole:
                for status, n in tally.items():
                    counts[status] = counts.get(status, 0) + n
        # a function whose source changed is run whole again: its mutants replace the
        # complete run's in the record's counts
        for function in sorted(whole):
            for status, n in kept["by_function"].get(function, {}).items():
                kept["counts"][status] -= n
                kept["mutants"] -= n
            for status, n in summary["by_function"][function].items():
                kept["counts"][status] = kept["counts"].get(status, 0) + n
                kept["mutants"] += n
            kept["by_function"][function] = summary["by_function"][function]
        kept["counts"] = {k: v for k, v in kept["counts"].items() if v}
        kept.setdefault("retests", []).append(
            {
                "commit": summary.get("commit") or head_commit(),
                "mutants": len(retested),
                "counts": counts,
                **({"whole": sorted(whole)} if whole else {}),
            }
        )
        kept["survivors"] = sorted(left + mutants, key=lambda m: m["key"])
        kept["score"] = kept_score(kept)
    else:
        kept = {
            "module": name,
            "commit": summary.get("commit") or head_commit(),
            "mutants": summary["mutants"],
            "counts": summary["counts"],
            "score": summary["score"],
            "survivors": mutants,
            "by_function": summary["by_function"],
        }
        KEPT.mkdir(exist_ok=True)
    path.write_text(json.dumps(kept, indent=1, ensure_ascii=False) + "\n", "utf-8")
    return path


def kept_score(kept: dict[str, Any]) -> float | None:
    """Detected / (detected + missed) of a complete run and its re-tests: a re-tested
    survivor that a test now kills counts as detected; one with no verdict (suspicious) as
    neither."""
    detected = sum(kept["counts"].get(s, 0) for s in DETECTED)
    for retest in kept.get("retests", []):
        detected += sum(retest["counts"].get(s, 0) for s in DETECTED)
    scored = detected + len(kept["survivors"])
    return detected / scored if scored else None


def retest_patterns(name: str, whole: list[str]) -> list[str]:
    """The kept survivors of ``name`` (docs/mutation/<name>.json) as mutmut names, and every
    mutant of the functions in ``whole`` (whose source changed, so that mutmut numbers their
    mutants anew) as a pattern."""
    kept = json.loads((KEPT / f"{name}.json").read_text("utf-8"))
    unknown = set(whole) - set(kept.get("by_function", {}))
    if unknown:
        sys.exit(f"--whole: {sorted(unknown)} are not functions of the record of {name}")
    keys = [m["key"] for m in kept["survivors"] if m["function"] not in whole]
    return keys + [mutmut_prefix(f) + "*" for f in whole]


def mutmut_prefix(function: str) -> str:
    """``models.joints.joint_axis`` -> ``armcontrol.models.joints.x_joint_axis__mutmut_``
    (the inverse of :func:`function_of`; a class name starts with a capital)."""
    parts = function.split(".")
    if len(parts) >= 3 and parts[-2][:1].isupper():
        path, name = ".".join(parts[:-2]), f"x\u01c1{parts[-2]}\u01c1{parts[-1]}"
    else:
        path, name = ".".join(parts[:-1]), f"x_{parts[-1]}"
    return f"armcontrol.{path}.{name}__mutmut_"


def load_explained() -> dict[str, tuple[str, str]]:
    """``explained.toml`` as {"<function>" or "<function> <n> <n> ...": (verdict, why)}."""
    table = tomllib.loads(EXPLAINED.read_text("utf-8"))
    explained: dict[str, tuple[str, str]] = {}
    for key, text in table.items():
        if not isinstance(text, str):
            sys.exit(f"{EXPLAINED}: {key!r} must be a string 'verdict: why'")
        verdict, sep, why = text.partition(":")
        if not sep or verdict not in VERDICTS or not why.strip():
            sys.exit(f"{EXPLAINED}: {key!r} must read '<{'|'.join(VERDICTS)}>: why', got {text!r}")
        explained[key] = (verdict, " ".join(why.split()))
    return explained


def explanation(mutant: dict[str, str], explained: dict[str, tuple[str, str]]) -> str | None:
    """The key of ``explained`` that covers the mutant: its own number, else its function."""
    number = number_of(mutant["key"])
    for key in explained:
        function, _, numbers = key.partition(" ")
        if function == mutant["function"] and numbers and number in map(int, numbers.split()):
            return key
    return mutant["function"] if mutant["function"] in explained else None


def survivor_numbers() -> dict[str, set[int]]:
    """The kept survivors' mutant numbers, by function."""
    numbers: dict[str, set[int]] = {}
    for module in kept_modules():
        for mutant in module["survivors"]:
            numbers.setdefault(mutant["function"], set()).add(number_of(mutant["key"]))
    return numbers


def stale_explanations() -> list[str]:
    """Keys of explained.toml that name no kept survivor (a function, or one of its numbers)."""
    numbers = survivor_numbers()
    stale = []
    for key in load_explained():
        function, _, listed = key.partition(" ")
        if function not in numbers or not set(map(int, listed.split())) <= numbers[function]:
            stale.append(key)
    return stale


def prune_explained() -> list[str]:
    """Remove from explained.toml what names no kept survivor (mutants a later run killed):
    a key's numbers that no longer survive, and keys left with none. Returns what went.
    Each entry must be one line, ``"key" = "verdict: why"``."""
    numbers = survivor_numbers()
    removed: list[str] = []
    lines = []
    for line in EXPLAINED.read_text("utf-8").splitlines():
        key, sep, value = line.partition('" = "')
        if not (line.startswith('"') and sep):
            lines.append(line)
            continue
        function, _, listed = key[1:].partition(" ")
        alive = numbers.get(function, set())
        if not listed:
            if alive:
                lines.append(line)
            else:
                removed.append(key[1:])
            continue
        keep_numbers = [n for n in listed.split() if int(n) in alive]
        if keep_numbers != listed.split():
            removed.append(key[1:])
        if keep_numbers:
            lines.append(f'"{function} {" ".join(keep_numbers)}{sep}{value}')
    EXPLAINED.write_text("\n".join(lines) + "\n", "utf-8")
    return removed


def kept_modules() -> list[dict[str, Any]]:
    return [json.loads(p.read_text("utf-8")) for p in sorted(KEPT.glob("*.json"))]


def render_page() -> tuple[str, list[str]]:
    """docs/mutation-survivors.md's text, and the survivors that have no explanation."""
    explained = load_explained()
    missing: list[str] = []
    lines = [
        "# Every surviving mutant",
        "",
        "The mutants that survived the last mutation run of each module (docs/testing.md), each",
        "with the line it changed and why it is left. Written by",
        "`tools/mutation.py --page` from `docs/mutation/<module>.json` (the survivors a run",
        "kept) and `docs/mutation/explained.toml` (why); edit those, not this page.",
        "",
        "Verdicts:",
        "",
        *(f"- **{v}**: {text}." for v, text in VERDICTS.items()),
        "",
    ]
    modules = kept_modules()
    lines += [
        "| module | mutants | score | survivors | " + " | ".join(VERDICTS) + " |",
        "| --- " * (4 + len(VERDICTS)) + "|",
    ]
    for kept in modules:
        tally = dict.fromkeys(VERDICTS, 0)
        for mutant in kept["survivors"]:
            key = explanation(mutant, explained)
            if key is not None:
                tally[explained[key][0]] += 1
        score = "–" if kept["score"] is None else f"{100 * kept['score']:.1f} %"
        lines.append(
            f"| {kept['module']} | {kept['mutants']} | {score} | {len(kept['survivors'])} | "
            + " | ".join(str(tally[v]) for v in VERDICTS)
            + " |"
        )
    lines.append("")
    for kept in modules:
        counts = ", ".join(f"{k} {v}" for k, v in sorted(kept["counts"].items()))
        score = kept["score"]
        runs = f"Complete run at commit `{kept['commit']}`: {kept['mutants']} mutants ({counts})"
        for retest in kept.get("retests", []):
            again = ", ".join(f"{k} {v}" for k, v in sorted(retest["counts"].items()))
            runs += (
                f"; its {retest['mutants']} survivors re-tested at `{retest['commit']}` ({again})"
            )
            if retest.get("whole"):
                names = ", ".join(f"`{f}`" for f in retest["whole"])
                runs += (
                    f", and every mutant of {names} (changed since) run anew there, in place of"
                    " the complete run's"
                )
        lines += [
            f"## {kept['module']}",
            "",
            runs
            + ". "
            + ("" if score is None else f"Score {100 * score:.1f} %; ")
            + f"{len(kept['survivors'])} survivors.",
            "",
        ]
        verdicts: dict[str, int] = {}
        for mutant in kept["survivors"]:
            key = explanation(mutant, explained)
            verdict = "not explained" if key is None else explained[key][0]
            verdicts[verdict] = verdicts.get(verdict, 0) + 1
        lines += [
            "Verdicts: " + ", ".join(f"{v} {n}" for v, n in sorted(verdicts.items())) + ".",
            "",
        ]
        by_function: dict[str, list[dict[str, str]]] = {}
        for mutant in kept["survivors"]:
            by_function.setdefault(mutant["function"], []).append(mutant)
        for function, mutants in by_function.items():
            lines += [f"### `{function}`", ""]
            groups: dict[str | None, list[dict[str, str]]] = {}
            for mutant in sorted(mutants, key=lambda m: number_of(m["key"])):
                groups.setdefault(explanation(mutant, explained), []).append(mutant)
            for key, group in groups.items():
                if key is None:
                    missing += [m["key"] for m in group]
                    lines.append("- **not explained**:")
                else:
                    verdict, why = explained[key]
                    lines.append(f"- **{verdict}**: {why}")
                for mutant in group:
                    lines.append(
                        f"  - {number_of(mutant['key'])}: {_code(mutant['removed'])} →"
                        f" {_code(mutant['added'])}"
                    )
            lines.append("")
    return "\n".join(lines).rstrip() + "\n", missing


def write_page() -> list[str]:
    """Write docs/mutation-survivors.md; return the survivors that have no explanation."""
    text, missing = render_page()
    PAGE.write_text(text, "utf-8")
    return missing


def _code(text: str) -> str:
    if not text:
        return "(nothing)"
    fence = "``" if "`" in text else "`"
    pad = " " if text.startswith("`") or text.endswith("`") else ""
    return f"{fence}{pad}{text}{pad}{fence}"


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
        "--keep", action="store_true", help="copy the last run's survivors to docs/mutation/"
    )
    parser.add_argument("--page", action="store_true", help="write docs/mutation-survivors.md")
    parser.add_argument(
        "--prune",
        action="store_true",
        help="drop from explained.toml the mutants that no longer survive",
    )
    parser.add_argument(
        "--retest",
        action="store_true",
        help="re-test only the kept survivors (docs/mutation/<module>.json), in a fresh "
        ".mutation/<module>-retest/; then --keep adds the result to the record",
    )
    parser.add_argument(
        "--whole",
        action="append",
        default=[],
        metavar="FUNCTION",
        help="with --retest: re-test every mutant of this function (its source changed, so "
        "mutmut numbers its mutants anew)",
    )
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
    if args.prune:
        for key in prune_explained():
            print(f"    pruned: {key}")
    if (args.page or args.prune) and not names:
        missing = write_page()
        print(f"wrote {PAGE.relative_to(ROOT)}; {len(missing)} survivors not explained")
        for key in missing:
            print(f"    not explained: {key}")
        return 1 if missing else 0
    if not names:
        parser.error("name one or more modules, or --all (--list shows them)")
    unknown = [n for n in names if n not in modules]
    if unknown:
        parser.error(f"unknown module(s) {unknown}; configured: {sorted(modules)}")
    if args.max_children < 1:
        parser.error("--max-children must be >= 1")
    if args.whole and not args.retest:
        parser.error("--whole needs --retest")
    for name in names:
        workspace = f"{name}-retest" if args.retest else name
        if args.keep:
            print(f"kept {keep(name, WORK / workspace).relative_to(ROOT)}")
            continue
        patterns = retest_patterns(name, args.whole) if args.retest else None
        fresh = (args.fresh or args.retest) and not args.report
        ws = prepare(name, modules[name], common, fresh, workspace)
        elapsed = None if args.report else run(name, ws, args.max_children, patterns)
        print_summary(summarise(name, ws, elapsed, patterns))
    if args.page:
        missing = write_page()
        print(f"wrote {PAGE.relative_to(ROOT)}; {len(missing)} survivors not explained")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
