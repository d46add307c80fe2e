"""From a geometric path to a timed trajectory within the robot's velocity/acceleration limits.

Steps (each verified by the scene's exact Drake checker):
1. **Shortcutting**: random pairs of points on the path are joined by a straight segment
   when that segment is free (exact check at ``path_resolution``).
2. **Smoothing**: a shape-preserving cubic (``PiecewisePolynomial.CubicShapePreserving``,
   zero end derivatives) through the waypoints, parameterized by chord length. The curve is
   sampled finer than ``path_resolution`` and checked; if it leaves free space the knots are
   refined (the curve then hugs the checked polyline), a few times at most. If no smooth curve
   passes, the fallback stops at every waypoint: straight segments, each timed on its own.
3. **Time parameterization**: Drake's ``Toppra`` (time-optimal path parameterization) with
   joint velocity and acceleration limits; the result is Drake's
   ``PathParameterizedTrajectory`` (or a ``CompositeTrajectory`` of those for the fallback).

Velocity limits come from the plant (URDF/SDFormat), scaled; the model files carry no
acceleration limits, so a configured default is used.
"""

from __future__ import annotations

import copy
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np

from pc_drake.errors import ConfigurationError, PcDrakeError
from pc_drake.settings import COUNT, NON_NEGATIVE_INT, POSITIVE, check_fields
from pc_drake.planning.shortcut import partial_shortcuts

if TYPE_CHECKING:
    from pc_drake.scene.scene import Scene

__all__ = ["TimingConfig", "TimedPath", "shortcut_path", "smooth_path", "parameterize_path", "joint_limits",
           "sample_trajectory", "shift_trajectory"]


@dataclass
class TimingConfig:
    """How a path becomes a trajectory."""

    velocity_scale: float = 0.8
    """Fraction of the plant's joint velocity limits to use."""
    default_velocity: float = 1.5
    """rad/s for a joint whose model gives no finite velocity limit."""
    acceleration: float = 3.0
    """rad/s^2 limit for every joint (the model files give none)."""
    shortcut_iterations: int = 60
    """Random shortcut attempts (0 keeps the planner's path)."""
    max_refinements: int = 4
    """Knot refinements of the smooth curve before falling back to stop-at-waypoints."""
    check_oversampling: int = 2
    """The smooth curve is sampled this many times finer than the scene's path resolution."""
    seed: int = 0

    def __post_init__(self) -> None:
        check_fields(self, {"velocity_scale": POSITIVE, "default_velocity": POSITIVE, "acceleration": POSITIVE,
                            "shortcut_iterations": NON_NEGATIVE_INT, "max_refinements": NON_NEGATIVE_INT,
                            "check_oversampling": COUNT, "seed": NON_NEGATIVE_INT}, "TimingConfig.")


@dataclass(kw_only=True)
class TimedPath:
    """A trajectory and how it was made."""

    trajectory: object
    """Drake ``Trajectory`` of q (rad); starts at t = 0."""
    waypoints: np.ndarray
    """The (shortcut) waypoints the curve passes through."""
    smooth: bool
    """False when the stop-at-waypoints fallback was used."""
    velocity_limits: np.ndarray
    acceleration_limits: np.ndarray
    refinements: int = 0
    checked_samples: int = 0
    info: dict = field(default_factory=dict)

    @property
    def duration(self) -> float:
        return float(self.trajectory.end_time() - self.trajectory.start_time())


def joint_limits(plant, config: TimingConfig) -> tuple[np.ndarray, np.ndarray]:
    """(velocity, acceleration) limits per joint, positive."""
    v = np.asarray(plant.GetVelocityUpperLimits(), dtype=float)
    v = np.where(np.isfinite(v) & (v > 0), v * config.velocity_scale, config.default_velocity)
    a = np.asarray(plant.GetAccelerationUpperLimits(), dtype=float)
    a = np.where(np.isfinite(a) & (a > 0), np.minimum(a, config.acceleration), config.acceleration)
    return v, a


def shortcut_path(scene: Scene, path: np.ndarray, iterations: int, rng: np.random.Generator) -> np.ndarray:
    """Random partial shortcuts (``pc_drake.planning.shortcut``), free by the exact check; never longer than ``path``."""
    return partial_shortcuts(scene, path, iterations, rng)


