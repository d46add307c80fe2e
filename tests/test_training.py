"""Trainer: the three methods run, resume continues exactly, data caching, a tiny trained planner."""

import dataclasses
import itertools

import numpy as np
import pytest
import torch

from pc_drake.data import PairDataConfig, generate_pairs
from pc_drake.errors import CheckpointError, ConfigurationError, PcDrakeError
from pc_drake.planning import PlannerConfig, TimeFieldPlanner, make_test_pairs
from pc_drake.training import Trainer, train_config_for
from pc_drake.training.losses import eikonal_speeds, tau_and_gradients

pytestmark = pytest.mark.integration  # end to end: outside the fast subset (-m "not slow and not integration")

TINY = {"batch_size": 256, "constraint_batch": 128, "warmup_steps": 5, "block_steps": 10, "threads": 2,
        "model": {"width": 32, "encoder_blocks": 1, "generator_blocks": 1, "fourier_features": 8},
        "data": {"num_pairs": 3000, "seed": 7}}


@pytest.fixture(scope="module")
def tiny_data(arm4, tmp_path_factory, monkeypatch_module):
    return generate_pairs(arm4, PairDataConfig(num_pairs=3000, seed=7), progress=False)


@pytest.fixture(scope="module")
def monkeypatch_module(tmp_path_factory):
    mp = pytest.MonkeyPatch()
    mp.setenv("PC_DRAKE_CACHE", str(tmp_path_factory.mktemp("cache")))
    yield mp
    mp.undo()


def test_pair_data(arm4, tiny_data):
    d = tiny_data
    assert d.xs.shape == (3000, 4) and d.xg.shape == (3000, 4)
    assert np.all(np.abs(d.xs) <= 0.5) and np.all(np.abs(d.xg) <= 0.5)
    lo = arm4.d_min / arm4.d_max
    assert d.speed_s.min() >= lo - 1e-6 and d.speed_g.max() <= 1 + 1e-6
    # 75 % of the starts lie in the band near obstacles
    near = (d.speed_s > lo + 1e-6) & (d.speed_s < 1 - 1e-6)
    assert near.mean() >= 0.74
    # the speeds are the scene's exact speeds
    assert np.allclose(d.speed_g[:50], arm4.speed(arm4.from_normalized(d.xg[:50])), atol=1e-6)
    # cached: a second call returns the same arrays without recomputation
    again = generate_pairs(arm4, PairDataConfig(num_pairs=3000, seed=7), progress=False,
                           speed_source=lambda q: (_ for _ in ()).throw(AssertionError("recomputed")))
    assert np.array_equal(again.xs, d.xs)


@pytest.mark.parametrize("method", ["ntfields", "pntfields", "pc"])
def test_methods_reduce_the_loss(arm4, tiny_data, tmp_path, method):
    config = train_config_for(arm4, method, {**TINY, "steps": 60, "constraint_start": 0.5})
    trainer = Trainer(arm4, config, tmp_path, data=tiny_data, progress=False)
    first = trainer.train_step()["loss"]
    summary = trainer.fit()
    assert summary["steps"] == 60
    assert summary["final_loss"] < first
    if method == "pc":
        assert trainer.constraint_stats["waypoints"] > 0
        assert 0 < trainer.constraint_stats["kept"] <= trainer.constraint_stats["waypoints"]
    else:
        assert trainer.constraint_stats["waypoints"] == 0


def test_resume_continues_exactly(arm4, tiny_data, tmp_path):
    config = train_config_for(arm4, "pc", {**TINY, "steps": 40, "constraint_start": 0.25})
    straight = Trainer(arm4, config, tmp_path / "a", data=tiny_data, progress=False)
    straight.fit()
    interrupted = Trainer(arm4, config, tmp_path / "b", data=tiny_data, progress=False)
    interrupted.fit(stop_at=23)
    assert interrupted.checkpoint_path.exists() and interrupted.step == 23
    resumed = Trainer(arm4, config, tmp_path / "b", data=tiny_data, progress=False)
    assert resumed.load_checkpoint() and resumed.step == 23
    resumed.fit()
    assert resumed.step == 40
    for a, b in zip(straight.model.state_dict().values(), resumed.model.state_dict().values()):
        assert torch.allclose(a, b, atol=1e-6)


