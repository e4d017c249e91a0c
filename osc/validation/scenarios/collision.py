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

from .base import ANY, NONNEGATIVE, POSITIVE, Metric, Param, Scenario, Setup, register
from .common import make_controller, make_simulation, reference_hook, run_params, tool_down_start, tool_recorder
from .priority import smootherstep

__all__ = ["PandaObstacle", "PandaMovingObstacle", "G1SelfCollision"]

LINKS = ("panda_link4", "panda_link5", "panda_link7", "panda_hand_tcp")


def measuring_shapes(capsules) -> robots.RobotShapes:
    """The controller's capsules as MuJoCo measuring geometry (MuJoCo's own distances to them)."""
    return robots.RobotShapes([(c.frame, c.p0, c.p1, c.radius) for c in capsules])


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
        "decoy_pairs": Param(0, "", "extra candidate pairs against spheres 2 m away (the broad phase's cost: "
                             "osc bench panda-obstacle --set decoy_pairs=46 for 50 pairs)", bounds=NONNEGATIVE),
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
        pairs = [(s, obstacle) for s in shapes]
        decoys = []
        for k in range(int(p["decoy_pairs"])):  # far spheres, one per len(shapes) pairs: what the broad phase drops
            if k % len(shapes) == 0:
                decoys.append(tasks.Sphere(p["obstacle_radius"], name=f"decoy{len(decoys)}"))
                decoys[-1].set_pose(centre + np.array([0.0, 2.0 + 0.2 * len(decoys), 0.0]))
            pairs.append((shapes[k % len(shapes)], decoys[-1]))
        avoid = tasks.CollisionAvoidance(pairs, margin=p["margin"], activation=p["activation"], kp=p["collision_kp"])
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
        measured = measuring_shapes(shapes)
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



