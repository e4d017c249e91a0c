"""Joint posture task.

For the joints (all of ``q`` for a fixed-base robot; ``q[7:]``, ``v[6:]`` below a floating
base, whose pose is left to other tasks)::

    q̈_j = q̈_r + K_P (q_r − q_j) + K_D (q̇_r − q̇_j)

With a small weight below a frame task it shapes the redundancy (the "null space") of a
7-DoF arm; as the only task it is a joint-space PD with inverse dynamics.
"""

from __future__ import annotations

import math

import numpy as np

from .base import CoreMirror, Task, check_gain, check_joint_reference, check_vector

__all__ = ["PostureTask"]


class PostureTask(Task):
    """Track a joint configuration ``q_r`` (with optional ``q̇_r``, ``q̈_r``)."""

    constant_jacobian = True
    #: ``_offset`` lags the reference (after a compiled-stack fast update, see :meth:`_fresh_offset`)
    _offset_stale = False
    #: the compiled stack holds the newest reference (a fast update): ``q_ref``, ``v_ref``, ``a_ref``
    #: are read back from it on first use (:meth:`_pull_refs`), not copied at every tick
    _refs_in_core = False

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
        self._floating = robot.floating_base
        self._qj, self._vj = robot.q_joints, robot.v_joints
        # fast-path bounds of set_reference (the same 1e-9 slack as check_joint_reference)
        self._q_lo, self._q_hi = robot.q_lower - 1e-9, robot.q_upper + 1e-9
        self.set_gains(self._kp_in, self._kd_in)
        self.q_ref = robot.q_home[robot.q_joints].copy()
        self.v_ref = np.zeros(robot.na)
        self.a_ref = np.zeros(robot.na)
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
        """Reference joint configuration (inside the joint limits), velocity and acceleration.

        ``q`` is a whole configuration ``(nq,)`` (a floating base's part is ignored), the joints
        alone ``(na,)``, or a dict ``{joint name: value}`` changing only those joints (an unknown
        name raises ``KeyError`` listing the closest joint names); ``v``, ``a`` likewise
        (``nv`` or ``na``)."""
        core = self._core
        # compiled stack: one call checks the values (finite, inside the limits) and updates its copy
        # and this task's q_ref, v_ref, a_ref
        if core is not None and core.tick.posture_reference(self._core_i, self, q, v, a):
            return
        if self.dim == 0:
            self._ref_in = q
            return
        robot = self.robot
        na = robot.na
        fast = self._fast_joints(q, robot.nq, self._qj)
        if fast is not None and (fast >= self._q_lo).all() and (fast <= self._q_hi).all():
            # the common case of a per-tick reference (float64 arrays, finite, inside the limits)
            vf = np.zeros(na) if v is None else self._fast_joints(v, robot.nv, self._vj)
            af = np.zeros(na) if a is None else self._fast_joints(a, robot.nv, self._vj)
            if vf is not None and af is not None:
                self.q_ref, self.v_ref, self.a_ref = fast, vf, af
                self._update_offset()
                return

        def joints(label, value, full, part):
            arr = np.asarray(value, dtype=float)
            size = na if arr.shape == (na,) else full
            arr = check_vector(f"{self.name} reference {label}", value, size)
            return arr if size == na else arr[part].copy()

        if isinstance(q, dict):
            full = self.q_ref.copy()
            for joint, value in q.items():
                full[robot.joint_index(joint)] = value
            q = full
        q = check_joint_reference(f"{self.name} reference", robot, q)
        self.q_ref = q
        self.v_ref = np.zeros(na) if v is None else joints("v", v, robot.nv, robot.v_joints)
        self.a_ref = np.zeros(na) if a is None else joints("a", a, robot.nv, robot.v_joints)
        self._update_offset()

    def _fast_joints(self, value, full: int, part: slice):
        """A copy of the joint entries of a finite float64 vector of shape ``(full,)`` or ``(na,)``,
        or ``None`` (the checked path then runs and names what is wrong)."""
        if type(value) is not np.ndarray or value.dtype != np.float64 or value.ndim != 1:
            return None
        n = value.shape[0]
        if n == self.dim:
            out = value.copy()
        elif n == full:
            out = value[part].copy()
        else:
            return None
        return out if math.isfinite(out @ out) else None

    def _pull_refs(self) -> None:
        """Take the reference the compiled stack holds (see ``_refs_in_core``)."""
        self._refs_in_core = False
        self._q_ref, self._v_ref, self._a_ref = self._core.tick.posture_refs(self._core_i)
        self._offset_stale = True

    q_ref = CoreMirror("Reference joint positions (``na``).")
    v_ref = CoreMirror("Reference joint velocities (``na``).")
    a_ref = CoreMirror("Reference joint accelerations (``na``).")

    def _update_offset(self) -> None:
        # b = (q̈_r + K_D q̇_r) + K_P e − K_D v: the bracket only changes with the reference/gains
        if self.a_ref is not None and hasattr(self, "kd"):
            self._refresh_offset()
            if self._core is not None:
                self._core.push(self)

    def _refresh_offset(self) -> None:
        self._offset = self.a_ref + self.kd * self.v_ref
        self._offset_stale = False

    def _fresh_offset(self) -> np.ndarray:
        """``q̈_r + K_D q̇_r``, recomputed if a fast update left it behind."""
        if self._refs_in_core:
            self._pull_refs()
        if self._offset_stale:
            self._refresh_offset()
        return self._offset

    def compute(self, rd) -> None:
        if self._floating:
            e = self.q_ref - rd.q[self._qj]
            v = rd.v[self._vj]
        else:
            e = self.q_ref - rd.q
            v = rd.v
        self.error = e
        b = self.kp * e
        b += self._fresh_offset()
        b -= self.kd * v
        self.b = b
