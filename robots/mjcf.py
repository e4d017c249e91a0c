"""Robots from an MJCF file (what MuJoCo users have): :func:`from_mjcf` gives the same
:class:`~robots.robot.Robot` :func:`robots.from_urdf` and the catalogue give.

Two parsers read the one file: pinocchio's MJCF parser builds the controller's model, MuJoCo builds the
simulated robot (:func:`robots.mujoco_model.mjcf_spec`: its own actuators replaced by one torque motor per
joint, its geoms kept for rendering and out of the collisions, the controller's contact spheres added). At
load the two are checked against each other at a few configurations — mass matrix, bias forces (gravity,
Coriolis, damping) and every body's placement — and a disagreement is refused, naming the worst entry.

What it refuses (:class:`MJCFError`, naming the file, the element and the reason): a file MuJoCo cannot
read, ball joints, a free joint below the root, equality constraints (closed chains, coupled joints),
tendons, a joint without a torque limit (``actuatorfrcrange``, or a motor's ``ctrlrange`` × ``gear``, or an
actuator's ``forcerange``). Joint friction (``frictionloss``) is removed from both models by default
(``joint_friction="remove"``; the controller's dynamics has no dry friction) or kept in MuJoCo only
(``"keep"``), and said so. Needs MuJoCo (the controller itself still needs only the pinocchio model).
"""

from __future__ import annotations

import os
import sys
from collections.abc import Sequence

import numpy as np
import pinocchio as pin

from .loaders import DescriptionError, contact_geometry, home_configuration
from .robot import ContactSphere, Foot, MJCFSource, Robot

__all__ = ["MJCFError", "from_mjcf", "check_against_mujoco"]


class MJCFError(DescriptionError):
    """An MJCF model the loader cannot turn into a robot (its message names the file, element and reason)."""


def _effort_limits(m, where: str) -> dict[int, float]:
    """Torque limit of every hinge / slide joint of the compiled MuJoCo model ``m``."""
    import mujoco

    limits = {}
    for j in range(m.njnt):
        if m.jnt_type[j] not in (int(mujoco.mjtJoint.mjJNT_HINGE), int(mujoco.mjtJoint.mjJNT_SLIDE)):
            continue
        name = mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_JOINT, j)
        effort = np.inf
        if m.jnt_actfrclimited[j]:
            effort = float(np.max(np.abs(m.jnt_actfrcrange[j])))
        for a in range(m.nu):
            if m.actuator_trntype[a] != int(mujoco.mjtTrn.mjTRN_JOINT) or m.actuator_trnid[a, 0] != j:
                continue
            if m.actuator_forcelimited[a]:
                effort = min(effort, float(np.max(np.abs(m.actuator_forcerange[a]))))
            elif (m.actuator_ctrllimited[a] and m.actuator_biastype[a] == int(mujoco.mjtBias.mjBIAS_NONE)
                  and m.actuator_gaintype[a] == int(mujoco.mjtGain.mjGAIN_FIXED)):  # a motor: force = gain gear ctrl
                effort = min(effort, float(np.max(np.abs(m.actuator_ctrlrange[a])) * abs(m.actuator_gainprm[a, 0])
                                           * abs(m.actuator_gear[a, 0])))
        if not (np.isfinite(effort) and effort > 0):
            raise MJCFError(f"{where}: <joint name={name!r}> has no torque limit (actuatorfrcrange, a motor's "
                            "ctrlrange × gear, or an actuator's forcerange)")
        limits[j] = effort
    return limits


def _check(m, where: str) -> None:
    import mujoco

    for j in range(m.njnt):
        name = mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_JOINT, j)
        if m.jnt_type[j] == int(mujoco.mjtJoint.mjJNT_BALL):
            raise MJCFError(f"{where}: <joint name={name!r} type='ball'>: ball joints are not supported")
        if m.jnt_type[j] == int(mujoco.mjtJoint.mjJNT_FREE) and (j != 0 or m.body_parentid[m.jnt_bodyid[j]] != 0):
            raise MJCFError(f"{where}: <freejoint name={name!r}>: a free joint is supported on the root body only")
    if m.neq:
        raise MJCFError(f"{where}: {m.neq} <equality> constraint(s): closed chains and coupled joints are not "
                        "supported")
    if m.ntendon:
        raise MJCFError(f"{where}: {m.ntendon} <tendon>(s): tendon-coupled joints are not supported")


