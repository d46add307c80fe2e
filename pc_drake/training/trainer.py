"""The trainer: one code path for PC-Planner and the two baselines, whose losses are objectives
(``objectives.OBJECTIVES``: ``pc``, ``ntfields``, ``pntfields``); the trainer draws the batches,
steps the optimizer on the budget's schedule, probes, rolls back and checkpoints.

Runs resume from checkpoints written every few minutes (``run_dir/checkpoint.pt``).
"""

from __future__ import annotations

import copy
import dataclasses
import math
import time
import warnings
from collections import deque
from pathlib import Path
from typing import TYPE_CHECKING, Callable

import numpy as np
import torch
from tqdm.auto import tqdm

from pc_drake.data.anchors import AnchorData, DirectionData
from pc_drake.data.bellman import BellmanGraph
from pc_drake.data.pairs import PairData, generate_pairs, with_contact_speed
from pc_drake.errors import CheckpointError, ConfigurationError, first_line
from pc_drake.files import atomic_path, write_json_atomic
from pc_drake.model.time_field import TimeField
from pc_drake.training.checkpoint import FORMAT as CHECKPOINT_FORMAT, read_checkpoint
from pc_drake.training.config import TrainConfig, check_contact_speed
from pc_drake.training.losses import speed_loss
from pc_drake.training.objectives import OBJECTIVES, TERMS, PCObjective

if TYPE_CHECKING:
    from pc_drake.scene.scene import Scene

__all__ = ["Trainer", "TRIVIAL_MARGIN"]

TRIVIAL_MARGIN = 0.05
"""A training whose final speed loss is not at least this much below the trivial field's is flagged."""


