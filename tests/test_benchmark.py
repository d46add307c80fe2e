"""The benchmark harness: every method on a tiny case, the JSON layout, independent
re-verification of every reported success, resume/merge, LazyPRM* and FMM on their own."""

from __future__ import annotations

import dataclasses
import json
import shutil

import numpy as np
import pytest

from pc_drake.benchmark import METHODS, SCHEMA, make_method, plot_results, run_benchmark, to_markdown, verify
from pc_drake.benchmark.methods import MethodUnavailable
from pc_drake.cli import main
from pc_drake.errors import ConfigurationError, PcDrakeError
from pc_drake.paths import SYSTEMS_DIR
from pc_drake.scene import Scene

pytestmark = pytest.mark.integration  # end to end: outside the fast subset (-m "not slow and not integration")

SUMMARY_KEYS = {"pairs", "challenging", "sr", "csr", "length_mean", "length_over_straight", "length_over_best",
                "time_median_ms", "time_mean_ms", "time_p95_ms", "claimed_but_rejected", "solvable", "sr_solvable",
                "csr_solvable", "replanned", "replanned_success", "replanned_time_median_ms", "direct_time_median_ms",
                "length_over_best_median", "stages"}


@pytest.fixture(scope="module")
def tiny(tmp_path_factory, arm4):
    run_dir = tmp_path_factory.mktemp("bench")
    methods = ["rrt_star", "rrt_connect", "lazy_prm_star", "fmm", "ntfields", "pc_noadapt", "pc"]
    return run_benchmark(arm4, methods, pairs=4, seed=7, time_limit=0.3, run_dir=run_dir, progress=False,
                         keep_paths=True, fmm_cells=14), run_dir


def test_schema(tiny):
    res, _ = tiny
    assert res["schema"] == SCHEMA and res["scene"] == "arm4_crafted" and res["pairs"] == 4
    for key in ("seed", "time_limit_s", "challenging", "git_commit", "machine", "date", "path_resolution"):
        assert key in res
    assert list(res["methods"]) == [m for m in METHODS if m in res["methods"]]  # the paper's order
    for name, entry in res["methods"].items():
        assert set(entry["summary"]) == SUMMARY_KEYS, name
        assert len(entry["records"]) == 4
        assert [r["pair"] for r in entry["records"]] == [0, 1, 2, 3]
    json.dumps(res)  # serializable as is


def test_every_success_passes_the_exact_check(tiny, arm4):
    res, _ = tiny
    from pc_drake.planning import make_test_pairs

    pairs = make_test_pairs(arm4, 4, seed=7)
    successes = 0
    for name, entry in res["methods"].items():
        for r in entry["records"]:
            if r["success"]:
                successes += 1
                path = np.asarray(r["path"])
                assert arm4.check_path(path).free, name  # re-verified independently
                np.testing.assert_allclose(path[0], pairs.q_start[r["pair"]], atol=1e-6)
                np.testing.assert_allclose(path[-1], pairs.q_goal[r["pair"]], atol=1e-6)
                assert r["length"] == pytest.approx(arm4.path_length(path))
    assert successes >= 10  # the tiny case is mostly solvable; a harness that rejects all would fail
    for entry in res["methods"].values():
        s = entry["summary"]
        if s["sr"]:
            assert s["length_over_best"] >= 1.0 - 1e-9 and s["length_over_straight"] >= 1.0 - 1e-9


def test_replanning_figures_count_the_records(tiny):
    for name, entry in tiny[0]["methods"].items():
        s, recs = entry["summary"], entry["records"]
        flags = [(r.get("info") or {}).get("replanned") for r in recs]
        if name in ("rrt_star", "rrt_connect", "lazy_prm_star", "fmm"):
            assert s["replanned"] is None, name
            continue
        assert s["replanned"] == sum(bool(f) for f in flags), name
        assert s["replanned_success"] == sum(bool(f) and r["success"] for f, r in zip(flags, recs)), name
        if name != "pc":
            assert s["replanned"] == 0, name  # only pc replans