def check_against_mujoco(robot: Robot, samples: int = 3, tol: float = 1e-6, seed: int = 0) -> dict:
    """Compare the controller's pinocchio model with the MuJoCo model the simulation builds, at ``samples``
    random configurations and velocities (the base 10 m up, nothing touching): the mass matrix, the
    acceleration under zero torque (gravity, Coriolis and damping: ``aba`` against ``mj_forward``) and the
    world placement of every body both have. Returns the largest differences (M and q̈ relative to their
    size, placements in m); :class:`~robots.loaders.DescriptionError` above ``tol``.

    Args:
        robot: a robot with a description to simulate (URDF or MJCF).
        samples: how many random states to compare.
        tol: the largest difference accepted [-] for the mass matrix and the accelerations (relative to
            the largest entry, at least 1), [m] and [-] for body positions and rotation-matrix entries.
        seed: seed of the random states (the default makes the check reproducible).

    Returns:
        ``{"M": …, "qdd": …, "placement": …}``: the largest difference of each kind over the samples.

    Raises:
        DescriptionError: when a difference exceeds ``tol`` (the message names each one).
        ValueError: when ``robot`` was made from a pinocchio model and has no description to simulate.
    """
    import mujoco

    mj = robot.build_mujoco()
    mj.model.dof_frictionloss[:] = 0.0  # (dry friction kept in MuJoCo only is a known, noted difference)
    data = mujoco.MjData(mj.model)
    pdata = robot.model.createData()
    rng = np.random.default_rng(seed)
    bodies = [(f.name, i) for i, f in enumerate(robot.model.frames)
              if f.type == pin.FrameType.BODY and mujoco.mj_name2id(mj.model, mujoco.mjtObj.mjOBJ_BODY, f.name) >= 0]
    idx = mj.dof_adr
    worst = {"M": 0.0, "qdd": 0.0, "placement": 0.0}
    M_mj = np.zeros((mj.model.nv, mj.model.nv))
    for _ in range(samples):
        q = robot.random_configuration(rng)
        if robot.floating_base:
            q[2] += 10.0
        v = rng.normal(size=robot.nv)
        mj.set_state(data, q, v)
        mj.set_torque(data, np.zeros(robot.na))
        mujoco.mj_forward(mj.model, data)
        mujoco.mj_fullM(mj.model, data, M_mj)
        M = pin.crba(robot.model, pdata, q)
        M = np.triu(M) + np.triu(M, 1).T
        a = pin.aba(robot.model, pdata, q, v, -robot.model.damping * v)
        a_mj = data.qacc[idx].copy()
        M_cmp = M_mj[np.ix_(idx, idx)]
        if robot.floating_base:  # MuJoCo's base linear velocity is in world axes: q̇_mj = T v, T = diag(R, I)
            R = pin.Quaternion(q[3:7]).toRotationMatrix()
            T = np.eye(robot.nv)
            T[0:3, 0:3] = R
            M_cmp = T.T @ M_cmp @ T
            a_mj[:3] = R.T @ a_mj[:3]  # d/dt (R v_lin) = R (a_lin + ω × v_lin)
            a = a.copy()
            a[:3] += np.cross(v[3:6], v[:3])
        worst["M"] = max(worst["M"], np.abs(M_cmp - M).max() / max(1.0, np.abs(M).max()))
        worst["qdd"] = max(worst["qdd"], np.abs(a_mj - a).max() / max(1.0, np.abs(a).max()))
        pin.framesForwardKinematics(robot.model, pdata, q)
        for name, fid in bodies:
            b = data.body(name)
            worst["placement"] = max(worst["placement"], np.abs(b.xpos - pdata.oMf[fid].translation).max(),
                                     np.abs(b.xmat.reshape(3, 3) - pdata.oMf[fid].rotation).max())
    bad = {k: v for k, v in worst.items() if v > tol}
    if bad:
        raise DescriptionError(f"robot {robot.name!r}: pinocchio's model and MuJoCo's disagree: "
                               + ", ".join(f"{k} by {v:.2e}" for k, v in bad.items()) + f" (tolerance {tol:g})")
    return worst


