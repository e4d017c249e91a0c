"""Panda force-control scenarios: ``panda-wipe``, ``panda-push-free``, ``panda-force-pi``.

The Panda's tool (a 1 cm sphere at ``panda_hand_tcp``, pointing down) works on a horizontal
compliant surface (a table of stiffness ``k_e`` at height ``table_z``), sensing the contact
through the flange F/T sensor (hand weight and inertia compensated by the controller, ``rd.wrench``).

* ``panda-wipe``: :class:`~tasks.HybridTask` — explicit PI force control of 10 N along the
  table normal, position control of a circle on the table, orientation held; Coulomb friction
  μ = 0.2 on the table (felt by the wrist sensor and fed forward by the force task).
  [force_rms] < 0.5 N after contact has settled, [track_rms] < 2 mm in the plane,
  [contact_lost_ticks] = 0, [max_force] ≤ f_d + max(2 N, 20 %) from the first contact on
  ([overshoot] the same above f_d), [max_torque_ratio] ≤ 1.
* ``panda-push-free``: a :class:`~tasks.ForceTask` pushing down with nothing below: the
  runaway protection keeps [max_speed] (tool speed along the push, MuJoCo) under the
  configured limit and the task reports ``no_contact`` ([no_contact_reported] = 1).
* ``panda-force-pi``: explicit PI force control against a stiff surface (k_e = 20000 N/m):
  [e_ss] < 1 % of F_d, no sustained oscillation ([oscillation] = half the peak-to-peak
  force over the last 0.5 s < 1 % of F_d), [max_force] / [overshoot] as ``panda-wipe``.

Every Panda scenario also reports [max_torque_rate] ≤ 1000 N·m/s (its stack has a
:class:`~tasks.TorqueRateLimit`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

import robots
import tasks
from osc.validation.metrics import (
    contact_lost_ticks,
    force_peak_metrics,
    max_torque_ratio,
    reference_at,
    rms,
    runaway_metrics,
    steady_force_metrics,
)

from .base import ANY, NONNEGATIVE, POSITIVE, Metric, Param, Scenario, Setup, register
from .common import (
    AVERAGE,
    DOWN,
    DT,
    explicit_force_options,
    explicit_force_params,
    make_controller,
    make_simulation,
    reference_hook,
    tool_down_start,
    tool_recorder,
)

PRESS_XY = (0.5, 0.0)  # where the tool presses [m] (a table centred under it)


@dataclass
class Press:
    """The Panda pressing down on a table (or on nothing): what :func:`pressing` builds."""

    robot: object
    table: object  # None: no table
    task: object
    controller: object
    sim: object
    record: object
    pose: object

    def setup(self, hook=None, **kw) -> Setup:
        """The scenario's :class:`Setup` (``kw``: ``sensors``, ``context``, ``delay``)."""
        return Setup(self.robot, self.controller, self.sim, hook, self.record, **kw)


def pressing(p: dict, *, xy=PRESS_XY, name: str = "press", table: dict | bool | None = None, kp: float = 400.0,
             controller_robot=None, velocity: bool = False, robot=None) -> Press:
    """The tool ``gap`` above a table of stiffness ``k_e`` at ``table_z``, pointing down at ``xy``,
    and its controller: a :class:`~tasks.HybridTask` pushing ``f_d`` along −z with the explicit
    force law (position in x–y with stiffness ``kp``, orientation held) + posture + torque limits
    (+ the robot's torque-rate limit, :func:`.common.make_controller`), built on ``controller_robot``
    (default: the simulated robot, ``robot``, by default the Panda).

    ``table``: keyword arguments of :func:`robots.table` over the default (centred under the tool,
    20 cm square), or ``False`` for no table. ``velocity``: also record the tool's velocity."""
    robot = robot or robots.load("panda")
    pose, q0 = tool_down_start(robot, xy[0], xy[1], p["table_z"] + p["gap"])
    surface = None
    if table is not False:
        kw = {"center": tuple(xy), "size": (0.2, 0.2), **(table or {})}
        surface = robots.table(p["table_z"], stiffness=p["k_e"], **kw)
    ctrl_robot = controller_robot or robot
    task = tasks.HybridTask(ctrl_robot.tool_frame, force_axis=2, rotation=DOWN, f_d=p["f_d"], kp=kp,
                            force_options=explicit_force_options(p), name=name)
    task.set_reference(pose.translation)
    task.set_orientation_reference(DOWN)
    stack = [task, tasks.PostureTask(kp=10.0, weight=1e-3, reference=q0), tasks.TorqueLimit()]
    ctrl = make_controller(ctrl_robot, stack, p)
    sim = make_simulation(robot, [] if surface is None else [surface], p, q0=q0)
    return Press(robot, surface, task, ctrl, sim, tool_recorder(robot.tool_frame, velocity=velocity), pose)


