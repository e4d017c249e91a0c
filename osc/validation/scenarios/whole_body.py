"""Helpers shared by the floating-base scenarios: the balance stack and MuJoCo's contact forces.

The balance stack (the same tasks as the peers' S3 benchmark, ``../shared/peers``):

* one contact per foot of the robot (:attr:`robots.Robot.feet`): a :class:`~tasks.SurfaceContact`
  for a sole (friction pyramid, CoP and yaw bounds), a :class:`~tasks.PointContact` for a point
  foot, rigid (hard acceleration rows with a PD towards the placement at activation);
* a :class:`~tasks.ContactForceTask` per contact, weight ``w_force``, towards an even share
  of the weight with the moments scaled by the sole size (a regulariser: it picks one wrench
  distribution among the many that balance — the one with centred CoPs);
* :class:`~tasks.CoMTask` (moving reference), :class:`~tasks.PostureTask` on the joints,
  :class:`~tasks.TorqueLimit`; optionally (``w_base > 0``) an :class:`~tasks.OrientationTask`
  keeping the root link upright.

What MuJoCo measures (:func:`contact_recorder`): for every foot, the sum of the forces of its
contact geoms on the robot (world axes) and the largest ratio ``‖f_t‖ / f_n`` over all the
robot's ground contacts at that instant — the friction-cone check is against the
*controller's* μ, smaller than the floor's MuJoCo friction, so it can fail.
"""

from __future__ import annotations

import mujoco
import numpy as np

from ..harness import resting_start, static_torque  # noqa: F401 (re-exported)

import tasks

__all__ = [
    "balance_stack",
    "contact_recorder",
    "floor_recorder",
    "foot_contacts",
    "foot_geoms",
    "resting_start",
]


#: TSID's Contact6d force-regularisation row weights (tangential, tangential, normal, moments)
TSID_FORCE_ROW_WEIGHTS = np.array([1.0, 1.0, 1e-3, 2.0, 2.0, 2.0])


def foot_contacts(robot, *, mu: float, f_min: float, f_max: float, kp: float, transition: float = 0.1):
    """One rigid contact per foot (world normal +z)."""
    out = []
    for foot in robot.feet:
        kw = dict(mu=mu, f_min=f_min, f_max=f_max, kp=kp, transition=transition, name=f"contact:{foot.frame}")
        if foot.kind == "surface":
            out.append(tasks.SurfaceContact(foot.frame, foot.half_length, foot.half_width, **kw))
        else:
            out.append(tasks.PointContact(foot.frame, radius=foot.radius, **kw))
    return out


def balance_stack(robot, p: dict):
    """(contacts, com task, posture task, force tasks, stack) from the scenario parameters
    ``mu, f_min, f_max, contact_kp, com_kp, com_weight, posture_kp, posture_weight, force_weight,
    force_reg`` and, for the base orientation task, ``base_kp, base_weight``."""
    contacts = foot_contacts(robot, mu=p["mu"], f_min=p["f_min"], f_max=p["f_max"], kp=p["contact_kp"])
    share = robot.mass * 9.81 / len(contacts)
    forces = []
    style = p.get("force_reg", "cop")
    for c in contacts:
        ref = np.zeros(c.dim)
        scale = None
        if style == "tsid":  # TSID's Contact6d: towards zero, rows [f_t, f_t, f_n, m, m, m] weighted [1, 1, 1e-3, 2, 2, 2]
            scale = np.sqrt(TSID_FORCE_ROW_WEIGHTS[:c.dim])
        else:  # "cop": towards an even share of the weight, moments priced as the corner forces that make them
            ref[2] = share
            if c.dim == 6:
                scale = [1.0, 1.0, 1.0, 1.0 / c.half_width, 1.0 / c.half_length, 1.0 / min(c.half_width, c.half_length)]
        forces.append(tasks.ContactForceTask(c, reference=ref, weight=p["force_weight"], scale=scale))
    com = tasks.CoMTask(kp=p["com_kp"], weight=p["com_weight"])
    posture = tasks.PostureTask(kp=p["posture_kp"], weight=p["posture_weight"])
    stack = [*contacts, *forces, com, posture, tasks.TorqueLimit()]
    if p.get("base_weight", 0.0) > 0:  # keep the base (pelvis) orientation of the start posture
        base = robot.model.frames[2].name  # the root link, first frame after universe and root_joint
        stack.append(tasks.OrientationTask(base, kp=p["base_kp"], weight=p["base_weight"], name="base_orientation"))
    return contacts, com, posture, forces, stack


