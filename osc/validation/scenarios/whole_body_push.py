"""``g1-push`` (a push on the pelvis) and ``g1-wall-push`` (pressing a wall with one hand).

Both run the Unitree G1 on the balance stack of :mod:`.whole_body` (two 6-D sole contacts,
CoM, posture, base orientation, torque limits) on the floor of :func:`.stand.floor`,
starting at rest in MuJoCo's equilibrium (:func:`.whole_body.resting_start`).
"""

from __future__ import annotations

from typing import ClassVar

import numpy as np
import pinocchio as pin

import robots
import tasks
from osc.validation.faults import Push
from osc.validation.metrics import (
    drift,
    foot_slip,
    friction_ratio,
    lost_after_first_contact,
    max_torque_ratio,
    non_foot_contact_ticks,
    rise,
    rms,
    supported_tick,
)

from .base import ANY, FRACTION, MIN_WINDOW_TICKS, NONNEGATIVE, POSITIVE, Metric, Param, Scenario, Setup, register
from .common import explicit_force_options, explicit_force_params, make_controller, make_simulation
from .stand import balance_params, floor
from .whole_body import balance_stack, contact_recorder, floor_recorder, resting_start

__all__ = ["G1Push", "G1WallPush", "arm_ik", "recover_time"]

_AXES = {"x": (1.0, 0.0, 0.0), "-x": (-1.0, 0.0, 0.0), "y": (0.0, 1.0, 0.0), "-y": (0.0, -1.0, 0.0)}


def recover_time(t: np.ndarray, err: np.ndarray, t0: float, threshold: float) -> float:
    """Time after ``t0`` from which ``err`` stays below ``threshold`` to the end of the log
    (0 if it never exceeds it after ``t0``; ``inf`` if it still does at the last tick)."""
    after = t >= t0 - 1e-12
    bad = np.flatnonzero(after & (err >= threshold))
    if bad.size == 0:
        return 0.0
    if bad[-1] == len(t) - 1:
        return float("inf")
    return float(t[bad[-1] + 1] - t0)


def _stack(robot, p: dict):
    _contacts, com, _posture, _forces, stack = balance_stack(robot, p)
    if p["momentum_weight"] > 0:
        stack.append(tasks.MomentumTask(kd=p["momentum_kd"], weight=p["momentum_weight"], components="angular"))
    return com, stack


