"""Ground truth and training of a scene's SADF; model files with manifests.

Ground truth (Drake's exact geometry queries):
- link distance: for every moving link, the minimum signed distance between its collision
  geometry and the environment (Drake's ``CalcRobotClearance``, environment pairs, padding
  added back), clipped at ``influence``. This is the definition used; the paper's alternative,
  the minimum over the 1,024 dense surface points of the point-to-environment distance, is
  ``point_definition_distance`` and is compared in ``benchmarks/sadf_eval.py``.
- point distance: the environment's signed distance at each sparse point (Drake's
  ``ComputeSignedDistanceToPoint`` against environment geometries), for L_d.
Configurations are concentrated near obstacles: half uniform in the box, half uniform
samples whose clearance is below 2 d_max, jittered.
"""

from __future__ import annotations

import time
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np
import torch
from tqdm import tqdm

from pc_drake.errors import CheckpointError, first_line
from pc_drake.files import atomic_path, load_tensors, write_json_atomic
from pc_drake.paths import scene_model_file, scene_models_dir
from pc_drake.provenance import git_commit, machine_info
from pc_drake.sadf.field import ArticulatedSADF
from pc_drake.sadf.model import SADFConfig, SADFNet
from pc_drake.sadf.shapes import LinkShape, farthest_points, link_shapes, random_primitive, sample_cloud
from pc_drake.scene.geometry import default_query_object, environment_geometry_ids
from pc_drake.settings import COUNT, NON_NEGATIVE, NON_NEGATIVE_INT, OPTIONAL_POSITIVE, POSITIVE, check_fields

if TYPE_CHECKING:
    from pc_drake.scene.scene import Scene

__all__ = ["SADFTrainConfig", "link_ground_truth", "point_ground_truth", "point_definition_distance",
           "sample_training_configs", "train_sadf", "save_sadf", "load_sadf", "default_sadf_path"]

FORMAT = "pc_drake.sadf/1"


@dataclass
class SADFTrainConfig:
    configs: int = 12000
    point_configs: int = 3000
    """Configurations whose sparse points also get exact point distances (L_d)."""
    influence: float = 0.3
    """Distances above this (m) are clipped: far from everything is all alike."""
    steps: int = 3000
    minutes: float | None = None
    batch: int = 128
    lr: float = 2e-3
    lambda_d: float = 0.5
    near_weight: float = 4.0
    """Extra loss weight of links whose true distance is below d_max."""
    encoder_steps: int = 600
    eval_configs: int = 1000
    threads: int = 2
    seed: int = 0
    model: SADFConfig = field(default_factory=SADFConfig)

    def validate(self) -> None:
        """Raise ``ConfigurationError`` (one line) on a setting no training can use."""
        check_fields(self, {"configs": COUNT, "point_configs": NON_NEGATIVE_INT, "influence": POSITIVE, "steps": COUNT,
                            "minutes": OPTIONAL_POSITIVE, "batch": COUNT, "lr": POSITIVE, "lambda_d": NON_NEGATIVE,
                            "near_weight": NON_NEGATIVE, "encoder_steps": NON_NEGATIVE_INT, "eval_configs": COUNT,
                            "threads": COUNT, "seed": NON_NEGATIVE_INT}, "SADF settings: ")


def default_sadf_path(scene: Scene | str) -> Path:
    """``sadf.pt`` in the models folder of a ``Scene`` or a built-in scene's name."""
    return scene_model_file(scene, "sadf.pt")


def link_ground_truth(scene: Scene, q: np.ndarray, link_names: list[str], influence: float) -> np.ndarray:
    """Exact per-link environment distances ``(B, L)`` (m), clipped at ``influence``."""
    from pydrake.planning import RobotCollisionType

    plant = scene.plant
    col = {int(plant.GetBodyByName(n, scene.robot_instance).index()): k for k, n in enumerate(link_names)}
    out = np.full((len(q), len(link_names)), influence)
    for i, x in enumerate(q):
        try:
            r = scene.checker.CalcRobotClearance(x, influence)
        except RuntimeError:  # Drake narrow-phase failure (see Scene._free_one): contact, the safe side
            out[i] = 0.0
            continue
        if r.size() == 0:
            continue
        dist = np.asarray(r.distances()) + scene.d_min  # the checker subtracts the env padding
        for body, kind, d in zip(r.robot_indices(), r.collision_types(), dist):
            k = col.get(int(body))
            if k is not None and kind == RobotCollisionType.kEnvironmentCollision:
                out[i, k] = min(out[i, k], d)
    return np.minimum(out, influence)


