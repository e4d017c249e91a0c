"""Panda force-control scenarios: ``panda-wipe``, ``panda-push-free``, ``panda-force-pi``.

The Panda's tool (a 1 cm sphere at ``panda_hand_tcp``, pointing down) works on a horizontal
compliant surface (a table of stiffness ``k_e`` at height ``table_z``), sensing the contact
through the flange F/T sensor (hand weight and inertia compensated by the controller, ``rd.wrench``).

* ``panda-wipe``: :class:`~tasks.HybridTask` — explicit PI force control of 10 N along the
  table normal, position control of a circle on the table, orientation held; Coulomb friction
  μ = 0.2 on the table (felt by the wrist sensor and fed forward by the force task).
  [force_rms] < 0.5 N after contact has settled, [track_rms] < 2 mm in the plane,
  [contact_lost_ticks] = 0, [max_torque_ratio] ≤ 1.
* ``panda-push-free``: a :class:`~tasks.ForceTask` pushing down with nothing below: the
  runaway protection keeps [max_speed] (tool speed along the push, MuJoCo) under the
  configured limit and the task reports ``no_contact`` ([no_contact_reported] = 1).
* ``panda-force-pi``: explicit PI force control against a stiff surface (k_e = 20000 N/m):
  [e_ss] < 1 % of F_d, no sustained oscillation ([oscillation] = half the peak-to-peak
  force over the last 0.5 s < 1 % of F_d).
"""

from __future__ import annotations

import math

import numpy as np
import pinocchio as pin

import robots
import tasks
from osc.controller import Controller
from osc.validation.harness import Simulation
from robots.ik import solve_posture

from .base import Metric, Param, Scenario, Setup, register, rms
from .common import reference_hook, tool_recorder

DOWN = np.diag([1.0, -1.0, -1.0])  # tool z axis pointing down; also the hybrid task frame


def _start(robot, x: float, y: float, z: float):
    pose = pin.SE3(DOWN, np.array([x, y, z]))
    return pose, solve_posture(robot, robot.tool_frame, pose)


def _pressing_controller(robot, p: dict, pose, q0, name: str, kp: float = 400.0):
    """Hybrid task pushing down (force along −z, position in x–y, orientation held) + posture + τ limits."""
    task = tasks.HybridTask(robot.tool_frame, force_axis=2, rotation=DOWN, f_d=p["f_d"], kp=kp,
                            force_options=_force_options(p), name=name)
    task.set_reference(pose.translation)
    task.set_orientation_reference(DOWN)
    ctrl = Controller(robot, [task, tasks.PostureTask(kp=10.0, weight=1e-3, reference=q0), tasks.TorqueLimit()],
                      dt=p["dt"])
    return task, ctrl


def _force_options(p: dict) -> dict:
    return {"law": "explicit", "kp": p["force_kp"], "ki": p["force_ki"], "damping": p["force_damping"],
            "speed_limit": p["speed_limit"], "search_distance": p["search_distance"],
            "compensate_tangential": bool(p.get("compensate_tangential", True))}


_COMMON = {
    "f_d": Param(10.0, "N", "desired normal force"),
    "force_kp": Param(0.5, "", "explicit law K_P"),
    "force_ki": Param(20.0, "1/s", "explicit law K_I"),
    "force_damping": Param(100.0, "1/s", "damping of the motion along the force axis"),
    "speed_limit": Param(0.1, "m/s", "runaway protection: max speed along the push"),
    "search_distance": Param(0.1, "m", "travel without contact before stopping"),
    "table_z": Param(0.3, "m", "table height (rest position of the surface)"),
    "gap": Param(0.01, "m", "start height of the tool above the table"),
    "dt": Param(1e-3, "s", "control period"),
}


