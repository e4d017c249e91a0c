"""Joint posture task.

For the joints (all of ``q`` for a fixed-base robot; ``q[7:]``, ``v[6:]`` below a floating
base, whose pose is left to other tasks)::

    q̈_j = q̈_r + K_P (q_r − q_j) + K_D (q̇_r − q̇_j)

With a small weight below a frame task it shapes the redundancy (the "null space") of a
7-DoF arm; as the only task it is a joint-space PD with inverse dynamics. The rows are computed
by the compiled core (``src/qposc_core/tasks/posture.cpp``).
"""

from __future__ import annotations

import numpy as np

from osc import _core

from .base import (
    Compiled,
    Task,
    as_float_array,
    check_gains,
    check_joint_reference,
    check_name,
    check_real,
    check_vector,
    given,
    pending_gain,
    pending_vector,
)

__all__ = ["PostureTask"]


def _pending_joints(name: str, q):
    """A reference given before bind: a dict ``{joint: value}`` (values finite numbers) or a joint vector, copied."""
    if isinstance(q, dict):
        return {check_name(f"{name}: a joint name", joint): check_real(f"{name}[{joint!r}]", value)
                for joint, value in q.items()}
    return pending_vector(name, q)


class PostureTask(Compiled, Task):
    """Track a joint configuration ``q_r`` (with optional ``q̇_r``, ``q̈_r``).

    Args:
        kp: stiffness ``K_P`` [1/s²], finite and ≥ 0: a scalar or one per joint (``na``).
        kd: damping ``K_D`` [1/s], a scalar or one per joint; default ``2 √kp`` (critical).
        weight: cost weight, finite and > 0 (ignored when hard); small by default, to shape the redundancy.
        hard: an equality constraint instead of a cost.
        priority: 0 = hard constraint, 1, 2, … = strict levels solved lexicographically (default 1).
        reference: initial ``q_r`` [rad or m] inside the joint limits: a whole ``q`` ``(nq,)`` (a floating
            base's part is ignored), the joints' ``(na,)``, or a dict ``{joint name: value}`` changing only
            those joints of ``q_home``; default: the robot's ``q_home``.
        name: the task's name, used in status and errors.

    Raises:
        TypeError: when ``name`` is not a str, a gain, the weight or the reference is not made of real
            numbers, or ``hard`` is not a bool.
        ValueError: when ``name`` is empty, a gain is negative, not finite or not a scalar or vector, the weight
            is not finite and > 0, the priority is not an int ≥ 0 (or contradicts ``hard``), or the reference
            is not a finite vector; at bind, when a gain or the reference has the wrong size or the reference
            is outside the joint limits.
        KeyError: at bind, when a joint name of a dict reference is not a joint of the robot.
    """

    def __init__(
        self,
        *,
        kp: float | np.ndarray = 10.0,
        kd: float | np.ndarray | None = None,
        weight: float = 1e-3,
        hard: bool = False,
        priority: int = 1,
        reference: np.ndarray | None = None,
        name: str = "posture",
    ) -> None:
        super().__init__(name, weight, hard, priority=priority, _impl=_core.PostureTask())
        self._robot = None
        self._gains_in = self._ref_in = None
        self._has_reference = False
        # checked now as far as they can be without the robot, and copied (sizes, joint limits: at bind)
        self.set_gains(kp, kd)
        if reference is not None:
            self.set_reference(reference)

    def bind(self, robot, dt: float) -> None:
        self._robot = robot
        self._bind_sizes(robot)
        impl = self._impl
        # the per-tick setter's bounds (the same 1e-9 slack as check_joint_reference)
        impl.q_lo, impl.q_hi = robot.q_lower - 1e-9, robot.q_upper + 1e-9
        if self._gains_in is not None:
            self.set_gains(*self._gains_in)
            self._gains_in = None
        if self._ref_in is not None or not self._has_reference:
            ref = (robot.q_home, None, None) if self._ref_in is None else self._ref_in
            self._ref_in = None
            if isinstance(ref[0], dict) and not self._has_reference:  # {joint: value}: changes q_home's joints
                self.set_reference(robot.q_home)
            self.set_reference(*ref)

    # ------------------------------------------------------------ settings
    kp = property(lambda self: self._impl.kp, doc="Stiffness ``K_P`` [1/s²] per joint.")
    kd = property(lambda self: self._impl.kd, doc="Damping ``K_D`` [1/s] per joint.")
    q_ref = property(lambda self: self._impl.q_ref, doc="Reference joint positions (``na``).")
    v_ref = property(lambda self: self._impl.v_ref, doc="Reference joint velocities (``na``).")
    a_ref = property(lambda self: self._impl.a_ref, doc="Reference joint accelerations (``na``).")

    def set_gains(self, kp, kd=None) -> None:
        """``kp`` [1/s²], ``kd`` [1/s] per joint or scalar; ``kd`` defaults to ``2 √kp``."""
        if self._robot is None:  # not bound yet: check what can be checked, remember a copy
            self._gains_in = (pending_gain(f"{self.name} kp", kp), pending_gain(f"{self.name} kd", kd))
            return
        n = self._robot.na
        kp, kd = check_gains(self.name, kp, kd, n)
        self._impl.kp, self._impl.kd = kp, kd

    def set_reference(self, q, v=None, a=None) -> None:
        """Reference joint configuration (inside the joint limits), velocity and acceleration.

        ``q`` is a whole configuration ``(nq,)`` (a floating base's part is ignored), the joints
        alone ``(na,)``, or a dict ``{joint name: value}`` changing only those joints (an unknown
        name raises ``KeyError`` listing the closest joint names); ``v``, ``a`` likewise
        (``nv`` or ``na``)."""
        robot = self._robot
        if robot is None:  # not bound yet: check what can be checked, remember a copy
            self._ref_in = (_pending_joints(f"{self.name} reference", q), pending_vector(f"{self.name} reference v", v),
                            pending_vector(f"{self.name} reference a", a))
            return
        impl = self._impl
        # finite float64 arrays inside the joint limits: one call
        if q is not None and impl.set_reference(q, v, a):
            self._has_reference = True
            return
        na = robot.na

        def joints(label, value, full, part):
            name = f"{self.name} reference {label}"
            shapes = f"({na},)" + ("" if full == na else f" (the joints) or ({full},) (a whole {label})")
            arr = as_float_array(name, value, f"a vector of shape {shapes}")
            if arr.shape == (na,):
                return check_vector(name, arr, na)
            if arr.shape == (full,):
                return check_vector(name, arr, full)[part].copy()
            raise ValueError(f"{name} must have shape {shapes}, got {arr.shape}: {given(value)}")

        if isinstance(q, dict):
            full = impl.q_ref  # a copy
            for joint, value in q.items():
                full[robot.joint_index(joint)] = check_real(f"{self.name} reference[{joint!r}]", value)
            q = full
        q = check_joint_reference(f"{self.name} reference", robot, q)
        v = np.zeros(na) if v is None else joints("v", v, robot.nv, robot.v_joints)
        a = np.zeros(na) if a is None else joints("a", a, robot.nv, robot.v_joints)
        impl.q_ref, impl.v_ref, impl.a_ref = q, v, a
        self._has_reference = True
