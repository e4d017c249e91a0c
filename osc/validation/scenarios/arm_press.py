"""Arm force-control scenario ``arm-press``: an arm's tool presses ``f_d`` on a compliant table.

The tool (a 1 cm sphere pointing down) starts ``gap`` above a table of stiffness ``k_e`` at
``table_z``; a :class:`~tasks.HybridTask` pushes ``f_d`` along −z with the explicit force law and
the :class:`~tasks.ForceTask`'s default options (position held in x–y, orientation held) + posture +
torque limits, sensing through the flange F/T sensor. The arms differ in effective mass at the tool
(start pose, x–y and orientation held: Panda 5.8 kg, UR5 4.5 kg, xArm7 3.8 kg), hence in their search
speed ``f_d (1 + K_P) / (m · damping)``: the lighter ones reach the runaway protection's speed limit
before the contact.

* [max_force] over the run (MuJoCo's surface force) ≤ ``f_d`` + max(2 N, 20 % of ``f_d``), and
  [overshoot] = max_force − ``f_d`` ≤ max(2 N, 20 % of ``f_d``): the contact is made without a force
  peak (the force is zero before the first contact, so both are the peak from the first contact on);
* [e_ss], [oscillation] over the last ``average`` seconds within 1 % of ``f_d``;
* [max_torque_ratio] ≤ 1.
"""

from __future__ import annotations

import robots
from osc.validation.metrics import force_peak_metrics, max_torque_ratio, steady_force_metrics

from .base import ANY, NONNEGATIVE, POSITIVE, Param, Scenario, Setup, register
from .common import AVERAGE, DT, explicit_force_params
from .panda_force import pressing

#: each arm's builder and where (x, y) [m] its tool presses
ARMS = {
    "panda": (lambda: robots.load("panda"), (0.5, 0.0)),
    "ur5": (lambda: robots.load("ur5"), (0.4, 0.2)),
    "xarm7": (lambda: robots.load("xarm7"), (0.45, 0.0)),
}


@register
class ArmPress(Scenario):
    name = "arm-press"
    description = "an arm presses f_d on a compliant table from a gap above it (explicit force law, default options)"
    default_duration = 2.0
    params = {
        "robot": Param("xarm7", "", "the arm (with a flange F/T sensor)", tuple(ARMS)),
        "f_d": Param(10.0, "N", "desired normal force", bounds=POSITIVE),
        "k_e": Param(5000.0, "N/m", "table stiffness", bounds=POSITIVE),
        "table_z": Param(0.3, "m", "table height (rest position of the surface)", bounds=ANY),
        "gap": Param(0.01, "m", "start height of the tool above the table", bounds=NONNEGATIVE),
        # the ForceTask's own defaults (the table scenarios of the Panda damp twice as much)
        **explicit_force_params(force_damping=50.0, tare=0.0),
        "average": AVERAGE,
        "dt": DT,
    }

    def setup(self, p: dict, duration: float) -> Setup:
        build, xy = ARMS[p["robot"]]
        x = pressing(p, robot=build(), xy=xy)
        return x.setup(context={"task": x.task})

    def evaluate(self, st: Setup, log, p: dict) -> dict:
        return {
            **force_peak_metrics(log.surface_force[:, 0], p["f_d"]),
            **steady_force_metrics(log, p["f_d"], p["average"], 0.01),
            "max_torque_ratio": max_torque_ratio(log),
        }