@register
class PandaWipe(Scenario):
    name = "panda-wipe"
    description = "Panda keeps 10 N on a table while its tool tracks a circle on the surface (hybrid control)"
    default_duration = 5.0
    params = dict(_COMMON, **{
        "k_e": Param(5000.0, "N/m", "table stiffness"),
        "friction": Param(0.2, "", "tool–table Coulomb friction coefficient (applied by the scene, see robots.scene)"),
        "compensate_tangential": Param(True, "", "feed the measured tangential (friction) force forward"),
        "radius": Param(0.1, "m", "circle radius"),
        "frequency": Param(0.5, "Hz", "circle frequency"),
        "kp": Param(400.0, "1/s^2", "position gain on the table plane"),
        "circle_start": Param(1.0, "s", "the circle starts after the contact has settled"),
        "ramp": Param(0.5, "s", "the circle's angular speed ramps up smoothly over this time"),
        "settle": Param(2.0, "s", "metrics start here"),
        "x": Param(0.55, "m", "circle start point x"),
        "y": Param(0.0, "m", "circle start point y"),
    })

    def setup(self, p: dict, duration: float) -> Setup:
        robot = robots.load("panda")
        pose, q0 = _start(robot, p["x"], p["y"], p["table_z"] + p["gap"])
        table = robots.table(p["table_z"], center=(p["x"] - p["radius"], p["y"]), stiffness=p["k_e"],
                             friction=p["friction"], size=(0.3, 0.3))
        task, ctrl = _pressing_controller(robot, p, pose, q0, "wipe", kp=p["kp"])
        w = 2.0 * math.pi * p["frequency"]
        r = p["radius"]
        c = pose.translation - np.array([r, 0.0, 0.0])
        t0 = p["circle_start"]

        ramp = p["ramp"]

        def ref(t):
            # angle θ(t) with a smooth (C²) ramp of the angular velocity from 0 to ω over `ramp` s
            if t <= t0:
                return c + [r, 0.0, 0.0], np.zeros(3), np.zeros(3)
            tau = t - t0
            if tau < ramp:
                u = tau / ramp
                s_ = u**3 * (10 - 15 * u + 6 * u * u)  # smoothstep of the speed
                ds = 30 * u * u * (1 - u) ** 2 / ramp
                # θ = ω ∫ s dt, closed form of the quintic's integral
                th = w * ramp * (2.5 * u**4 - 3 * u**5 + u**6)
                thd, thdd = w * s_, w * ds
            else:
                th = w * (ramp / 2 + (tau - ramp))
                thd, thdd = w, 0.0
            sn, co = math.sin(th), math.cos(th)
            pos = c + r * np.array([co, sn, 0.0])
            vel = r * thd * np.array([-sn, co, 0.0])
            acc = r * thdd * np.array([-sn, co, 0.0]) - r * thd * thd * np.array([co, sn, 0.0])
            return pos, vel, acc

        hook, _ = reference_hook(ref, duration, p["dt"], task.set_reference)

        sim = Simulation(robot, [table], dt=p["dt"], q0=q0)
        return Setup(robot, ctrl, sim, hook, tool_recorder(robot.tool_frame), context={"ref": ref, "task": task})

    def evaluate(self, st: Setup, log, p: dict) -> dict:
        mask = log.after(p["settle"])
        f = log.surface_force[mask, 0]
        ref = np.array([st.context["ref"](t)[0] for t in log.t[mask]])
        err = (ref - log.extra["tool_pos"][mask])[:, :2]
        ratio = float(np.max(np.abs(log.tau) / st.robot.effort_limit))
        return {
            "force_rms": Metric(rms(f - p["f_d"]), 0.0, 0.5, "abs", "N"),
            "track_rms": Metric(rms(err), 0.0, 2e-3, "abs", "m"),
            "contact_lost_ticks": Metric(float(np.sum(f <= 0.0)), 0.0, 0.0, "abs", "ticks"),
            "max_torque_ratio": Metric(ratio, 1.0, 0.0, "le", ""),
        }


@register
class PandaPushFree(Scenario):
    name = "panda-push-free"
    description = "force task commanded with nothing to push against: speed limit and no-contact report"
    default_duration = 4.0
    # light motion damping so that, without the protection, the push would run away
    params = dict(_COMMON, force_damping=Param(5.0, "1/s", "damping of the motion along the force axis"))

    def setup(self, p: dict, duration: float) -> Setup:
        robot = robots.load("panda")
        pose, q0 = _start(robot, 0.5, 0.0, p["table_z"] + p["gap"])
        task, ctrl = _pressing_controller(robot, p, pose, q0, "push")
        sim = Simulation(robot, [], dt=p["dt"], q0=q0)

        def record(sim_, res):
            b = sim_.data.body(robot.tool_frame)
            return {"tool_pos": b.xpos.copy(), "tool_vel": _body_velocity(sim_, robot.tool_frame)}

        return Setup(robot, ctrl, sim, None, record, context={"task": task})

    def evaluate(self, st: Setup, log, p: dict) -> dict:
        v_push = -log.extra["tool_vel"][:, 2]
        reported = 1.0 if st.context["task"].status == "no_contact" else 0.0
        return {
            "max_speed": Metric(float(np.max(v_push)), p["speed_limit"], 0.0, "le", "m/s"),
            "no_contact_reported": Metric(reported, 1.0, 0.0, "abs", ""),
            "final_speed": Metric(float(np.abs(v_push[-1])), 0.0, 1e-3, "abs", "m/s"),
        }


@register
class PandaForcePI(Scenario):
    name = "panda-force-pi"
    description = "explicit PI force control (seed 002) against a stiff surface, k_e = 20000 N/m"
    default_duration = 3.0
    params = dict(_COMMON, **{
        "k_e": Param(20000.0, "N/m", "surface stiffness"),
        "average": Param(0.5, "s", "steady-state window"),
    })

    def setup(self, p: dict, duration: float) -> Setup:
        robot = robots.load("panda")
        pose, q0 = _start(robot, 0.5, 0.0, p["table_z"] + p["gap"])
        surface = robots.table(p["table_z"], center=(0.5, 0.0), stiffness=p["k_e"], size=(0.2, 0.2))
        task, ctrl = _pressing_controller(robot, p, pose, q0, "press")
        sim = Simulation(robot, [surface], dt=p["dt"], q0=q0)
        return Setup(robot, ctrl, sim, None, tool_recorder(robot.tool_frame), context={"task": task})

    def evaluate(self, st: Setup, log, p: dict) -> dict:
        mask = log.t >= log.t[-1] - p["average"]
        f = log.surface_force[mask, 0]
        e_ss = abs(p["f_d"] - float(np.mean(f)))
        osc = 0.5 * float(np.max(f) - np.min(f))
        return {
            "e_ss": Metric(e_ss, 0.0, 0.01 * p["f_d"], "abs", "N"),
            "oscillation": Metric(osc, 0.0, 0.01 * p["f_d"], "abs", "N"),
        }


def _body_velocity(sim, body: str) -> np.ndarray:
    import mujoco

    out = np.zeros(6)
    mujoco.mj_objectVelocity(sim.model, sim.data, mujoco.mjtObj.mjOBJ_BODY, sim.model.body(body).id, out, 0)
    return out[3:].copy()  # linear velocity, world axes