def test_resume_accepts_a_checkpoint_that_recorded_an_unused_anchor_weight(arm4, tiny_data, tmp_path):
    """Checkpoints written before unused roadmap terms were recorded as 0 say anchor_weight 0.5 for a
    run that had no roadmap data (its anchor loss logged 0 in every block): the same objective, so
    they resume; one whose anchors were used does not resume without them."""
    from pc_drake.training.checkpoint import read_checkpoint

    config = train_config_for(arm4, "pc", {**TINY, "steps": 40})
    first = Trainer(arm4, config, tmp_path, data=tiny_data, progress=False)
    first.fit(stop_at=23)
    assert first.config.anchor_weight == 0  # no roadmap data: recorded as unused
    state = torch.load(first.checkpoint_path, weights_only=False)
    state["config"]["anchor_weight"] = 0.5  # as such a checkpoint recorded it
    torch.save(state, first.checkpoint_path)
    resumed = Trainer(arm4, config, tmp_path, data=tiny_data, progress=False)
    assert resumed.load_checkpoint() and resumed.step == 23
    for h in state["history"]:
        if "anchor_loss" in h:
            h["anchor_loss"] = 0.1  # the anchors were used in that run
    torch.save(state, first.checkpoint_path)
    with pytest.raises(CheckpointError, match="anchor settings"):
        read_checkpoint(first.checkpoint_path, arm4, resumed.config)
    # a run with anchors resumes with the same anchors: a checkpoint from before ``anchor_source``
    # trained with the roadmap's, one with the grid's does not resume with the roadmap's
    anchored = dataclasses.replace(resumed.config, anchor_weight=0.5)
    del state["config"]["anchor_source"]
    torch.save(state, first.checkpoint_path)
    assert read_checkpoint(first.checkpoint_path, arm4, anchored)["step"] == 23
    state["config"]["anchor_source"] = "grid"
    torch.save(state, first.checkpoint_path)
    with pytest.raises(CheckpointError, match="anchor settings"):
        read_checkpoint(first.checkpoint_path, arm4, anchored)
    state["config"]["anchor_weight"] = 0.0
    state["config"]["bellman_weight"] = 1.0  # a run with the Bellman term does not resume without it
    for h in state["history"]:
        if "bellman_loss" in h:
            h["bellman_loss"] = 0.2
    torch.save(state, first.checkpoint_path)
    with pytest.raises(CheckpointError, match="bellman_weight 1.0"):
        read_checkpoint(first.checkpoint_path, arm4, resumed.config)


def test_resume_rejects_other_method_and_corrupt_file(arm4, tiny_data, tmp_path):
    config = train_config_for(arm4, "ntfields", {**TINY, "steps": 5})
    Trainer(arm4, config, tmp_path, data=tiny_data, progress=False).fit()
    other = Trainer(arm4, train_config_for(arm4, "pc", {**TINY, "steps": 5}), tmp_path, data=tiny_data,
                    progress=False)
    with pytest.raises(CheckpointError, match="method"):
        other.load_checkpoint()
    (tmp_path / "checkpoint.pt").write_bytes(b"garbage")
    with pytest.raises(CheckpointError, match="checkpoint.pt"):
        other.load_checkpoint()


def test_bad_training_settings(arm4):
    with pytest.raises(PcDrakeError, match="unknown method"):
        train_config_for(arm4, "rrt")
    with pytest.raises(PcDrakeError, match="unknown training setting"):
        train_config_for(arm4, "pc", {"learning_rate": 1})


