"""``hold``: posture task + gravity compensation only; the arm must not drift.

The controller is the QP with one :class:`~tasks.PostureTask` (reference = start posture)
and torque limits: inverse dynamics cancels gravity and Coriolis exactly, so the tool
should stay where it started. ``drift`` is the largest distance of the tool body (MuJoCo's
measurement) from its start position over the run [m]; it must stay below 1 mm.
"""

from __future__ import annotations

import robots
import tasks
from osc.validation.metrics import drift, max_torque_ratio

from .base import POSITIVE, Metric, Param, Scenario, Setup, register
from .common import DT, SUBSTEPS, make_controller, make_simulation, tool_recorder


@register
class Hold(Scenario):
    name = "hold"
    description = "posture + gravity compensation: the tool must not drift"
    default_duration = 5.0
    params = {
        "robot": Param("panda", "", "robot to hold", ("panda", "ur5")),
        "kp": Param(10.0, "1/s^2", "posture stiffness (PostureTask.kp)", bounds=POSITIVE),
        "max_drift": Param(1e-3, "m", "pass threshold on the tool drift", bounds=POSITIVE),
        "dt": DT,
        "substeps": SUBSTEPS,
    }

    def setup(self, p: dict, duration: float) -> Setup:
        robot = robots.load(p["robot"])
        posture = tasks.PostureTask(kp=p["kp"], weight=1.0, reference=robot.q_home)
        ctrl = make_controller(robot, [posture, tasks.TorqueLimit()], p)
        sim = make_simulation(robot, [robots.Ground()], p, q0=robot.q_home)
        return Setup(robot, ctrl, sim, None, tool_recorder(robot.tool_frame))

    def evaluate(self, st: Setup, log, p: dict) -> dict:
        return {
            "drift": Metric(drift(log.extra["tool_pos"]), 0.0, p["max_drift"], "abs", "m"),
            "max_torque_ratio": max_torque_ratio(log),
        }
