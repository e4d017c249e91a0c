"""The MuJoCo model of a :class:`robots.Robot` (the validation side: the controller never imports it).

:func:`mujoco_spec` builds an ``MjSpec`` from the robot's geometry-free URDF text, adding one
torque (motor) actuator per actuated joint (``ctrl`` = joint torque [N·m] or force [N], range =
the URDF effort limit), the wrist F/T sensor and the robot's contact geometry; :func:`build_mujoco`
adds a scene and compiles it into a :class:`MujocoRobot`, which maps pinocchio's ``q`` / ``v`` to
MuJoCo's ``qpos`` / ``qvel`` (see :mod:`robots.robot` for the conventions).
"""

from __future__ import annotations

import sys
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import mujoco
import numpy as np

from .robot import Robot
from .urdf import add_mujoco_compiler_block

if TYPE_CHECKING:
    from .robot import MJCFSource

__all__ = ["MujocoRobot", "build_mujoco", "mujoco_spec", "mjcf_spec"]


@dataclass
class MujocoRobot:
    """A compiled MuJoCo model of a robot (plus scene) and its state-vector mapping.

    Made by :func:`build_mujoco` (:meth:`robots.Robot.build_mujoco`).

    Args:
        robot: the robot the model is of.
        model: the ``MjModel``.
        qpos_adr: indices into ``data.qpos`` of pinocchio's ``q`` entries, in order.
        dof_adr: indices into ``data.qvel`` of pinocchio's ``v`` entries, in order.
        actuator_ids: MuJoCo actuator index of each actuated joint, in the robot's order.
        scene: the scene objects that were added (with their MuJoCo ids resolved).
        ft_adr: the ``data.sensordata`` addresses of the wrist F/T sensor's force and torque readings
            (3 values each), or ``None`` for a robot without one.
    """

    robot: Robot
    model: mujoco.MjModel
    qpos_adr: np.ndarray
    dof_adr: np.ndarray
    actuator_ids: np.ndarray
    scene: list = field(default_factory=list)
    ft_adr: tuple[int, int] | None = None

    def read_ft(self, data: mujoco.MjData) -> tuple[np.ndarray, np.ndarray]:
        """Raw wrist F/T reading: (force [N], torque [N·m]) the sensor link's parent exerts on the
        payload beyond it, in the sensor frame. The controller (``sensors={"ft_force": …, "ft_torque": …}``)
        compensates the payload to get the contact wrench.

        Args:
            data: the MuJoCo data of this model (after ``mj_forward`` or a step).

        Returns:
            ``(force, torque)``, copies ``(3,)`` each.

        Raises:
            RuntimeError: when the robot has no force/torque sensor.
        """
        if self.ft_adr is None:
            raise RuntimeError(f"robot {self.robot.name!r} has no force/torque sensor")
        fa, ta = self.ft_adr
        return data.sensordata[fa:fa + 3].copy(), data.sensordata[ta:ta + 3].copy()

    def make_data(self) -> mujoco.MjData:
        """A new ``MjData`` of this model (its initial state: ``qpos0``, at rest)."""
        return mujoco.MjData(self.model)

    def get_state(self, data: mujoco.MjData) -> tuple[np.ndarray, np.ndarray]:
        """(q, v) in pinocchio's convention, read from MuJoCo ``data`` (see the module table).

        Args:
            data: the MuJoCo data of this model.

        Returns:
            ``(q, v)``: new arrays ``(nq,)`` and ``(nv,)``, pinocchio order (a floating base first: its
            quaternion ``(x, y, z, w)``, its linear velocity in the base frame).
        """
        q = data.qpos[self.qpos_adr]  # fancy indexing: new arrays
        v = data.qvel[self.dof_adr]
        if self.robot.floating_base:
            w, x, y, z = q[3:7]
            q[3:7] = (x, y, z, w)
            # world-frame linear velocity → base frame: v_lin = Rᵀ ṗ
            R = np.empty(9)
            mujoco.mju_quat2Mat(R, data.qpos[self.qpos_adr[3:7]])
            v[0:3] = R.reshape(3, 3).T @ v[0:3]
        return q, v

    def set_state(self, data: mujoco.MjData, q: np.ndarray, v: np.ndarray | None = None) -> None:
        """Write pinocchio ``q`` (and ``v``, default zero) into MuJoCo ``data`` and run ``mj_forward``.

        Args:
            data: the MuJoCo data of this model; the robot's ``qpos`` / ``qvel`` entries are overwritten.
            q: configuration ``(nq,)``, pinocchio order (a floating base first: position [m], quaternion
                ``(x, y, z, w)``, normalised here).
            v: velocity ``(nv,)``, pinocchio order (a floating base's linear velocity in the base frame);
                default zero.
        """
        q = np.array(q, dtype=float)
        v = np.zeros(len(self.dof_adr)) if v is None else np.array(v, dtype=float)
        if self.robot.floating_base:
            x, y, z, w = q[3:7] / np.linalg.norm(q[3:7])
            q[3:7] = (w, x, y, z)
            R = np.empty(9)
            mujoco.mju_quat2Mat(R, q[3:7])
            v[0:3] = R.reshape(3, 3) @ v[0:3]
        data.qpos[self.qpos_adr] = q
        data.qvel[self.dof_adr] = v
        mujoco.mj_forward(self.model, data)

    def set_torque(self, data: mujoco.MjData, tau: np.ndarray) -> None:
        """Command joint torques ``tau`` (robot's actuated-joint order) to the motors.

        Args:
            data: the MuJoCo data of this model (``data.ctrl`` is written; MuJoCo clamps it to the motors'
                ranges, the effort limits).
            tau: joint torques [N·m] or forces [N] ``(na,)``, in ``robot.actuated_joints`` order.
        """
        data.ctrl[self.actuator_ids] = tau