class Trainer:
    """Trains a ``TimeField`` for a scene.

    Args:
        scene: the ``Scene``.
        config: ``TrainConfig`` (see ``train_config_for``).
        run_dir: folder for checkpoints and the log.
        device: torch device ('cpu', 'cuda'); default CUDA when present.
        collision_oracle: ``(B, dof) normalized -> (B,) bool free`` for constraint waypoints
            (default: the scene's exact Drake checker).
        data: pre-computed ``PairData`` (default: generated/cached from ``config.data``).
        anchors: roadmap travel-time anchors (``pc_drake.data.anchors``); used by ``pc`` when
            ``config.anchor_weight > 0``.
        directions: roadmap direction anchors (``roadmap_directions``); used by ``pc`` when
            ``config.direction_weight > 0``.
        bellman: the roadmap's edge tables (``pc_drake.data.bellman``); used by ``pc`` when
            ``config.bellman_weight > 0``.
        on_checkpoint: called with the checkpoint's path after each checkpoint is written (a
            cluster task copies it to the driver's run folder, so a retried task resumes there).
        probe: ``model -> {"sr": ..., "csr": ...}``, the plain descent's success on held-out pairs
            (``pc_drake.pipeline`` builds it from the planner, a later stage); run every
            ``config.probe_minutes`` and for ``config.early_stop_patience``.
    """

    def __init__(self, scene: Scene, config: TrainConfig, run_dir: str | Path, *, device=None,
                 collision_oracle: Callable | None = None, data: PairData | None = None, progress: bool = True,
                 anchors: AnchorData | None = None, on_checkpoint: Callable[[Path], None] | None = None,
                 directions: DirectionData | None = None, probe: Callable[[TimeField], dict] | None = None,
                 bellman: BellmanGraph | None = None):
        self.scene = scene
        self.on_checkpoint = on_checkpoint
        self.probe = probe if config.probe_pairs > 0 else None
        self.probes: list[dict] = []
        self.early_stopped: int | None = None
        self.config = config
        self.objective = OBJECTIVES[config.method]
        self.run_dir = Path(run_dir)
        self.run_dir.mkdir(parents=True, exist_ok=True)
        try:
            self.device = torch.device(device or ("cuda" if torch.cuda.is_available() else "cpu"))
            torch.empty(1, device=self.device)
        except (RuntimeError, AssertionError) as exc:
            raise ConfigurationError(f"device {device!r} is not usable here: {first_line(exc, 120)}") from None
        self.progress = progress
        torch.set_num_threads(config.threads)
        self.oracle = collision_oracle or (lambda x: scene.is_free(scene.from_normalized(x)))
        floor = check_contact_speed(scene, config.contact_speed) if config.contact_speed is not None else None
        t0 = time.perf_counter()
        self.data = data if data is not None else generate_pairs(scene, config.data, progress=progress)
        self.data_seconds = time.perf_counter() - t0
        if floor is not None:
            self.data = with_contact_speed(self.data, floor, config.contact_speed)
        torch.manual_seed(config.seed)
        self.model = TimeField(config.model).to(self.device)
        self.optimizer = torch.optim.AdamW(_parameter_groups(self.model, config.weight_decay), lr=config.lr)
        dev = self.device
        self.xs = torch.as_tensor(self.data.xs, device=dev)
        self.xg = torch.as_tensor(self.data.xg, device=dev)
        self.ss = torch.as_tensor(self.data.speed_s, device=dev)
        self.sg = torch.as_tensor(self.data.speed_g, device=dev)
        length = math.sqrt(scene.dof)
        dist = (self.xg - self.xs).norm(dim=-1)
        self.weights = ((length - dist) / length).clamp(0.2, 0.95)
        s_low = scene.d_min / scene.d_max + 1e-4
        self.both_free = (self.ss > s_low) & (self.sg > s_low) & (dist > config.min_pair_distance)
        # sampling weights live on the CPU (the generator does), computed once, not every step
        self.speed_weights = self.weights.cpu()
        self.constraint_weights = (self.weights * self.both_free.float()).cpu()
        self.generator = torch.Generator(device="cpu").manual_seed(config.seed)
        self.step = 0
        self.total_steps = config.steps if config.minutes is None else None
        self.elapsed = 0.0
        self.clock_from: tuple[float, float] | None = None
        """A wall-clock run's (progress, elapsed seconds) when its constraints came on: from there its
        progress runs on the clock, to the budget's end (``progress_fraction``)."""
        self.history: list[dict] = []
        self.rollbacks = 0
        self.prev_block_loss: float | None = None
        self.snapshots: deque = deque(maxlen=3)
        self.constraint_stats = {"waypoints": 0, "kept": 0}
        pc = isinstance(self.objective, PCObjective)
        use_anchors = pc and config.anchor_weight > 0 and anchors is not None and len(anchors)
        self.anchor_xs = torch.as_tensor(anchors.xs, device=dev) if use_anchors else None
        self.anchor_xg = torch.as_tensor(anchors.xg, device=dev) if use_anchors else None
        self.anchor_time = torch.as_tensor(anchors.time, device=dev) if use_anchors else None
        self.anchor_slack = (anchors.slack if use_anchors and anchors.slack is not None else config.anchor_slack)
        use_directions = (pc and config.direction_weight > 0 and directions is not None
                          and len(directions))
        self.direction_data = (tuple(torch.as_tensor(a, device=dev) for a in
                                     (directions.xs, directions.xg, directions.direction)) if use_directions else None)
        use_bellman = pc and config.bellman_weight > 0 and bellman is not None and len(bellman)
        # the tables stay on the CPU (indexed by the CPU generator's draws); rows go to the device
        self.bellman = ({name: torch.as_tensor(getattr(bellman, name)) for name in
                         ("x", "neighbors", "cost", "near", "component", "states")} if use_bellman else None)
        # the config records the weights the loss uses: a roadmap term without its data (no roadmap
        # given, or another method) reads 0, so that a manifest never shows a weight that was unused
        unused = {name: 0.0 for name, used in (("anchor_weight", use_anchors), ("direction_weight", use_directions),
                                               ("bellman_weight", use_bellman)) if not used and getattr(config, name)}
        if unused:
            self.config = dataclasses.replace(config, **unused)

    # ------------------------------------------------------------ schedule
    def lr_at(self, step: int) -> float:
        c = self.config
        if step < c.warmup_steps:
            return c.lr * (step + 1) / c.warmup_steps
        if self.clock_from is not None:
            p = self.progress_fraction()
        else:
            total = self.total_steps or c.steps
            p = min(1.0, (step - c.warmup_steps) / max(1, total - c.warmup_steps))
            if c.minutes is not None:  # a slower machine still finishes the schedule in time
                p = max(p, min(1.0, self.elapsed / (60.0 * c.minutes)))
        return c.lr_min + 0.5 * (c.lr - c.lr_min) * (1 + math.cos(math.pi * p))

    def progress_fraction(self) -> float:
        """Training progress in [0, 1]: by steps, or by wall time when that runs out first. A wall-clock
        run whose constraints are on goes on the clock from there (``clock_from``): its progress runs
        linearly from where it was to 1 at the budget's end, whatever the estimate of its step count
        said, so the budget is used and the schedule stays continuous."""
        c = self.config
        if c.minutes is not None and self.clock_from is not None:
            p0, t0 = self.clock_from
            budget = 60.0 * c.minutes
            by_clock = p0 + (1.0 - p0) * (self.elapsed - t0) / max(1e-9, budget - t0)
            return min(1.0, max(by_clock, self.step / max(1, c.steps)))
        by_steps = self.step / max(1, self.total_steps or c.steps)
        if c.minutes is None:
            return by_steps  # deterministic for a given seed
        return max(by_steps, self.elapsed / (60.0 * c.minutes))

    def constraints_on(self) -> bool:
        if not self.objective.constrained:
            return False
        if self.clock_from is not None:
            return True
        progress = self.progress_fraction()
        on = progress >= self.config.constraint_start
        if on and self.config.minutes is not None:  # latched: from here the run goes on the clock
            self.clock_from = (progress, self.elapsed)
        return on

    def _step_bound(self) -> int:
        """The step the loop runs to: the estimate, or, for a run on the clock, the cap (its budget
        ends it)."""
        if self.clock_from is not None:
            return self.config.steps
        return self.total_steps or self.config.steps

    # ---------------------------------------------------------------- step
    def _batch(self, size: int, weights: torch.Tensor):
        """Indices of ``size`` pairs drawn with ``weights`` (a CPU tensor, see ``__init__``)."""
        return torch.multinomial(weights, size, replacement=True, generator=self.generator).to(self.device)

    def train_step(self) -> dict:
        for group in self.optimizer.param_groups:
            group["lr"] = self.lr_at(self.step)
        idx = self._batch(self.config.batch_size, self.speed_weights)
        terms = self.objective.terms(self, idx)
        loss = sum(weight * value for weight, value in terms.values())
        self.optimizer.zero_grad(set_to_none=True)
        self.objective.backward_loss(self, loss).backward()
        self.optimizer.step()
        self.step += 1
        return {"loss": loss.item(), **{k: float(terms[k][1].item()) if k in terms else 0.0 for k in TERMS}}

    # ----------------------------------------------------------- checkpoint
    @property
    def checkpoint_path(self) -> Path:
        return self.run_dir / "checkpoint.pt"

    def state(self) -> dict:
        return {
            "format": CHECKPOINT_FORMAT,
            "scene": self.scene.name, "scene_hash": self.scene.hash,
            "config": self.config.to_dict(),
            "model": self.model.state_dict(), "optimizer": self.optimizer.state_dict(),
            "step": self.step, "total_steps": self.total_steps, "elapsed": self.elapsed,
            "generator": self.generator.get_state(), "torch_rng": torch.get_rng_state(),
            "history": self.history, "rollbacks": self.rollbacks, "prev_block_loss": self.prev_block_loss,
            "constraint_stats": self.constraint_stats, "data_seconds": self.data_seconds,
            "probes": self.probes, "constraint_extra": getattr(self, "_constraint_extra", 0.0),
            "clock_from": self.clock_from,
        }

    @property
    def checkpoint_interval_s(self) -> float:
        """Seconds between checkpoints: ``checkpoint_minutes``, and at most a tenth of a wall-clock
        budget (not under 10 s), so a short run killed midway loses at most a tenth of it."""
        interval = 60.0 * float(self.config.checkpoint_minutes)
        if self.config.minutes is not None:
            interval = min(interval, max(10.0, 6.0 * float(self.config.minutes)))
        return interval

    @property
    def probe_interval_s(self) -> float:
        interval = 60.0 * float(self.config.probe_minutes)
        if self.config.minutes is not None:
            interval = min(interval, max(10.0, 6.0 * float(self.config.minutes)))
        return interval

    def run_probe(self) -> dict:
        """Probe the plain descent now; record it in ``probes`` (with its own time, which counts
        in the training's wall time) and return it."""
        t0 = time.perf_counter()
        result = dict(self.probe(self.model))
        record = {"step": self.step, "time_s": self.elapsed, "constraints_on": self.constraints_on(),
                  "sr": float(result["sr"]),
                  "csr": float(result.get("csr", float("nan"))), "probe_s": time.perf_counter() - t0}
        self.probes.append(record)
        return record

    def plateaued(self) -> bool:
        """Whether the last ``early_stop_patience`` probes, all taken after the constraints switched
        on, failed to raise the best SR seen before them by a point."""
        k = self.config.early_stop_patience
        if not k or not self.constraints_on():
            return False
        window, earlier = self.probes[-k:], self.probes[:-k]
        if len(window) < k or not earlier or not all(p.get("constraints_on", True) for p in window):
            return False
        best_before = max(p["sr"] for p in earlier)
        return all(p["sr"] < best_before + 0.01 for p in window)

    def save_checkpoint(self) -> None:
        with atomic_path(self.checkpoint_path) as tmp:
            torch.save(self.state(), tmp)
        if self.on_checkpoint is not None:
            self.on_checkpoint(self.checkpoint_path)

    def load_checkpoint(self) -> bool:
        """Resume from ``run_dir/checkpoint.pt``; False if there is none."""
        path = self.checkpoint_path
        if not path.exists():
            return False
        state = read_checkpoint(path, self.scene, self.config)
        try:
            self.model.load_state_dict(state["model"])
            self.optimizer.load_state_dict(state["optimizer"])
            self.generator.set_state(state["generator"])
            torch.set_rng_state(state["torch_rng"])
        except Exception as exc:  # noqa: BLE001 - tensors of another network or a damaged file
            raise CheckpointError(f"checkpoint {path} does not fit this run ({first_line(exc, 160)})") from None
        self.step, self.elapsed = state["step"], state["elapsed"]
        # in steps mode the (possibly new) --steps wins; a wall-clock run keeps its fixed total
        self.total_steps = state.get("total_steps") if self.config.minutes is not None else self.config.steps
        self.history, self.rollbacks = state["history"], state["rollbacks"]
        self.prev_block_loss = state.get("prev_block_loss")
        self.constraint_stats = state.get("constraint_stats") or {"waypoints": 0, "kept": 0}
        self.probes = list(state.get("probes") or [])
        self._constraint_extra = float(state.get("constraint_extra") or 0.0)
        clock = state.get("clock_from") if self.config.minutes is not None else None
        self.clock_from = (float(clock[0]), float(clock[1])) if clock is not None else None
        return True

    # ------------------------------------------------------------------ run
    def _fix_total_steps(self, seconds_per_step: float) -> None:
        c = self.config
        if self.total_steps is not None:
            return
        extra = 0.0
        if self.objective.constrained:  # constraint steps cost more: time one and weight the two phases
            t0 = time.perf_counter()
            self.objective.constraint_terms(self)[0].item()
            extra = time.perf_counter() - t0
        self._constraint_extra = extra
        frac = c.constraint_start if self.objective.constrained else 1.0
        per_step = seconds_per_step * frac + (seconds_per_step + extra) * (1 - frac)
        budget = c.minutes * 60.0 - self.elapsed
        self.total_steps = int(max(self.step + 1, min(c.steps, self.step + budget / per_step)))

    def _extend_total_steps(self, seconds_per_step: float) -> None:
        """With a wall-clock budget, in the first half of the run: raise ``total_steps`` when the
        steps have become faster than the early estimate (a job that shared the cores at the start
        finished), so the budget is used; never lowers it (a slower run ends at the budget)."""
        c = self.config
        if c.minutes is None or self.total_steps is None or self.step >= 0.5 * self.total_steps:
            return
        frac = c.constraint_start if self.objective.constrained else 1.0
        extra = getattr(self, "_constraint_extra", 0.0)
        remaining = c.minutes * 60.0 - self.elapsed
        # (frac T - s) a + (1 - frac) T (a + extra) = remaining time, solved for T
        total = (remaining + self.step * seconds_per_step) / (seconds_per_step + (1 - frac) * extra)
        if total > 1.05 * self.total_steps:
            self.total_steps = int(min(c.steps, total))

    def fit(self, *, stop_at: int | None = None) -> dict:
        """Train until ``total_steps`` (or the wall-clock budget); returns the run summary.

        Ctrl-C writes a checkpoint before it stops the run.

        Args:
            stop_at: stop (and checkpoint) at this step, as an interruption would.
        """
        try:
            return self._fit(stop_at)
        except KeyboardInterrupt:
            self.save_checkpoint()
            raise

    def _fit(self, stop_at: int | None) -> dict:
        c = self.config
        last_ckpt = last_probe = time.perf_counter()
        block: list[float] = []
        block_parts: list[tuple[float, float]] = []
        bar = tqdm(total=self.total_steps or c.steps, initial=self.step, desc=f"{c.method} {self.scene.name}",
                   disable=not self.progress, dynamic_ncols=True)
        session_start = time.perf_counter()
        elapsed_at_start = self.elapsed
        probe_t0, probe_step = None, None
        block_t0 = None  # start of the current block (after the first one: a clean rate measurement)
        if not self.snapshots:  # a rollback before the first block boundary has somewhere to go
            self.snapshots.append((self.step, copy.deepcopy(self.model.state_dict()),
                                   copy.deepcopy(self.optimizer.state_dict())))
        while self.step < self._step_bound():
            if self.total_steps is None and self.step >= 5 and probe_t0 is None:
                probe_t0, probe_step = time.perf_counter(), self.step
            if self.total_steps is None and probe_t0 is not None and self.step - probe_step >= 20:
                self._fix_total_steps((time.perf_counter() - probe_t0) / (self.step - probe_step))
                bar.total = self.total_steps
            if self.step % c.block_steps == 0:
                self.snapshots.append((self.step, copy.deepcopy(self.model.state_dict()),
                                       copy.deepcopy(self.optimizer.state_dict())))
            stats = self.train_step()
            if not math.isfinite(stats["loss"]):
                self._rollback("non-finite loss")
                block, block_parts = [], []
                continue
            block.append(stats["loss"])
            block_parts.append((stats["speed"], stats["anchor"], stats["direction"], stats["bellman"]))
            bar.update(1)
            if len(block) >= c.block_steps:
                if block_t0 is not None and not self.constraints_on():
                    self._extend_total_steps((time.perf_counter() - block_t0) / len(block))
                    bar.total = self.total_steps or c.steps
                elif block_t0 is not None and self.clock_from is not None:  # the bar's total: the clock's
                    per_step = (time.perf_counter() - block_t0) / len(block)
                    left = max(0.0, 60.0 * c.minutes - self.elapsed)
                    bar.total = int(min(c.steps, self.step + left / max(per_step, 1e-9)))
                mean = float(np.mean(block))
                spike = self.prev_block_loss is not None and mean > c.rollback_ratio * self.prev_block_loss
                if spike and len(self.snapshots) >= 2:
                    self._rollback(f"loss {mean:.3f} > {c.rollback_ratio} x {self.prev_block_loss:.3f}")
                else:
                    self.prev_block_loss = mean
                    parts = np.mean(block_parts, axis=0)
                    self.history.append({"step": self.step, "loss": mean, "speed_loss": float(parts[0]),
                                         "anchor_loss": float(parts[1]), "direction_loss": float(parts[2]),
                                         "bellman_loss": float(parts[3]),
                                         "lr": self.lr_at(self.step),
                                         "time_s": self.elapsed + time.perf_counter() - session_start})
                bar.set_postfix(loss=f"{mean:.4f}", lr=f"{self.lr_at(self.step):.1e}",
                                pc="on" if self.constraints_on() else "off",
                                **({"probe_sr": f"{self.probes[-1]['sr']:.0%}"} if self.probes else {}))
                block, block_parts = [], []
                block_t0 = time.perf_counter()
            self.elapsed = elapsed_at_start + time.perf_counter() - session_start
            if c.minutes is not None and self.elapsed > c.minutes * 60.0:
                break
            if stop_at is not None and self.step >= stop_at:
                break
            if self.probe is not None and time.perf_counter() - last_probe > self.probe_interval_s:
                record = self.run_probe()
                last_probe = time.perf_counter()
                bar.set_postfix(loss=f"{self.prev_block_loss or float('nan'):.4f}", probe_sr=f"{record['sr']:.0%}",
                                pc="on" if self.constraints_on() else "off")
                if self.plateaued():
                    self.early_stopped = self.step
                    tqdm.write(f"{c.method} {self.scene.name}: early stop at step {self.step}: the probe's SR "
                               f"({record['sr']:.0%}) has not risen for {c.early_stop_patience} probes")
                    break
            if time.perf_counter() - last_ckpt > self.checkpoint_interval_s:
                self.save_checkpoint()
                last_ckpt = time.perf_counter()
        bar.close()
        self.elapsed = elapsed_at_start + time.perf_counter() - session_start
        self.save_checkpoint()
        final_speed = next((h["speed_loss"] for h in reversed(self.history) if "speed_loss" in h), None)
        trivial = self.trivial_speed_loss()
        learned = final_speed is not None and final_speed < (1.0 - TRIVIAL_MARGIN) * trivial
        if final_speed is not None and not learned:
            warnings.warn(f"{c.method} on {self.scene.name}: the final speed loss {final_speed:.3f} is within "
                          f"{100 * TRIVIAL_MARGIN:.0f} % of the loss of a field of speed 1 everywhere ({trivial:.3f}): "
                          "the field has learned little of the scene", stacklevel=2)
        return {"steps": self.step, "wall_time_s": self.elapsed, "rollbacks": self.rollbacks,
                "final_loss": next((h["loss"] for h in reversed(self.history) if "loss" in h), None),
                "final_speed_loss": final_speed, "trivial_speed_loss": trivial, "learned_beyond_trivial": learned,
                "data_seconds": self.data_seconds, "constraint_stats": self.constraint_stats,
                "probes": self.probes, "early_stopped_at": self.early_stopped}

    def trivial_speed_loss(self) -> float:
        """The speed loss, over the whole training set as the batches draw it, of the trivial field
        T = |g - s| (speed 1 everywhere): what a field that learned nothing of the scene scores."""
        ones = torch.ones_like(self.ss)
        weights = self.speed_weights.to(self.ss.device, self.ss.dtype)
        return float(speed_loss(ones, ones, self.ss, self.sg, weights=weights))

    def _rollback(self, reason: str) -> None:
        step, model_state, opt_state = self.snapshots[0] if len(self.snapshots) < 2 else self.snapshots[-2]
        self.model.load_state_dict(model_state)
        self.optimizer.load_state_dict(opt_state)
        self.rollbacks += 1
        self.history.append({"step": self.step, "rollback_to": step, "reason": reason})

    def write_log(self, summary: dict) -> None:
        write_json_atomic(self.run_dir / "summary.json", summary, indent=2, default=str)


def _parameter_groups(model: TimeField, weight_decay: float) -> list[dict]:
    """AdamW groups: the network's weights decay; feature-grid tables do not (a cell that few
    samples reach would otherwise be pulled to zero between its visits, as Instant-NGP notes)."""
    grid = {id(p) for p in model.grid.parameters()} if model.grid is not None else set()
    groups = [{"params": [p for p in model.parameters() if id(p) not in grid], "weight_decay": weight_decay}]
    if grid:  # one group without grids, as checkpoints of the paper's network hold
        groups.append({"params": [p for p in model.parameters() if id(p) in grid], "weight_decay": 0.0})
    return groups