# ----------------------------------------------------------------------------- g1-push
@register
class G1Push(Scenario):
    """``g1-push``: a push of ``force`` [N] for ``push_duration`` [s] on the pelvis from
    ``t_push``: MuJoCo ``xfrc_applied`` at the pelvis COM along ``direction``
    (:class:`osc.validation.faults.Push`, which adds and removes only its own contribution, so the
    harness's scene friction — which does the same — stays compatible); the controller is not
    told. Forward (``x``, the default) and sideways (``y``) pass; backwards (``-x``: the CoM is
    only 7 cm in front of the heels, the capture point of a 10 N·s push ~8 cm) does not.

    Stack: the balance stack of :mod:`.whole_body` with the ``g1-stand`` numbers except
    CoM K_P = 20 /s² (10 recovers in ~1.4 s, at the limit) and f_min = 60 N per sole
    (with 5 N the controller plans the recovery with one sole almost unloaded, and the
    unmeasured push's moment then lifts it by 4–7 mm and slides it); plus an angular-momentum
    damping task (:class:`~tasks.MomentumTask`, K_D = 10 /s, weight 1e-2). Base orientation:
    weight 1, K_P = 10 /s².

    Metrics (MuJoCo):

    * ``com_recover_time`` [s]: with ``e(t) = ‖c_r − c(t)‖`` (MuJoCo's CoM against the CoM task's
      reference, all three axes), the time from the end of the push after which ``e`` stays
      below ``com_threshold`` (5 mm) until the end of the run (0 if it never exceeds it after
      the push; ``inf`` if it still does at the last tick); ≤ ``recover_max`` (1.5 s).
    * ``stays_standing`` (1 = yes): all of ``base_height_dev`` ≤ ``height_tol`` (largest
      change of the pelvis height from the start), ``foot_slip`` ≤ ``slip_tol`` (largest
      horizontal displacement of a foot body, once the floor carries the weight),
      ``foot_lift`` ≤ ``lift_tol`` (largest rise of a foot body) and
      ``non_foot_contacts`` = 0 (ticks with a robot geom other than a sole sphere touching
      the floor); each is also reported.
    * ``max_torque_ratio`` ≤ 1.
    """

    name = "g1-push"
    description = "Unitree G1 standing, pushed on the pelvis with 100 N for 0.1 s (unknown to the controller)"
    default_duration = 3.0
    params: ClassVar[dict] = {
        **balance_params(with_sway=False, com_kp=20.0, f_min=60.0),
        "force": Param(100.0, "N", "push force", bounds=NONNEGATIVE),
        "push_duration": Param(0.1, "s", "push duration", bounds=NONNEGATIVE),
        "t_push": Param(0.5, "s", "push start", bounds=NONNEGATIVE),
        "direction": Param("x", "", "push direction (world axes; x is forward)", tuple(_AXES)),
        "body": Param("pelvis", "", "pushed body"),
        "momentum_weight": Param(1e-2, "", "angular momentum damping task weight (0: no task)",
                                 aliases=("w_momentum",), bounds=NONNEGATIVE),
        "momentum_kd": Param(10.0, "1/s", "angular momentum damping gain", aliases=("kd_momentum",),
                             bounds=NONNEGATIVE),
        "com_threshold": Param(5e-3, "m", "CoM error below which the robot has recovered", bounds=POSITIVE),
        "recover_max": Param(1.5, "s", "com_recover_time must be below this", bounds=POSITIVE),
        "height_tol": Param(0.03, "m", "largest change of the pelvis height", bounds=POSITIVE),
        "slip_tol": Param(3e-3, "m", "largest horizontal foot displacement", bounds=POSITIVE),
        "lift_tol": Param(3e-3, "m", "largest rise of a foot body", bounds=POSITIVE),
    }

    def min_duration(self, p: dict) -> float:
        # room after the push for a recovery as slow as recover_max
        return p["t_push"] + p["push_duration"] + p["recover_max"]

    def setup(self, p: dict, duration: float) -> Setup:
        robot = robots.load("g1")
        com, stack = _stack(robot, p)
        ctrl = make_controller(robot, stack, p)
        sim = make_simulation(robot, [floor(p)], p)
        resting_start(sim)
        push = Push(p["body"], tuple(p["force"] * np.array(_AXES[p["direction"]])), p["t_push"], p["push_duration"])

        def hook(t, _ctrl):
            push.apply(sim, t)

        record = contact_recorder(sim, floor_recorder(sim))
        return Setup(robot, ctrl, sim, hook, record, context={"com": com, "push": push})

    def evaluate(self, st: Setup, log, p: dict) -> dict:
        x = log.extra
        c_ref = st.context["com"].c_ref
        err = np.linalg.norm(x["com"] - c_ref, axis=1)
        t_end = p["t_push"] + p["push_duration"]
        rec = recover_time(log.t, err, t_end, p["com_threshold"])
        k0 = supported_tick(log, st.robot)
        m = {
            "com_recover_time": Metric(rec, p["recover_max"], 0.0, "le", "s"),
            "base_height_dev": Metric(drift(x["base_pos"][:, 2]), p["height_tol"], 0.0, "le", "m"),
            "foot_slip": Metric(foot_slip(log, st.robot), p["slip_tol"], 0.0, "le", "m"),
            "foot_lift": Metric(rise(x["feet_pos"][k0:, :, 2]), p["lift_tol"], 0.0, "le", "m"),
            "non_foot_contacts": Metric(non_foot_contact_ticks(log), 0.0, 0.0, "abs", "ticks"),
            "max_torque_ratio": max_torque_ratio(log),
        }
        standing = all(m[k].passed for k in ("base_height_dev", "foot_slip", "foot_lift", "non_foot_contacts"))
        m["stays_standing"] = Metric(float(standing), 1.0, 0.0, "abs", "")
        return m


# ------------------------------------------------------------------------ g1-wall-push
LEFT_ARM = tuple(f"left_{n}_joint" for n in ("shoulder_pitch", "shoulder_roll", "shoulder_yaw", "elbow",
                                               "wrist_roll", "wrist_pitch", "wrist_yaw"))


