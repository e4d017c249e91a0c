"""``panda-reach``: the Panda's tool tracks a circle with a fixed orientation.

Stack: :class:`~tasks.FrameTask` on ``panda_hand_tcp`` (PD + feedforward on a moving
reference), :class:`~tasks.PostureTask` with a small weight (the redundancy), and
:class:`~tasks.TorqueLimit` at the URDF effort limits. The start posture comes from
inverse kinematics (mink): tool at ``(start_x, start_y, start_z)`` pointing down.

Reference: ``p_r(t) = p_0 + r [0, sin ωt, cos ωt − 1]`` in the world y–z plane
(through ``p_0`` at ``t = 0``), with its exact velocity and acceleration as feedforward,
ω = 2π·frequency. The robot starts at rest, so the first ~0.5 s is a transient (the
reference starts moving at ``r ω``); metrics are taken after ``settle`` seconds.

Metrics (measured by MuJoCo on the tool body): ``pos_rms`` [m] and ``rot_rms`` [rad] of
the tracking error after ``settle``, ``max_torque_ratio`` = max |τ_i| / τ_max,i of the QP's torque before
the clamp to the limits, over the run (:func:`osc.validation.metrics.max_torque_ratio`).
"""

from __future__ import annotations

import numpy as np

import robots
import tasks
from osc.validation.metrics import max_torque_ratio, reference_at, rms

from .base import ANY, NONNEGATIVE, POSITIVE, Metric, Param, Scenario, Setup, register
from .common import (
    make_controller,
    make_simulation,
    orientation_errors,
    reference_hook,
    run_params,
    tool_down_start,
    tool_recorder,
)


def circle_reference(t: float, p0: np.ndarray, radius: float, omega: float):
    """``p0 + r [0, sin ωt, cos ωt − 1]`` (a circle in the world y–z plane through ``p0`` at
    ``t = 0``) with its exact velocity and acceleration: ``(p, v, a)``."""
    s, c = np.sin(omega * t), np.cos(omega * t)
    p = p0 + radius * np.array([0.0, s, c - 1.0])
    v = radius * omega * np.array([0.0, c, -s])
    a = -radius * omega**2 * np.array([0.0, s, c])
    return p, v, a


@register
class PandaReach(Scenario):
    name = "panda-reach"
    description = "Panda tool tracks a circle (fixed orientation), posture in the redundancy, torque limits"
    default_duration = 4.0
    params = {
        "radius": Param(0.1, "m", "circle radius", bounds=POSITIVE),
        "frequency": Param(0.5, "Hz", "revolutions per second", bounds=NONNEGATIVE),
        "kp": Param(100.0, "1/s^2", "frame task stiffness (position and orientation)", bounds=POSITIVE),
        "kd": Param(20.0, "1/s", "frame task damping", bounds=NONNEGATIVE),
        "weight": Param(1.0, "", "frame task weight", bounds=POSITIVE),
        "posture_kp": Param(10.0, "1/s^2", "posture task stiffness", bounds=POSITIVE),
        "posture_weight": Param(1e-3, "", "posture task weight", bounds=POSITIVE),
        "start_x": Param(0.45, "m", "tool start position x (world)", bounds=ANY),
        "start_y": Param(0.0, "m", "tool start position y", bounds=ANY),
        "start_z": Param(0.45, "m", "tool start position z", bounds=ANY),
        "settle": Param(1.0, "s", "metrics ignore the first `settle` seconds", bounds=NONNEGATIVE),
        **run_params(),
    }

    def setup(self, p: dict, duration: float) -> Setup:
        robot = robots.load("panda")
        frame = robot.tool_frame
        start, q0 = tool_down_start(robot, p["start_x"], p["start_y"], p["start_z"])
        ee = tasks.FrameTask(frame, kp=p["kp"], kd=p["kd"], weight=p["weight"], name="tool")
        posture = tasks.PostureTask(kp=p["posture_kp"], weight=p["posture_weight"], reference=q0)
        ctrl = make_controller(robot, [ee, posture, tasks.TorqueLimit()], p)
        ee.set_reference(start)
        omega = 2.0 * np.pi * p["frequency"]
        p0 = start.translation.copy()
        dt = p["dt"]
        hook, P = reference_hook(lambda t: circle_reference(t, p0, p["radius"], omega), duration, dt,
                                 ee.set_position_reference)

        sim = make_simulation(robot, [robots.Ground()], p, q0=q0)
        return Setup(robot, ctrl, sim, hook, tool_recorder(frame),
                     context={"P": P, "dt": dt, "R_ref": start.rotation.copy()})

    def evaluate(self, st: Setup, log, p: dict) -> dict:
        ref = reference_at(st.context["P"], log, st.context["dt"])
        mask = log.after(p["settle"])
        pos_err = ref[mask] - log.extra["tool_pos"][mask]
        rot_err = orientation_errors(log.extra["tool_rot"][mask], st.context["R_ref"])
        return {
            "pos_rms": Metric(rms(pos_err), 0.0, 2e-3, "abs", "m"),
            "rot_rms": Metric(rms(rot_err), 0.0, 1e-2, "abs", "rad"),
            "max_torque_ratio": max_torque_ratio(log),
        }
