"""Declared trainings: the file states the recipes the shipped models were trained with, bad files are
one-line errors, and `pc-drake train-suite` trains, records and skips what its recipe already made."""

from __future__ import annotations

import json

import pytest

from pc_drake.benchmark.training_suites import (TrainingRecipe, _done, load_training_suites,
                                                run_training_suite)
from pc_drake.cli import main
from pc_drake.errors import ConfigurationError
from pc_drake.paths import SHIPPED_MODELS_DIR

SUITES = load_training_suites()


_BEFORE = {"anchor_weight": 0.0}
"""Settings newer than some shipped manifests, and what those trainings used."""


def _manifest(scene: str, method: str) -> dict:
    return json.loads((SHIPPED_MODELS_DIR / scene / f"{method}.json").read_text())


def _stages(scene: str, recipe: TrainingRecipe) -> list[tuple[TrainingRecipe, dict, dict]]:
    """(stage's recipe, its settings, its roadmap record) per stage, from the shipped manifest: a refined
    model's first stage is the warm start its manifest records."""
    m = _manifest(scene, recipe.method)
    if recipe.refine is None:
        assert not (m.get("warm_start") or {}).get("settings"), scene
        return [(recipe, m["settings"], m.get("roadmap") or {})]
    before = m["warm_start"]
    assert before["scene"] == scene and before["settings"] and before["steps"] > 0, scene
    return [(recipe.first_stage(), before["settings"], {}), (recipe.refined(), m["settings"], m.get("roadmap") or {})]


@pytest.mark.parametrize("name", sorted(SUITES))
def test_each_recipe_is_the_one_its_shipped_model_records(name):
    for scene, full in SUITES[name].recipes.items():
        for recipe, s, roadmap in _stages(scene, full):
            _check_stage(scene, recipe, s, roadmap)


def _check_stage(scene: str, recipe: TrainingRecipe, s: dict, roadmap: dict) -> None:
    assert s["method"] == recipe.method and s["threads"] == recipe.threads, scene
    assert s["data"]["num_pairs"] == recipe.pairs, scene
    # the manifest keeps the fitting's share when a roadmap was built inside the budget
    budget = roadmap.get("budget_minutes", s["minutes"])
    assert budget == recipe.minutes, scene
    if recipe.steps is not None:
        assert s["steps"] == recipe.steps, scene
    for section, values in recipe.set.items():
        for key, value in (values.items() if isinstance(values, dict) else [(None, values)]):
            # a manifest from before a setting existed trained with its value of then
            got = s.get(section, _BEFORE.get(section)) if key is None else s[section][key]
            assert got == value, (scene, section, key)


@pytest.mark.parametrize("name", sorted(n for n, suite in SUITES.items() if any(
    r.method == "pc" for r in suite.recipes.values())))
def test_a_recipe_retrains_its_model_with_the_roadmap_terms_it_was_trained_with(name, scene_by_name):
    """Today's defaults under a recipe's settings give the anchor, direction and Bellman weights its
    shipped model was trained with: a recipe silent on a setting whose default changed would not."""
    from pc_drake.training.config import train_config_for

    for scene, full in SUITES[name].recipes.items():
        for recipe, s, _ in _stages(scene, full):  # each stage of a refined recipe
            config = train_config_for(scene_by_name(scene), recipe.method, recipe.overrides())
            for key in ("anchor_weight", "direction_weight", "bellman_weight"):
                assert getattr(config, key) == s.get(key, 0.0), (scene, key)


def test_every_shipped_time_field_has_its_declared_training():
    declared = {(scene, r.method) for suite in SUITES.values() for scene, r in suite.recipes.items()}
    shipped = {(p.parent.name, p.stem) for p in SHIPPED_MODELS_DIR.glob("*/*.pt")
               if p.stem in ("pc", "ntfields", "pntfields")}
    assert shipped == declared


@pytest.mark.parametrize("body, message", [
    ("s: {method: pc, scenes: {arm4_crafted: {}}}", "give minutes or steps"),
    ("s: {method: pc, minutes: 1, scenes: {nowhere: {}}}", "unknown scene 'nowhere'"),
    ("s: {method: pc, minutes: 1, size: 3, scenes: {arm4_crafted: {}}}", "unknown keys ['size']"),
    ("s: {method: rrt, minutes: 1, scenes: {arm4_crafted: {}}}", "method must be one of"),
    ("s: {method: pc, minutes: -1, scenes: {arm4_crafted: {}}}", "minutes"),
    ("s: {method: pc, minutes: 1, scenes: {arm4_crafted: {wide: 1}}}", "expected a mapping of"),
    ("s: {method: pc, minutes: 1}", "needs scenes"),
    ("[1, 2]", "expected a mapping of suite names"),
])
def test_bad_trainings_files_are_one_line_errors(tmp_path, body, message):
    path = tmp_path / "trainings.yaml"
    path.write_text(body)
    with pytest.raises(ConfigurationError, match=message.replace("[", r"\[").replace("]", r"\]")) as err:
        load_training_suites(path)
    assert "\n" not in str(err.value)


def test_scene_settings_go_over_the_suites(tmp_path):
    path = tmp_path / "t.yaml"
    path.write_text("s: {method: pc, minutes: 2, threads: 1, set: {lr: 0.001, model: {width: 32}},\n"
                    "    scenes: {arm4_crafted: {pairs: 500, set: {lr: 0.002}}, arm6_crafted: {steps: 9}}}")
    suite = load_training_suites(path)["s"]
    a, b = suite.recipes["arm4_crafted"], suite.recipes["arm6_crafted"]
    assert a.overrides() == {"lr": 0.002, "model": {"width": 32}, "threads": 1, "data": {"num_pairs": 500}}
    assert (b.minutes, b.steps, b.set) == (2, 9, {"lr": 0.001, "model": {"width": 32}})


