"""Centre-of-mass task.

With ``c`` the centre of mass (world frame), ``ċ = J_com v`` and ``c̈ = J_com q̈ + J̇_com v``,
the task asks::

    J_com q̈ = c̈_r + K_P (c_r − c) + K_D (ċ_r − ċ) − J̇_com v

(``error = c_r − c`` [m]). ``axes`` keeps a subset of the world axes (``"xy"`` for a
horizontal CoM task, leaving the height to a posture). The Jacobian and the drift come from
the tick's one pinocchio pass (:class:`osc.robot_data.RobotData`).
"""

from __future__ import annotations

import numpy as np

from .base import Task, check_gain, check_vector

__all__ = ["CoMTask"]

_AXES = {"x": 0, "y": 1, "z": 2}


class CoMTask(Task):
    """Track a centre-of-mass reference ``c_r`` (with ``ċ_r``, ``c̈_r`` feedforward).

    Args:
        kp: stiffness [1/s²] (scalar or one per kept axis); ``kd`` [1/s] defaults to ``2 √kp``.
        weight, hard: cost weight or hard equality.
        reference: initial ``c_r`` [m]; default: the CoM at the robot's ``q_home``.
        axes: world axes to control, e.g. ``"xyz"`` (default) or ``"xy"``.
    """

    def __init__(self, *, kp=10.0, kd=None, weight: float = 1.0, hard: bool = False, reference=None,
                 axes: str = "xyz", name: str = "com") -> None:
        super().__init__(name, weight, hard)
        if not axes or any(a not in _AXES for a in axes) or len(set(axes)) != len(axes):
            raise ValueError(f"{name}: axes must be distinct letters of 'xyz', got {axes!r}")
        self.axes = [_AXES[a] for a in axes]
        self.dim = len(self.axes)
        self._all = self.dim == 3
        self.set_gains(kp, kd)
        self._ref_in = reference
        self.error = np.zeros(self.dim)

    def set_gains(self, kp, kd=None) -> None:
        self.kp = check_gain(f"{self.name} kp", kp, self.dim)
        self.kd = 2.0 * np.sqrt(self.kp) if kd is None else check_gain(f"{self.name} kd", kd, self.dim)
        if self._core is not None:
            self._core.push(self)

    def bind(self, robot, dt: float) -> None:
        import pinocchio as pin

        self.robot = robot
        if self._ref_in is None:
            c0 = pin.centerOfMass(robot.model, robot.model.createData(), robot.q_home)
            self.set_reference(c0)
        else:
            self.set_reference(self._ref_in)

    def set_reference(self, c, v=None, a=None) -> None:
        """CoM position [m], velocity [m/s] and acceleration [m/s²] references (world, 3 each)."""
        core = self._core
        # compiled stack: one call checks the values and updates its copy and this task's
        if core is not None and core.tick.com_reference(self._core_i, self, c, v, a):
            return
        self.c_ref = check_vector(f"{self.name} reference", c, 3)
        self.v_ref = np.zeros(3) if v is None else check_vector(f"{self.name} reference velocity", v, 3)
        self.a_ref = np.zeros(3) if a is None else check_vector(f"{self.name} reference acceleration", a, 3)
        if self._core is not None:
            self._core.push(self)

    def compute(self, rd) -> None:
        e = self.c_ref - rd.com()
        de = self.v_ref - rd.com_velocity()
        acc = self.a_ref - rd.com_drift()
        J = rd.com_jacobian()
        if not self._all:
            ax = self.axes
            e, de, acc, J = e[ax], de[ax], acc[ax], J[ax]
        self.error = e
        self.A_qdd = J
        self.b = acc + self.kp * e + self.kd * de
