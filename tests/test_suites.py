"""Declared benchmark suites: the file is valid, each suite's committed tables were made on its
pair set, and `pc-drake bench-suite` runs, resumes and carries methods over."""

from __future__ import annotations

import json

import pytest

from pc_drake.benchmark.suites import Suite, load_suites, run_suite
from pc_drake.cli import main
from pc_drake.errors import ConfigurationError

pytestmark = pytest.mark.integration  # end to end: outside the fast subset (-m "not slow and not integration")

SUITES = load_suites()


def test_the_suites_file_declares_every_committed_table_family():
    assert {"manipulators", "manipulators1000", "rigid", "rigid_rrtstar", "rigid1000"} <= set(SUITES)


@pytest.mark.parametrize("name", sorted(SUITES))
def test_committed_tables_are_the_suites_pair_sets(name):
    """Running the suite plans the pairs of the committed table: same scene, pair set, seed, limit."""
    suite, found = SUITES[name], 0
    for scene in suite.scenes:
        path = suite.table(scene).with_suffix(".json")
        if not path.is_file():
            continue
        found += 1
        table = json.loads(path.read_text())
        assert (table["scene"], table["pair_set"], table["seed"], table["time_limit_s"]) == \
               (scene, suite.pairs, suite.seed, suite.time_limit), path
        assert table["pairs"] == (suite.first or suite.pairs), path
        assert set(table["methods"]) <= set(suite.methods), path
    assert found, f"suite {name} has no committed table"


def test_bad_suites_are_one_line_errors(tmp_path):
    for text, needle in [("s: {scenes: [nowhere], methods: [pc], output: 'x_{scene}'}", "unknown scenes"),
                         ("s: {scenes: [arm4_crafted], methods: [magic], output: 'x_{scene}'}", "methods"),
                         ("s: {scenes: [arm4_crafted], methods: [pc], output: 'x'}", "{scene}"),
                         ("s: {scenes: [arm4_crafted], methods: [pc], output: 'x_{scene}', pairs: 0}", "pairs"),
                         ("s: {scenes: [arm4_crafted], methods: [pc], output: 'x_{scene}', colour: red}", "unknown keys")]:
        path = tmp_path / "suites.yaml"
        path.write_text(text)
        with pytest.raises(ConfigurationError) as info:
            load_suites(path)
        assert needle in str(info.value) and "\n" not in str(info.value)
    assert main(["bench-suite", "no_such_suite"]) == 2


def test_a_suite_runs_resumes_and_carries_methods_over(tmp_path, monkeypatch):
    suite = Suite(name="tiny", scenes=["arm4_crafted"], methods=["ntfields", "pc_noadapt"], pairs=4, seed=3,
                  time_limit=1.0, output=str(tmp_path / "out_{scene}"))
    suite.validate()
    (path,) = run_suite(suite, run_root=tmp_path / "runs", progress=False)
    first = json.loads(path.read_text())
    assert set(first["methods"]) == {"ntfields", "pc_noadapt"} and first["pairs"] == 4
    assert path.with_suffix(".md").is_file() and path.with_suffix(".png").is_file()
    # one method again, in a fresh run folder: the other comes from the written table
    (path,) = run_suite(suite, methods=["pc_noadapt"], run_root=tmp_path / "runs2", progress=False)
    again = json.loads(path.read_text())
    assert again["methods"]["ntfields"]["records"] == first["methods"]["ntfields"]["records"]
    assert again["methods"]["ntfields"].get("reused_from")