def test_rrt_star_uses_its_time_limit(tiny):
    times = [r["time_s"] for r in tiny[0]["methods"]["rrt_star"]["records"]]
    assert min(times) >= 0.25  # it keeps improving until the limit


def test_resume_and_merge(tiny, arm4):
    res, run_dir = tiny
    again = run_benchmark(arm4, ["pc"], pairs=4, seed=7, time_limit=0.3, run_dir=run_dir, progress=False,
                          fmm_cells=14)
    # nothing re-planned: the same records, and the other methods merged from the run folder
    assert again["methods"]["pc"]["records"][0]["time_s"] == res["methods"]["pc"]["records"][0]["time_s"]
    assert set(again["methods"]) == set(res["methods"])
    with pytest.raises(PcDrakeError, match="other settings"):
        run_benchmark(arm4, ["pc"], pairs=4, seed=8, time_limit=0.3, run_dir=run_dir, progress=False)


def test_interrupted_method_continues(arm4, tmp_path):
    # the first K pairs of a set are planned, then the rest of the same set continues
    first = run_benchmark(arm4, ["pc_noadapt"], pairs=3, first=2, seed=3, run_dir=tmp_path, progress=False)
    assert first["pairs"] == 2 and first["pair_set"] == 3
    data = json.loads((tmp_path / "pc_noadapt.json").read_text())
    assert len(data["records"]) == 2
    more = run_benchmark(arm4, ["pc_noadapt"], pairs=3, seed=3, run_dir=tmp_path, progress=False)
    assert len(more["methods"]["pc_noadapt"]["records"]) == 3
    assert more["methods"]["pc_noadapt"]["records"][:2] == first["methods"]["pc_noadapt"]["records"]
    # another pair count draws other pairs, so its records cannot be mixed into this folder
    with pytest.raises(PcDrakeError, match="other settings"):
        run_benchmark(arm4, ["pc_noadapt"], pairs=4, seed=3, run_dir=tmp_path, progress=False)


def test_first_pairs_are_the_sets_first_pairs(arm4):
    from pc_drake.planning import make_test_pairs

    res = run_benchmark(arm4, ["pc_noadapt"], pairs=6, first=2, seed=5, progress=False, keep_paths=True)
    pairs = make_test_pairs(arm4, 6, seed=5)
    records = res["methods"]["pc_noadapt"]["records"]
    assert [r["pair"] for r in records] == [0, 1]
    for r in records:  # a descent returns a path even when it fails: its ends are the query's
        path = np.asarray(r["path"])
        np.testing.assert_allclose(path[0], pairs.q_start[r["pair"]], atol=1e-6)
        np.testing.assert_allclose(path[-1], pairs.q_goal[r["pair"]], atol=1e-6)
    assert res["challenging"] == int(pairs.challenging[:2].sum())
    assert "the first 2 of 6 pairs" in to_markdown(res)
    with pytest.raises(ConfigurationError, match="--first"):
        run_benchmark(arm4, ["pc_noadapt"], pairs=3, first=4, progress=False)