def test_planner_on_a_tiny_trained_field(arm4, tiny_data, tmp_path):
    config = train_config_for(arm4, "ntfields", {**TINY, "steps": 150})
    trainer = Trainer(arm4, config, tmp_path, data=tiny_data, progress=False)
    trainer.fit()
    planner = TimeFieldPlanner(arm4, trainer.model, PlannerConfig(max_iters=150))
    pairs = make_test_pairs(arm4, 12, seed=5)
    results = planner.plan_many(pairs.q_start, pairs.q_goal)
    assert len(results) == 12
    for r, qs, qg in zip(results, pairs.q_start, pairs.q_goal):
        assert r.time_s > 0 and r.iterations >= 0
        assert np.allclose(r.path[0], qs) and np.allclose(r.path[-1], qg)
        assert r.length >= np.linalg.norm(qg - qs) - 1e-9  # never shorter than the straight line
        if r.success:
            assert arm4.check_path(r.path).free
        else:
            assert r.reason
    # easy pairs (straight segment free) are solved when the descent converges along it
    easy = [r for r, c in zip(results, pairs.challenging) if not c]
    assert easy


def _band_violation(model, anchors, slack):
    from pc_drake.training.losses import anchor_loss

    with torch.no_grad():
        T = model.travel_time(torch.as_tensor(anchors.xs), torch.as_tensor(anchors.xg))
        return float(anchor_loss(T, torch.as_tensor(anchors.time), slack))


def _trained_without_and_with(arm4, tiny_data, tmp_path, term: str, **inputs) -> dict:
    """Two 80-step trainings with ``{term}_weight`` 0 and 2 (``anchor``, ``direction``, ``bellman``),
    ``inputs`` given to the trainer; the term's logged loss is 0 exactly when its weight is."""
    trainers = {}
    for weight in (0.0, 2.0):
        config = train_config_for(arm4, "pc", {**TINY, "steps": 80, f"{term}_weight": weight})
        trainer = Trainer(arm4, config, tmp_path / f"{term}{weight}", data=tiny_data, progress=False, **inputs)
        trainer.fit()
        parts = [h[f"{term}_loss"] for h in trainer.history if f"{term}_loss" in h]
        assert (max(parts) == 0.0) == (weight == 0.0)
        trainers[weight] = trainer
    return trainers


def test_a_roadmap_term_without_its_data_is_recorded_with_weight_0(arm4, tiny_data, tmp_path):
    config = train_config_for(arm4, "pc", {**TINY, "steps": 2, "anchor_weight": 0.5, "direction_weight": 0.3,
                                           "bellman_weight": 0.2})
    trainer = Trainer(arm4, config, tmp_path, data=tiny_data, progress=False)
    assert (trainer.config.anchor_weight, trainer.config.direction_weight, trainer.config.bellman_weight) == (0, 0, 0)
    assert config.anchor_weight == 0.5  # the caller's config is left as it was
    assert trainer.config.to_dict() == {**config.to_dict(), "anchor_weight": 0.0, "direction_weight": 0.0,
                                        "bellman_weight": 0.0}


def test_roadmap_anchors_pull_the_field_into_their_band(arm4, tiny_data, tmp_path):
    from pc_drake.data.anchors import AnchorConfig, roadmap_anchors
    from pc_drake.data.roadmap import RoadmapConfig, build_roadmap

    roadmap = build_roadmap(arm4, RoadmapConfig(nodes=300, max_nodes=400, seed=2), progress=False)
    train_set = roadmap_anchors(roadmap, AnchorConfig(pairs=4000, sources=40, seed=0), progress=False)
    held_out = roadmap_anchors(roadmap, AnchorConfig(pairs=1000, sources=40, seed=1), progress=False)
    trainers = _trained_without_and_with(arm4, tiny_data, tmp_path, "anchor", anchors=train_set)
    assert trainers[0.0].anchor_time is None and trainers[2.0].anchor_time is not None
    violation = {w: _band_violation(t.model, held_out, t.config.anchor_slack) for w, t in trainers.items()}
    assert violation[2.0] < 0.7 * violation[0.0]


