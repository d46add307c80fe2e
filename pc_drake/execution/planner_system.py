"""``PlannerSystem``: a trained time-field planner as a Drake ``LeafSystem``.

Ports
    inputs:  ``goal`` (dof, optional: connect it, or give a fixed sequence of goals),
             ``state`` (measured [q; v], 2 dof, optional: plan from where the robot is).
    outputs: ``trajectory`` (abstract: the current Drake ``Trajectory`` of q, in simulation time),
             ``desired_state`` ([q; v] of that trajectory at the current time, 2 dof),
             ``status`` ([code, goal index, plans made]; codes in ``PlannerStatus``).

Planning happens in unrestricted-update events only: at initialization, and in a periodic
check (``check_period``) when the goal input changed or, for a goal sequence, when the current
motion has finished. Outputs only evaluate the stored trajectory. A goal that is invalid
(wrong size, NaN, outside the limits, in collision) or a failed plan sets the status and holds
the arm where it is; nothing is raised inside the simulator loop.
"""

from __future__ import annotations

import logging
import time
from dataclasses import dataclass, field
from enum import IntEnum

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.systems.framework import BasicVector, LeafSystem

from pc_drake.errors import ConfigurationError, PcDrakeError
from pc_drake.execution.timing import TimingConfig, parameterize_path, shift_trajectory

__all__ = ["PlannerSystem", "PlannerStatus", "PlanRecord"]

LOG = logging.getLogger("pc_drake")


class PlannerStatus(IntEnum):
    IDLE = 0
    """No goal yet."""
    EXECUTING = 1
    """A trajectory is being followed."""
    REACHED = 2
    """The current trajectory has ended at its goal."""
    FAILED = -1
    """The planner found no collision-free path; the arm holds."""
    BAD_GOAL = -2
    """The goal is invalid (size, NaN, limits, collision); the arm holds."""


@dataclass
class PlanRecord:
    """One planning event."""

    goal_index: int
    goal: list
    t_start: float
    """Simulation time at which the motion starts."""
    status: int
    reason: str = ""
    plan_time_s: float = 0.0
    """Wall time of planning (time field + exact check + adaptive replanning)."""
    timing_time_s: float = 0.0
    """Wall time of shortcutting, smoothing and Toppra."""
    path_length: float = 0.0
    duration: float = 0.0
    replanned: bool = False
    waypoints: list = field(default_factory=list)
    """The planner's path (rad)."""


@dataclass
class _State:
    """The system's abstract state (Drake deep-copies it)."""

    trajectory: object = None
    goal: np.ndarray | None = None
    goal_index: int = -1
    status: int = PlannerStatus.IDLE
    hold_q: np.ndarray | None = None
    records: list = field(default_factory=list)


def _hold(q: np.ndarray, t: float):
    from pydrake.trajectories import PiecewisePolynomial

    return PiecewisePolynomial.ZeroOrderHold([t, t + 1.0], np.repeat(np.asarray(q, float)[:, None], 2, axis=1))


