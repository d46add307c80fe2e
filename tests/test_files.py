"""Hostile files: payloads never run, damaged files are one-line errors, writes are whole or absent,
and a changed mesh makes the shipped model stale."""

from __future__ import annotations

import json
import os
import shutil
from pathlib import Path

import numpy as np
import pytest
import torch

from pc_drake.errors import CheckpointError, PcDrakeError
from pc_drake.files import atomic_path, load_tensors, read_cache, read_json_object, write_json_atomic
from pc_drake.model.io import default_model_path, load_time_field
from pc_drake.sadf.train import default_sadf_path, load_sadf
from pc_drake.scene import Scene
from pc_drake.training import Trainer, train_config_for


class _Payload:
    """Unpickling this object creates a directory: the stand-in for arbitrary code."""

    def __init__(self, target: Path):
        self.target = str(target)

    def __reduce__(self):
        return os.mkdir, (self.target,)


def _payload_file(path: Path, target: Path, template: dict) -> Path:
    torch.save({**template, "extra": _Payload(target)}, path)
    return path


def test_a_model_file_never_runs_code(arm4, tmp_path):
    target = tmp_path / "pwned"
    shipped = torch.load(default_model_path("arm4_crafted", "pc"), weights_only=True)
    path = _payload_file(tmp_path / "pc.pt", target, shipped)
    with pytest.raises(CheckpointError, match="refusing to load"):
        load_time_field(path, scene=arm4)
    assert not target.exists()


def test_a_sadf_file_never_runs_code(arm4, tmp_path):
    target = tmp_path / "pwned"
    shipped = torch.load(default_sadf_path("arm4_crafted"), weights_only=True)
    path = _payload_file(tmp_path / "sadf.pt", target, shipped)
    with pytest.raises(CheckpointError, match="refusing to load"):
        load_sadf(arm4, path)
    assert not target.exists()


def test_a_checkpoint_never_runs_code(arm4, tmp_path):
    target = tmp_path / "pwned"
    config = train_config_for(arm4, "ntfields", {"steps": 2, "batch_size": 64, "threads": 1,
                                                 "model": {"width": 16, "encoder_blocks": 1, "generator_blocks": 1,
                                                           "fourier_features": 4},
                                                 "data": {"num_pairs": 500, "seed": 3}})
    trainer = Trainer(arm4, config, tmp_path / "run", progress=False)
    trainer.save_checkpoint()
    state = torch.load(trainer.checkpoint_path, weights_only=True)
    _payload_file(trainer.checkpoint_path, target, state)
    with pytest.raises(CheckpointError, match="refusing to load"):
        Trainer(arm4, config, tmp_path / "run", progress=False).load_checkpoint()
    assert not target.exists()


def test_the_package_never_loads_pickles():
    root = Path(__file__).resolve().parents[1] / "pc_drake"
    offenders = [str(p) for p in root.rglob("*.py") if "weights_only=False" in p.read_text()]
    assert offenders == []