def test_reuse_carries_other_methods_over(tiny, arm4, tmp_path):
    res, _ = tiny
    table = tmp_path / "table.json"
    table.write_text(json.dumps(res))
    again = run_benchmark(arm4, ["pc_noadapt"], pairs=4, seed=7, time_limit=0.3, progress=False, fmm_cells=14,
                          reuse=table)
    assert set(again["methods"]) == set(res["methods"])
    assert "reused_from" not in again["methods"]["pc_noadapt"]  # the named method was run again
    for name in ("rrt_connect", "pc"):
        assert again["methods"][name]["records"] == res["methods"][name]["records"]
        assert again["methods"][name]["reused_from"]["git_commit"] == res["git_commit"]
    assert "records carried over from the run of" in to_markdown(again)
    sub = run_benchmark(arm4, ["pc_noadapt"], pairs=4, first=2, seed=7, time_limit=0.3, progress=False,
                        fmm_cells=14, reuse=res)
    assert [r["pair"] for r in sub["methods"]["pc"]["records"]] == [0, 1]
    for kwargs, match in (({"pairs": 5}, "pair set"), ({"seed": 8}, "seed"), ({"time_limit": 1.0}, "time limit"),
                          ({"fmm_cells": 20}, "FMM grid")):
        args = {"pairs": 4, "seed": 7, "time_limit": 0.3, "fmm_cells": 14, **kwargs}
        with pytest.raises(ConfigurationError, match=match):
            run_benchmark(arm4, ["pc_noadapt"], progress=False, reuse=res, **args)
    with pytest.raises(ConfigurationError, match="no such result"):
        run_benchmark(arm4, ["pc_noadapt"], pairs=4, progress=False, reuse=tmp_path / "missing.json")
    (tmp_path / "bad.json").write_text("{not json")
    assert main(["bench", "arm4_crafted", "--methods", "pc_noadapt", "--pairs", "4", "--reuse",
                 str(tmp_path / "bad.json"), "--run-dir", str(tmp_path / "cli")]) == 2


def test_reuse_keeps_provenance_and_checks_coverage_first(tiny, arm4, tmp_path):
    res, _ = tiny
    once = run_benchmark(arm4, ["pc_noadapt"], pairs=4, seed=7, time_limit=0.3, progress=False, fmm_cells=14,
                         reuse=res)
    twice = run_benchmark(arm4, ["fmm"], pairs=4, seed=7, time_limit=0.3, progress=False, fmm_cells=14,
                          reuse={**once, "date": "later", "git_commit": "other"})
    # carried twice, still named after the run that measured it
    assert twice["methods"]["rrt_connect"]["reused_from"]["date"] == res["date"]
    assert twice["methods"]["pc_noadapt"]["reused_from"]["date"] == "later"
    gap = json.loads(json.dumps(res))
    gap["methods"]["pc"]["records"] = gap["methods"]["pc"]["records"][:3]
    gap["methods"]["rrt_star"] = {"unavailable": "not here", "info": {}}
    with pytest.raises(ConfigurationError, match="3 of the first 4 pairs for pc"):
        run_benchmark(arm4, ["pc_noadapt"], pairs=4, seed=7, time_limit=0.3, progress=False, fmm_cells=14,
                      reuse=gap, run_dir=tmp_path / "run")
    assert not (tmp_path / "run" / "pc_noadapt.json").exists()  # refused before planning anything
    ok = run_benchmark(arm4, ["pc_noadapt"], pairs=4, first=3, seed=7, time_limit=0.3, progress=False,
                       fmm_cells=14, reuse=gap)
    assert ok["methods"]["rrt_star"]["unavailable"] == "not here" and ok["methods"]["rrt_star"]["reused_from"]


def test_markdown_and_plot(tiny, tmp_path):
    res, _ = tiny
    text = to_markdown(res)
    assert "| method | SR % | CSR % |" in text and "| pc |" in text and "| rrt_star |" in text
    png = plot_results(res, tmp_path / "bench.png")
    assert png.stat().st_size > 5000


def test_unavailable_methods_are_reported(tmp_path):
    # a copy of a scene under another name has no trained models; a 6-DoF scene has no FMM grid
    src = SYSTEMS_DIR / "arm4_crafted.yaml"
    text = src.read_text()
    copy = tmp_path / "arm4_copy.yaml"
    copy.write_text(text)
    scene = Scene.load(copy)
    res = run_benchmark(scene, ["ntfields", "pc"], pairs=1, progress=False)
    assert "no trained" in res["methods"]["pc"]["unavailable"]
    assert "unavailable" in res["methods"]["ntfields"]


def test_fmm_is_refused_beyond_four_joints(scene_by_name):
    with pytest.raises(MethodUnavailable, match="does not fit"):
        make_method(scene_by_name("arm6_crafted"), "fmm")