def _backup_residual(model, graph, nodes, goals) -> float:
    from pc_drake.training.objectives import bellman_targets

    tensors = {k: torch.as_tensor(getattr(graph, k)) for k in ("x", "neighbors", "cost", "near", "component", "states")}
    target = bellman_targets(model, tensors, torch.as_tensor(nodes), torch.as_tensor(goals))
    with torch.no_grad():
        T = model.travel_time(torch.as_tensor(graph.x[nodes]), torch.as_tensor(graph.x[goals]))
    ok = torch.isfinite(target)
    return float(torch.abs(torch.log(T[ok]) - torch.log(target[ok])).mean())


def test_the_bellman_term_makes_the_field_consistent_with_its_one_hop_backups(arm4, tiny_data, tmp_path):
    from pc_drake.data.bellman import BellmanConfig, bellman_graph
    from pc_drake.data.roadmap import RoadmapConfig, build_roadmap

    roadmap = build_roadmap(arm4, RoadmapConfig(nodes=300, max_nodes=400, seed=2), progress=False)
    graph = bellman_graph(roadmap, BellmanConfig(near_goals=16))
    rng = np.random.default_rng(5)  # held-out states: the trainer's draws come from its own generator
    nodes = rng.choice(graph.states, 400)
    goals = graph.near[nodes, rng.integers(0, graph.near.shape[1], 400)]
    keep = goals != nodes
    trainers = _trained_without_and_with(arm4, tiny_data, tmp_path, "bellman", bellman=graph)
    assert trainers[0.0].bellman is None and trainers[2.0].bellman is not None
    residual = {w: _backup_residual(t.model, graph, nodes[keep], goals[keep]) for w, t in trainers.items()}
    assert residual[2.0] < 0.85 * residual[0.0]  # measured 0.33 against 0.44


def test_train_builds_the_roadmap_beside_the_model(arm4, tmp_path, monkeypatch_module):
    from pc_drake.data.roadmap import load_roadmap
    from pc_drake.pipeline import train

    settings = {**TINY, "eval_pairs": 3, "anchor_weight": 0.5, "roadmap": {"nodes": 120, "max_nodes": 200},
                "anchors": {"pairs": 2000, "sources": 10}}
    path, manifest = train(arm4, "pc", steps=20, out=tmp_path / "m" / "pc.pt", run_dir=tmp_path / "run",
                           overrides=settings, progress=False)
    roadmap = load_roadmap(path.with_name("roadmap.npz"), arm4)
    assert len(roadmap) == 120 and manifest["roadmap"]["nodes"] == 120 and not manifest["roadmap"]["reused"]
    assert 0 < manifest["roadmap"]["anchors"] <= 2000  # pairs of connected nodes only
    planner = TimeFieldPlanner.load(arm4, path=path)  # the roadmap beside the model is found
    assert planner.router is not None and len(planner.router.roadmap) == 120
    # a second training with the same settings reuses it; the paper's recipe builds none
    _, again = train(arm4, "pc", steps=5, out=tmp_path / "m" / "pc.pt", run_dir=tmp_path / "run2",
                     overrides=settings, progress=False)
    assert again["roadmap"]["reused"]
    _, paper = train(arm4, "pc", steps=5, out=tmp_path / "p" / "pc.pt", run_dir=tmp_path / "run3",
                     overrides={**settings, "anchor_weight": 0.0, "build_roadmap": False}, progress=False)
    assert paper["roadmap"] is None and not (tmp_path / "p" / "roadmap.npz").exists()