@register
class PandaMovingObstacle(Scenario):
    """``panda-moving-obstacle``: a sphere moves at ``speed`` towards the Panda's elbow while the tool holds its
    pose; the collision rows make the arm yield in its redundancy (the tool task is soft but its pose is reachable
    with the elbow moved), then the posture brings it back once the sphere has passed.

    The sphere starts ``start_distance`` from the elbow (``panda_link4``) along world +y and moves along −y past
    it (the obstacle's velocity enters the rows), then stops ``travel_distance`` further. Metrics (MuJoCo):
    ``margin_shortfall`` ≤ 1 mm, ``tool_max_error`` (the tool's position error over the run) < 5 mm,
    ``elbow_return``: the elbow's distance from its start at the end < 5 mm, ``max_torque_ratio`` ≤ 1, the
    Panda's ``max_torque_rate`` ≤ 1000 N·m/s."""

    name = "panda-moving-obstacle"
    description = "Panda: a sphere moves towards the elbow at 0.3 m/s; the arm yields in its redundancy, then returns"
    default_duration = 5.0
    params = {
        "speed": Param(0.3, "m/s", "obstacle speed", bounds=POSITIVE),
        "obstacle_radius": Param(0.05, "m", "obstacle radius", bounds=POSITIVE),
        "offset_z": Param(0.0, "m", "obstacle path height above the elbow", bounds=ANY),
        "start_distance": Param(0.4, "m", "obstacle start: this far from the elbow along +y", bounds=POSITIVE),
        "travel_distance": Param(0.8, "m", "how far it travels (then stops)", bounds=POSITIVE),
        "capsule_radius": Param(0.06, "m", "radius of the arm's capsules", bounds=POSITIVE),
        "margin": Param(0.02, "m", "smallest distance kept", bounds=POSITIVE),
        "activation": Param(0.12, "m", "pairs closer than this enter the QP (faded in)", bounds=POSITIVE),
        "collision_kp": Param(400.0, "1/s^2", "distance damper stiffness", bounds=POSITIVE),
        "kp": Param(100.0, "1/s^2", "tool task stiffness", bounds=POSITIVE),
        "posture_kp": Param(10.0, "1/s^2", "posture stiffness (what brings the elbow back)", bounds=POSITIVE),
        **run_params(),
    }

    def setup(self, p: dict, duration: float) -> Setup:
        robot = robots.load("panda")
        start, q0 = tool_down_start(robot, 0.45, 0.0, 0.40)
        links = ("panda_link3", "panda_link4", "panda_link5")  # upper arm and forearm around the elbow
        shapes = tasks.link_capsules(robot, links, p["capsule_radius"])
        import pinocchio as pin

        data = robot.model.createData()
        pin.framesForwardKinematics(robot.model, data, q0)
        elbow0 = data.oMf[robot.frame_id("panda_link4")].translation.copy()
        c0 = elbow0 + np.array([0.0, p["start_distance"], p["offset_z"]])
        obstacle = tasks.Sphere(p["obstacle_radius"], name="obstacle")
        obstacle.set_pose(c0)
        avoid = tasks.CollisionAvoidance([(s, obstacle) for s in shapes], margin=p["margin"],
                                         activation=p["activation"], kp=p["collision_kp"])
        tool = tasks.FrameTask(robot.tool_frame, kp=p["kp"], name="tool")
        posture = tasks.PostureTask(kp=p["posture_kp"], weight=1e-3, reference=q0)
        ctrl = make_controller(robot, [tool, posture, avoid, tasks.TorqueLimit()], p)
        tool.set_reference(start)
        obst = robots.SphereObstacle(tuple(c0), p["obstacle_radius"])
        measured = measuring_shapes(shapes)
        sim = make_simulation(robot, [robots.Ground(), obst, measured], p, q0=q0)
        t_stop = p["travel_distance"] / p["speed"]

        def obstacle_at(t):
            s = min(t, t_stop)
            return c0 + np.array([0.0, -p["speed"] * s, 0.0]), np.array([0.0, -p["speed"] if t < t_stop else 0.0, 0.0])

        def hook(t, _ctrl):
            c, v = obstacle_at(t)
            obstacle.set_pose(c, velocity=v)
            obst.move(sim.data, c)

        tool_rec = tool_recorder(robot.tool_frame)

        def record(s, res):
            out = tool_rec(s, res)
            out["distance"] = measured.min_distance(s.model, s.data, obst.geom_id)
            out["elbow"] = s.data.body("panda_link4").xpos.copy()
            return out

        return Setup(robot, ctrl, sim, hook, record, context={"tool0": start.translation.copy(), "elbow0": elbow0})

    def evaluate(self, st: Setup, log, p: dict) -> dict:
        d_min = float(np.min(log.extra["distance"]))
        tool_err = np.linalg.norm(log.extra["tool_pos"] - st.context["tool0"], axis=1)
        moved = np.linalg.norm(log.extra["elbow"] - st.context["elbow0"], axis=1)
        return {
            "min_distance": Metric(d_min, 0.0, np.inf, "abs", "m"),
            "margin_shortfall": Metric(p["margin"] - d_min, 1e-3, 0.0, "le", "m"),
            "elbow_yield": Metric(float(np.max(moved)), 0.0, np.inf, "abs", "m"),
            "tool_max_error": Metric(float(np.max(tool_err)), 5e-3, 0.0, "le", "m"),
            "elbow_return": Metric(float(moved[-1]), 5e-3, 0.0, "le", "m"),
            "max_torque_ratio": max_torque_ratio(log),
        }


G1_ARM = ("shoulder_yaw_link", "elbow_link", "wrist_roll_link", "hand_contact")


def _balance() -> dict:
    from .stand import balance_params

    return balance_params(with_sway=False, com_weight=10.0)  # the CoM over the hands' pull