def _refine(points: np.ndarray) -> np.ndarray:
    mids = 0.5 * (points[:-1] + points[1:])
    out = np.empty((2 * len(points) - 1, points.shape[1]))
    out[0::2], out[1::2] = points, mids
    return out


def _spline(points: np.ndarray):
    from pydrake.trajectories import PiecewisePolynomial

    breaks = np.r_[0.0, np.cumsum(np.linalg.norm(np.diff(points, axis=0), axis=1))]
    # C2 (continuous path acceleration), so Toppra's limits hold between its grid points too
    zero = np.zeros(points.shape[1])
    return PiecewisePolynomial.CubicWithContinuousSecondDerivatives(breaks, points.T, zero, zero)


def _curve_samples(scene: Scene, curve, oversampling: int) -> np.ndarray:
    """Samples of the curve, consecutive ones at most path_resolution / oversampling apart."""
    step = scene.path_resolution / max(1, oversampling)
    n = 64
    while True:
        s = np.linspace(curve.start_time(), curve.end_time(), n)
        pts = np.asarray(curve.vector_values(s)).T
        gap = np.linalg.norm(np.diff(pts, axis=0), axis=1).max() if n > 1 else 0.0
        if gap <= step or n > 2_000_000:
            return pts
        n = int(n * gap / step * 1.1) + 2


def smooth_path(scene: Scene, waypoints: np.ndarray, config: TimingConfig):
    """A smooth collision-free curve through ``waypoints`` or ``None`` (see module docs).

    Returns ``(curve, refinements, checked_samples)``; ``curve`` is ``None`` when every
    refinement left free space.
    """
    points = np.asarray(waypoints, dtype=float)
    checked = 0
    for refinement in range(config.max_refinements + 1):
        curve = _spline(points)
        samples = _curve_samples(scene, curve, config.check_oversampling)
        checked += len(samples)
        lo_ok = np.all(samples >= scene.q_min - 1e-9) and np.all(samples <= scene.q_max + 1e-9)
        if lo_ok and np.all(scene.is_free(samples)):
            return curve, refinement, checked
        points = _refine(points)
    return None, config.max_refinements, checked


def _toppra_once(curve, plant, v: np.ndarray, a: np.ndarray, grid_points: int):
    from pydrake.multibody.optimization import CalcGridPointsOptions, Toppra
    from pydrake.trajectories import PathParameterizedTrajectory

    options = CalcGridPointsOptions()
    options.max_seg_length = max(1e-3, (curve.end_time() - curve.start_time()) / grid_points)
    options.min_points = grid_points
    toppra = Toppra(curve, plant, Toppra.CalcGridPoints(curve, options))
    toppra.AddJointVelocityLimit(-v, v)
    toppra.AddJointAccelerationLimit(-a, a)
    scaling = toppra.SolvePathParameterization()
    if scaling is None:
        raise PcDrakeError("Toppra found no time parameterization for the path")
    return PathParameterizedTrajectory(curve, scaling)


def _limit_ratios(traj, v: np.ndarray, a: np.ndarray, dt: float = 1e-3) -> tuple[float, float]:
    """Largest |qdot|/v and |qddot|/a on a dense time grid (Toppra's path acceleration jumps
    at its grid points, so the peaks sit there; a fine grid finds them)."""
    n = max(400, int((traj.end_time() - traj.start_time()) / dt))
    _, _, qd, qdd = sample_trajectory(traj, n=n)
    return float(np.max(np.abs(qd) / v)), float(np.max(np.abs(qdd) / a))


def _toppra(curve, plant, v: np.ndarray, a: np.ndarray, grid_points: int = 400, attempts: int = 4):
    """Toppra, then a check of the limits between its grid points: Toppra enforces them at the
    grid points only, so where the sampled trajectory overshoots, the limits handed to Toppra
    are tightened by the overshoot and it is solved again."""
    v_in, a_in = v.copy(), a.copy()
    for _ in range(attempts):
        traj = _toppra_once(curve, plant, v_in, a_in, grid_points)
        rv, ra = _limit_ratios(traj, v, a)
        if rv <= 1.0 + 1e-3 and ra <= 1.0 + 1e-3:
            return traj
        v_in = v_in / max(1.0, rv) * 0.995
        a_in = a_in / max(1.0, ra) * 0.99
    return traj