def test_lazy_prm_reuses_its_roadmap(arm4):
    from pc_drake.planning import make_test_pairs

    planner = make_method(arm4, "lazy_prm_star", time_limit=2.0, seed=0)
    pairs = make_test_pairs(arm4, 5, seed=11)
    checks = []
    for i in range(5):
        out = planner.plan(pairs.q_start[i], pairs.q_goal[i])
        checks.append(out.info["edge_checks"])
        if out.claimed:
            assert verify(arm4, out.path, pairs.q_start[i], pairs.q_goal[i])[0]
    assert checks == sorted(checks)  # edge verdicts accumulate across queries
    n = len(planner.nodes)
    planner.plan(pairs.q_start[0], pairs.q_goal[0])
    assert len(planner.nodes) == n  # query nodes are removed afterwards


def test_bad_input(arm4):
    with pytest.raises(ConfigurationError, match="unknown method"):
        run_benchmark(arm4, ["rrt"], pairs=1)
    with pytest.raises(ConfigurationError):
        run_benchmark(arm4, ["pc"], pairs=0)
    assert main(["bench", "arm4_crafted", "--methods", "nope", "--pairs", "1"]) == 2


def test_cli_writes_outputs(tmp_path, capsys):
    out = tmp_path / "r.json"
    code = main(["bench", "arm4_crafted", "--methods", "pc_noadapt,rrt_connect", "--pairs", "2", "--time-limit",
                 "0.5", "--json", str(out), "--markdown", str(tmp_path / "r.md"), "--plot", str(tmp_path / "r.png"),
                 "--run-dir", str(tmp_path / "run")])
    assert code == 0
    data = json.loads(out.read_text())
    assert set(data["methods"]) == {"pc_noadapt", "rrt_connect"}
    assert (tmp_path / "r.md").read_text().startswith("### arm4_crafted")
    assert (tmp_path / "r.png").is_file()
    shutil.rmtree(tmp_path / "run")


def test_fcl_geometry_matches_drake_distances(scene_by_name):
    from pc_drake.benchmark.fcl_geometry import FclScene

    for name in ("arm4_crafted", "ur5_single_cabinet"):  # primitives; meshes (convex hulls)
        scene = scene_by_name(name)
        fcl_scene = FclScene(scene)
        q = scene.sample_uniform(40, np.random.default_rng(5))
        d_fcl = np.array([fcl_scene.env_distance(x) for x in q])
        d_drake = scene.clearance(q, influence=10.0, workers=1).environment
        both = (d_fcl > 1e-4) & (d_drake > 1e-4)
        assert both.sum() >= 5
        np.testing.assert_allclose(d_fcl[both], d_drake[both], atol=1e-5)
        collide = np.array([fcl_scene.collides(x) for x in q])
        np.testing.assert_array_equal(collide, d_drake <= 0.0)


def test_grid_size_only_matters_where_fmm_runs(ur5_single, arm4, tmp_path):
    # a 6-DoF scene has no FMM grid, so a run folder merges whatever grid size was asked for
    run_benchmark(ur5_single, ["pc_noadapt"], pairs=2, seed=7, time_limit=0.3, run_dir=tmp_path / "ur5",
                  progress=False, fmm_cells=14)
    again = run_benchmark(ur5_single, ["pc_noadapt"], pairs=2, seed=7, time_limit=0.3, run_dir=tmp_path / "ur5",
                          progress=False, fmm_cells=20)
    assert len(again["methods"]["pc_noadapt"]["records"]) == 2
    run_benchmark(arm4, ["pc_noadapt"], pairs=2, seed=7, time_limit=0.3, run_dir=tmp_path / "arm4", progress=False,
                  fmm_cells=14)
    with pytest.raises(PcDrakeError, match="other settings"):  # on 4 DoF the grid is part of the result
        run_benchmark(arm4, ["pc_noadapt"], pairs=2, seed=7, time_limit=0.3, run_dir=tmp_path / "arm4",
                      progress=False, fmm_cells=20)