@register
class G1SelfCollision(Scenario):
    """``g1-self-collision``: the standing G1 (``g1-stand``'s balance stack, no sway) is asked to cross its hands in
    front of its chest — each hand's target on the other side — which the arms cannot do without hitting each
    other or the torso.

    Shapes: a torso capsule (``torso_link``, radius ``torso_radius``) and per arm capsules along shoulder yaw →
    elbow → wrist → hand contact (:func:`tasks.link_capsules`, radius ``arm_radius``); the pairs are
    :func:`tasks.self_collision_pairs` (different bodies, parent–child joints excluded). The hand targets move
    from the start (quintic over ``travel`` seconds) to (``reach_x``, ∓``cross_y``, ``reach_z``). Metrics:
    ``margin_shortfall`` = ``margin`` − MuJoCo's smallest distance over the pairs ≤ 1 mm; ``g1-stand``'s
    ``com_rms`` (the CoM held where it started) < 5 mm, ``foot_slip`` < 1 mm, ``friction_ok``,
    ``max_torque_ratio`` ≤ 1. The CoM task's weight is 10 (``g1-stand``: 1): the hands reaching 25 cm forward
    would otherwise pull the CoM by ~1 cm."""

    name = "g1-self-collision"
    description = "Unitree G1 crosses its hands in front of its chest while standing; self-collision rows keep arms apart"
    default_duration = 3.0
    params = {
        "reach_x": Param(0.25, "m", "hand targets x (world)", bounds=ANY),
        "reach_z": Param(0.85, "m", "hand targets z (world)", bounds=ANY),
        "cross_y": Param(0.10, "m", "each hand's target this far on the other side of the mid-plane", bounds=ANY),
        "travel": Param(1.5, "s", "the hand targets' motion time", bounds=POSITIVE),
        "hand_kp": Param(50.0, "1/s^2", "hand position task stiffness", bounds=POSITIVE),
        "hand_weight": Param(0.1, "", "hand position task weight", bounds=POSITIVE),
        "arm_radius": Param(0.035, "m", "radius of the arms' capsules", bounds=POSITIVE),
        "torso_radius": Param(0.07, "m", "radius of the torso capsule", bounds=POSITIVE),
        "margin": Param(0.02, "m", "smallest distance kept", bounds=POSITIVE),
        "activation": Param(0.08, "m", "pairs closer than this enter the QP (faded in)", bounds=POSITIVE),
        "collision_kp": Param(400.0, "1/s^2", "distance damper stiffness", bounds=POSITIVE),
        "settle": Param(0.5, "s", "com_rms ignores the first `settle` seconds", bounds=NONNEGATIVE),
        **_balance(),
    }

    def setup(self, p: dict, duration: float) -> Setup:
        import pinocchio as pin

        from .stand import floor
        from .whole_body import balance_stack, contact_recorder, resting_start

        robot = robots.load("g1")
        _contacts, com, posture, _forces, stack = balance_stack(robot, p)
        torso = tasks.Capsule(p["torso_radius"], [0.0, 0.0, 0.02], [0.0, 0.0, 0.22], frame="torso_link", name="torso")
        shapes = [torso]
        for side in ("left", "right"):
            shapes += tasks.link_capsules(robot, [f"{side}_{n}" for n in G1_ARM], p["arm_radius"], prefix=side)
        pairs = tasks.self_collision_pairs(robot, shapes)
        avoid = tasks.CollisionAvoidance(pairs, margin=p["margin"], activation=p["activation"], kp=p["collision_kp"])
        hands = {side: tasks.PositionTask(f"{side}_hand_contact", kp=p["hand_kp"], weight=p["hand_weight"],
                                          name=f"{side}_hand") for side in ("left", "right")}
        ctrl = make_controller(robot, [*stack, *hands.values(), avoid], p)
        measured = measuring_shapes(shapes)
        sim = make_simulation(robot, [floor(p), measured], p)
        q0 = resting_start(sim)
        posture.set_reference(q0[robot.q_joints])
        c0 = pin.centerOfMass(robot.model, robot.model.createData(), q0)
        com.set_reference(c0)
        data = robot.model.createData()
        pin.framesForwardKinematics(robot.model, data, q0)
        moves = {}
        for side, sign in (("left", -1.0), ("right", 1.0)):
            a = data.oMf[robot.frame_id(f"{side}_hand_contact")].translation.copy()
            b = np.array([p["reach_x"], sign * p["cross_y"], p["reach_z"]])
            moves[side] = (a, b)
            hands[side].set_position_reference(a)

        def hook(t, _ctrl):
            s, ds, dds = smootherstep(t, p["travel"])
            for side, (a, b) in moves.items():
                hands[side].set_position_reference(a + s * (b - a), ds * (b - a), dds * (b - a))

        index = {id(s): k for k, s in enumerate(shapes)}
        pair_idx = [(index[id(a)], index[id(b)]) for a, b in pairs]

        def extra(s, _res):
            return {"self_distance": measured.min_pair_distance(s.model, s.data, pair_idx)}

        return Setup(robot, ctrl, sim, hook, contact_recorder(sim, extra), context={"C": None, "c0": c0, "dt": p["dt"]})

    def evaluate(self, st: Setup, log, p: dict) -> dict:
        from osc.validation.metrics import foot_slip, friction_ratio

        d_min = float(np.min(log.extra["self_distance"]))
        mask = log.after(p["settle"])
        return {
            "min_self_distance": Metric(d_min, 0.0, np.inf, "abs", "m"),
            "margin_shortfall": Metric(p["margin"] - d_min, 1e-3, 0.0, "le", "m"),
            "com_rms": Metric(rms(st.context["c0"] - log.extra["com"][mask]), 0.0, 5e-3, "abs", "m"),
            "foot_slip": Metric(foot_slip(log, st.robot), 0.0, 1e-3, "abs", "m"),
            "friction_ok": Metric(friction_ratio(log, st.robot), p["mu"], 0.0, "le", ""),
            "max_torque_ratio": max_torque_ratio(log),
        }