def test_train_with_grid_anchors_records_their_source(arm4, tmp_path, monkeypatch):
    """``anchor_source`` 'grid': the anchors are FMM times between grid cells, with their own band."""
    from pc_drake.pipeline import train

    monkeypatch.setenv("PC_DRAKE_CACHE", str(tmp_path / "cache"))
    settings = {**TINY, "eval_pairs": 3, "anchor_weight": 0.5, "anchor_source": "grid", "direction_weight": 0.3,
                "roadmap": {"nodes": 60, "max_nodes": 60},
                "grid_anchors": {"cells": 10 ** 4, "sources": 3, "goals": 200, "directions": 20}}
    _, manifest = train(arm4, "pc", steps=5, out=tmp_path / "m" / "pc.pt", run_dir=tmp_path / "run",
                        overrides=settings, progress=False)
    assert manifest["roadmap"]["anchor_source"] == "grid" and manifest["roadmap"]["anchors"] == 600
    assert 0 < manifest["roadmap"]["directions"] <= 60 and "direction_s" not in manifest["roadmap"]  # the grid's
    assert manifest["settings"]["anchor_source"] == "grid" and manifest["settings"]["anchor_weight"] == 0.5
    assert (tmp_path / "cache" / "fidelity").is_dir()
    with pytest.raises(PcDrakeError, match="anchor_source must be one of"):
        train(arm4, "pc", steps=5, out=tmp_path / "x" / "pc.pt", overrides={**settings, "anchor_source": "fmm"},
              progress=False)


def test_a_user_scene_trains_into_its_own_folder(tmp_path, monkeypatch_module):
    """A scene file outside systems/ keeps its model, roadmap and run folder beside it, never in the
    package's models/ or runs/; the planner finds the model there by default."""
    from pc_drake.paths import DATA_HOME, MODELS_DIR, SHIPPED_MODELS_DIR, SYSTEMS_DIR
    from pc_drake.pipeline import train
    from pc_drake.scene import Scene

    scene_file = tmp_path / "my_cell.yaml"
    scene_file.write_text((SYSTEMS_DIR / "arm4_crafted.yaml").read_text())
    scene = Scene.load(scene_file)
    settings = {**TINY, "eval_pairs": 3, "roadmap": {"nodes": 60, "max_nodes": 60}}
    path, _ = train(scene, "pc", steps=5, overrides=settings, progress=False)
    assert path == tmp_path / "models" / "my_cell" / "pc.pt" and path.is_file()
    assert (tmp_path / "models" / "my_cell" / "roadmap.npz").is_file()
    assert (tmp_path / "runs" / "my_cell" / "pc" / "checkpoint.pt").is_file()
    assert not (MODELS_DIR / "my_cell").exists() and not (SHIPPED_MODELS_DIR / "my_cell").exists()
    assert not (DATA_HOME / "runs" / "my_cell").exists()
    planner = TimeFieldPlanner.load(scene)
    assert planner.router is not None and len(planner.router.roadmap) == 60


def test_the_manifest_compares_the_loss_with_the_trivial_field(arm4, tiny_data, tmp_path):
    """The trivial field's loss (speed 1 everywhere) against an independent loop over the data, and
    the flag that a field learned beyond it."""
    config = train_config_for(arm4, "ntfields", {**TINY, "steps": 30})
    trainer = Trainer(arm4, config, tmp_path, data=tiny_data, progress=False)
    w = trainer.speed_weights.numpy().astype(float)
    per_pair = [sum(abs(1 - np.sqrt(s)) + abs(1 - np.sqrt(1 / s)) for s in (float(a), float(b)))
                for a, b in zip(tiny_data.speed_s, tiny_data.speed_g)]
    assert trainer.trivial_speed_loss() == pytest.approx(float(np.dot(w, per_pair) / w.sum()), rel=1e-5)
    summary = trainer.fit()
    assert summary["trivial_speed_loss"] == pytest.approx(trainer.trivial_speed_loss())
    assert summary["learned_beyond_trivial"] == (summary["final_speed_loss"] < 0.95 * summary["trivial_speed_loss"])


def test_data_estimate_counts_the_rejection_sampling():
    from pc_drake.data.pairs import _CHUNK, data_estimate

    est = data_estimate(0.018, 6.0, 200_000, 150_000)  # the sparse shelf: 1.8 % in the band
    assert est["queries"] == pytest.approx(150_000 / 0.018 + 50_000 + 200_000)
    assert est["minutes"] == pytest.approx(est["queries"] * 6.0 / _CHUNK / 60)