def point_ground_truth(scene: Scene, points: np.ndarray, influence: float) -> np.ndarray:
    """The environment's exact signed distance at world points ``(N, 3)``, clipped at ``influence``."""
    query = default_query_object(scene)
    env = set(environment_geometry_ids(scene))
    out = np.full(len(points), influence)
    for i, p in enumerate(points):
        for r in query.ComputeSignedDistanceToPoint(p, influence):
            if r.id_G in env and r.distance < out[i]:
                out[i] = r.distance
    return out


def point_definition_distance(scene: Scene, q: np.ndarray, shapes, influence: float) -> np.ndarray:
    """The paper's definition: min over each link's dense points of the point distance ``(B,)``."""
    kin = scene.torch_kinematics(dtype=torch.float64)
    names = kin.body_names
    idx = [names.index(s.name) for s in shapes]
    poses = kin(torch.as_tensor(q, dtype=torch.float64))[:, idx].numpy()
    out = np.full(len(q), influence)
    for b in range(len(q)):
        pts = np.concatenate([s.dense @ poses[b, k, :3, :3].T + poses[b, k, :3, 3] for k, s in enumerate(shapes)])
        out[b] = point_ground_truth(scene, pts, influence).min()
    return out


def sample_training_configs(scene: Scene, n: int, rng: np.random.Generator, d_near: float) -> np.ndarray:
    half = n // 2
    uniform = scene.sample_uniform(n - half, rng)
    near, have = [], 0
    while have < half:
        cand = scene.sample_uniform(4 * half, rng)
        clear = scene.clearance(cand, influence=2 * d_near).environment
        pick = cand[clear < d_near]
        near.append(pick)
        have += len(pick)
    near = np.concatenate(near)[:half]
    near = np.clip(near + rng.normal(scale=0.02, size=near.shape), scene.q_min, scene.q_max)
    return np.concatenate([uniform, near])


def pretrain_encoder(net: SADFNet, shapes, config: SADFTrainConfig, rng: np.random.Generator, progress=True) -> float:
    """Self-supervised local-distance pretraining of the shape encoder on the links + primitives."""
    cfg = net.config
    meshes_dense, sparse = [], []
    for s in shapes:
        meshes_dense.append(s.dense)
        sparse.append(s.sparse)
    for _ in range(48):
        m = random_primitive(rng)
        cloud = sample_cloud(m, cfg.dense_points, int(rng.integers(1 << 30)))
        meshes_dense.append(cloud)
        sparse.append(cloud[farthest_points(cloud, cfg.sparse_points)])
    dense_t = torch.as_tensor(np.stack(meshes_dense), dtype=torch.float32)
    sparse_t = torch.as_tensor(np.stack(sparse), dtype=torch.float32)
    # targets: unsigned distance to each shape's dense cloud (a fine proxy of its surface)
    opt = torch.optim.Adam(net.encoder.parameters(), lr=2e-3)
    loss_v = float("nan")
    for _ in tqdm(range(config.encoder_steps), desc="sadf shape encoder", disable=not progress):
        off = torch.randn(*sparse_t.shape) * 0.03
        query = sparse_t + off
        target = torch.cdist(query, dense_t).min(dim=-1).values
        feats = net.encoder(dense_t, sparse_t)
        loss = (net.encoder.local_distance(feats, off) - target).abs().mean()
        opt.zero_grad()
        loss.backward()
        opt.step()
        loss_v = float(loss.detach())
    return loss_v