def test_solvable_never_counts_the_method_being_scored(tiny):
    res, _ = tiny
    methods = res["methods"]
    solved = {m: {r["pair"] for r in e["records"] if r["success"]} for m, e in methods.items()}
    for name, entry in methods.items():
        by_others = set().union(*(v for m, v in solved.items() if m != name))
        s = entry["summary"]
        assert s["solvable"] == len(by_others)
        if by_others:
            assert s["sr_solvable"] == pytest.approx(len(solved[name] & by_others) / len(by_others))
    # pc reports what produced each success; the sampling planners report no stages
    assert methods["pc"]["summary"]["stages"] is not None
    assert sum(methods["pc"]["summary"]["stages"].values()) == len(solved["pc"])
    assert methods["rrt_connect"]["summary"]["stages"] is None


def test_a_single_method_has_no_solvable_pairs(arm4):
    res = run_benchmark(arm4, ["pc_noadapt"], pairs=3, seed=11, progress=False)
    s = res["methods"]["pc_noadapt"]["summary"]
    assert s["solvable"] == 0 and s["sr_solvable"] is None  # nothing else solved them


def test_records_of_a_retrained_model_are_not_reused(tmp_path, arm4):
    first = run_benchmark(arm4, ["pc_noadapt"], pairs=2, seed=13, run_dir=tmp_path, progress=False)
    record_file = tmp_path / "pc_noadapt.json"
    data = json.loads(record_file.read_text())
    assert data["info"]["model_sha256"]
    for r in data["records"]:
        r["time_s"] = 123.0  # what a stale run of another model would hold
    data["info"]["model_sha256"] = "0" * 16
    record_file.write_text(json.dumps(data))
    again = run_benchmark(arm4, ["pc_noadapt"], pairs=2, seed=13, run_dir=tmp_path, progress=False)
    assert all(r["time_s"] < 100 for r in again["methods"]["pc_noadapt"]["records"])  # planned anew
    assert [r["success"] for r in again["methods"]["pc_noadapt"]["records"]] == \
        [r["success"] for r in first["methods"]["pc_noadapt"]["records"]]


def test_the_records_hash_covers_the_route_settings(arm4, monkeypatch):
    """pc's records are keyed by the roadmap route's settings too (the planner takes them at their
    defaults), so a changed route default does not carry old records over; pc_noadapt has no route."""

    from pc_drake.benchmark import methods

    before = {name: methods.neural_model_sha256(arm4, name) for name in ("pc", "pc_noadapt")}
    assert before["pc"] is not None and before["pc_noadapt"] is not None
    changed = dataclasses.replace(methods.route_config(methods.PlannerConfig()), partial_shortcuts=0)
    monkeypatch.setattr(methods, "route_config", lambda config: changed)
    assert methods.neural_model_sha256(arm4, "pc") != before["pc"]
    assert methods.neural_model_sha256(arm4, "pc_noadapt") == before["pc_noadapt"]


def test_the_records_hash_leaves_out_the_settings_that_change_only_the_cost(arm4, monkeypatch):
    """``replan_batch`` changes no answer (``tests/test_lockstep.py``): the committed records stay current;
    a setting that changes answers changes the hash."""
    from pc_drake.benchmark import methods

    before = methods.neural_model_sha256(arm4, "pc")
    configs = {"batch": methods.PlannerConfig(replan_batch=1), "answers": methods.PlannerConfig(patience=41)}
    monkeypatch.setattr(methods, "_planner_config", lambda name: configs["batch"])
    assert methods.neural_model_sha256(arm4, "pc") == before
    monkeypatch.setattr(methods, "_planner_config", lambda name: configs["answers"])
    assert methods.neural_model_sha256(arm4, "pc") != before