@pytest.mark.parametrize("damage", ["empty", "truncated", "not_a_dict", "no_method", "bad_state"])
def test_damaged_model_files_are_one_line_errors(arm4, tmp_path, damage):
    src = default_model_path("arm4_crafted", "pc")
    path = tmp_path / "pc.pt"
    payload = torch.load(src, weights_only=True)
    if damage == "empty":
        path.write_bytes(b"")
    elif damage == "truncated":
        path.write_bytes(src.read_bytes()[: src.stat().st_size // 2])
    elif damage == "not_a_dict":
        torch.save([1, 2, 3], path)
    elif damage == "no_method":
        torch.save({k: v for k, v in payload.items() if k != "method"}, path)
    else:
        torch.save({**payload, "state_dict": {"w": 3}}, path)
    with pytest.raises(CheckpointError) as info:
        load_time_field(path, scene=arm4)
    assert "\n" not in str(info.value) and "weights_only" not in str(info.value)


@pytest.mark.parametrize("text", ["[1, 2]", "{\"scene\": ", ""])
def test_damaged_manifests_are_one_line_errors(arm4, tmp_path, text):
    src = default_model_path("arm4_crafted", "pc")
    shutil.copyfile(src, tmp_path / "pc.pt")
    (tmp_path / "pc.json").write_text(text)
    with pytest.raises(CheckpointError, match="manifest"):
        load_time_field(tmp_path / "pc.pt", scene=arm4)


@pytest.mark.parametrize("damage", ["no_shapes_key", "bad_shapes", "truncated"])
def test_damaged_sadf_files_are_one_line_errors(arm4, tmp_path, damage):
    src = default_sadf_path("arm4_crafted")
    data = torch.load(src, weights_only=True)
    path = tmp_path / "sadf.pt"
    if damage == "no_shapes_key":
        torch.save({k: v for k, v in data.items() if k != "shapes"}, path)
    elif damage == "bad_shapes":
        torch.save({**data, "shapes": [{"name": "x"}]}, path)
    else:
        path.write_bytes(src.read_bytes()[:1000])
    with pytest.raises(CheckpointError) as info:
        load_sadf(arm4, path)
    assert "\n" not in str(info.value)


def test_atomic_path_keeps_the_old_file_when_the_writer_fails(tmp_path):
    target = tmp_path / "data.json"
    write_json_atomic(target, {"v": 1})
    with pytest.raises(RuntimeError):
        with atomic_path(target) as tmp:
            tmp.write_text("{\"v\": 2")  # half written, then the writer dies
            raise RuntimeError("killed")
    assert json.loads(target.read_text()) == {"v": 1}
    assert [p.name for p in tmp_path.iterdir()] == ["data.json"]  # no temporary left behind


def test_atomic_path_names_are_unique_and_keep_the_suffix(tmp_path):
    target = tmp_path / "cache.npz"
    with atomic_path(target) as a, atomic_path(target) as b:
        assert a != b and a.suffix == b.suffix == ".npz"
        np.savez(a, x=np.arange(3))
        np.savez(b, x=np.arange(4))
    with np.load(target) as data:  # the last writer wins, whole
        assert len(data["x"]) in (3, 4)


def test_read_json_object_and_read_cache(tmp_path):
    bad = tmp_path / "bad.json"
    for text, match in (("[1]", "not an object"), ("{", "not readable JSON")):
        bad.write_text(text)
        with pytest.raises(PcDrakeError, match=match):
            read_json_object(bad, PcDrakeError, "record")
    with pytest.raises(PcDrakeError, match="not found"):
        read_json_object(tmp_path / "missing.json", PcDrakeError)
    cache = tmp_path / "grid.npy"
    cache.write_bytes(b"\x93NUMPY trunc")
    with pytest.warns(UserWarning, match="rebuilding"):
        assert read_cache(cache, np.load, "grid cache") is None
    assert not cache.exists()
    with pytest.raises(CheckpointError, match="not found"):
        load_tensors(tmp_path / "none.pt", CheckpointError, "model file")


def test_a_changed_mesh_makes_the_shipped_model_stale(tmp_path, monkeypatch):
    """se2_triangle_fixed's robot is a mesh: scaling that mesh (scene file and SDFormat unchanged)
    changes the hash, and the shipped model refuses to load with the usual one-line error."""
    import pc_drake.scene.assets as assets
    from pc_drake.paths import SHIPPED_MODELS_DIR

    for folder in ("robots", "environments"):
        shutil.copytree(SHIPPED_MODELS_DIR / folder, tmp_path / folder)
    monkeypatch.setattr(assets, "SHIPPED_MODELS_DIR", tmp_path)
    same = Scene.load("se2_triangle_fixed")
    load_time_field(default_model_path("se2_triangle_fixed", "pc"), scene=same)  # a copied, unchanged mesh loads
    mesh = tmp_path / "robots" / "se2_triangle.obj"
    lines = [" ".join(["v"] + [f"{4 * float(c):.6f}" for c in line.split()[1:]]) if line.startswith("v ") else line
             for line in mesh.read_text().splitlines()]
    mesh.write_text("\n".join(lines) + "\n")
    scaled = Scene.load("se2_triangle_fixed")
    assert scaled.hash != same.hash
    with pytest.raises(CheckpointError, match="retrain") as info:
        load_time_field(default_model_path("se2_triangle_fixed", "pc"), scene=scaled)
    assert "\n" not in str(info.value)


def test_a_damaged_bench_record_is_planned_again_and_damaged_settings_are_one_line(arm4, tmp_path):
    from pc_drake.benchmark import run_benchmark

    first = run_benchmark(arm4, ["pc_noadapt"], pairs=3, seed=3, run_dir=tmp_path, progress=False)
    record = tmp_path / "pc_noadapt.json"
    record.write_text(record.read_text()[:40])  # killed mid-write by an older writer
    with pytest.warns(UserWarning, match="benchmark run record"):
        again = run_benchmark(arm4, ["pc_noadapt"], pairs=3, seed=3, run_dir=tmp_path, progress=False)
    assert again["methods"]["pc_noadapt"]["summary"]["sr"] == first["methods"]["pc_noadapt"]["summary"]["sr"]
    (tmp_path / "meta.json").write_text("{\"scene\": \"arm4")
    with pytest.raises(PcDrakeError, match="meta.json is not readable JSON"):
        run_benchmark(arm4, ["pc_noadapt"], pairs=3, seed=3, run_dir=tmp_path, progress=False)


def test_damaged_grid_and_pair_caches_are_rebuilt(arm4, tmp_path, monkeypatch):
    from pc_drake.benchmark.fmm import FMMMethod
    from pc_drake.data import PairDataConfig, generate_pairs

    monkeypatch.setenv("PC_DRAKE_CACHE", str(tmp_path))
    config = PairDataConfig(num_pairs=300, seed=5)
    data = generate_pairs(arm4, config, progress=False)
    (cache,) = (tmp_path / "pairs").glob("*.npz")
    cache.write_bytes(cache.read_bytes()[:100])
    with pytest.warns(UserWarning, match="training-data cache"):
        again = generate_pairs(arm4, config, progress=False)
    np.testing.assert_array_equal(again.xs, data.xs)
    with np.load(cache) as stored:  # rebuilt whole
        np.testing.assert_array_equal(stored["xs"], data.xs)
    FMMMethod(arm4, cells=8)
    (grid,) = (tmp_path / "fmm").glob("*.npy")
    grid.write_bytes(grid.read_bytes()[:90])
    with pytest.warns(UserWarning, match="FMM grid cache"):
        FMMMethod(arm4, cells=8)
    assert np.load(grid).shape == (8,) * arm4.dof


def test_atomic_writes_get_the_permissions_of_a_plain_open(tmp_path):
    import os
    import stat

    write_json_atomic(tmp_path / "a.json", {"v": 1})
    (tmp_path / "b.json").write_text("{}")
    mode = lambda p: stat.S_IMODE(os.stat(p).st_mode)  # noqa: E731
    assert mode(tmp_path / "a.json") == mode(tmp_path / "b.json")


def test_a_built_in_scene_reads_its_trained_file_from_the_data_home_then_the_shipped_models(tmp_path, monkeypatch):
    """With a data home apart from the shipped models (``PC_DRAKE_HOME``, or an installed wheel), a
    training writes there; loading prefers a file there and falls back to the shipped one."""
    import pc_drake.paths as paths
    from pc_drake.data.roadmap import default_roadmap_path
    from pc_drake.model.io import model_output_path

    monkeypatch.setattr(paths, "MODELS_DIR", tmp_path / "models")
    shipped = paths.SHIPPED_MODELS_DIR / "arm4_crafted"
    assert default_model_path("arm4_crafted", "pc") == shipped / "pc.pt"
    assert default_roadmap_path("arm4_crafted") == paths.scene_model_file("arm4_crafted", "roadmap.npz")
    assert model_output_path("arm4_crafted", "pc") == tmp_path / "models" / "arm4_crafted" / "pc.pt"
    model_output_path("arm4_crafted", "pc").parent.mkdir(parents=True)
    shutil.copy(shipped / "pc.pt", model_output_path("arm4_crafted", "pc"))
    assert default_model_path("arm4_crafted", "pc") == tmp_path / "models" / "arm4_crafted" / "pc.pt"
    # a file neither written nor shipped: the written path, for the caller's error message
    assert default_model_path("arm4_crafted", "nope") == tmp_path / "models" / "arm4_crafted" / "nope.pt"