def parameterize_path(scene: Scene, path, config: TimingConfig | None = None) -> TimedPath:
    """A timed, collision-free trajectory along a collision-free ``path`` ``(N, dof)`` (rad).

    Raises ``ConfigurationError`` if the path itself is not collision-free (the exact check).
    """
    from pydrake.trajectories import CompositeTrajectory

    config = config or TimingConfig()
    path = scene.validate_q(np.atleast_2d(path), name="path", check_limits=False)
    if len(path) < 1:
        raise ConfigurationError("path has no waypoints")
    if len(path) == 1:
        path = np.repeat(path, 2, axis=0)
    check = scene.check_path(path)
    if not check.free:
        raise ConfigurationError(f"path collides at segment {check.segment}; only collision-free paths are timed")
    v, a = joint_limits(scene.plant, config)
    rng = np.random.default_rng(config.seed)
    waypoints = shortcut_path(scene, path, config.shortcut_iterations, rng)
    if np.linalg.norm(waypoints[-1] - waypoints[0]) < 1e-9 and len(waypoints) <= 2:
        # start == goal: a zero-length hold
        from pydrake.trajectories import PiecewisePolynomial

        traj = PiecewisePolynomial.ZeroOrderHold([0.0, 1e-3], np.repeat(waypoints[:1].T, 2, axis=1))
        return TimedPath(trajectory=traj, waypoints=waypoints, smooth=True, velocity_limits=v, acceleration_limits=a)
    curve, refinements, checked = smooth_path(scene, waypoints, config)
    if curve is not None:
        return TimedPath(trajectory=_toppra(curve, scene.plant, v, a), waypoints=waypoints, smooth=True, velocity_limits=v,
                         acceleration_limits=a, refinements=refinements, checked_samples=checked)
    # fallback: stop at every waypoint; straight segments are inside the checked polyline
    pieces, t0 = [], 0.0
    for i in range(len(waypoints) - 1):
        seg = _toppra(_spline(waypoints[i:i + 2]), scene.plant, v, a)
        pieces.append(shift_trajectory(seg, t0 - seg.start_time()))
        t0 = pieces[-1].end_time()
    return TimedPath(trajectory=CompositeTrajectory(pieces), waypoints=waypoints, smooth=False, velocity_limits=v,
                     acceleration_limits=a, refinements=refinements, checked_samples=checked)


def shift_trajectory(traj, offset: float):
    """The same trajectory ``offset`` seconds later (PathParameterizedTrajectory or PiecewisePolynomial)."""
    from pydrake.trajectories import CompositeTrajectory, PathParameterizedTrajectory, PiecewisePolynomial

    if offset == 0.0:
        return traj
    if isinstance(traj, PathParameterizedTrajectory):
        scaling = copy.deepcopy(traj.time_scaling())
        scaling.shiftRight(offset)
        return PathParameterizedTrajectory(traj.path(), scaling)
    if isinstance(traj, PiecewisePolynomial):
        out = copy.deepcopy(traj)
        out.shiftRight(offset)
        return out
    if isinstance(traj, CompositeTrajectory):
        return CompositeTrajectory([shift_trajectory(traj.segment(i), offset) for i in range(traj.get_number_of_segments())])
    raise TypeError(f"cannot shift a {type(traj).__name__}")


def sample_trajectory(traj, dt: float = 0.005, *, n: int | None = None):
    """(t, q, qdot, qddot) every ``dt`` seconds, or at ``n`` even times (arrays ``(N,)``, ``(N, dof)`` x3)."""
    if n is None:
        t = np.r_[np.arange(traj.start_time(), traj.end_time(), dt), traj.end_time()]
    else:
        t = np.linspace(traj.start_time(), traj.end_time(), n)
    try:
        d1, d2 = traj.MakeDerivative(1), traj.MakeDerivative(2)
        q, qd, qdd = (np.asarray(x.vector_values(t)).T for x in (traj, d1, d2))
    except (RuntimeError, TypeError):  # trajectories without derivative trajectories
        q = np.array([traj.value(ti).ravel() for ti in t])
        qd = np.array([traj.EvalDerivative(ti, 1).ravel() for ti in t])
        qdd = np.array([traj.EvalDerivative(ti, 2).ravel() for ti in t])
    return t, q, qd, qdd
