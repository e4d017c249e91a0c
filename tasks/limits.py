"""Joint position, joint velocity and torque limits as hard inequality constraints.

Position and velocity limits become bounds on q̈ for the coming tick:

* velocity, horizon ``T_v``:  ``(−v_max − v)/T_v ≤ q̈ ≤ (v_max − v)/T_v``
* position, horizon ``T_p``:  a constant q̈ held for ``T_p`` must not carry ``q`` past its
  limit, ``q + v T_p + ½ q̈ T_p² ≤ q_max`` (and symmetrically for ``q_min``), i.e.
  ``2 (q_min − q − v T_p)/T_p² ≤ q̈ ≤ 2 (q_max − q − v T_p)/T_p²``.

Each bound is a non-empty interval (``q_min < q_max``, ``v_max > 0``); outside the position
range both of its ends push back towards the range. Torque limits bound τ directly. The
intersection with the torque limits may be empty (a joint too fast to stop in time): the
QP is then infeasible and the controller's documented fallback applies.
"""

from __future__ import annotations

import numpy as np

from .base import Constraint, check_gain

__all__ = ["JointPositionLimit", "JointVelocityLimit", "TorqueLimit"]


def _positive(name: str, value: float) -> float:
    value = float(value)
    if not (np.isfinite(value) and value > 0):
        raise ValueError(f"{name} must be finite and > 0, got {value!r}")
    return value


class JointPositionLimit(Constraint):
    """``q_min ≤ q ≤ q_max`` (URDF limits by default, optionally shrunk by ``margin`` [rad or m])."""

    constant_jacobian = True

    def __init__(self, horizon: float = 0.05, margin: float = 0.0, name: str = "joint_position_limit") -> None:
        super().__init__(name)
        self.horizon = _positive(f"{name} horizon [s]", horizon)
        self.margin = float(margin)

    def bind(self, robot, dt: float) -> None:
        self.dim = robot.na  # the joints (a floating base has no limits)
        self.A_qdd = np.array(robot.selection, dtype=float)
        self._qj, self._vj = robot.q_joints, robot.v_joints
        self.q_min = robot.q_lower + self.margin
        self.q_max = robot.q_upper - self.margin
        if np.any(self.q_min > self.q_max):
            raise ValueError(f"{self.name}: margin {self.margin} leaves an empty joint range")

    def compute(self, rd) -> None:
        T = self.horizon
        k = 2.0 / (T * T)
        drift = rd.q[self._qj] + rd.v[self._vj] * T
        self.lower = k * (self.q_min - drift)
        self.upper = k * (self.q_max - drift)


class JointVelocityLimit(Constraint):
    """``|v| ≤ scale · v_max`` (URDF velocity limits), reached within ``horizon`` [s]."""

    constant_jacobian = True

    def __init__(self, horizon: float | None = None, scale: float = 1.0, name: str = "joint_velocity_limit") -> None:
        super().__init__(name)
        self.horizon = None if horizon is None else _positive(f"{name} horizon [s]", horizon)
        self.scale = _positive(f"{name} scale", scale)

    def bind(self, robot, dt: float) -> None:
        self.dim = robot.na
        self.A_qdd = np.array(robot.selection, dtype=float)
        self._vj = robot.v_joints
        self.v_max = self.scale * check_gain(f"{self.name} v_max", robot.velocity_limit, robot.na, positive=True)
        self.T = self.horizon if self.horizon is not None else 10.0 * dt

    def compute(self, rd) -> None:
        inv = 1.0 / self.T
        v = rd.v[self._vj]
        self.lower = (-self.v_max - v) * inv
        self.upper = (self.v_max - v) * inv


class TorqueLimit(Constraint):
    """``−τ_max ≤ τ ≤ τ_max`` with the URDF effort limits (times ``scale``) or given limits."""

    constant_jacobian = True
    tau_identity = True
    relaxable = False  # hardware: kept hard by the relaxed QP of a failed tick

    def __init__(self, limits: np.ndarray | None = None, scale: float = 1.0, name: str = "torque_limit") -> None:
        super().__init__(name)
        self._limits_in = limits
        self.scale = _positive(f"{name} scale", scale)

    def bind(self, robot, dt: float) -> None:
        self.dim = robot.na
        self.A_tau = np.eye(robot.na)
        lim = robot.effort_limit if self._limits_in is None else self._limits_in
        self.tau_max = self.scale * check_gain(f"{self.name} limits", lim, robot.na, positive=True)
        self.lower = -self.tau_max
        self.upper = self.tau_max.copy()

    def compute(self, rd) -> None:  # constant bounds
        pass