def test_the_records_hash_holds_the_pocket_escape_only_where_it_runs(arm4, monkeypatch):
    """The harness plans one query at a time: ``pocket_escape_batches`` changes none of its answers; the
    escape's budget changes the answers of the planner with the roadmap tier and of no field alone."""
    from pc_drake.benchmark import methods

    planner_config = methods._planner_config
    before = {name: methods.neural_model_sha256(arm4, name) for name in ("pc", "pc_noadapt")}

    def with_escape(**escape):
        monkeypatch.setattr(methods, "_planner_config",
                            lambda name: dataclasses.replace(planner_config(name), **escape))
        return {name: methods.neural_model_sha256(arm4, name) for name in ("pc", "pc_noadapt")}

    assert with_escape(pocket_escape_batches=True) == before
    changed = with_escape(pocket_escape_s=2.5)
    assert changed["pc"] != before["pc"] and changed["pc_noadapt"] == before["pc_noadapt"]


def test_the_records_hash_holds_the_compiled_descents_version(arm4, monkeypatch):
    """A change of the compiled descent's arithmetic (its ``KERNEL_VERSION``) makes the records stale."""
    from pc_drake.benchmark import methods
    from pc_drake.planning import compiled_field

    before = methods.neural_model_sha256(arm4, "pc_noadapt")
    monkeypatch.setattr(compiled_field, "KERNEL_VERSION", compiled_field.KERNEL_VERSION + "-changed")
    assert methods.neural_model_sha256(arm4, "pc_noadapt") != before


def test_reuse_refuses_records_of_another_model(tmp_path, arm4):
    """--reuse carries a neural method's records only when they are of the model it would plan with now."""
    table = run_benchmark(arm4, ["pc_noadapt", "rrt_connect"], pairs=2, seed=14, time_limit=0.3,
                          run_dir=tmp_path / "a", progress=False)
    table["methods"]["pc_noadapt"]["info"]["model_sha256"] = "0" * 16  # retrained since
    with pytest.raises(ConfigurationError, match="another model"):
        run_benchmark(arm4, ["rrt_connect"], pairs=2, seed=14, time_limit=0.3, reuse=table,
                      run_dir=tmp_path / "b", progress=False)
    again = run_benchmark(arm4, ["rrt_connect", "pc_noadapt"], pairs=2, seed=14, time_limit=0.3, reuse=table,
                          run_dir=tmp_path / "c", progress=False)  # named in methods: rerun, not carried
    assert "reused_from" not in again["methods"]["pc_noadapt"]


def test_every_method_has_a_factory():
    from pc_drake.benchmark.methods import FACTORIES, METHODS

    assert set(FACTORIES) == set(METHODS) and len(METHODS) == len(set(METHODS))


def test_a_free_path_the_method_gave_up_on_is_a_failure(tiny, arm4):
    """Success is claimed and exact-checked: a method that answers 'no path' with a path that happens
    to be free (a stalled descent's joined branches) is scored a failure, and an old table's record of
    that kind is rescored the same way."""
    import copy

    from pc_drake.benchmark import MethodOutput
    from pc_drake.benchmark.harness import plan_record, summarize_table
    from pc_drake.planning import make_test_pairs

    pairs = make_test_pairs(arm4, 4, seed=7)
    free = [i for i in range(4) if arm4.check_path(np.stack([pairs.q_start[i], pairs.q_goal[i]])).free]
    assert free, "the tiny set has a straight-line pair"
    i = free[0]

    class GivesUp:  # returns the (free) straight segment but says it found nothing
        def plan(self, qs, qg):
            return MethodOutput(path=np.stack([qs, qg]), claimed=False, time_s=0.0, info={})

    r = plan_record(arm4, GivesUp(), i, pairs.q_start[i], pairs.q_goal[i])
    assert r["valid_path"] and not r["claimed"] and not r["success"] and r["length"] is None
    res = copy.deepcopy(tiny[0])
    rec = res["methods"]["pc"]["records"]
    solved = [x for x in rec if x["success"]]
    assert solved
    solved[0]["claimed"] = False  # an old-rule record: counted because its path was free
    sr_before = res["methods"]["pc"]["summary"]["sr"]
    summarize_table(res, make_test_pairs(arm4, 4, seed=7))
    assert not solved[0]["success"] and solved[0]["valid_path"] and solved[0]["length"] is None
    assert res["methods"]["pc"]["summary"]["sr"] == pytest.approx(sr_before - 0.25)