def foot_geoms(sim) -> list[np.ndarray]:
    """MuJoCo geom ids of each foot's contact spheres (in ``robot.feet`` order)."""
    return sim.foot_geoms()


def contact_recorder(sim, extra=None):
    """``record`` callback: per-foot MuJoCo contact force on the robot (world, N), the largest
    ``‖f_t‖/f_n`` of any robot–floor contact, the CoM (MuJoCo's subtree COM of the root body),
    the positions of the feet's frames (their MuJoCo bodies) and ``feet_slide``: the integral of
    the velocity of each foot's material point at its contact point (the sole frame origin, or a
    sphere foot's lowest point) — what slips, rolling excluded; ``extra(sim, res)`` may add entries."""
    geoms = foot_geoms(sim)
    owner = {}
    for i, ids in enumerate(geoms):
        for g in ids:
            owner[int(g)] = i
    nfeet = len(geoms)
    root = sim.model.jnt_bodyid[mujoco.mj_name2id(sim.model, mujoco.mjtObj.mjOBJ_JOINT, "root_joint")]
    def contact_body(f):  # the body of the contact frame itself if MuJoCo has one (go2's *_contact)
        bid = mujoco.mj_name2id(sim.model, mujoco.mjtObj.mjOBJ_BODY, f.frame)
        return bid if bid >= 0 else sim.data.body(f.body or f.frame).id

    feet_bodies = [contact_body(f) for f in sim.robot.feet]
    radii = np.array([f.radius if f.kind == "point" else 0.0 for f in sim.robot.feet])
    f6 = np.zeros(6)
    vel = np.zeros(6)
    slide = np.zeros((nfeet, 3))
    dt = sim.dt

    def record(s, res):
        d, m = s.data, s.model
        F = np.zeros((nfeet, 3))
        ratio = 0.0
        for i in range(d.ncon):
            con = d.contact[i]
            foot = owner.get(int(con.geom1), owner.get(int(con.geom2)))
            if foot is None:
                continue
            mujoco.mj_contactForce(m, d, i, f6)
            fn = f6[0]
            if fn > 1e-9:
                ratio = max(ratio, float(np.hypot(f6[1], f6[2]) / fn))
            fw = con.frame.reshape(3, 3).T @ f6[:3]  # contact frame rows: normal, tangent 1, tangent 2
            if fw[2] < 0:  # the force on the robot pushes it up
                fw = -fw
            F[foot] += fw
        for i, (b, r) in enumerate(zip(feet_bodies, radii)):
            # velocity of the foot's material point at its contact point (sole frame origin, or
            # the lowest point of a sphere foot, c − r e_z): [ω; v] at the body origin, world axes
            mujoco.mj_objectVelocity(m, d, mujoco.mjtObj.mjOBJ_XBODY, b, vel, 0)
            w, v = vel[:3], vel[3:]
            slide[i, 0] += (v[0] - r * w[1]) * dt
            slide[i, 1] += (v[1] + r * w[0]) * dt
            slide[i, 2] += v[2] * dt
        out = {"foot_force": F, "friction_ratio": ratio, "com": d.subtree_com[root].copy(),
               "feet_pos": d.xpos[feet_bodies].copy(), "feet_slide": slide.copy()}
        if extra is not None:
            out.update(extra(s, res))
        return out

    return record


def floor_recorder(sim):
    """Extra :func:`contact_recorder` entries: ``non_foot_contacts``, how many contacts the floor
    (MuJoCo's ``ground`` geom) has with robot geoms that are not a foot's, and ``base_pos``, the
    MuJoCo position of the base body (the root joint's)."""
    feet = {int(g) for ids in foot_geoms(sim) for g in ids}
    ground = mujoco.mj_name2id(sim.model, mujoco.mjtObj.mjOBJ_GEOM, "ground")
    base = sim.model.jnt_bodyid[mujoco.mj_name2id(sim.model, mujoco.mjtObj.mjOBJ_JOINT, "root_joint")]

    def extra(s, _res):
        n = 0
        for i in range(s.data.ncon):
            c = s.data.contact[i]
            g1, g2 = int(c.geom1), int(c.geom2)
            if ground in (g1, g2):
                other = g2 if g1 == ground else g1
                n += other not in feet
        return {"non_foot_contacts": n, "base_pos": s.data.xpos[base].copy()}

    return extra