def _payload(m, body: str):
    """The rigid payload beyond ``body``: ``body`` and every body welded below it (no joint), in its frame."""
    import mujoco

    from .payload import Payload

    root = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, body)
    d = mujoco.MjData(m)
    mujoco.mj_forward(m, d)
    world_root = pin.SE3(d.xmat[root].reshape(3, 3).copy(), d.xpos[root].copy())
    total = pin.Inertia.Zero()
    names = []
    for b in range(m.nbody):
        k = b
        while k != root and k != 0 and m.body_jntnum[k] == 0:
            k = m.body_parentid[k]
        if k != root or (b != root and m.body_jntnum[b] != 0):
            continue
        names.append(mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_BODY, b))
        R_i = d.ximat[b].reshape(3, 3)
        inertia_world = pin.Inertia(float(m.body_mass[b]), d.xipos[b].copy(), R_i @ np.diag(m.body_inertia[b]) @ R_i.T)
        total += world_root.actInv(inertia_world)
    mass = float(total.mass)
    return Payload(mass, np.array(total.lever) if mass > 0 else np.zeros(3), np.array(total.inertia), tuple(names))


def from_mjcf(
    path: str | os.PathLike,
    *,
    tool_frame: str | None = None,
    ft_frame: str | None = None,
    q_home: Sequence[float] | dict | None = None,
    feet: Sequence[Foot] = (),
    name: str | None = None,
    joint_friction: str = "remove",
    tool_radius: float = 0.01,
    contact_spheres: Sequence[ContactSphere] = (),
    torque_rate_limit: float | Sequence[float] | None = None,
    torque_rate_period: float | None = None,
    description: str | None = None,
    verbose: bool = True,
) -> Robot:
    """A :class:`~robots.robot.Robot` from an MJCF file (a free joint on the root body makes it a floating
    base). Arguments as :func:`robots.from_urdf`'s (``tool_frame``, ``ft_frame`` and the feet name MJCF
    bodies); the body frames are pinocchio's frames of the same names.

    The two models are always compared (:func:`check_against_mujoco`); there is no ``check`` switch.

    Args:
        path: path of the MJCF ``.xml`` file (its includes and mesh paths are MuJoCo's to resolve).
        tool_frame: the end-effector body (default for a fixed base: the end of the longest chain; for a
            floating base none). The simulation puts a ``tool_radius`` contact sphere centred on it.
        ft_frame: body carrying a wrist force/torque sensor (MuJoCo simulates it; the body and those welded
            below it are the payload the controller compensates), or ``None``.
        q_home: the default configuration (``nq`` values, pinocchio order; a floating base first, quaternion
            ``(x, y, z, w)``), or a mapping ``{joint: value}`` [rad or m] for some joints; default: zeros
            clipped into the joint limits. Unless given whole, a floating base stands upright with its
            lowest foot on the ground z = 0.
        feet: the feet of a floating-base robot (:class:`~robots.robot.Foot`, frames and bodies named as
            the MJCF bodies); each gets its MuJoCo contact spheres.
        name: the robot's name (default: the ``<mujoco model>`` name, else ``"robot"``).
        joint_friction: ``"remove"`` (default) or ``"keep"`` (in MuJoCo only) the joints' ``frictionloss``.
        tool_radius: radius of the tool's contact sphere [m], default 0.01 (0: none).
        contact_spheres: more MuJoCo contact spheres (hands, knees), on MJCF bodies.
        torque_rate_limit: the robot interface's torque-rate limit [N·m/s or N/s], one value for every
            actuated joint or one per joint, finite and > 0; ``None`` (default): not known.
        torque_rate_period: the period at which the interface checks that rate [s], finite and > 0;
            ``None`` (default): the controller's period.
        description: one line about the robot (default: the file's path).
        verbose: print the model notes (``robot.model_notes``) at load (to stderr); default ``True``.

    Returns:
        The robot (``robot.mjcf`` names the file MuJoCo's model is built from).

    Raises:
        FileNotFoundError: when ``path`` is not a file.
        MJCFError: when the model is one the loader refuses (see the module), or MuJoCo or pinocchio
            cannot read it.
        DescriptionError: when pinocchio's and MuJoCo's models of the file disagree.
        KeyError: when ``ft_frame`` is not a body of the file, or a frame or joint name (``tool_frame``, a
            foot's frame, a joint of a ``q_home`` mapping) is not in the model (closest names listed).
        ValueError: when ``joint_friction`` is neither ``"remove"`` nor ``"keep"``, a whole ``q_home`` has
            not ``nq`` values, or ``torque_rate_limit`` / ``torque_rate_period`` is not finite and > 0.
    """
    import mujoco

    if joint_friction not in ("remove", "keep"):
        raise ValueError(f"joint_friction must be 'remove' or 'keep', got {joint_friction!r}")
    where = os.fspath(path)
    if not os.path.isfile(where):
        raise FileNotFoundError(f"no MJCF file {where!r}")
    try:
        m = mujoco.MjSpec.from_file(where).compile()
    except Exception as exc:  # MuJoCo's parser and compiler errors name the element and line
        raise MJCFError(f"{where}: MuJoCo cannot read it: {exc}") from None
    _check(m, where)
    efforts = _effort_limits(m, where)
    try:
        model = pin.buildModelFromMJCF(where)
    except Exception as exc:
        raise MJCFError(f"{where}: pinocchio's MJCF parser cannot read it: {exc}") from None
    floating = model.njoints > 1 and model.joints[1].shortname() == "JointModelFreeFlyer"
    notes = []
    # the torque limits MuJoCo's actuators give, on the pinocchio model (its parser reads actuatorfrcrange only)
    limit = np.array(model.effortLimit, dtype=float)  # (the binding returns a copy: assigned back below)
    for j, effort in efforts.items():
        jname = mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_JOINT, j)
        if not model.existJointName(jname):
            raise MJCFError(f"{where}: <joint name={jname!r}> is not in pinocchio's model of the file")
        limit[model.idx_vs[model.getJointId(jname)]] = effort
    model.effortLimit = limit
    friction = {mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_JOINT, j): float(m.dof_frictionloss[m.jnt_dofadr[j]])
                for j in efforts if m.dof_frictionloss[m.jnt_dofadr[j]] > 0}
    if friction:
        text = ", ".join(f"{k} {v:g}" for k, v in friction.items()) + " [N·m or N]"
        notes.append(("joint friction (frictionloss) removed from both models (the controller's h(q, v) has none): "
                      if joint_friction == "remove" else
                      "joint friction (frictionloss) kept in MuJoCo only — the controller's model lacks it: ") + text)
    model.friction = np.zeros(model.nv)
    if np.any(m.dof_armature > 0) and not np.any(model.armature > 0):
        raise MJCFError(f"{where}: the joints' armature is not in pinocchio's model of the file")
    if tool_frame is None and not floating:
        from .loaders import _deepest_link

        tool_frame = _deepest_link(model)
    q_home = home_configuration(model, q_home, floating, feet)
    spheres = contact_geometry(tool_frame, tool_radius, feet, contact_spheres)
    source = MJCFSource(where, strip_friction=joint_friction == "remove")
    payload = _payload(m, ft_frame) if ft_frame is not None else None
    if ft_frame is not None and mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, ft_frame) < 0:
        raise KeyError(f"ft_frame {ft_frame!r} is not a body of {where}")
    robot = Robot(name or m.names.split(b"\0", 1)[0].decode() or "robot", None, tool_frame=tool_frame,
                  q_home=q_home, contact_spheres=spheres, ft_sensor_link=ft_frame, floating_base=floating,
                  feet=tuple(feet), model=model, torque_rate_limit=torque_rate_limit,
                  torque_rate_period=torque_rate_period, description=description or f"from {where}",
                  mjcf=source, payload=payload)
    robot.model_notes = notes
    robot.simulation_differences = [n for n in notes if "MuJoCo only" in n]
    check_against_mujoco(robot)
    if verbose:
        for note in notes:
            print(f"robots.from_mjcf({os.path.basename(where)}): {note}", file=sys.stderr)
    return robot
