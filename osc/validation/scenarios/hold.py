"""``hold``: posture task + gravity compensation only; the arm must not drift.

The controller is the QP with one :class:`~tasks.PostureTask` (reference = start posture)
and torque limits: inverse dynamics cancels gravity and Coriolis exactly, so the tool
should stay where it started. ``drift`` is the largest distance of the tool body (MuJoCo's
measurement) from its start position over the run [m]; it must stay below 1 mm.
"""

from __future__ import annotations

import numpy as np

import robots
import tasks
from osc.controller import Controller
from osc.validation.harness import Simulation

from .base import Metric, Param, Scenario, Setup, register
from .common import tool_recorder


@register
class Hold(Scenario):
    name = "hold"
    description = "posture + gravity compensation: the tool must not drift"
    default_duration = 5.0
    params = {
        "robot": Param("panda", "", "robot to hold", ("panda", "ur5")),
        "kp": Param(10.0, "1/s^2", "posture stiffness"),
        "max_drift": Param(1e-3, "m", "pass threshold on the tool drift"),
        "dt": Param(1e-3, "s", "control period"),
        "substeps": Param(2, "", "MuJoCo steps per control tick"),
    }

    def setup(self, p: dict, duration: float) -> Setup:
        robot = robots.load(p["robot"])
        posture = tasks.PostureTask(kp=p["kp"], weight=1.0, reference=robot.q_home)
        ctrl = Controller(robot, [posture, tasks.TorqueLimit()], dt=p["dt"])
        sim = Simulation(robot, [robots.Ground()], dt=p["dt"], substeps=p["substeps"], q0=robot.q_home)
        return Setup(robot, ctrl, sim, None, tool_recorder(robot.tool_frame))

    def evaluate(self, st: Setup, log, p: dict) -> dict:
        pos = log.extra["tool_pos"]
        drift = float(np.max(np.linalg.norm(pos - pos[0], axis=1)))
        ratio = float(np.max(np.abs(log.tau) / st.robot.effort_limit))
        return {
            "drift": Metric(drift, 0.0, p["max_drift"], "abs", "m"),
            "max_torque_ratio": Metric(ratio, 1.0, 0.0, "le", ""),
        }
