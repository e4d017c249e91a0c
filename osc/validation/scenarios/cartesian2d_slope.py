"""``cartesian2d-slope``: the 2-DOF Cartesian robot pressing on a slanted surface (a textbook exercise of stiffness and hybrid control).

Task coordinates ``u`` (normal to the surface, into it) and ``v`` (along it), the surface at
``u = u_e`` with stiffness ``k_e``, inclined by ``angle`` (45° in the exercise: ``u = (q1 − q2)/√2``,
``v = (q1 + q2)/√2``). The robot starts at ``(u_0, v_0)`` touching the surface, must move to
``v_d`` and press with ``f_d1``.

``mode=stiffness`` (the exercise): :class:`~tasks.StiffnessTask` on ``(u, v)`` with
``stiffness`` k_p [N/m], ``damping`` k_v [N·s/m]; ``u_d = u_e + f_d/k_p`` from the exercise's hint (its
``f_d1``). Predictions: ``v → v_d`` and ``f̄ = k_p k_e (u_d − u_e)/(k_p + k_e)`` (slightly below
``f_d`` because ``k_e`` is finite).

``mode=hybrid``: :class:`~tasks.HybridTask` — force control along ``u`` (law ``force_law``),
position control along ``v`` with gains ``kp`` [1/s²], ``kd`` [1/s]: ``f̄ = f_d`` (within 1 %)
while ``v → v_d``.

Metrics: ``v_final`` (MuJoCo tool position, mean of the last 0.5 s) within 1 cm of ``v_d``,
``f_ss`` (MuJoCo contact force, same window) within 1 % of the prediction.
"""

from __future__ import annotations

import math

import numpy as np

import robots
import tasks

from .base import ANY, NONNEGATIVE, POSITIVE, Bounds, Metric, Param, Scenario, Setup, register
from .common import AVERAGE, DT, make_controller, make_simulation, tool_recorder


@register
class Cartesian2dSlope(Scenario):
    name = "cartesian2d-slope"
    description = "2-DOF Cartesian robot pressing on a slanted surface (stiffness or hybrid control)"
    default_duration = 8.0
    params = {
        "mode": Param("stiffness", "", "controller", ("stiffness", "hybrid")),
        "angle": Param(45.0, "deg", "surface inclination (normal from −x towards +z)",
                       bounds=Bounds(-180.0, 180.0, low_open=True)),
        "v_d": Param(3.0, "m", "desired position along the surface", bounds=ANY),
        "f_d": Param(2.0, "N", "desired normal force (the exercise's f_d1)", aliases=("f_d1",), bounds=POSITIVE),
        "k_e": Param(1000.0, "N/m", "surface stiffness", bounds=POSITIVE),
        "u_e": Param(3.0 / math.sqrt(2.0), "m", "surface position along u", bounds=ANY),
        "v_0": Param(5.0, "m", "start position along v", bounds=ANY),
        "u_0": Param(3.0 / math.sqrt(2.0), "m", "start position along u", bounds=ANY),
        "m1": Param(1.0, "kg", "mass moved by q1 (horizontal)", bounds=POSITIVE),
        "m2": Param(1.0, "kg", "mass of the vertical carriage", bounds=POSITIVE),
        "stiffness": Param(10.0, "N/m", "stiffness mode: StiffnessTask.stiffness (the exercise's k_p)", aliases=("k_p",),
                           bounds=POSITIVE),
        "damping": Param(10.0, "N·s/m", "stiffness mode: StiffnessTask.damping (the exercise's k_v)", aliases=("k_v",),
                         bounds=NONNEGATIVE),
        "kp": Param(10.0, "1/s^2", "hybrid mode: HybridTask.kp, position gain along v", bounds=POSITIVE),
        "kd": Param(10.0, "1/s", "hybrid mode: HybridTask.kd, velocity gain along v", bounds=NONNEGATIVE),
        "force_law": Param("explicit", "", "hybrid mode force law (ForceTask.law)", ("explicit", "fe", "fd")),
        "force_kp": Param(0.5, "", "hybrid explicit law K_P (ForceTask.kp)", bounds=NONNEGATIVE),
        "force_ki": Param(5.0, "1/s", "hybrid explicit law K_I (ForceTask.ki)", bounds=NONNEGATIVE),
        "average": AVERAGE,
        "dt": DT,
    }

    @staticmethod
    def axes(angle_deg: float):
        th = math.radians(angle_deg)
        u_hat = np.array([math.cos(th), 0.0, -math.sin(th)])
        v_hat = np.array([math.sin(th), 0.0, math.cos(th)])
        return u_hat, v_hat, np.column_stack([u_hat, [0.0, 1.0, 0.0], v_hat])

    def setup(self, p: dict, duration: float) -> Setup:
        robot = robots.load("cartesian2d", m1=p["m1"], m2=p["m2"])
        u_hat, v_hat, R = self.axes(p["angle"])
        centre = p["u_e"] * u_hat + 0.5 * (p["v_d"] + p["v_0"]) * v_hat
        half = abs(p["v_0"] - p["v_d"]) + 1.0
        surface = robots.CompliantSurface(position=tuple(centre), normal=tuple(-u_hat), stiffness=p["k_e"],
                                          size=(half, half))
        start = p["u_0"] * u_hat + p["v_0"] * v_hat
        q0 = np.zeros(2)
        q0[robot.joint_index("q1")] = start[0]
        q0[robot.joint_index("q2")] = start[2]
        u_d = p["u_e"] + p["f_d"] / p["stiffness"]
        if p["mode"] == "stiffness":
            task = tasks.StiffnessTask(robot.tool_frame, p["stiffness"], damping=p["damping"], rotation=R, axes=(0, 2))
            task.set_reference(u_d * u_hat + p["v_d"] * v_hat)
        else:
            opts = {"law": p["force_law"], "kp": p["force_kp"], "ki": p["force_ki"], "k_e": p["k_e"],
                    "speed_limit": 1.0, "search_distance": 1.0}
            task = tasks.HybridTask(robot.tool_frame, force_axis=0, rotation=R, f_d=p["f_d"],
                                    kp=p["kp"], kd=p["kd"], orientation_kp=None, force_options=opts)
            task.set_reference(p["u_e"] * u_hat + p["v_d"] * v_hat)
        ctrl = make_controller(robot, [task, tasks.TorqueLimit()], p)
        sim = make_simulation(robot, [surface], p, q0=q0)
        return Setup(robot, ctrl, sim, None, tool_recorder(robot.tool_frame),
                     context={"u_hat": u_hat, "v_hat": v_hat, "u_d": u_d})

    def evaluate(self, st: Setup, log, p: dict) -> dict:
        mask = log.last(p["average"])
        pos = log.extra["tool_pos"][mask]
        v_final = float(np.mean(pos @ st.context["v_hat"]))
        f = float(np.mean(log.surface_force[mask, 0]))
        if p["mode"] == "stiffness":
            kp, ke = p["stiffness"], p["k_e"]
            f_pred = kp * ke * (st.context["u_d"] - p["u_e"]) / (kp + ke)
        else:
            f_pred = p["f_d"]
        return {
            "v_final": Metric(v_final, p["v_d"], 0.01, "abs", "m"),
            "f_ss": Metric(f, f_pred, 0.01, "rel", "N"),
        }