def mujoco_spec(robot: Robot, visual: bool = False) -> mujoco.MjSpec:
    """A fresh ``MjSpec`` of the robot: URDF + motors + contact spheres, nothing else; with ``visual`` its
    visual meshes too (``robot.visual_urdf``, or an MJCF's geoms), which do not collide and weigh nothing
    (the inertias stay the description's: the dynamics are the same with and without them).

    Each call returns a new spec, so scenes added to it never leak into another model.

    Args:
        robot: the robot (its URDF text, or its MJCF file).
        visual: add the visual meshes (default ``False``).

    Returns:
        The spec, not compiled, with MuJoCo's timestep 0.5 ms (:func:`build_mujoco` sets its own).

    Raises:
        ValueError: when the robot was made from a pinocchio model (no description to simulate).
        KeyError: when a contact sphere's body is not a body of the MuJoCo model.
    """
    if getattr(robot, "mjcf", None) is not None:
        spec = mjcf_spec(robot.mjcf)
    elif robot.urdf is None:
        raise ValueError(f"robot {robot.name!r} was made from a pinocchio model and has no description to simulate")
    else:
        text = robot.urdf
        if visual and getattr(robot, "visual_urdf", None) is not None:
            text = robot.visual_urdf.replace("</robot>", VISUAL_COMPILER_BLOCK + "</robot>")
        spec = mujoco.MjSpec.from_string(add_mujoco_compiler_block(text))
        for g in spec.geoms:  # the visual meshes: drawn (group 2), never in contact, massless
            g.contype, g.conaffinity, g.group = 0, 0, 2
            g.mass, g.density = 0.0, 0.0
        if robot.floating_base:
            spec.worldbody.first_body().add_freejoint(name="root_joint")
    # (the URDF's visuals are gone already; at compile time, keep the scene's non-colliding geoms: obstacles,
    # measuring shapes)
    spec.compiler.discardvisual = False
    if visual:  # a sky behind the robot in rendered frames (a texture: no effect on the physics)
        spec.add_texture(name="skybox", type=mujoco.mjtTexture.mjTEXTURE_SKYBOX,
                         builtin=mujoco.mjtBuiltin.mjBUILTIN_GRADIENT, rgb1=[0.72, 0.80, 0.90],
                         rgb2=[0.18, 0.20, 0.26], width=256, height=256)
    spec.option.timestep = 5e-4
    spec.modelname = robot.name
    for jname, effort in zip(robot.actuated_joints, robot.effort_limit):
        act = spec.add_actuator(name=f"{jname}_motor", target=jname, trntype=mujoco.mjtTrn.mjTRN_JOINT)
        # A pure torque source: force = gain * ctrl with gain 1, no bias.
        act.gainprm[0] = 1.0
        act.ctrlrange = [-float(effort), float(effort)]
        act.ctrllimited = True
    if robot.ft_sensor_link is not None:
        # a wrist F/T sensor: MuJoCo reports the force and torque the parent link exerts on
        # everything beyond the site, in the site frame (= the sensor link frame)
        spec.body(robot.ft_sensor_link).add_site(name="ft_site", pos=[0.0, 0.0, 0.0], size=[0.005, 0, 0])
        for kind, typ in (("force", mujoco.mjtSensor.mjSENS_FORCE), ("torque", mujoco.mjtSensor.mjSENS_TORQUE)):
            spec.add_sensor(name=f"ft_{kind}", type=typ, objtype=mujoco.mjtObj.mjOBJ_SITE, objname="ft_site")
    for k, sph in enumerate(robot.contact_spheres):
        body = spec.body(sph.body)
        if body is None:
            raise KeyError(f"contact sphere body {sph.body!r} is not a body of the MuJoCo model")
        body.add_geom(
            name=f"contact_sphere_{k}",
            type=mujoco.mjtGeom.mjGEOM_SPHERE,
            size=[sph.radius, 0.0, 0.0],
            pos=list(sph.pos),
            mass=0.0,
            density=0.0,
            rgba=[0.9, 0.4, 0.1, 1.0],
        )
    return spec