def _tiny_suite(tmp_path, steps: int, arm4_keys: str):
    """A trainings file with one suite 'tiny': arm4 for ``steps`` steps on 3,000 pairs, no roadmap."""
    path = tmp_path / "t.yaml"
    path.write_text(f"tiny:\n  method: pc\n  steps: {steps}\n  pairs: 3000\n  threads: 1\n"
                    "  set: {eval_pairs: 4, probe_pairs: 0, build_roadmap: false, constraint_start: 0.5}\n"
                    f"  scenes: {{arm4_crafted: {arm4_keys}}}\n")
    return path


@pytest.mark.integration
def test_train_suite_trains_records_and_skips_what_it_made(tmp_path, capsys, monkeypatch):
    monkeypatch.setenv("PC_DRAKE_HOME", str(tmp_path / "home"))
    path = _tiny_suite(tmp_path, 30, "{}")
    suite = load_training_suites(path)["tiny"]
    runs = tmp_path / "runs"
    [(scene, model, trained)] = run_training_suite(suite, out_dir=tmp_path / "models", run_root=runs, progress=False)
    assert trained and model == tmp_path / "models" / "arm4_crafted" / "pc.pt" and model.is_file()
    manifest = json.loads(model.with_suffix(".json").read_text())
    assert manifest["training"]["steps"] == 30 and manifest["settings"]["data"]["num_pairs"] == 3000
    # the same recipe again: nothing trained, the same file
    [(_, again, trained)] = run_training_suite(suite, out_dir=tmp_path / "models", run_root=runs, progress=False)
    assert not trained and again == model
    record = runs / "arm4_crafted" / "done.json"
    recipe = suite.recipes["arm4_crafted"]
    assert _done(record, recipe, json.loads(record.read_text())["scene_hash"]) == model
    # another recipe, or a model file changed since, is not "done"
    other = TrainingRecipe(**{**recipe.to_dict(), "steps": 31})
    assert _done(record, other, json.loads(record.read_text())["scene_hash"]) is None
    model.write_bytes(model.read_bytes() + b"x")
    assert _done(record, recipe, json.loads(record.read_text())["scene_hash"]) is None
    # a run folder of another recipe is not mixed into this one
    changed = tmp_path / "t2.yaml"
    changed.write_text(path.read_text().replace("steps: 30", "steps: 31"))
    with pytest.raises(ConfigurationError, match="another recipe"):
        run_training_suite(load_training_suites(changed)["tiny"], out_dir=tmp_path / "models", run_root=runs,
                           progress=False)


@pytest.mark.integration
def test_a_refined_recipe_trains_two_stages_and_records_the_first(tmp_path, monkeypatch):
    """``refine``: the first stage as declared, then a warm start from its model with the refinement's
    budget and settings; the model's manifest records the first stage's settings and cost."""
    monkeypatch.setenv("PC_DRAKE_HOME", str(tmp_path / "home"))
    path = _tiny_suite(tmp_path, 20, "{refine: {steps: 12, set: {lr: 0.0005}}}")
    suite = load_training_suites(path)["tiny"]
    recipe = suite.recipes["arm4_crafted"]
    assert recipe.refined().steps == 12 and recipe.refined().set["lr"] == 0.0005 and recipe.refined().pairs == 3000
    assert recipe.first_stage().refine is None and recipe.first_stage().steps == 20
    runs = tmp_path / "runs"
    [(_, model, trained)] = run_training_suite(suite, out_dir=tmp_path / "models", run_root=runs, progress=False)
    assert trained and model == tmp_path / "models" / "arm4_crafted" / "pc.pt"
    m = json.loads(model.with_suffix(".json").read_text())
    first = runs / "arm4_crafted" / "stage1" / "pc.pt"
    assert m["warm_start"]["file"] == str(first) and first.is_file()
    first_m = json.loads(first.with_suffix(".json").read_text())
    assert m["training"]["steps"] == 12 and m["settings"]["lr"] == 0.0005
    assert m["warm_start"]["steps"] == first_m["training"]["steps"] == 20
    assert m["warm_start"]["wall_time_s"] == first_m["training"]["wall_time_s"]
    assert m["warm_start"]["settings"] == first_m["settings"] and first_m["settings"]["steps"] == 20
    [(_, again, trained)] = run_training_suite(suite, out_dir=tmp_path / "models", run_root=runs, progress=False)
    assert not trained and again == model


@pytest.mark.parametrize("refine, message", [("{wide: 1}", "refine: expected a mapping of"),
                                             ("{set: {lr: 0.1}}", "refine: give minutes or steps"),
                                             ("{minutes: -2}", "refine: minutes")])
def test_bad_refinements_are_one_line_errors(tmp_path, refine, message):
    path = tmp_path / "t.yaml"
    path.write_text(f"s: {{method: pc, minutes: 1, scenes: {{arm4_crafted: {{refine: {refine}}}}}}}")
    with pytest.raises(ConfigurationError, match=message) as err:
        load_training_suites(path)
    assert "\n" not in str(err.value)


def test_train_suite_cli_lists_and_refuses_unknown_suites(capsys):
    assert main(["train-suite", "--list"]) == 0
    assert "rigid_pc:" in capsys.readouterr().out
    assert main(["train-suite", "nowhere"]) == 2
    assert "unknown suite 'nowhere'" in capsys.readouterr().err
