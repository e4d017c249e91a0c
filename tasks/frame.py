"""Frame motion tasks: full pose (SE3), position only, orientation only.

For a frame with world placement ``(R, p)`` and reference ``(R_r, p_r)`` the error is

    e = [ p_r − p ;  log₃(R_r Rᵀ) ]          (world axes, 6-vector [m; rad])

and the task asks the frame's classical acceleration to follow the PD law with feedforward

    J q̈ + J̇ v = a_r + K_P e + K_D (v_r − J v)

where ``J`` is the ``LOCAL_WORLD_ALIGNED`` frame Jacobian, ``v_r`` and ``a_r`` the reference
twist and acceleration ``[linear; angular]`` in world axes at the frame origin. With
exact dynamics and the task satisfied, each row obeys ``ë + K_D ė + K_P e = 0``
(for the rotation rows, to first order in the error).

:class:`PositionTask` keeps rows 0–2, :class:`OrientationTask` rows 3–5.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from .base import ZERO3, Task, check_gain, check_rotation, check_vector

__all__ = ["FrameTask", "PositionTask", "OrientationTask"]


class _FrameMotionTask(Task):
    _rows: slice = slice(0, 6)
    #: ``_offset`` lags ``_vel_ref``/``_acc_ref`` (after a compiled-stack fast update, see :meth:`_fresh_offset`)
    _offset_stale = False

    def __init__(
        self,
        frame: str,
        *,
        kp: float | np.ndarray = 100.0,
        kd: float | np.ndarray | None = None,
        weight: float = 1.0,
        hard: bool = False,
        name: str | None = None,
    ) -> None:
        super().__init__(name or f"{type(self).__name__}:{frame}", weight, hard)
        self.frame = frame
        self.dim = self._rows.stop - self._rows.start
        self._p_ref: np.ndarray | None = None
        self._R_ref = np.eye(3)
        self._vel_ref = np.zeros(6)
        self._acc_ref = np.zeros(6)
        self.set_gains(kp, kd)
        self.error = np.zeros(self.dim)
        self.frame_id = -1

    # ------------------------------------------------------------ settings
    def set_gains(self, kp, kd=None) -> None:
        """``kp`` [1/s²] and ``kd`` [1/s] (scalar or per row); ``kd`` defaults to ``2 √kp``."""
        self.kp = check_gain(f"{self.name} kp", kp, self.dim)
        self.kd = 2.0 * np.sqrt(self.kp) if kd is None else check_gain(f"{self.name} kd", kd, self.dim)
        self._update_offset()

    def set_reference(self, pose: pin.SE3, velocity=None, acceleration=None) -> None:
        """Reference placement (world), twist and acceleration (6-vectors ``[lin; ang]``, world axes).

        For :class:`PositionTask` / :class:`OrientationTask` only the matching part is used.
        """
        if not isinstance(pose, pin.SE3):
            raise TypeError(f"{self.name}: pose must be a pinocchio.SE3, got {type(pose).__name__}")
        p = check_vector(f"{self.name} reference position", np.array(pose.translation), 3)
        self._R_ref = np.ascontiguousarray(check_rotation(f"{self.name} reference rotation", pose.rotation))
        self._p_ref = p
        self._vel_ref = np.zeros(6) if velocity is None else check_vector(f"{self.name} velocity", velocity, 6)
        self._acc_ref = np.zeros(6) if acceleration is None else check_vector(f"{self.name} acceleration", acceleration, 6)
        self._update_offset()

    def set_position_reference(self, position, velocity=None, acceleration=None) -> None:
        """Change only the translational part of the reference (keeps the reference rotation).

        The fast path for trajectories: ``position``, ``velocity``, ``acceleration`` are 3-vectors
        [m, m/s, m/s²] in world axes (velocity and acceleration default to zero).
        """
        if self._p_ref is None:
            raise RuntimeError(f"{self.name}: bind the task to a controller (or set a full reference) first")
        if self._rows.start >= 3:
            raise TypeError(f"{self.name}: an orientation task has no position reference")
        core = self._core
        # compiled stack: one call checks the values and updates its copy and this task's
        if core is not None and core.tick.frame_position(self._core_i, self, position, velocity, acceleration):
            return
        p = check_vector(f"{self.name} position", position, 3)
        v = ZERO3 if velocity is None else check_vector(f"{self.name} velocity", velocity, 3)
        a = ZERO3 if acceleration is None else check_vector(f"{self.name} acceleration", acceleration, 3)
        self._p_ref = p
        self._vel_ref[:3] = v
        self._acc_ref[:3] = a
        # the translational rows of the offset a_r + K_D v_r
        kd = self.kd[:3]
        off = kd * v
        off += a
        self._offset[:3] = off
        if self._core is not None:
            self._core.push_frame_position(self)

    def set_orientation_reference(self, rotation, angular_velocity=None, angular_acceleration=None) -> None:
        """Change only the rotational part of the reference: a 3×3 matrix or a unit
        ``pinocchio.Quaternion`` (world), angular velocity and acceleration 3-vectors (world axes)."""
        if self._p_ref is None:
            raise RuntimeError(f"{self.name}: bind the task to a controller (or set a full reference) first")
        R = check_rotation(f"{self.name} orientation", rotation)
        w = ZERO3 if angular_velocity is None else check_vector(f"{self.name} angular velocity", angular_velocity, 3)
        dw = ZERO3 if angular_acceleration is None else check_vector(f"{self.name} angular acceleration",
                                                                       angular_acceleration, 3)
        self._R_ref = np.ascontiguousarray(R)
        self._vel_ref[3:] = w
        self._acc_ref[3:] = dw
        self._update_offset()

    def _update_offset(self) -> None:
        # b = (a_r + K_D v_r) + K_P e − K_D J v − J̇ v: the bracket changes only with reference/gains
        if self._acc_ref is not None and hasattr(self, "kd"):
            self._refresh_offset()
            if self._core is not None:
                self._core.push(self)

    def _refresh_offset(self) -> None:
        rows = self._rows
        self._offset = self._acc_ref[rows] + self.kd * self._vel_ref[rows]
        self._offset_stale = False

    def _fresh_offset(self) -> np.ndarray:
        """``a_r + K_D v_r`` (rows of the task), recomputed if a fast update left it behind."""
        if self._offset_stale:
            self._refresh_offset()
        return self._offset

    @property
    def reference(self) -> pin.SE3 | None:
        """The reference placement (a copy)."""
        return None if self._p_ref is None else pin.SE3(self._R_ref, self._p_ref)

    # ------------------------------------------------------------ binding
    def bind(self, robot, dt: float) -> None:
        self.frame_id = robot.frame_id(self.frame)
        self.nv = robot.nv
        if self._p_ref is None:
            # default reference: the frame's placement at the robot's home configuration
            data = robot.model.createData()
            pin.framesForwardKinematics(robot.model, data, robot.q_home)
            self.set_reference(data.oMf[self.frame_id])

    # ------------------------------------------------------------ rows
    def _error(self, oMf: pin.SE3) -> np.ndarray:
        e = np.empty(6)
        e[:3] = self._p_ref - oMf.translation
        e[3:] = pin.log3(self._R_ref @ oMf.rotation.T)
        return e

    def compute(self, rd) -> None:
        fid = self.frame_id
        e = self._error(rd.frame_placement(fid))
        J = rd.frame_jacobian(fid)
        drift = rd.frame_drift(fid)
        if self.dim != 6:
            J = J[self._rows]
            drift = drift[self._rows]
        self.error = e
        self.A_qdd = J
        # b = K_P e + (a_r + K_D v_r) − K_D (J v) − J̇ v
        b = self.kp * e
        b += self._fresh_offset()
        b -= drift
        Jv = J @ rd.v
        Jv *= self.kd
        b -= Jv
        self.b = b


class FrameTask(_FrameMotionTask):
    """Full pose of a frame (6 rows: position then orientation, world axes)."""

    _rows = slice(0, 6)


class PositionTask(_FrameMotionTask):
    """Position of a frame origin (3 rows, world axes)."""

    _rows = slice(0, 3)

    def _error(self, oMf: pin.SE3) -> np.ndarray:
        return self._p_ref - oMf.translation


class OrientationTask(_FrameMotionTask):
    """Orientation of a frame (3 rows: rotation-vector error, world axes)."""

    _rows = slice(3, 6)

    def _error(self, oMf: pin.SE3) -> np.ndarray:
        return pin.log3(self._R_ref @ oMf.rotation.T)