def arm_ik(robot, frame: str, target: pin.SE3, joints, q0: np.ndarray, iterations: int = 200) -> np.ndarray:
    """``q0`` with only ``joints`` changed so that ``frame`` reaches ``target`` (world pose):
    damped Gauss–Newton on the SE(3) log error, inside the joint limits, base and other joints
    fixed (so the feet stay where they are). ``RuntimeError`` if it does not converge."""
    m = robot.model
    d = m.createData()
    fid = robot.frame_id(frame)
    idx = np.array([robot.joint_index(j) for j in joints])
    cols, qi = robot.nv_base + idx, robot.nq_base + idx
    lo, hi = robot.q_lower[idx], robot.q_upper[idx]
    q = np.array(q0, dtype=float)
    err = np.full(6, np.inf)
    for _ in range(iterations):
        pin.computeJointJacobians(m, d, q)
        pin.updateFramePlacements(m, d)
        dM = d.oMf[fid].actInv(target)
        err = pin.log6(dM).vector
        if np.linalg.norm(err) < 1e-10:
            return q
        J = pin.Jlog6(dM) @ pin.getFrameJacobian(m, d, fid, pin.LOCAL)[:, cols]
        q[qi] = np.clip(q[qi] + np.linalg.solve(J.T @ J + 1e-8 * np.eye(len(cols)), J.T @ err), lo, hi)
    raise RuntimeError(f"arm IK for {frame!r} did not converge (error {np.linalg.norm(err):.2e}); target out of reach?")


def smoothstep(t: float, t0: float, T: float) -> tuple[float, float, float]:
    """``σ = 3s² − 2s³`` (``s = (t − t0)/T`` clipped to [0, 1]) and its first two time derivatives."""
    if t <= t0:
        return 0.0, 0.0, 0.0
    if t >= t0 + T:
        return 1.0, 0.0, 0.0
    s = (t - t0) / T
    return 3 * s**2 - 2 * s**3, (6 * s - 6 * s**2) / T, (6 - 12 * s) / T**2


