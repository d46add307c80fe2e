"""Random work cells: a loadable scene per seed, reproducible, with reach poses that are free,
inside the planning box and on their targets (Drake's kinematics), and task queries between them."""

from __future__ import annotations

import json

import numpy as np
import pytest

from pc_drake.errors import SceneError
from pc_drake.scene import Scene
from pc_drake.scene.cells import HOME, CellConfig, cell_sdf, generate_cell, load_tasks


@pytest.fixture(scope="module")
def cell(tmp_path_factory):
    return generate_cell(2, tmp_path_factory.mktemp("cells"))


def test_a_cell_is_a_scene_with_reach_poses_on_their_targets(cell):
    scene = Scene.load(cell.scene_file)
    assert scene.dof == 6 and cell.sdf_file.is_file()
    tasks = json.loads(cell.tasks_file.read_text())
    assert tasks["scene_hash"] == scene.hash and len(tasks["targets"]) >= 2
    kinds = {p["kind"] for p in cell.parts}
    assert {"pedestal", "shelf"} <= kinds
    for target in tasks["targets"]:
        q = np.array(target["q"])
        assert np.all(q >= scene.q_min) and np.all(q <= scene.q_max)
        assert scene.is_free(q[None])[0] and scene.clearance(q[None]).environment[0] >= scene.d_min
        tool = scene.body_poses(q)["tool0"][:3, 3]
        assert np.all(np.abs(tool - np.array(target["point"])) <= 0.01 + 1e-6)
    home = np.array(tasks["home"])
    assert scene.is_free(home[None])[0]
    assert np.linalg.norm(home - np.array(HOME)) < 2.0
    names, starts, goals = load_tasks(cell.tasks_file, scene)
    assert len(names) == len(starts) == len(goals) == len(tasks["queries"]) >= 3 * len(tasks["targets"]) - 1
    assert all(scene.is_free(starts)) and all(scene.is_free(goals))
    assert any(n.startswith("home->") for n in names) and any(n.endswith("->home") for n in names)


def test_the_same_seed_gives_the_same_cell_and_other_seeds_differ(cell, tmp_path):
    again = generate_cell(2, tmp_path)
    assert again.sdf_file.read_text() == cell.sdf_file.read_text()
    assert json.loads(again.tasks_file.read_text())["queries"] == json.loads(cell.tasks_file.read_text())["queries"]
    texts = {cell_sdf(seed)[0] for seed in range(6)}
    assert len(texts) == 6


def test_more_poses_per_target_keep_the_first_and_add_distinct_free_ones(cell, tmp_path):
    more = generate_cell(2, tmp_path, CellConfig(poses_per_target=2))
    one, two = (json.loads(c.tasks_file.read_text())["targets"] for c in (cell, more))
    assert two[: len(one)] == one  # the first poses are the single-pose cell's
    extra = two[len(one):]
    assert extra and all("#1" in t["name"] for t in extra)
    scene = Scene.load(more.scene_file)
    q = np.array([t["q"] for t in extra])
    assert all(scene.is_free(q)) and len(np.unique(np.round(np.array([t["q"] for t in two]), 6), axis=0)) == len(two)
    names, _, _ = load_tasks(more.tasks_file, scene)
    assert len(names) >= 3 * len(two) - 1


def test_tasks_of_another_scene_are_refused(cell, tmp_path):
    other = Scene.load("ur5_single_cabinet")
    with pytest.raises(SceneError, match="another scene"):
        load_tasks(cell.tasks_file, other)
    bad = tmp_path / "bad_tasks.json"
    data = json.loads(cell.tasks_file.read_text())
    data["queries"][0]["goal"] = [0.0, 1.0]
    bad.write_text(json.dumps(data))
    with pytest.raises(SceneError, match="6 numbers"):
        load_tasks(bad, Scene.load(cell.scene_file))
    data["queries"][0]["goal"] = [0.0, float("nan"), 0.0, 0.0, 0.0, 0.0]
    bad.write_text(json.dumps(data))
    with pytest.raises(SceneError, match="NaN|finite") as info:
        load_tasks(bad, Scene.load(cell.scene_file))
    assert "\n" not in str(info.value)


def test_cell_command(tmp_path, capsys):
    from pc_drake.cli import main

    assert main(["cell", "4", "--out", str(tmp_path)]) == 0
    assert (tmp_path / "cell_4.yaml").is_file() and "pc-drake train" in capsys.readouterr().out
    with pytest.raises(SystemExit) as exc:
        main(["cell", "x"])
    assert exc.value.code == 2


@pytest.mark.integration
def test_the_benchmark_plans_a_cells_task_queries(cell, tmp_path):
    pytest.importorskip("ompl")
    from pc_drake.benchmark import run_benchmark, to_markdown
    from pc_drake.errors import PcDrakeError

    scene = Scene.load(cell.scene_file)
    names, starts, goals = load_tasks(cell.tasks_file, scene)
    run_dir = tmp_path / "run"
    out = run_benchmark(scene, ["rrt_connect"], tasks=cell.tasks_file, time_limit=1.0, run_dir=run_dir, progress=False,
                        keep_paths=True)
    records = out["methods"]["rrt_connect"]["records"]
    assert out["pairs"] == len(names) == len(records) and out["tasks"]["names"] == names
    assert out["challenging"] == int(scene.segment_collides(starts, goals).sum())
    assert [r["pair"] for r in records] == list(range(len(names)))
    for r in records:  # each record plans the query of its index, judged by the exact check
        if r["success"]:
            np.testing.assert_allclose(r["path"][0], starts[r["pair"]], atol=1e-9)
            np.testing.assert_allclose(r["path"][-1], goals[r["pair"]], atol=1e-9)
            assert scene.check_path(np.array(r["path"])).free
    assert any(r["success"] for r in records)
    assert "task queries of" in to_markdown(out)
    other = tmp_path / "other_tasks.json"
    data = json.loads(cell.tasks_file.read_text())
    data["queries"] = data["queries"][:2]
    other.write_text(json.dumps(data))
    with pytest.raises(PcDrakeError, match="other settings"):
        run_benchmark(scene, ["rrt_connect"], tasks=other, time_limit=1.0, run_dir=run_dir, progress=False)
