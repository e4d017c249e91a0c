"""Joint posture task.

For the actuated joints (all joints of a fixed-base robot)::

    q̈ = q̈_r + K_P (q_r − q) + K_D (q̇_r − q̇)

With a small weight below a frame task it shapes the redundancy (the "null space") of a
7-DoF arm; as the only task it is a joint-space PD with inverse dynamics.
"""

from __future__ import annotations

import numpy as np

from .base import Task, check_gain, check_joint_reference, check_vector

__all__ = ["PostureTask"]


class PostureTask(Task):
    """Track a joint configuration ``q_r`` (with optional ``q̇_r``, ``q̈_r``)."""

    constant_jacobian = True

    def __init__(
        self,
        *,
        kp: float | np.ndarray = 10.0,
        kd: float | np.ndarray | None = None,
        weight: float = 1e-3,
        hard: bool = False,
        reference: np.ndarray | None = None,
        name: str = "posture",
    ) -> None:
        super().__init__(name, weight, hard)
        self._kp_in, self._kd_in = kp, kd
        self._ref_in = reference
        self.dim = 0

    def bind(self, robot, dt: float) -> None:
        self.robot = robot
        self.dim = robot.na
        self.A_qdd = np.array(robot.selection, dtype=float)
        self.set_gains(self._kp_in, self._kd_in)
        self.q_ref = robot.q_home.copy()
        self.v_ref = np.zeros(robot.nv)
        self.a_ref = np.zeros(robot.nv)
        self._update_offset()
        if self._ref_in is not None:
            self.set_reference(self._ref_in)
        self.error = np.zeros(self.dim)

    def set_gains(self, kp, kd=None) -> None:
        """``kp`` [1/s²], ``kd`` [1/s] per joint or scalar; ``kd`` defaults to ``2 √kp``."""
        if self.dim == 0:  # not bound yet: remember
            self._kp_in, self._kd_in = kp, kd
            return
        self.kp = check_gain(f"{self.name} kp", kp, self.dim)
        self.kd = 2.0 * np.sqrt(self.kp) if kd is None else check_gain(f"{self.name} kd", kd, self.dim)
        self._update_offset()

    def set_reference(self, q, v=None, a=None) -> None:
        """Reference configuration (inside the joint limits), velocity and acceleration.

        ``q`` is a full configuration ``(nq,)`` or a dict ``{joint name: value}`` changing only
        those joints (an unknown name raises ``KeyError`` listing the closest joint names).
        """
        if self.dim == 0:
            self._ref_in = q
            return
        robot = self.robot
        if isinstance(q, dict):
            full = self.q_ref.copy()
            for joint, value in q.items():
                full[robot.joint_index(joint)] = value
            q = full
        q = check_joint_reference(f"{self.name} reference", robot, q)
        self.q_ref = q
        self.v_ref = np.zeros(robot.nv) if v is None else check_vector(f"{self.name} reference v", v, robot.nv)
        self.a_ref = np.zeros(robot.nv) if a is None else check_vector(f"{self.name} reference a", a, robot.nv)
        self._update_offset()

    def _update_offset(self) -> None:
        # b = (q̈_r + K_D q̇_r) + K_P e − K_D v: the bracket only changes with the reference/gains
        if hasattr(self, "a_ref") and hasattr(self, "kd"):
            self._offset = self.a_ref + self.kd * self.v_ref

    def compute(self, rd) -> None:
        e = self.q_ref - rd.q
        self.error = e
        b = self.kp * e
        b += self._offset
        b -= self.kd * rd.v
        self.b = b