@register
class G1WallPush(Scenario):
    """``g1-wall-push``: the G1 presses a wall with its left hand at ``f_d`` while balancing.

    Scene: the floor of :func:`.stand.floor` and a wall (:func:`robots.wall`: a plate on a
    spring of stiffness ``k_e``, normal −x, hand–wall friction ``wall_friction``) whose rest
    surface is ``gap`` ahead of the centre of the left hand's 2 cm contact sphere.

    Start: the standing posture with the left arm (7 joints, :func:`arm_ik`; legs and base
    untouched) placing ``left_hand_contact`` at (``hand_x``, ``hand_y``, ``hand_z``), the rubber
    hand pointing forward (world axes), then lowered to rest on the floor
    (:func:`.whole_body.resting_start`). The hand is close to the mid-plane (y = 5 cm): the
    wall force's yaw moment ``f y_h`` is taken by the soles as a fore–aft force difference
    (≈ 8.4 N per N·m), which at y_h = 20 cm loads one sole with ~36 N of the 30 N total and
    breaks the friction check.

    Controller: the balance stack of :mod:`.whole_body` (``g1-stand`` numbers; posture towards
    the start posture) plus a :class:`~tasks.HybridTask` at ``left_hand_contact``: explicit PI
    force control along world +x (into the wall) on the wrench measured by the wrist F/T
    sensor (``left_wrist_yaw_link``, hand payload compensated by the controller), position
    control in y and z, the hand orientation held. The force reference is ``f_touch`` until
    ``t_ramp`` (the hand approaches under the task's speed limit and touches), then rises
    smoothly (``σ = 3s² − 2s³``) to ``f_d`` over ``ramp`` seconds.

    CoM reference, from statics: the wall pushes the robot back with ``f`` at the hand height
    ``z_h``, so at rest the floor's centre of pressure lies ``Δ = f z_h/(m g)`` behind the
    CoM's ground projection (7.3 cm for 30 N at 0.8 m). The reference ends with the CoP
    ``cop_back · Δ`` behind the sole centre ``x_s`` (mean of the two soles), i.e.
    ``c_x = x_s + (1 − cop_back) Δ``, and moves there from the start CoM with the same ``σ``
    as the force (exact velocity and acceleration feedforward). With ``cop_back`` = 0.5 the
    front sole corners are nearly unloaded and their ‖f_t‖/f_n reaches 0.3; 0.25 leaves
    the CoM 3 cm behind the toes should the wall vanish.

    Simulation choices: the hand–wall friction is the scene-side regularised Coulomb friction
    (``wall_friction_model`` ``"coulomb"``, viscous below ``wall_friction_eps``), applied once per
    physics step. MuJoCo's own frictional contact (``"mujoco"``) drops the hand–wall contact for
    single ticks during the first 0.1 s of touch (the normal-force chatter of frictional contacts,
    google-deepmind/mujoco#1768; 1–8 ticks with a 10–20 % model error, none with the exact model).
    The force task's low-passed friction feed-forward keeps the hand from chattering on the
    regularised friction (measured: the same τ second difference, 0.038 N·m RMS, with
    ``v_ε`` = 2 and 5 cm/s as with MuJoCo's friction).
    The floor's ``impratio`` is 100 instead of ``g1-stand``'s 10: MuJoCo's soft friction lets a
    sole creep at a speed proportional to a *sustained* tangential load (~15 N per sole here:
    ≈ 0.4–0.9 mm/s with 10, ten times less with 100).

    Metrics (MuJoCo): ``force_rms`` (normal force on the wall vs ``f_d`` from ``settle``)
    < 1.5 N; ``contact_lost_ticks`` (ticks without contact force after the first contact) = 0;
    from the tick the floor carries 95 % of the weight: ``foot_slip`` < 1 mm (horizontal),
    ``friction_ok`` (largest ``‖f_t‖/f_n`` of any robot–floor contact) ≤ μ;
    ``max_torque_ratio`` ≤ 1.
    """

    name = "g1-wall-push"
    description = "Unitree G1 presses a wall with its left hand at 30 N (hybrid force task) while balancing"
    default_duration = 4.0
    params: ClassVar[dict] = {
        **balance_params(with_sway=False, floor_impratio=100.0),
        "f_d": Param(30.0, "N", "desired normal force on the wall", bounds=POSITIVE),
        "f_touch": Param(2.0, "N", "force reference during the approach", bounds=NONNEGATIVE),
        "t_ramp": Param(0.5, "s", "the force reference starts rising from f_touch", bounds=NONNEGATIVE),
        "ramp": Param(1.0, "s", "duration of the force ramp", bounds=NONNEGATIVE),
        "settle": Param(2.5, "s", "force_rms starts here", bounds=NONNEGATIVE),
        "cop_back": Param(0.25, "", "final CoP behind the sole centre, as a fraction of Δ = f_d z_h/(m g)",
                          bounds=FRACTION),
        "k_e": Param(5000.0, "N/m", "wall stiffness", bounds=POSITIVE),
        "wall_friction": Param(0.1, "", "hand–wall Coulomb friction (scene-side, see robots.scene)",
                               bounds=NONNEGATIVE),
        "wall_friction_model": Param("coulomb", "", "hand–wall friction: scene-side Coulomb or MuJoCo's contact",
                                     ("coulomb", "mujoco")),
        "wall_friction_eps": Param(0.05, "m/s", "hand–wall friction is viscous below this sliding speed",
                                   bounds=POSITIVE),
        "hand_x": Param(0.30, "m", "start position of the left hand contact sphere centre, x", bounds=ANY),
        "hand_y": Param(0.05, "m", "start position of the left hand contact sphere centre, y", bounds=ANY),
        "hand_z": Param(0.80, "m", "start position of the left hand contact sphere centre, z", bounds=ANY),
        "gap": Param(0.01, "m", "wall rest surface ahead of the hand sphere centre at the start", bounds=NONNEGATIVE),
        "hand_kp": Param(400.0, "1/s^2", "hybrid task position gain (y, z)", aliases=("kp_hand",), bounds=POSITIVE),
        "hand_orientation_kp": Param(100.0, "1/s^2", "hybrid task orientation gain",
                                     aliases=("kp_hand_rot",), bounds=POSITIVE),
        "hand_weight": Param(1.0, "", "hybrid task weight", aliases=("w_hand",), bounds=POSITIVE),
        **explicit_force_params(speed_limit=0.05, search_distance=0.05, tare=0.0),
    }

    def min_duration(self, p: dict) -> float:
        # force_rms starts at settle, and not before the end of the force ramp
        return max(p["settle"], p["t_ramp"] + p["ramp"]) + MIN_WINDOW_TICKS * p["dt"]

    def setup(self, p: dict, duration: float) -> Setup:
        robot = robots.load("g1")
        hand = np.array([p["hand_x"], p["hand_y"], p["hand_z"]])
        q0 = arm_ik(robot, "left_hand_contact", pin.SE3(np.eye(3), hand), LEFT_ARM, robot.q_home)
        radius = next(s.radius for s in robot.contact_spheres if s.body == "left_hand_contact")
        wall = robots.wall(hand[0] + p["gap"], stiffness=p["k_e"], y=hand[1], z=hand[2], friction=p["wall_friction"],
                           friction_model=p["wall_friction_model"], friction_eps=p["wall_friction_eps"],
                           tool_radius=radius, size=(0.15, 0.15), name="wall")
        sim = make_simulation(robot, [floor(p), wall], p)
        q0 = resting_start(sim, q0)

        _contacts, com, posture, _forces, stack = balance_stack(robot, p)
        posture.set_reference(q0[robot.q_joints])
        data = robot.model.createData()
        c0 = pin.centerOfMass(robot.model, data, q0)
        pin.framesForwardKinematics(robot.model, data, q0)
        x_s = float(np.mean([data.oMf[robot.frame_id(f.frame)].translation[0] for f in robot.feet]))
        z_h = float(data.oMf[robot.frame_id("left_hand_contact")].translation[2])
        delta = p["f_d"] * z_h / (robot.mass * 9.81)
        c_final = x_s + (1.0 - p["cop_back"]) * delta
        com.set_reference(c0)
        task = tasks.HybridTask("left_hand_contact", force_axis=0, rotation=np.eye(3), f_d=p["f_touch"],
                                kp=p["hand_kp"], orientation_kp=p["hand_orientation_kp"], weight=p["hand_weight"],
                                name="wall_push", force_options=explicit_force_options(p))
        task.set_reference(hand)
        task.set_orientation_reference(np.eye(3))
        ctrl = make_controller(robot, [*stack, task], p)

        f0, f1 = p["f_touch"], p["f_d"]
        ex = np.array([1.0, 0.0, 0.0])

        def hook(t, _ctrl):
            s, ds, dds = smoothstep(t, p["t_ramp"], p["ramp"])
            f = f0 + (f1 - f0) * s
            task.set_force_reference(f, (f1 - f0) * ds, (f1 - f0) * dds)
            shift = c_final - c0[0]  # the CoM moves with the force ramp
            com.set_reference(c0 + shift * s * ex, shift * ds * ex, shift * dds * ex)

        def extra(s_, _res):
            w = ctrl.rd.wrench
            return {"wrench": np.zeros(6) if w is None else w.copy(),
                    "hand_pos": s_.data.body("left_hand_contact").xpos.copy()}

        return Setup(robot, ctrl, sim, hook, contact_recorder(sim, extra),
                     context={"task": task, "c0": c0, "c_final": c_final, "x_s": x_s, "z_h": z_h, "delta": delta})

    def evaluate(self, st: Setup, log, p: dict) -> dict:
        f = log.surface_force[:, 0]
        settled = log.after(p["settle"])
        return {
            "force_rms": Metric(rms(f[settled] - p["f_d"]), 0.0, 1.5, "abs", "N"),
            "contact_lost_ticks": Metric(lost_after_first_contact(f), 0.0, 0.0, "abs", "ticks"),
            "foot_slip": Metric(foot_slip(log, st.robot), 0.0, 1e-3, "abs", "m"),
            "friction_ok": Metric(friction_ratio(log, st.robot), p["mu"], 0.0, "le", ""),
            "max_torque_ratio": max_torque_ratio(log),
        }