class PlannerSystem(LeafSystem):
    """A trained planner in a Drake diagram (see the module docs for ports and events).

    Args:
        planner: a ``TimeFieldPlanner``.
        goals: a sequence of goals executed one after another (when ``goal`` is not connected).
        q_initial: the start when the ``state`` input is not connected.
        timing: ``TimingConfig`` of the time parameterization.
        check_period: seconds between checks of the goal input / end of motion.
        dwell: seconds to wait at a goal before the next one of the sequence.
    """

    def __init__(self, planner, *, goals=None, q_initial=None, timing: TimingConfig | None = None,
                 check_period: float = 0.02, dwell: float = 0.25):
        super().__init__()
        self.planner = planner
        self.scene = planner.scene
        self.dof = self.scene.dof
        self.timing = timing or TimingConfig()
        self.dwell = float(dwell)
        if check_period <= 0:
            raise ConfigurationError("check_period must be positive")
        self.goals = None if goals is None else [np.asarray(g, dtype=float) for g in goals]
        if self.goals is not None and len(self.goals) == 0:
            raise ConfigurationError("goals is empty")
        self.q_initial = None if q_initial is None else self.scene.validate_q(q_initial, name="q_initial",
                                                                              check_limits=False)
        self.set_name("pc_drake_planner")
        self._goal_port = self.DeclareVectorInputPort("goal", self.dof)
        self._state_port = self.DeclareVectorInputPort("state", 2 * self.dof)
        self._state_index = self.DeclareAbstractState(AbstractValue.Make(_State()))
        self.DeclareAbstractOutputPort("trajectory", lambda: AbstractValue.Make(None), self._calc_trajectory)
        self.DeclareVectorOutputPort("desired_state", BasicVector(2 * self.dof), self._calc_desired,
                                     prerequisites_of_calc={self.abstract_state_ticket(self._state_index),
                                                            self.time_ticket()})
        self.DeclareVectorOutputPort("status", BasicVector(3), self._calc_status,
                                     prerequisites_of_calc={self.abstract_state_ticket(self._state_index)})
        self.DeclareInitializationUnrestrictedUpdateEvent(self._update)
        self.DeclarePeriodicUnrestrictedUpdateEvent(check_period, 0.0, self._update)

    # ------------------------------------------------------------ accessors
    def get_goal_input_port(self):
        return self._goal_port

    def get_state_input_port(self):
        return self._state_port

    def get_trajectory_output_port(self):
        return self.GetOutputPort("trajectory")

    def get_desired_state_output_port(self):
        return self.GetOutputPort("desired_state")

    def get_status_output_port(self):
        return self.GetOutputPort("status")

    def records(self, context) -> list[PlanRecord]:
        """Every planning event so far (in this context)."""
        return list(self._get(context).records)

    def current_status(self, context) -> PlannerStatus:
        return PlannerStatus(self._get(context).status)

    def finished(self, context) -> bool:
        """The last goal (of the sequence, or the goal input's latest) is reached or was given up on."""
        st = self._get(context)
        if st.status in (PlannerStatus.IDLE, PlannerStatus.EXECUTING):
            return False
        return self.goals is None or st.goal_index >= len(self.goals) - 1

    def _get(self, context) -> _State:
        return context.get_abstract_state(self._state_index).get_value()

    # --------------------------------------------------------------- events
    def _measured_q(self, context) -> np.ndarray | None:
        if self._state_port.HasValue(context):
            return np.asarray(self._state_port.Eval(context), dtype=float)[: self.dof]
        return None

    def _update(self, context, state) -> None:
        st: _State = state.get_mutable_abstract_state(self._state_index).get_value()
        t = context.get_time()
        if st.hold_q is None:  # first event: where the arm starts
            q0 = self._measured_q(context)
            if q0 is None:
                q0 = self.q_initial
            if q0 is None:
                raise ConfigurationError("PlannerSystem needs the 'state' input connected or q_initial")
            st.hold_q = np.asarray(q0, dtype=float)
            st.trajectory = _hold(st.hold_q, t)
        if st.status == PlannerStatus.EXECUTING and t >= st.trajectory.end_time():
            st.status = PlannerStatus.REACHED
        if self._goal_port.HasValue(context):
            goal = np.asarray(self._goal_port.Eval(context), dtype=float)
            same = st.goal is not None and goal.shape == st.goal.shape and np.allclose(goal, st.goal, atol=1e-9,
                                                                                        equal_nan=True)
            if not same:
                st.goal = goal.copy()
                self._plan(st, context, goal, st.goal_index + 1)
        elif self.goals is not None:
            nxt = st.goal_index + 1
            idle = st.status == PlannerStatus.IDLE
            # after a goal is reached, or given up on, the sequence goes on to the next one
            settled = st.status in (PlannerStatus.REACHED, PlannerStatus.FAILED, PlannerStatus.BAD_GOAL)
            done_dwelling = settled and t >= st.trajectory.start_time() + self._motion_time(st) + self.dwell
            if nxt < len(self.goals) and (idle or done_dwelling):
                st.goal = self.goals[nxt]
                self._plan(st, context, self.goals[nxt], nxt)
        state.get_mutable_abstract_state(self._state_index).set_value(st)

    @staticmethod
    def _motion_time(st: _State) -> float:
        """Length of the current motion (0 for a hold)."""
        if st.status in (PlannerStatus.FAILED, PlannerStatus.BAD_GOAL):
            return 0.0
        return st.trajectory.end_time() - st.trajectory.start_time()

    def _start_q(self, st: _State, context) -> np.ndarray:
        """Plan from the measured configuration when it is free, else from the commanded one."""
        t = context.get_time()
        commanded = _eval(st.trajectory, t)[0]
        measured = self._measured_q(context)
        if measured is not None and bool(self.scene.is_free(measured)):
            within = np.all(measured >= self.scene.q_min) and np.all(measured <= self.scene.q_max)
            if within:
                return measured
        return commanded

    def _plan(self, st: _State, context, goal, index: int) -> None:
        t = context.get_time()
        st.goal_index = index
        q_start = self._start_q(st, context)
        record = PlanRecord(goal_index=index, goal=np.asarray(goal, float).ravel().tolist(), t_start=t,
                            status=int(PlannerStatus.FAILED))
        try:
            goal = self.scene.validate_q(goal, name="goal")
            if goal.ndim != 1:
                raise ConfigurationError(f"goal must have {self.dof} values")
            if not self.scene.is_free(goal):
                raise ConfigurationError("goal is in collision")
        except PcDrakeError as exc:
            record.status, record.reason = int(PlannerStatus.BAD_GOAL), str(exc)
            self._hold_here(st, q_start, t, PlannerStatus.BAD_GOAL)
            LOG.warning("planner: goal %d rejected at t=%.2fs: %s; holding position", index, t, exc)
            st.records.append(record)
            return
        t0 = time.perf_counter()
        try:
            result = self.planner.plan(q_start, goal)
        except PcDrakeError as exc:
            result = None
            record.reason = str(exc)
        record.plan_time_s = time.perf_counter() - t0
        if result is None or not result.success:
            record.reason = record.reason or result.reason
            self._hold_here(st, q_start, t, PlannerStatus.FAILED)
            LOG.warning("planner: no path to goal %d at t=%.2fs (%s); holding position", index, t, record.reason)
            st.records.append(record)
            return
        record.path_length, record.replanned = float(result.length), bool(result.replanned)
        record.waypoints = np.asarray(result.path).tolist()
        t1 = time.perf_counter()
        try:
            timed = parameterize_path(self.scene, result.path, self.timing)
        except PcDrakeError as exc:
            record.reason = f"time parameterization failed: {exc}"
            self._hold_here(st, q_start, t, PlannerStatus.FAILED)
            LOG.warning("planner: %s; holding position", record.reason)
            st.records.append(record)
            return
        record.timing_time_s = time.perf_counter() - t1
        record.duration = timed.duration
        record.status = int(PlannerStatus.EXECUTING)
        st.trajectory = shift_trajectory(timed.trajectory, t - timed.trajectory.start_time())
        st.status = PlannerStatus.EXECUTING
        st.hold_q = np.asarray(goal, dtype=float)
        st.records.append(record)
        LOG.info("planner: goal %d planned in %.0f ms (length %.2f rad, %.2f s motion)", index,
                 1e3 * record.plan_time_s, record.path_length, record.duration)

    def _hold_here(self, st: _State, q: np.ndarray, t: float, status: PlannerStatus) -> None:
        st.hold_q = np.asarray(q, dtype=float)
        st.trajectory = _hold(st.hold_q, t)
        st.status = status

    # -------------------------------------------------------------- outputs
    def _calc_trajectory(self, context, output) -> None:
        output.set_value(self._get(context).trajectory)

    def _calc_desired(self, context, output) -> None:
        st = self._get(context)
        if st.trajectory is None:  # before initialization
            q = self.q_initial if self.q_initial is not None else np.zeros(self.dof)
            output.SetFromVector(np.r_[q, np.zeros(self.dof)])
            return
        q, v = _eval(st.trajectory, context.get_time())
        output.SetFromVector(np.r_[q, v])

    def _calc_status(self, context, output) -> None:
        st = self._get(context)
        output.SetFromVector([float(st.status), float(st.goal_index), float(len(st.records))])



def _eval(traj, t: float) -> tuple[np.ndarray, np.ndarray]:
    """q and v of a trajectory at ``t``, held (zero velocity) outside its time span."""
    if t <= traj.start_time():
        return np.asarray(traj.value(traj.start_time())).ravel(), np.zeros(traj.rows())
    if t >= traj.end_time():
        return np.asarray(traj.value(traj.end_time())).ravel(), np.zeros(traj.rows())
    return np.asarray(traj.value(t)).ravel(), np.asarray(traj.EvalDerivative(t, 1)).ravel()
