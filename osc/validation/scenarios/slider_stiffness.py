"""``slider-stiffness``: stiffness control of a 1-DOF robot against a wall (compliance control: PD plus gravity compensation against an elastic environment).

The slider (mass ``m``) runs a :class:`~tasks.StiffnessTask` (PD + gravity compensation;
``stiffness`` k_p, ``damping`` k_v) towards ``x_d`` inside a wall of stiffness ``k_e`` at ``x_e``.
Seed 001 predicts

    x̄ = (k_p x_d + k_e x_e) / (k_p + k_e),     f̄ = k_p k_e (x_d − x_e) / (k_p + k_e)

Measured: the tool position (MuJoCo body) and the wall's contact force (MuJoCo contacts),
averaged over the last ``average`` seconds; each within 1 % of the prediction.
"""

from __future__ import annotations

import numpy as np

import robots
import tasks

from .base import ANY, NONNEGATIVE, POSITIVE, Metric, Param, Scenario, Setup, register
from .common import AVERAGE, DT, make_controller, make_simulation, tool_recorder


@register
class SliderStiffness(Scenario):
    name = "slider-stiffness"
    description = "1-DOF stiffness control against a wall, steady-state x and f vs closed form"
    default_duration = 4.0
    params = {
        "m": Param(1.0, "kg", "slider mass", bounds=POSITIVE),
        "stiffness": Param(100.0, "N/m", "controller stiffness k_p (StiffnessTask.stiffness)", aliases=("k_p",),
                           bounds=POSITIVE),
        "damping": Param(20.0, "N·s/m", "controller damping k_v (StiffnessTask.damping)", aliases=("k_v",),
                         bounds=NONNEGATIVE),
        "k_e": Param(1000.0, "N/m", "wall stiffness", bounds=POSITIVE),
        "x_e": Param(0.1, "m", "wall rest position", bounds=ANY),
        "x_d": Param(0.15, "m", "desired position (inside the wall)", bounds=ANY),
        "x_0": Param(0.0, "m", "start position", bounds=ANY),
        "average": AVERAGE,
        "dt": DT,
    }

    def setup(self, p: dict, duration: float) -> Setup:
        robot = robots.load("slider1d", mass=p["m"])
        wall = robots.wall(p["x_e"], stiffness=p["k_e"])
        task = tasks.StiffnessTask(robot.tool_frame, p["stiffness"], damping=p["damping"], axes=(0,))
        task.set_reference([p["x_d"], 0.0, 0.0])
        ctrl = make_controller(robot, [task, tasks.TorqueLimit()], p)
        sim = make_simulation(robot, [wall], p, q0=[p["x_0"]])
        return Setup(robot, ctrl, sim, None, tool_recorder(robot.tool_frame), context={"wall": wall})

    def evaluate(self, st: Setup, log, p: dict) -> dict:
        mask = log.last(p["average"])
        x = float(np.mean(log.extra["tool_pos"][mask, 0]))
        f = float(np.mean(log.surface_force[mask, 0]))
        kp, ke, xd, xe = p["stiffness"], p["k_e"], p["x_d"], p["x_e"]
        x_pred = (kp * xd + ke * xe) / (kp + ke)
        f_pred = kp * ke * (xd - xe) / (kp + ke)
        return {
            "x_ss": Metric(x, x_pred, 0.01, "rel", "m"),
            "f_ss": Metric(f, f_pred, 0.01, "rel", "N"),
        }