_COMMON = {
    "f_d": Param(10.0, "N", "desired normal force", bounds=POSITIVE),
    **explicit_force_params(),
    "table_z": Param(0.3, "m", "table height (rest position of the surface)", bounds=ANY),
    "gap": Param(0.01, "m", "start height of the tool above the table", bounds=NONNEGATIVE),
    "dt": DT,
}


@register
class PandaWipe(Scenario):
    name = "panda-wipe"
    camera = (150.0, -12.0, None)  # low and from the side: the tool on the table, its force arrows
    description = "Panda keeps 10 N on a table while its tool tracks a circle on the surface (hybrid control)"
    default_duration = 5.0
    params = dict(_COMMON, **{
        "k_e": Param(5000.0, "N/m", "table stiffness", bounds=POSITIVE),
        "friction": Param(0.2, "", "tool–table Coulomb friction coefficient (applied by the scene, see robots.scene)",
                          bounds=NONNEGATIVE),
        "radius": Param(0.1, "m", "circle radius", bounds=POSITIVE),
        "frequency": Param(0.5, "Hz", "circle frequency", bounds=NONNEGATIVE),
        "kp": Param(400.0, "1/s^2", "position gain on the table plane", bounds=POSITIVE),
        "circle_start": Param(1.0, "s", "the circle starts after the contact has settled", bounds=NONNEGATIVE),
        "ramp": Param(0.5, "s", "the circle's angular speed ramps up smoothly over this time", bounds=NONNEGATIVE),
        "settle": Param(2.0, "s", "metrics start here", bounds=NONNEGATIVE),
        "x": Param(0.55, "m", "circle start point x", bounds=ANY),
        "y": Param(0.0, "m", "circle start point y", bounds=ANY),
        # above a real wrist sensor's noise: with σ 0.5 N per axis, the 3 ms low-pass of the reading crosses
        # 0.5 N while the tool is still in the air, and each false contact winds the force law's integrator
        # (a 4–10 N overshoot at the real touch)
        "contact_threshold": _COMMON["contact_threshold"].with_default(2.0),
    })

    def setup(self, p: dict, duration: float) -> Setup:
        r = p["radius"]
        x = pressing(p, xy=(p["x"], p["y"]), name="wipe", kp=p["kp"],
                     table={"center": (p["x"] - r, p["y"]), "friction": p["friction"], "size": (0.3, 0.3)})
        task = x.task
        w = 2.0 * math.pi * p["frequency"]
        c = x.pose.translation - np.array([r, 0.0, 0.0])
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

        hook, P = reference_hook(ref, duration, p["dt"], task.set_reference)
        return x.setup(hook, context={"P": P, "task": task})

    def evaluate(self, st: Setup, log, p: dict) -> dict:
        mask = log.after(p["settle"])
        f = log.surface_force[mask, 0]
        ref = reference_at(st.context["P"], log, p["dt"])[mask]
        err = (ref - log.extra["tool_pos"][mask])[:, :2]
        return {
            "force_rms": Metric(rms(f - p["f_d"]), 0.0, 0.5, "abs", "N"),
            "track_rms": Metric(rms(err), 0.0, 2e-3, "abs", "m"),
            "contact_lost_ticks": Metric(contact_lost_ticks(f), 0.0, 0.0, "abs", "ticks"),
            **force_peak_metrics(log.surface_force[:, 0], p["f_d"]),
            "max_torque_ratio": max_torque_ratio(log),
        }


@register
class PandaPushFree(Scenario):
    name = "panda-push-free"
    description = "force task commanded with nothing to push against: speed limit and no-contact report"
    default_duration = 4.0
    # light motion damping so that, without the protection, the push would run away
    params = dict(_COMMON, force_damping=_COMMON["force_damping"].with_default(5.0))

    def min_duration(self, p: dict) -> float:
        # the search cannot report no_contact before the tool has travelled search_distance at speed_limit
        return p["search_distance"] / p["speed_limit"]

    def setup(self, p: dict, duration: float) -> Setup:
        x = pressing(p, name="push", table=False, velocity=True)
        return x.setup(context={"task": x.task})

    def evaluate(self, st: Setup, log, p: dict) -> dict:
        return runaway_metrics(log, st.context["task"], p["speed_limit"])


@register
class PandaForcePI(Scenario):
    name = "panda-force-pi"
    description = "explicit PI force control (Lynch & Park, Modern Robotics §11.5) against a stiff surface, k_e = 20000 N/m"
    default_duration = 3.0
    params = dict(_COMMON, **{
        "k_e": Param(20000.0, "N/m", "surface stiffness", bounds=POSITIVE),
        "average": AVERAGE,
    })

    def setup(self, p: dict, duration: float) -> Setup:
        x = pressing(p)
        return x.setup(context={"task": x.task})

    def evaluate(self, st: Setup, log, p: dict) -> dict:
        return {**steady_force_metrics(log, p["f_d"], p["average"], 0.01),
                **force_peak_metrics(log.surface_force[:, 0], p["f_d"])}