def train_sadf(scene: Scene, config: SADFTrainConfig | None = None, *, out: str | Path | None = None,
               progress: bool = True) -> tuple[Path, dict]:
    """Generate ground truth, pretrain the shape encoder, train the SADF; write model + manifest."""

    config = config or SADFTrainConfig()
    config.validate()
    torch.set_num_threads(config.threads)
    rng = np.random.default_rng(config.seed)
    t_start = time.perf_counter()
    shapes = link_shapes(scene, dense=config.model.dense_points, sparse=config.model.sparse_points, seed=config.seed)
    names = [s.name for s in shapes]
    t0 = time.perf_counter()
    q = sample_training_configs(scene, config.configs, rng, scene.d_max)
    link_gt = link_ground_truth(scene, q, names, config.influence)
    kin = scene.torch_kinematics(dtype=torch.float32)
    sparse = torch.as_tensor(np.stack([s.sparse for s in shapes]), dtype=torch.float32)
    idx = torch.as_tensor([kin.body_names.index(n) for n in names])

    def world(qb):
        poses = kin(torch.as_tensor(qb, dtype=torch.float32))[:, idx]
        return torch.einsum("blij,lpj->blpi", poses[..., :3, :3], sparse) + poses[..., :3, 3].unsqueeze(2)

    n_pt = min(config.point_configs, len(q))
    pt_index = rng.choice(len(q), n_pt, replace=False)
    pts = world(q[pt_index]).reshape(-1, 3).numpy()
    point_gt = point_ground_truth(scene, pts, config.influence).reshape(n_pt, len(shapes), -1)
    gt_seconds = time.perf_counter() - t0
    torch.manual_seed(config.seed)
    if config.model.point_encoding == "grid" and config.model.bounds is None:
        every = world(q[: min(len(q), 4000)]).reshape(-1, 3)
        margin = 0.15
        config.model.bounds = [(every.min(0).values - margin).tolist(), (every.max(0).values + margin).tolist()]
    net = SADFNet(config.model)
    enc_loss = pretrain_encoder(net, shapes, config, rng, progress)
    for p in net.encoder.parameters():
        p.requires_grad_(False)
    dense = torch.as_tensor(np.stack([s.dense for s in shapes]), dtype=torch.float32)
    with torch.no_grad():
        feats = net.encoder(dense, sparse)
    params = [p for n_, p in net.named_parameters() if not n_.startswith("encoder.")]
    opt = torch.optim.Adam(params, lr=config.lr)
    sched = torch.optim.lr_scheduler.CosineAnnealingLR(opt, config.steps, eta_min=config.lr * 0.02)
    q_t = torch.as_tensor(q, dtype=torch.float32)
    gt_t = torch.as_tensor(link_gt, dtype=torch.float32)
    has_pt = torch.zeros(len(q), dtype=torch.bool)
    has_pt[torch.as_tensor(pt_index)] = True
    pt_full = torch.zeros(len(q), len(shapes), config.model.sparse_points)
    pt_full[torch.as_tensor(pt_index)] = torch.as_tensor(point_gt, dtype=torch.float32)
    gen = torch.Generator().manual_seed(config.seed)
    history, t_train = [], time.perf_counter()
    bar = tqdm(range(config.steps), desc=f"sadf {scene.name}", disable=not progress)
    steps_done = 0
    for step in bar:
        b = torch.randint(len(q), (config.batch,), generator=gen)
        dist, d_pts = net(world(q_t[b]), feats.unsqueeze(0))
        target = gt_t[b]
        w = 1.0 + config.near_weight * (target < scene.d_max).float()
        loss_sadf = (w * torch.nn.functional.smooth_l1_loss(dist, target, beta=0.01, reduction="none")).mean()
        mask = has_pt[b]
        loss_d = (torch.nn.functional.smooth_l1_loss(d_pts[mask], pt_full[b][mask], beta=0.01)
                  if mask.any() else dist.sum() * 0)
        loss = loss_sadf + config.lambda_d * loss_d
        opt.zero_grad()
        loss.backward()
        opt.step()
        sched.step()
        steps_done = step + 1
        if step % 100 == 0:
            history.append({"step": step, "loss": float(loss), "loss_sadf": float(loss_sadf), "loss_d": float(loss_d)})
            bar.set_postfix(loss=f"{float(loss):.4f}")
        if config.minutes is not None and time.perf_counter() - t_train > 60 * config.minutes:
            break
    train_seconds = time.perf_counter() - t_train
    manifest = {
        "format": FORMAT, "scene": scene.name, "scene_hash": scene.hash, "links": names,
        "settings": {**{k: v for k, v in asdict(config).items() if k != "model"}, "model": config.model.to_dict()},
        "training": {"steps": steps_done, "train_seconds": train_seconds, "ground_truth_seconds": gt_seconds,
                     "encoder_final_loss": enc_loss, "wall_time_s": time.perf_counter() - t_start,
                     "history": history},
        "ground_truth": "per-link exact signed distance to the environment (Drake CalcRobotClearance), "
                        f"clipped at {config.influence} m",
        "git_commit": git_commit(), "machine": machine_info(), "trained_at": time.strftime("%Y-%m-%d %H:%M:%S"),
    }
    field_ = ArticulatedSADF(scene, net, shapes)
    manifest["evaluation"] = evaluate_sadf(scene, field_, np.random.default_rng(config.seed + 99), n=config.eval_configs,
                                           influence=config.influence)
    path = save_sadf(out or scene_models_dir(scene) / "sadf.pt", net, shapes, manifest)
    return path, manifest