def test_warm_start_begins_from_another_scenes_model(arm4, tmp_path, monkeypatch_module):
    """--init loads the weights of a model trained for another version of the scene (its hash differs)
    before the first step; a network of other settings is a one-line error."""
    from pc_drake.model.io import load_time_field
    from pc_drake.paths import SYSTEMS_DIR
    from pc_drake.pipeline import train
    from pc_drake.scene import Scene

    moved = tmp_path / "arm4_moved.yaml"
    moved.write_text((SYSTEMS_DIR / "arm4_crafted.yaml").read_text() + "\n# the obstacles moved\n")
    scene = Scene.load(moved)
    assert scene.hash != arm4.hash
    settings = {**TINY, "eval_pairs": 3, "build_roadmap": False, "lr": 1e-12, "lr_min": 1e-12, "warmup_steps": 0}
    shipped = "models/arm4_crafted/pc.pt"
    path, manifest = train(scene, "pc", steps=2, init=shipped, overrides={k: v for k, v in settings.items() if k != "model"},
                           progress=False, run_dir=tmp_path / "run")
    assert manifest["warm_start"]["scene"] == "arm4_crafted"
    warm, _ = load_time_field(path, scene=scene)
    ref, _ = load_time_field(shipped)
    for a, b in zip(warm.state_dict().values(), ref.state_dict().values()):  # a step of lr 1e-12 moves nothing
        assert torch.allclose(a, b, atol=1e-6)
    with pytest.raises(PcDrakeError, match="not the one this training builds"):
        train(scene, "pc", steps=2, init=shipped, overrides=settings, progress=False, run_dir=tmp_path / "run2")


def test_the_training_probe_plans_held_out_pairs_and_stops_on_a_plateau(arm4, tiny_data, tmp_path):
    """The probe is the plain descent on held-out pairs, each success exact-checked: its SR equals
    an independent run of the planner on the same pairs; an SR that stops rising stops the fitting
    once the constraints are on, and not before."""
    from pc_drake.pipeline import PROBE_SEED, descent_probe

    config = train_config_for(arm4, "pc", {**TINY, "steps": 60, "probe_pairs": 10, "probe_minutes": 1e-4})
    trainer = Trainer(arm4, config, tmp_path / "probe", data=tiny_data, progress=False,
                      probe=descent_probe(arm4, 10))
    summary = trainer.fit()
    assert len(summary["probes"]) >= 5 and summary["early_stopped_at"] is None
    assert [p["step"] for p in summary["probes"]] == sorted(p["step"] for p in summary["probes"])
    assert all(0.0 <= p["sr"] <= 1.0 for p in summary["probes"])
    assert any(h.get("loss") for h in trainer.history)  # the probes left the model trainable
    assert all(p.requires_grad for p in trainer.model.parameters())
    probed = descent_probe(arm4, 10)(trainer.model)
    pairs = make_test_pairs(arm4, 10, seed=PROBE_SEED)
    planner = TimeFieldPlanner(arm4, trainer.model, PlannerConfig(adaptive=False, straight_first=False))
    again = planner.plan_many(pairs.q_start, pairs.q_goal)
    assert probed["sr"] == pytest.approx(np.mean([r.success for r in again]))
    assert all(arm4.check_path(r.path).free for r in again if r.success)

    # the stopping rule, on a scripted SR sequence: it waits for the constraints, then for
    # `patience` probes without a gain of a point over the best before them
    scripted = itertools.chain([0.2, 0.5, 0.5, 0.505], itertools.repeat(0.5))
    config = train_config_for(arm4, "pc", {**TINY, "steps": 400, "probe_pairs": 10, "probe_minutes": 1e-4,
                                           "early_stop_patience": 3, "constraint_start": 0.5})
    trainer = Trainer(arm4, config, tmp_path / "stop", data=tiny_data, progress=False,
                      probe=lambda model: {"sr": next(scripted), "csr": 0.0})
    summary = trainer.fit()
    stop = summary["early_stopped_at"]
    assert stop is not None and 200 <= stop < 400 and summary["steps"] == stop
    srs = [p["sr"] for p in summary["probes"]]
    assert max(srs[:-3]) == 0.505 and all(s < 0.515 for s in srs[-3:])


