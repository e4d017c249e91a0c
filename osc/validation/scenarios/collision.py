"""``panda-obstacle``: the Panda's tool follows a line through a sphere; :class:`~tasks.CollisionAvoidance` keeps the
arm's capsules ``margin`` away from it.

Robot shapes: capsules of radius ``capsule_radius`` along ``panda_link4`` → ``panda_link5`` (the forearm) →
``panda_link7`` → ``panda_hand_tcp`` and a sphere at the tool (:func:`tasks.link_capsules`); the obstacle a sphere (``obstacle_x, _y, _z``,
``obstacle_radius``). The tool (soft :class:`~tasks.FrameTask`, pointing down) moves along world y from
``y0`` to ``y1`` (a quintic in time over ``travel`` seconds, then held) at the obstacle's x and at ``line_z``,
2 cm below its centre: the straight line goes through the sphere, so the tool must go around it (a line
through the very centre is the reactive method's local minimum: the pull and the push are collinear and the
tool waits until the reference is past). The same shapes are added to MuJoCo
(:class:`robots.RobotShapes`, never in contact) and the distance is MuJoCo's own (``mj_geomDistance``),
independent of the controller's coal.

Metrics: ``min_distance`` (MuJoCo) over the run and ``margin_shortfall`` = ``margin`` − ``min_distance`` ≤ 1 mm; ``track_rms_free``: the tool's error
(MuJoCo) < 2 mm where the obstacle is out of reach — before the reference comes within ``reach`` of its
centre and after it has been beyond it again for ``recover`` seconds (``reach`` = obstacle radius + capsule
radius + activation); ``max_torque_ratio`` ≤ 1; the Panda's ``max_torque_rate`` ≤ 1000 N·m/s.
"""

from __future__ import annotations

import numpy as np

import robots
import tasks
from osc.validation.metrics import max_torque_ratio, reference_at, rms

from .base import ANY, POSITIVE, Metric, Param, Scenario, Setup, register
from .common import make_controller, make_simulation, reference_hook, run_params, tool_down_start, tool_recorder
from .priority import smootherstep

__all__ = ["PandaObstacle"]

LINKS = ("panda_link4", "panda_link5", "panda_link7", "panda_hand_tcp")


@register
class PandaObstacle(Scenario):
    name = "panda-obstacle"
    description = "Panda: the tool follows a line through a sphere; collision rows keep the arm `margin` away"
    default_duration = 4.5
    params = {
        "obstacle_x": Param(0.45, "m", "obstacle centre x", bounds=ANY),
        "obstacle_y": Param(0.0, "m", "obstacle centre y", bounds=ANY),
        "obstacle_z": Param(0.42, "m", "obstacle centre z (the line runs 2 cm below the centre)", bounds=ANY),
        "obstacle_radius": Param(0.04, "m", "obstacle radius", bounds=POSITIVE),
        "capsule_radius": Param(0.04, "m", "radius of the arm's capsules", bounds=POSITIVE),
        "margin": Param(0.02, "m", "smallest distance kept", bounds=POSITIVE),
        "activation": Param(0.1, "m", "pairs closer than this enter the QP (faded in)", bounds=POSITIVE),
        "collision_kp": Param(400.0, "1/s^2", "distance damper stiffness", bounds=POSITIVE),
        "line_z": Param(0.40, "m", "height of the tool's line", bounds=ANY),
        "y0": Param(-0.2, "m", "tool start y", bounds=ANY),
        "y1": Param(0.2, "m", "tool end y", bounds=ANY),
        "travel": Param(3.0, "s", "time to go from y0 to y1", bounds=POSITIVE),
        "kp": Param(100.0, "1/s^2", "tool task stiffness", bounds=POSITIVE),
        "recover": Param(1.0, "s", "track_rms_free counts again this long after the obstacle is out of reach",
                         bounds=POSITIVE),
        **run_params(),
    }

    def setup(self, p: dict, duration: float) -> Setup:
        robot = robots.load("panda")
        centre = np.array([p["obstacle_x"], p["obstacle_y"], p["obstacle_z"]])
        start, q0 = tool_down_start(robot, centre[0], p["y0"], p["line_z"])
        shapes = tasks.link_capsules(robot, LINKS, p["capsule_radius"])
        obstacle = tasks.Sphere(p["obstacle_radius"], name="obstacle")
        obstacle.set_pose(centre)
        avoid = tasks.CollisionAvoidance([(s, obstacle) for s in shapes], margin=p["margin"],
                                         activation=p["activation"], kp=p["collision_kp"])
        tool = tasks.FrameTask(robot.tool_frame, kp=p["kp"], name="tool")
        posture = tasks.PostureTask(kp=10.0, weight=1e-3, reference=q0)
        ctrl = make_controller(robot, [tool, posture, avoid, tasks.TorqueLimit()], p)
        tool.set_reference(start)
        p0 = start.translation.copy()
        span = p["y1"] - p["y0"]

        def reference(t):
            s, ds, dds = smootherstep(t, p["travel"])
            e = np.array([0.0, span, 0.0])
            return p0 + s * e, ds * e, dds * e

        hook, P = reference_hook(reference, duration, p["dt"], tool.set_position_reference)
        obst = robots.SphereObstacle(tuple(centre), p["obstacle_radius"])
        measured = robots.RobotShapes([(s.frame, s.p0, s.p1, s.radius) for s in shapes])
        sim = make_simulation(robot, [robots.Ground(), obst, measured], p, q0=q0)
        tool_rec = tool_recorder(robot.tool_frame)

        def record(s, res):
            out = tool_rec(s, res)
            out["distance"] = measured.min_distance(s.model, s.data, obst.geom_id)
            return out

        reach = p["obstacle_radius"] + p["capsule_radius"] + p["activation"]
        return Setup(robot, ctrl, sim, hook, record, context={"P": P, "dt": p["dt"], "centre": centre, "reach": reach,
                                                              "avoid": avoid})

    def evaluate(self, st: Setup, log, p: dict) -> dict:
        ref = reference_at(st.context["P"], log, st.context["dt"])
        err = ref - log.extra["tool_pos"]
        near = np.linalg.norm(ref - st.context["centre"], axis=1) < st.context["reach"]
        free = ~near
        if near.any():  # after leaving the reach, give the tool `recover` seconds to come back to the line
            last = np.flatnonzero(near)[-1]
            free[last: last + int(round(p["recover"] / p["dt"])) + 1] = False
        return {
            "min_distance": Metric(float(np.min(log.extra["distance"])), 0.0, np.inf, "abs", "m"),
            # how far the closest approach went below the margin (≤ 1 mm)
            "margin_shortfall": Metric(p["margin"] - float(np.min(log.extra["distance"])), 1e-3, 0.0, "le", "m"),
            "track_rms_free": Metric(rms(err[free]) if free.any() else np.inf, 0.0, 2e-3, "abs", "m"),
            "max_torque_ratio": max_torque_ratio(log),
        }

