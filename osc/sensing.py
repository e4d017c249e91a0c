"""From a wrist force/torque reading to the contact wrench the tasks use.

A wrist F/T sensor at link ``s`` measures the wrench ``(F_s, M_s)`` that the link before it
exerts on the payload beyond it (hand, fingers, tool), in the sensor frame. Newton–Euler
for that rigid payload (mass ``m``, COM ``c``, inertia ``I_c``)::

    F_s + F_env + m g = m a_c
    M_s + M_env,s + r × m g = I_c α + ω × I_c ω + r × m a_c,     r = c − s

so the wrench the **robot applies to the environment** (= −environment on robot), about the
sensor origin, is ``f = F_s + m g − m a_c`` and ``m_s = M_s + r × m g − I_c α − ω × I_c ω −
r × m a_c``; it is then moved to the tool frame origin ``p``: ``m_p = m_s + (s − p) × f``.

The payload's velocity ``ω`` is exact (from ``v``); its accelerations ``a_c``, ``α`` use the
joint accelerations estimated by differencing the measured joint velocities over the last
tick, ``q̈ ≈ (v_k − v_{k−1}) / Δt`` (not the planned q̈: under an unknown external force the
plan and the motion differ, which is exactly when the sensor matters). On a real robot that
difference is noisy; pass ``None`` to compensate gravity and the velocity terms only.

:class:`WrenchEstimator` returns ``[f; m_p]`` in world axes at the tool frame origin; a
task expresses it in its own frame. Positive ``n_in · f`` = pushing along ``n_in``.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin

__all__ = ["WrenchEstimator"]


class WrenchEstimator:
    """Payload-compensated wrench the robot applies to the environment, at ``tool_frame``."""

    def __init__(self, robot, tool_frame: str | None = None) -> None:
        if robot.ft_sensor_link is None:
            raise ValueError(f"robot {robot.name!r} has no force/torque sensor (ft_sensor_link)")
        self.robot = robot
        self.sensor_id = robot.frame_id(robot.ft_sensor_link)
        self.tool_id = robot.frame_id(tool_frame or robot.tool_frame)
        p = robot.payload
        self.mass = p.mass
        self.com = p.com
        self.inertia = p.inertia
        self.gravity = np.array(robot.model.gravity.linear)

    def estimate(self, rd, force: np.ndarray, torque: np.ndarray, qdd_est: np.ndarray | None) -> np.ndarray:
        """6-vector ``[f; m]``: world axes, moment about the tool frame origin."""
        oMs = rd.frame_placement(self.sensor_id)
        R = oMs.rotation
        s = oMs.translation
        f = R @ force
        m_s = R @ torque
        if self.mass > 0.0:
            r = R @ self.com
            w = rd.frame_velocity(self.sensor_id)[3:]
            acc = rd.frame_drift(self.sensor_id).copy()
            if qdd_est is not None:
                acc += rd.frame_jacobian(self.sensor_id) @ qdd_est
            a_s, alpha = acc[:3], acc[3:]
            a_c = a_s + np.cross(alpha, r) + np.cross(w, np.cross(w, r))
            Ic = R @ self.inertia @ R.T
            mg = self.mass * self.gravity
            f = f + mg - self.mass * a_c
            m_s = m_s + np.cross(r, mg) - Ic @ alpha - np.cross(w, Ic @ w) - np.cross(r, self.mass * a_c)
        p = rd.frame_placement(self.tool_id).translation
        out = np.empty(6)
        out[:3] = f
        out[3:] = m_s + np.cross(s - p, f)
        return out


def wrench_in_frame(wrench_world: np.ndarray, R: np.ndarray) -> np.ndarray:
    """Express a world-axes wrench ``[f; m]`` in the axes of a frame with rotation ``R`` (same point)."""
    out = np.empty(6)
    out[:3] = R.T @ wrench_world[:3]
    out[3:] = R.T @ wrench_world[3:]
    return out


__all__.append("wrench_in_frame")
_ = pin  # pinocchio types appear in the docstrings
