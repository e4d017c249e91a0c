"""Frame motion tasks: full pose (SE3), position only, orientation only.

For a frame with world placement ``(R, p)`` and reference ``(R_r, p_r)`` the error is

    e = [ p_r − p ;  log₃(R_r Rᵀ) ]          (world axes, 6-vector [m; rad])

and the task asks the frame's classical acceleration to follow the PD law with feedforward

    J q̈ + J̇ v = a_r + K_P e + K_D (v_r − J v)

where ``J`` is the ``LOCAL_WORLD_ALIGNED`` frame Jacobian, ``v_r`` and ``a_r`` the reference
twist and acceleration ``[linear; angular]`` in world axes at the frame origin. With
exact dynamics and the task satisfied, each row obeys ``ë + K_D ė + K_P e = 0``
(for the rotation rows, to first order in the error).

:class:`PositionTask` keeps rows 0–2, :class:`OrientationTask` rows 3–5. The rows are computed
by the compiled core (``src/qposc_core/tasks/frame.cpp``).
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from osc import _core

from .base import (
    Compiled,
    Task,
    check_gains,
    check_name,
    check_rotation,
    check_vector,
    checked_reference,
    construction_only,
    optional_vector,
)

__all__ = ["FrameTask", "PositionTask", "OrientationTask"]


class _FrameMotionTask(Compiled, Task):
    #: first row and number of rows of ``[linear; angular]`` this task keeps
    _rows = (0, 6)

    def __init__(
        self,
        frame: str,
        *,
        kp: float | np.ndarray = 100.0,
        kd: float | np.ndarray | None = None,
        weight: float = 1.0,
        hard: bool = False,
        priority: int = 1,
        name: str | None = None,
    ) -> None:
        check_name(f"{type(self).__name__}: frame", frame)
        super().__init__(f"{type(self).__name__}:{frame}" if name is None else name, weight, hard,
                         priority=priority,
                         _impl=_core.FrameTask(*self._rows))
        self._frame = frame
        self._has_reference = False
        self.set_gains(kp, kd)

    frame = construction_only("frame", "The controlled frame's name.")

    # ------------------------------------------------------------ settings
    @property
    def kp(self) -> np.ndarray:
        """Stiffness ``K_P`` [1/s²] per row."""
        return self._impl.kp

    @property
    def kd(self) -> np.ndarray:
        """Damping ``K_D`` [1/s] per row."""
        return self._impl.kd

    def set_gains(self, kp, kd=None) -> None:
        """``kp`` [1/s²] and ``kd`` [1/s] (scalar or per row); ``kd`` defaults to ``2 √kp``."""
        n = self._rows[1]
        kp, kd = check_gains(self.name, kp, kd, n)
        self._impl.kp, self._impl.kd = kp, kd

    def set_reference(self, pose: pin.SE3, velocity=None, acceleration=None) -> None:
        """Reference placement (world), twist and acceleration (6-vectors ``[lin; ang]``, world axes).

        For :class:`PositionTask` / :class:`OrientationTask` only the matching part is used.
        """
        if not isinstance(pose, pin.SE3):
            raise TypeError(f"{self.name}: pose must be a pinocchio.SE3, got {type(pose).__name__}")
        p = check_vector(f"{self.name} reference position", np.array(pose.translation), 3)
        R = check_rotation(f"{self.name} reference rotation", pose.rotation)
        vel = optional_vector(f"{self.name} velocity", velocity, 6)
        acc = optional_vector(f"{self.name} acceleration", acceleration, 6)
        impl = self._impl
        impl.p_ref, impl.R_ref, impl.v_ref, impl.a_ref = p, R, vel, acc
        self._has_reference = True

    def set_position_reference(self, position, velocity=None, acceleration=None) -> None:
        """Change only the translational part of the reference (keeps the reference rotation).

        The per-tick path for trajectories: ``position``, ``velocity``, ``acceleration`` are 3-vectors
        [m, m/s, m/s²] in world axes (velocity and acceleration default to zero).
        """
        if not self._has_reference:
            raise RuntimeError(f"{self.name}: bind the task to a controller (or set a full reference) first")
        if self._rows[0] >= 3:
            raise TypeError(f"{self.name}: an orientation task has no position reference")
        impl = self._impl
        # fast: finite float64 (3,) arrays (the compiled call takes no None position: the checked path names it)
        if position is None or not impl.set_position_reference(position, velocity, acceleration):
            impl.set_position_reference(*checked_reference(self.name, position, velocity, acceleration))

    def set_orientation_reference(self, rotation, angular_velocity=None, angular_acceleration=None) -> None:
        """Change only the rotational part of the reference: a 3×3 matrix or a unit
        ``pinocchio.Quaternion`` (world), angular velocity and acceleration 3-vectors (world axes)."""
        if not self._has_reference:
            raise RuntimeError(f"{self.name}: bind the task to a controller (or set a full reference) first")
        if self._rows[0] + self._rows[1] <= 3:
            raise TypeError(f"{self.name}: a position task has no orientation reference")
        R = check_rotation(f"{self.name} orientation", rotation)
        w = optional_vector(f"{self.name} angular velocity", angular_velocity, 3)
        dw = optional_vector(f"{self.name} angular acceleration", angular_acceleration, 3)
        impl = self._impl
        vel, acc = impl.v_ref, impl.a_ref
        vel[3:], acc[3:] = w, dw
        impl.R_ref, impl.v_ref, impl.a_ref = R, vel, acc

    @property
    def reference(self) -> pin.SE3 | None:
        """The reference placement (a copy)."""
        return pin.SE3(self._impl.R_ref, self._impl.p_ref) if self._has_reference else None

    @property
    def reference_velocity(self) -> np.ndarray:
        """The reference twist ``[linear; angular]`` (world axes)."""
        return self._impl.v_ref

    @property
    def reference_acceleration(self) -> np.ndarray:
        """The reference acceleration ``[linear; angular]`` (world axes)."""
        return self._impl.a_ref

    # ------------------------------------------------------------ binding
    @property
    def frame_id(self) -> int:
        return self._impl.fid

    def bind(self, robot, dt: float) -> None:
        self._impl.fid = robot.frame_id(self.frame)
        self._bind_sizes(robot)
        if not self._has_reference:
            # default reference: the frame's placement at the robot's home configuration
            data = robot.model.createData()
            pin.framesForwardKinematics(robot.model, data, robot.q_home)
            self.set_reference(data.oMf[self.frame_id])


class FrameTask(_FrameMotionTask):
    """Full pose of a frame (6 rows: position then orientation, world axes).

    Args:
        frame: the controlled frame's name (resolved at bind); the reference defaults to its placement at
            the robot's ``q_home``.
        kp: stiffness ``K_P`` [1/s²], finite and ≥ 0: a scalar or one per row (6: ``[linear; angular]``,
            world axes).
        kd: damping ``K_D`` [1/s], a scalar or one per row; default ``2 √kp`` (critical).
        weight: cost weight, finite and > 0 (ignored when hard).
        hard: an equality constraint instead of a cost.
        priority: 0 = hard constraint, 1, 2, … = strict levels solved lexicographically (default 1).
        name: the task's name, used in status and errors; default ``"FrameTask:<frame>"``.

    Raises:
        TypeError: when ``frame`` or ``name`` is not a str, a gain or the weight is not made of real numbers,
            or ``hard`` is not a bool.
        ValueError: when ``frame`` or ``name`` is empty, a gain is negative, not finite or of the wrong size,
            the weight is not finite and > 0, or the priority is not an int ≥ 0 (or contradicts ``hard``).
        KeyError: at bind, when ``frame`` is not a frame of the robot.
    """

    _rows = (0, 6)


class PositionTask(_FrameMotionTask):
    """Position of a frame origin (3 rows, world axes).

    Args:
        frame: the controlled frame's name (resolved at bind); the reference defaults to its placement at
            the robot's ``q_home``.
        kp: stiffness ``K_P`` [1/s²], finite and ≥ 0: a scalar or one per row (3: x, y, z of the world axes).
        kd: damping ``K_D`` [1/s], a scalar or one per row; default ``2 √kp`` (critical).
        weight: cost weight, finite and > 0 (ignored when hard).
        hard: an equality constraint instead of a cost.
        priority: 0 = hard constraint, 1, 2, … = strict levels solved lexicographically (default 1).
        name: the task's name, used in status and errors; default ``"PositionTask:<frame>"``.

    Raises:
        TypeError: when ``frame`` or ``name`` is not a str, a gain or the weight is not made of real numbers,
            or ``hard`` is not a bool.
        ValueError: when ``frame`` or ``name`` is empty, a gain is negative, not finite or of the wrong size,
            the weight is not finite and > 0, or the priority is not an int ≥ 0 (or contradicts ``hard``).
        KeyError: at bind, when ``frame`` is not a frame of the robot.
    """

    _rows = (0, 3)


class OrientationTask(_FrameMotionTask):
    """Orientation of a frame (3 rows: rotation-vector error, world axes).

    Args:
        frame: the controlled frame's name (resolved at bind); the reference defaults to its placement at
            the robot's ``q_home``.
        kp: stiffness ``K_P`` [1/s²], finite and ≥ 0: a scalar or one per row (3: about the world axes).
        kd: damping ``K_D`` [1/s], a scalar or one per row; default ``2 √kp`` (critical).
        weight: cost weight, finite and > 0 (ignored when hard).
        hard: an equality constraint instead of a cost.
        priority: 0 = hard constraint, 1, 2, … = strict levels solved lexicographically (default 1).
        name: the task's name, used in status and errors; default ``"OrientationTask:<frame>"``.

    Raises:
        TypeError: when ``frame`` or ``name`` is not a str, a gain or the weight is not made of real numbers,
            or ``hard`` is not a bool.
        ValueError: when ``frame`` or ``name`` is empty, a gain is negative, not finite or of the wrong size,
            the weight is not finite and > 0, or the priority is not an int ≥ 0 (or contradicts ``hard``).
        KeyError: at bind, when ``frame`` is not a frame of the robot.
    """

    _rows = (3, 3)