def test_early_stop_option(arm4):
    from pc_drake.cli import main

    assert train_config_for(arm4, "pc", {"early_stop_patience": 4}).early_stop_patience == 4
    with pytest.raises(SystemExit) as exc:
        main(["train", "arm4_crafted", "--early-stop", "0"])
    assert exc.value.code == 2


def test_direction_anchors_turn_the_descent_along_the_roadmaps_routes(arm4, tiny_data, tmp_path):
    from pc_drake.data.anchors import DirectionConfig, roadmap_directions
    from pc_drake.data.roadmap import RoadmapConfig, build_roadmap
    from pc_drake.model.velocity import descent_velocities

    roadmap = build_roadmap(arm4, RoadmapConfig(nodes=300, max_nodes=400, seed=2), progress=False)
    train_set = roadmap_directions(roadmap, DirectionConfig(pairs=4000, sources=40, seed=0), progress=False)
    held_out = roadmap_directions(roadmap, DirectionConfig(pairs=1000, sources=40, seed=1), progress=False)
    trainers = _trained_without_and_with(arm4, tiny_data, tmp_path, "direction", directions=train_set)
    assert trainers[0.0].direction_data is None and trainers[2.0].direction_data is not None
    agreement = {}
    for weight, trainer in trainers.items():
        _, v, _ = descent_velocities(trainer.model, torch.as_tensor(held_out.xs), torch.as_tensor(held_out.xg))
        v = v.numpy()
        agreement[weight] = float(np.mean(np.sum(v * held_out.direction, 1) / np.linalg.norm(v, axis=1)))
    # the descent's direction at held-out node pairs follows the route's more closely
    assert agreement[2.0] > agreement[0.0] + 0.05


def test_a_budget_run_extends_its_step_count_when_steps_get_faster(arm4, tiny_data, tmp_path):
    """The step count fixed from an early, contended rate grows when later steps are faster (the
    arithmetic against a hand computation); it never shrinks, and not past the run's first half."""
    config = train_config_for(arm4, "pc", {**TINY, "steps": 100_000, "minutes": 1.0, "constraint_start": 0.5})
    trainer = Trainer(arm4, config, tmp_path, data=tiny_data, progress=False)
    trainer.total_steps, trainer.step, trainer.elapsed, trainer._constraint_extra = 1000, 100, 6.0, 0.01
    trainer._extend_total_steps(0.02)
    # (0.5 T - 100) 0.02 + 0.5 T (0.02 + 0.01) = 54  ->  T = (54 + 2) / 0.025
    assert trainer.total_steps == int((54 + 2) / 0.025)
    before = trainer.total_steps
    trainer._extend_total_steps(1.0)  # slower now: unchanged
    assert trainer.total_steps == before
    trainer.step = before // 2 + 1
    trainer._extend_total_steps(1e-4)  # past the first half: unchanged
    assert trainer.total_steps == before


def test_a_budget_run_uses_its_budget_when_its_step_estimate_was_too_low(arm4, tiny_data, tmp_path, monkeypatch):
    """An early estimate of the step count that is far too low (as when the first constraint step is
    timed cold) no longer ends the run early: from the constraints' start the schedule runs on the
    clock to the budget's end, the learning rate falling without a jump."""
    config = train_config_for(arm4, "pc", {**TINY, "steps": 100_000, "minutes": 0.25, "constraint_start": 0.5,
                                           "warmup_steps": 2, "probe_pairs": 0})  # no probe: its time is a jump
    trainer = Trainer(arm4, config, tmp_path, data=tiny_data, progress=False)

    estimates = []

    def too_low(seconds_per_step):
        trainer.total_steps = trainer.step + 20  # the constraints come on 10 steps from here
        estimates.append(trainer.total_steps)

    monkeypatch.setattr(trainer, "_fix_total_steps", too_low)
    summary = trainer.fit()
    assert trainer.clock_from is not None and 0.5 <= trainer.clock_from[0] < 0.8  # latched where they came on
    # the whole budget, not the time of the estimated steps (on a loaded machine the budget may end the
    # run before it reaches them: no claim on the step count)
    assert summary["wall_time_s"] >= 15.0 and estimates
    lrs = [h["lr"] for h in trainer.history]
    assert all(b <= a + 1e-12 for a, b in zip(lrs, lrs[1:]))  # continuous: no restart
    assert trainer.lr_at(trainer.step) == pytest.approx(config.lr_min, rel=0.05)
    # resumed, a run on the clock stays on it
    again = Trainer(arm4, config, tmp_path, data=tiny_data, progress=False)
    assert again.load_checkpoint() and again.clock_from == trainer.clock_from and again.constraints_on()


