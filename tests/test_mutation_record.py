"""The kept record of mutation testing (docs/mutation-survivors.md) is whole and current:
every surviving mutant a run kept is explained, every explanation names a kept survivor, and
the page is what its two sources give."""

from __future__ import annotations

import importlib.util
import json
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent


@pytest.fixture(scope="module")
def mutation():
    spec = importlib.util.spec_from_file_location("mutation_tool", ROOT / "tools" / "mutation.py")
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = module
    spec.loader.exec_module(module)
    yield module
    sys.modules.pop(spec.name, None)


def test_every_kept_survivor_is_explained(mutation):
    _, missing = mutation.render_page()
    assert missing == []


def test_every_explanation_names_a_kept_survivor(mutation):
    assert mutation.stale_explanations() == []


def test_the_page_is_written_from_the_record(mutation):
    text, _ = mutation.render_page()
    assert (ROOT / "docs" / "mutation-survivors.md").read_text("utf-8") == text


def test_the_record_lists_each_survivor_once_with_its_change(mutation):
    for path in sorted((ROOT / "docs" / "mutation").glob("*.json")):
        kept = json.loads(path.read_text("utf-8"))
        keys = [m["key"] for m in kept["survivors"]]
        assert len(keys) == len(set(keys)), path.name
        last = kept["retests"][-1]["counts"] if kept.get("retests") else kept["counts"]
        missed = last.get("survived", 0) + last.get("no tests", 0)
        # a re-test may leave some functions' survivors as they were (--skip)
        assert missed == len(keys) if not kept.get("retests") else missed <= len(keys)
        if kept.get("retests"):
            assert kept["score"] == pytest.approx(mutation.kept_score(kept))
        for mutant in kept["survivors"]:
            assert f".{kept['module']}." in mutant["key"], mutant["key"]
            assert mutant["function"] == mutation.function_of(mutant["key"])
            assert mutant["removed"] or mutant["added"], mutant["key"]


def test_function_names_follow_mutmut_keys(mutation):
    assert mutation.function_of("armcontrol.models.dh.x__check_inertial__mutmut_12") == (
        "models.dh._check_inertial"
    )
    assert mutation.function_of(
        "armcontrol.models.kernels.x\u01c1ChainDynamics\u01c1_run__mutmut_3"
    ) == ("models.kernels.ChainDynamics._run")
    assert mutation.number_of("armcontrol.metrics.x_iae__mutmut_107") == 107