def evaluate_sadf(scene: Scene, field_, rng, *, n: int = 1000, influence: float = 0.3) -> dict:
    """Accuracy on held-out configurations (uniform and near obstacles) against the exact distance."""
    q = sample_training_configs(scene, n, rng, scene.d_max)
    exact = np.minimum(scene.clearance(q, influence=influence).environment, influence)
    pred = field_.distance(q)
    near = exact < scene.d_max
    agree = np.mean((pred >= scene.d_min) == (exact >= scene.d_min))
    return {"configs": n, "mae_all_m": float(np.abs(pred - exact).mean()),
            "mae_near_m": float(np.abs(pred - exact)[near].mean()) if near.any() else None,
            "near_configs": int(near.sum()), "collision_agreement_at_d_min": float(agree)}


def save_sadf(path, net: SADFNet, shapes, manifest: dict) -> Path:
    """Write the SADF (``.pt``: tensors and plain data only) and its manifest (``.json``), each
    whole or not at all."""
    path = Path(path)
    payload = {"format": FORMAT, "config": net.config.to_dict(), "state": net.state_dict(),
               "shapes": [{"name": s.name, "dense": torch.as_tensor(np.asarray(s.dense)),
                           "sparse": torch.as_tensor(np.asarray(s.sparse))} for s in shapes],
               "scene_hash": manifest["scene_hash"]}
    with atomic_path(path) as tmp:
        torch.save(payload, tmp)
    write_json_atomic(path.with_suffix(".json"), manifest, indent=1)
    return path


def load_sadf(scene: Scene, path=None, *, device="cpu") -> ArticulatedSADF:
    """The scene's trained SADF (default ``models/<scene>/sadf.pt``); checks the scene hash."""

    path = Path(path or default_sadf_path(scene))
    if not path.is_file():
        raise CheckpointError(f"no SADF model {path}; train one with `pc-drake train-sadf {scene.name}`")
    data = load_tensors(path, CheckpointError, "SADF model")
    fields = {"config": dict, "state": dict, "shapes": list, "scene_hash": str}
    if data.get("format") != FORMAT or not all(isinstance(data.get(k), t) for k, t in fields.items()):
        raise CheckpointError(f"{path} is not a pc_drake SADF model")
    if data["scene_hash"] != scene.hash:
        raise CheckpointError(f"SADF model {path} was trained for another environment (scene hash "
                              f"{data['scene_hash']} != {scene.hash})")
    try:
        net = SADFNet(SADFConfig(**data["config"]))
        net.load_state_dict(data["state"])
        shapes = [LinkShape(str(s["name"]), np.asarray(s["dense"], dtype=float), np.asarray(s["sparse"], dtype=float))
                  for s in data["shapes"]]
    except Exception as exc:  # noqa: BLE001 - damaged contents: wrong keys, shapes or tensors
        raise CheckpointError(f"{path}: the SADF model's contents are damaged ({first_line(exc, 160)})") from None
    if not shapes:
        raise CheckpointError(f"{path} holds no link shapes")
    return ArticulatedSADF(scene, net, shapes, device=device)