def test_contact_speed_relabels_the_configurations_in_contact(arm4, tiny_data, tmp_path):
    """contact_speed sets the speed of the pairs' ends in contact (Drake's own verdict, checked
    here independently) and leaves every other speed as the scene's model gave it."""
    config = train_config_for(arm4, "ntfields", {**TINY, "steps": 60, "contact_speed": 0.02})
    trainer = Trainer(arm4, config, tmp_path, data=tiny_data, progress=False)
    for x, before, after in ((tiny_data.xs, tiny_data.speed_s, trainer.ss), (tiny_data.xg, tiny_data.speed_g, trainer.sg)):
        contact = ~np.asarray(arm4.is_free(arm4.from_normalized(x[:400].astype(float)), exact=True))
        after = after.numpy()[:400]
        assert contact.any() and (~contact).any()
        assert np.all(after[contact] == np.float32(0.02))
        assert np.array_equal(after[~contact], before[:400][~contact])
    # the field trained with it is slower in contact than the one trained with the paper's floor
    paper = Trainer(arm4, train_config_for(arm4, "ntfields", {**TINY, "steps": 60}), tmp_path / "paper",
                    data=tiny_data, progress=False)

    contact = torch.nonzero(trainer.ss < 0.05).squeeze(1)[:500]

    def contact_speed_of(t: Trainer) -> float:
        t.fit()
        xs, xg = t.xs[contact], t.xg[contact]
        tau, gs, gg, _, _ = tau_and_gradients(t.model, xs, xg, create_graph=False)
        return float(eikonal_speeds(tau, gs, gg, xg - xs)[0].detach().median())

    assert contact_speed_of(trainer) < contact_speed_of(paper)


def test_contact_speed_must_lie_below_the_floor(arm4, tiny_data, tmp_path):
    with pytest.raises(ConfigurationError, match="floor"):  # before any work: where the settings are read
        train_config_for(arm4, "pc", {**TINY, "contact_speed": 0.1})
    with pytest.raises(PcDrakeError, match="contact_speed"):
        train_config_for(arm4, "pc", {"contact_speed": -1})
    assert train_config_for(arm4, "pc", {"contact_speed": "0.02"}).contact_speed == 0.02  # as --set gives it
    config = train_config_for(arm4, "pc", TINY)
    config.contact_speed = 0.5  # set past the reader: the trainer refuses it too
    with pytest.raises(ConfigurationError, match="floor"):
        Trainer(arm4, config, tmp_path, data=tiny_data, progress=False)


def test_a_run_resumes_only_with_its_contact_speed(arm4, tiny_data, tmp_path):
    config = train_config_for(arm4, "ntfields", {**TINY, "steps": 20, "contact_speed": 0.02})
    Trainer(arm4, config, tmp_path, data=tiny_data, progress=False).fit()
    for other in (None, 0.05):
        changed = dataclasses.replace(config, contact_speed=other)
        with pytest.raises(CheckpointError, match="contact_speed"):
            Trainer(arm4, changed, tmp_path, data=tiny_data, progress=False).load_checkpoint()
    assert Trainer(arm4, config, tmp_path, data=tiny_data, progress=False).load_checkpoint()
