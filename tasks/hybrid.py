"""Hybrid position/force control in a task frame (seed 000 / 001).

In a task frame with rotation ``R`` (world), the axis ``force_axis`` is force-controlled
(a :class:`~tasks.force.ForceTask` along ``R[:, force_axis]``, the direction the robot
pushes) and the complementary axes are position-controlled:

    S_m Rᵀ (J q̈ + J̇ v) = S_m Rᵀ (ẍ_r + K_P (x_r − x) + K_D (ẋ_r − ẋ))

with ``S_m`` selecting the free axes (the selections are complementary: ``S_m + S_f = I``).
Optionally the frame's orientation is held too (3 more rows, world axes). One line::

    HybridTask("panda_hand_tcp", force_axis=2, rotation=R_table, f_d=10.0, kp=400.0)

``force_options`` go to the :class:`~tasks.force.ForceTask` (law, gains, speed limit, …).
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from .base import Task, check_gain, check_rotation, check_vector
from .force import ForceTask

__all__ = ["HybridTask", "selection_matrices"]


def selection_matrices(force_axes, n: int = 3) -> tuple[np.ndarray, np.ndarray]:
    """Complementary diagonal selections ``(S_f, S_m)`` with ``S_f + S_m = I``."""
    S_f = np.zeros((n, n))
    for a in force_axes:
        if a not in range(n):
            raise ValueError(f"force axis {a!r} is not in 0..{n - 1}")
        S_f[a, a] = 1.0
    return S_f, np.eye(n) - S_f


class HybridTask(Task):
    """Force along one task-frame axis, position along the others (and optional orientation)."""

    uses_wrench = True

    def __init__(self, frame: str, *, force_axis: int = 2, rotation=None, f_d: float = 10.0,
                 kp: float = 400.0, kd: float | None = None, orientation_kp: float | None = 400.0,
                 orientation_kd: float | None = None, weight: float = 1.0, hard: bool = False,
                 name: str | None = None, force_options: dict | None = None) -> None:
        super().__init__(name or f"HybridTask:{frame}", weight, hard)
        R = np.eye(3) if rotation is None else check_rotation(f"{self.name} task frame rotation", rotation)
        self.frame = frame
        self.R = R
        self.S_f, self.S_m = selection_matrices([force_axis])
        self.free_axes = R[:, np.flatnonzero(np.diag(self.S_m))]  # 3 × 2: the position-controlled axes
        self.force = ForceTask(frame, direction=R[:, force_axis], f_d=f_d, name=f"{self.name}:force",
                               **(force_options or {}))
        self.contacts = self.force.contacts
        self.kp = check_gain(f"{self.name} kp", kp, 2)
        self.kd = 2.0 * np.sqrt(self.kp) if kd is None else check_gain(f"{self.name} kd", kd, 2)
        self.hold_orientation = orientation_kp is not None
        if self.hold_orientation:
            self.kp_rot = check_gain(f"{self.name} orientation_kp", orientation_kp, 3)
            self.kd_rot = 2.0 * np.sqrt(self.kp_rot) if orientation_kd is None else check_gain(
                f"{self.name} orientation_kd", orientation_kd, 3)
        self.n_motion = 2 + (3 if self.hold_orientation else 0)
        self.dim = self.n_motion + self.force.dim
        self._x_ref: np.ndarray | None = None
        self._v_ref = np.zeros(3)
        self._a_ref = np.zeros(3)
        self._R_ref: np.ndarray | None = None

    @property
    def status(self) -> str:
        return self.force.status

    def set_reference(self, position, velocity=None, acceleration=None) -> None:
        """Position reference (world) — only its free-axis components are used."""
        core = self._core
        # compiled stack: one call checks the values and updates its copy and this task's
        if core is not None and core.tick.hybrid_position(self._core_i, self, position, velocity, acceleration):
            return
        self._x_ref = check_vector(f"{self.name} position", position, 3)
        self._v_ref = np.zeros(3) if velocity is None else check_vector(f"{self.name} velocity", velocity, 3)
        self._a_ref = np.zeros(3) if acceleration is None else check_vector(f"{self.name} acceleration", acceleration, 3)
        if hasattr(self, "_v6_ref"):
            self._v6_ref[:3] = self._v_ref
            self._a6_ref[:3] = self._a_ref
        if self._core is not None:
            self._core.push(self)

    def set_orientation_reference(self, rotation) -> None:
        """Orientation held by the task: a 3×3 rotation matrix or a unit ``pinocchio.Quaternion`` (world)."""
        self._R_ref = check_rotation(f"{self.name} orientation reference", rotation)
        if self._core is not None:
            self._core.push(self)

    def set_force_reference(self, f_d: float, fdot: float = 0.0, fddot: float = 0.0) -> None:
        self.force.set_force_reference(f_d, fdot, fddot)

    def bind(self, robot, dt: float) -> None:
        self.frame_id = robot.frame_id(self.frame)
        self.force.bind(robot, dt)
        m = self.n_motion
        P = np.zeros((m, 6))
        P[:2, :3] = self.free_axes.T
        if self.hold_orientation:
            P[2:5, 3:] = np.eye(3)
        self._P = P
        self._e6 = np.zeros(6)
        self._kp_m = np.concatenate([self.kp, self.kp_rot]) if self.hold_orientation else self.kp.copy()
        # K_D per world row, applied before the projection onto the free axes: exact only when
        # both free axes share one gain, which is therefore required
        self._kd6 = np.ones(6)
        if not np.allclose(self.kd, self.kd[0]):
            raise ValueError(f"{self.name}: the two free axes must share one kd (got {self.kd})")
        self._kd6[:3] = self.kd[0]
        if self.hold_orientation:
            self._kd6[3:] = self.kd_rot
        self._v6_ref = np.zeros(6)
        self._a6_ref = np.zeros(6)
        data = robot.model.createData()
        pin.framesForwardKinematics(robot.model, data, robot.q_home)
        if self._x_ref is None:
            self._x_ref = data.oMf[self.frame_id].translation.copy()
        if self._R_ref is None:
            self._R_ref = data.oMf[self.frame_id].rotation.copy()
        self._v6_ref[:3] = self._v_ref
        self._a6_ref[:3] = self._a_ref
        self.A_qdd = np.zeros((self.dim, robot.nv))
        B = np.zeros((self.dim, 3))
        B[self.n_motion:] = self.force.lam_blocks[0][1]
        self.lam_blocks = [(self.force.contact, B)]
        self.error = np.zeros(self.n_motion + 1)

    def compute(self, rd) -> None:
        fid = self.frame_id
        J6 = rd.frame_jacobian(fid)
        drift = rd.frame_drift(fid)
        oMf = rd.frame_placement(fid)
        twist = J6 @ rd.v
        P = self._P  # free axes (2 linear rows) and, if held, the 3 angular rows
        e6 = self._e6
        e6[:3] = self._x_ref - oMf.translation
        if self.hold_orientation:
            e6[3:] = pin.log3(self._R_ref @ oMf.rotation.T)
        e = P @ e6
        m = self.n_motion
        A = self.A_qdd
        A[:m] = P @ J6
        b = np.empty(self.dim)
        # b = P a_r + K_P e + K_D P (v_r − J v) − P J̇ v
        bm = self._kp_m * e
        bm += P @ (self._kd6 * (self._v6_ref - twist) + self._a6_ref - drift)
        b[:m] = bm
        self.force.compute_from(rd, J6, twist, oMf.translation, drift)
        A[m:] = self.force.A_qdd
        b[m:] = self.force.b
        self.error = np.concatenate((e, self.force.error))
        self.b = b