#: MuJoCo's URDF import with the visual meshes kept (massless: the inertias stay the URDF's)
VISUAL_COMPILER_BLOCK = ('<mujoco><compiler fusestatic="false" discardvisual="false" balanceinertia="false" '
                         'strippath="false"/></mujoco>')


def mjcf_spec(source: MJCFSource) -> mujoco.MjSpec:
    """The ``MjSpec`` of an MJCF robot (:class:`~robots.robot.MJCFSource`) as the simulation uses it: its own
    actuators, keyframes and contact pairs removed (a torque motor per joint is added by :func:`mujoco_spec`),
    its geoms kept for rendering but out of the collisions (the contact spheres of the controller's contact
    model collide), its free joint named ``root_joint``, and with ``strip_friction`` no joint friction.

    Args:
        source: the MJCF file and what to change in it.

    Returns:
        The spec, not compiled.
    """
    spec = mujoco.MjSpec.from_file(source.path)
    for el in list(spec.actuators) + list(spec.keys) + list(spec.pairs) + list(spec.excludes):
        spec.delete(el)
    for g in spec.geoms:
        g.contype = 0
        g.conaffinity = 0
    for j in spec.joints:
        if j.type == mujoco.mjtJoint.mjJNT_FREE:
            j.name = "root_joint"
        elif source.strip_friction:
            j.frictionloss = 0.0
    return spec


def build_mujoco(robot: Robot, scene: Sequence = (), timestep: float = 5e-4, visual: bool = False) -> MujocoRobot:
    """Compile the robot with the given scene objects (see :mod:`robots.scene`).

    ``timestep`` is MuJoCo's integration step [s]; the default 0.5 ms (two physics steps
    per 1 kHz control tick) resolves the stiff tool–surface contacts of the scenes.

    Args:
        robot: the robot.
        scene: scene objects (:mod:`robots.scene`), each added with its ``add_to(spec, robot)`` and, after
            compilation, given its MuJoCo ids with ``resolve(model)``.
        timestep: MuJoCo's integration step [s], > 0.
        visual: with the robot's visual meshes (rendering only; they do not collide).

    Returns:
        The compiled model with the robot's state-vector mapping and the scene.

    Raises:
        ValueError: when ``timestep`` is not > 0, a scene object is invalid, or the robot has no
            description to simulate.
        KeyError: when a contact sphere's (or a scene object's) body is not a body of the MuJoCo model.
    """
    if not timestep > 0:
        raise ValueError(f"timestep must be positive [s], got {timestep!r}")
    spec = mujoco_spec(robot, visual)
    spec.option.timestep = float(timestep)
    for d in getattr(robot, "simulation_differences", ()):  # the simulated robot is not the controller's model
        print(f"MuJoCo's {robot.name} differs from the controller's model: {d}", file=sys.stderr)
    added = [obj.add_to(spec, robot) for obj in scene]
    model = spec.compile()
    return _bind(robot, model, added)

def _bind(robot, model: mujoco.MjModel, scene: list) -> MujocoRobot:
    qpos_adr, dof_adr, act_ids = [], [], []
    if robot.floating_base:
        jid = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, "root_joint")
        qpos_adr += list(range(model.jnt_qposadr[jid], model.jnt_qposadr[jid] + 7))
        dof_adr += list(range(model.jnt_dofadr[jid], model.jnt_dofadr[jid] + 6))
    for jname in robot.joint_names:
        jid = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, jname)
        if jid < 0:
            raise RuntimeError(f"joint {jname!r} is missing from the MuJoCo model")
        qpos_adr.append(model.jnt_qposadr[jid])
        dof_adr.append(model.jnt_dofadr[jid])
    for jname in robot.actuated_joints:
        act_ids.append(mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_ACTUATOR, f"{jname}_motor"))
    # MuJoCo may order the joints differently from pinocchio (Talos: its URDF parser visits
    # the tree in another order); the address vectors map every entry, only repeats are wrong
    if len(set(dof_adr)) != len(dof_adr):  # pragma: no cover - defensive
        raise RuntimeError("two pinocchio joints map to the same MuJoCo dof")
    for obj in scene:
        if hasattr(obj, "resolve"):
            obj.resolve(model)
    ft_adr = None
    if robot.ft_sensor_link is not None:
        ft_adr = (int(model.sensor("ft_force").adr[0]), int(model.sensor("ft_torque").adr[0]))
    return MujocoRobot(
        robot=robot,
        model=model,
        qpos_adr=np.array(qpos_adr, dtype=int),
        dof_adr=np.array(dof_adr, dtype=int),
        actuator_ids=np.array(act_ids, dtype=int),
        scene=scene,
        ft_adr=ft_adr,
    )
