"""One robot description → a pinocchio ``Model`` and a MuJoCo ``MjModel``.

:class:`Robot` holds the geometry-free URDF text, the pinocchio model built from it, and
builds MuJoCo models from the *same* text with :class:`mujoco.MjSpec`, adding one torque
(motor) actuator per actuated joint (``ctrl`` = joint torque [N·m] or force [N], range =
the URDF effort limit), the robot's contact geometry and, on request, a scene.

State vectors: for fixed-base robots pinocchio's ``q``/``v`` and MuJoCo's robot
``qpos``/``qvel`` entries are the same numbers in the same joint order; :class:`MujocoRobot`
keeps the addresses, so MuJoCo models with extra joints (a spring plate of a scene) map
correctly.

Floating-base robots (``floating_base=True``) get pinocchio's ``JointModelFreeFlyer`` and a
MuJoCo free joint on the root link. The two conventions differ and :class:`MujocoRobot`
converts between them:

==========================  ======================================  ==========================================
                            pinocchio ``q`` / ``v``                 MuJoCo ``qpos`` / ``qvel``
==========================  ======================================  ==========================================
base position               ``q[0:3]`` world                        ``qpos[0:3]`` world
base orientation            ``q[3:7]`` quaternion ``(x, y, z, w)``  ``qpos[3:7]`` quaternion ``(w, x, y, z)``
base linear velocity        ``v[0:3]`` **base frame** (``Rᵀ ṗ``)    ``qvel[0:3]`` **world frame** (``ṗ``)
base angular velocity       ``v[3:6]`` base frame                   ``qvel[3:6]`` base frame
joints                      ``q[7:]``, ``v[6:]``                    same order, same values
==========================  ======================================  ==========================================
"""

from __future__ import annotations

import difflib
from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field

import mujoco
import numpy as np
import pinocchio as pin

from .urdf import add_mujoco_compiler_block

__all__ = ["ContactSphere", "Foot", "MujocoRobot", "Robot", "close_matches_message"]


def close_matches_message(kind: str, name: str, candidates: Iterable[str]) -> str:
    """Error text for an unknown name that lists the closest valid names."""
    candidates = list(candidates)
    close = difflib.get_close_matches(name, candidates, n=5, cutoff=0.4)
    hint = f"; closest: {', '.join(close)}" if close else ""
    return f"unknown {kind} {name!r}{hint} (there are {len(candidates)} {kind}s; see robot.frame_names())"


@dataclass(frozen=True)
class ContactSphere:
    """A collision sphere attached to a robot body in MuJoCo.

    ``pos`` is the sphere centre in the body frame [m]. Robot tool frames are defined at
    the centre of their contact sphere; scenes offset their surfaces by ``radius`` so that
    contact starts exactly when the tool frame origin reaches the surface position.
    """

    body: str
    radius: float
    pos: tuple[float, float, float] = (0.0, 0.0, 0.0)


@dataclass(frozen=True)
class Foot:
    """A foot of a floating-base robot, as the controller's contact model sees it.

    ``kind="surface"``: a rectangular sole, ``frame`` at the centre of its bottom face (z = outward
    normal when flat), half extents ``half_length`` (frame x) × ``half_width`` (frame y) [m], for
    a :class:`tasks.SurfaceContact`; in MuJoCo four spheres at its corners. ``kind="point"``: a
    point foot, a sphere of ``radius`` [m] centred on ``frame``, for a rolling
    :class:`tasks.PointContact` (``radius=``); its contact point is the sphere's lowest point.
    ``body`` is the MuJoCo body carrying the frame (default ``frame``).
    """

    frame: str
    kind: str = "surface"
    half_length: float = 0.0
    half_width: float = 0.0
    radius: float = 0.0
    body: str | None = None

    def __post_init__(self) -> None:
        if self.kind not in ("surface", "point"):
            raise ValueError(f"foot kind must be 'surface' or 'point', got {self.kind!r}")


@dataclass
class MujocoRobot:
    """A compiled MuJoCo model of a robot (plus scene) and its state-vector mapping.

    Attributes:
        model: the ``MjModel``.
        qpos_adr: indices into ``data.qpos`` of pinocchio's ``q`` entries, in order.
        dof_adr: indices into ``data.qvel`` of pinocchio's ``v`` entries, in order.
        actuator_ids: MuJoCo actuator index of each actuated joint, in the robot's order.
        scene: the scene objects that were added (with their MuJoCo ids resolved).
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
        payload beyond it, in the sensor frame. Use :class:`osc.sensing.WrenchEstimator` to get
        the contact wrench."""
        if self.ft_adr is None:
            raise RuntimeError(f"robot {self.robot.name!r} has no force/torque sensor")
        fa, ta = self.ft_adr
        return data.sensordata[fa:fa + 3].copy(), data.sensordata[ta:ta + 3].copy()

    def make_data(self) -> mujoco.MjData:
        return mujoco.MjData(self.model)

    def get_state(self, data: mujoco.MjData) -> tuple[np.ndarray, np.ndarray]:
        """(q, v) in pinocchio's convention, read from MuJoCo ``data`` (see the module table)."""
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
        """Write pinocchio ``q`` (and ``v``, default zero) into MuJoCo ``data`` and run ``mj_forward``."""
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
        """Command joint torques ``tau`` (robot's actuated-joint order) to the motors."""
        data.ctrl[self.actuator_ids] = tau


class Robot:
    """A robot described once, available to pinocchio and MuJoCo.

    Attributes:
        name: catalogue name.
        urdf: the geometry-free URDF text both models are built from.
        model: pinocchio ``Model`` (fixed base).
        joint_names: names of the moving joints in pinocchio's order.
        actuated_joints: names of the actuated joints (all of them for fixed-base robots).
        selection: ``S`` (na × nv) with ``v_actuated = S v``; ``Sᵀ τ`` is the generalised force.
        effort_limit, velocity_limit, q_lower, q_upper: from the URDF, per actuated joint / per q.
        q_home: a default configuration.
        tool_frame: the frame name scenarios use as end effector.
        contact_spheres: collision spheres added to the MuJoCo model.
    """

    def __init__(
        self,
        name: str,
        urdf: str,
        *,
        tool_frame: str,
        q_home: Sequence[float],
        contact_spheres: Sequence[ContactSphere] = (),
        ft_sensor_link: str | None = None,
        description: str = "",
        floating_base: bool = False,
        feet: Sequence[Foot] = (),
    ) -> None:
        self.name = name
        self.description = description
        self.urdf = urdf
        self.floating_base = bool(floating_base)
        if self.floating_base:
            self.model: pin.Model = pin.buildModelFromXML(urdf, pin.JointModelFreeFlyer())
        else:
            self.model = pin.buildModelFromXML(urdf)
        model = self.model
        self.nq, self.nv = model.nq, model.nv
        first = 2 if self.floating_base else 1
        #: the moving 1-DoF joints (the free flyer ``root_joint`` excluded), pinocchio order
        self.joint_names: list[str] = [model.names[i] for i in range(first, model.njoints)]
        for i in range(first, model.njoints):
            if model.joints[i].nq != 1 or model.joints[i].nv != 1:
                raise NotImplementedError(
                    f"joint {model.names[i]!r} of type {model.joints[i].shortname()} is not supported "
                    "(only 1-DoF revolute and prismatic joints below the root)"
                )
        #: entries of ``q`` / ``v`` that belong to the free-flyer base (7 / 6, or 0 / 0)
        self.nq_base, self.nv_base = (7, 6) if self.floating_base else (0, 0)
        #: slices of the joint entries in ``q`` and ``v``
        self.q_joints = slice(self.nq_base, self.nq)
        self.v_joints = slice(self.nv_base, self.nv)
        self.actuated_joints = list(self.joint_names)
        self.na = len(self.actuated_joints)
        self.selection = np.zeros((self.na, self.nv))
        self.selection[:, self.v_joints] = np.eye(self.na)
        self.effort_limit = np.array(model.effortLimit, dtype=float)[self.v_joints].copy()
        self.velocity_limit = np.array(model.velocityLimit, dtype=float)[self.v_joints].copy()
        #: joint position limits (one per joint, base excluded)
        self.q_lower = np.array(model.lowerPositionLimit, dtype=float)[self.q_joints].copy()
        self.q_upper = np.array(model.upperPositionLimit, dtype=float)[self.q_joints].copy()
        if np.any(self.effort_limit <= 0):
            raise ValueError(f"robot {name!r}: every actuated joint needs a positive URDF effort limit, got {self.effort_limit}")
        self.q_home = np.asarray(q_home, dtype=float).copy()
        if self.q_home.shape != (self.nq,):
            raise ValueError(f"robot {name!r}: q_home has shape {self.q_home.shape}, expected ({self.nq},)")
        if self.floating_base:
            self.q_home[3:7] /= np.linalg.norm(self.q_home[3:7])
        self.tool_frame = tool_frame
        self.frame_id(tool_frame)  # validates
        #: feet of a floating-base robot (contact frames and their geometry)
        self.feet = tuple(feet)
        for foot in self.feet:
            self.frame_id(foot.frame)
        self.contact_spheres = tuple(contact_spheres)
        #: link carrying the wrist force/torque sensor (MuJoCo site ``ft_site`` at its origin)
        self.ft_sensor_link = ft_sensor_link
        self.payload = None
        if ft_sensor_link is not None:
            from .payload import payload_beyond

            self.frame_id(ft_sensor_link)
            self.payload = payload_beyond(urdf, ft_sensor_link)
        self._mj_model: mujoco.MjModel | None = None

    # ------------------------------------------------------------------ frames
    def frame_names(self) -> list[str]:
        return [f.name for f in self.model.frames]

    def frame_id(self, name: str) -> int:
        """pinocchio frame index of ``name``; ``KeyError`` listing close matches if unknown."""
        if not isinstance(name, str):
            raise TypeError(f"frame name must be a str, got {type(name).__name__}")
        if not self.model.existFrame(name):
            raise KeyError(close_matches_message("frame", name, self.frame_names()))
        return self.model.getFrameId(name)

    def joint_index(self, name: str) -> int:
        """Index of joint ``name`` among the joints (= its index in ``q[q_joints]``, ``v[v_joints]``,
        ``τ``; for a fixed-base robot also in ``q`` and ``v``)."""
        if name not in self.joint_names:
            raise KeyError(close_matches_message("joint", name, self.joint_names))
        return self.joint_names.index(name)

    @property
    def mass(self) -> float:
        """Total mass [kg]."""
        return float(sum(inertia.mass for inertia in self.model.inertias))

    # ------------------------------------------------------------------ MuJoCo
    def mujoco_spec(self) -> mujoco.MjSpec:
        """A fresh ``MjSpec`` of the robot: URDF + motors + contact spheres, nothing else.

        Each call returns a new spec, so scenes added to it never leak into another model.
        """
        spec = mujoco.MjSpec.from_string(add_mujoco_compiler_block(self.urdf))
        spec.option.timestep = 5e-4
        spec.modelname = self.name
        if self.floating_base:
            spec.worldbody.first_body().add_freejoint(name="root_joint")
        for jname, effort in zip(self.actuated_joints, self.effort_limit):
            act = spec.add_actuator(name=f"{jname}_motor", target=jname, trntype=mujoco.mjtTrn.mjTRN_JOINT)
            # A pure torque source: force = gain * ctrl with gain 1, no bias.
            act.gainprm[0] = 1.0
            act.ctrlrange = [-float(effort), float(effort)]
            act.ctrllimited = True
        if self.ft_sensor_link is not None:
            # a wrist F/T sensor: MuJoCo reports the force and torque the parent link exerts on
            # everything beyond the site, in the site frame (= the sensor link frame)
            spec.body(self.ft_sensor_link).add_site(name="ft_site", pos=[0.0, 0.0, 0.0], size=[0.005, 0, 0])
            for kind, typ in (("force", mujoco.mjtSensor.mjSENS_FORCE), ("torque", mujoco.mjtSensor.mjSENS_TORQUE)):
                spec.add_sensor(name=f"ft_{kind}", type=typ, objtype=mujoco.mjtObj.mjOBJ_SITE, objname="ft_site")
        for k, sph in enumerate(self.contact_spheres):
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

    def build_mujoco(self, scene: Sequence = (), timestep: float = 5e-4) -> MujocoRobot:
        """Compile the robot with the given scene objects (see :mod:`robots.scene`).

        ``timestep`` is MuJoCo's integration step [s]; the default 0.5 ms (two physics steps
        per 1 kHz control tick) resolves the stiff tool–surface contacts of the scenes.
        """
        if not timestep > 0:
            raise ValueError(f"timestep must be positive [s], got {timestep!r}")
        spec = self.mujoco_spec()
        spec.option.timestep = float(timestep)
        added = [obj.add_to(spec, self) for obj in scene]
        model = spec.compile()
        return self._bind(model, added)

    def _bind(self, model: mujoco.MjModel, scene: list) -> MujocoRobot:
        qpos_adr, dof_adr, act_ids = [], [], []
        if self.floating_base:
            jid = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, "root_joint")
            qpos_adr += list(range(model.jnt_qposadr[jid], model.jnt_qposadr[jid] + 7))
            dof_adr += list(range(model.jnt_dofadr[jid], model.jnt_dofadr[jid] + 6))
        for jname in self.joint_names:
            jid = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, jname)
            if jid < 0:
                raise RuntimeError(f"joint {jname!r} is missing from the MuJoCo model")
            qpos_adr.append(model.jnt_qposadr[jid])
            dof_adr.append(model.jnt_dofadr[jid])
        for jname in self.actuated_joints:
            act_ids.append(mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_ACTUATOR, f"{jname}_motor"))
        # MuJoCo may order the joints differently from pinocchio (Talos: its URDF parser visits
        # the tree in another order); the address vectors map every entry, only repeats are wrong
        if len(set(dof_adr)) != len(dof_adr):  # pragma: no cover - defensive
            raise RuntimeError("two pinocchio joints map to the same MuJoCo dof")
        for obj in scene:
            if hasattr(obj, "resolve"):
                obj.resolve(model)
        ft_adr = None
        if self.ft_sensor_link is not None:
            ft_adr = (int(model.sensor("ft_force").adr[0]), int(model.sensor("ft_torque").adr[0]))
        return MujocoRobot(
            robot=self,
            model=model,
            qpos_adr=np.array(qpos_adr, dtype=int),
            dof_adr=np.array(dof_adr, dtype=int),
            actuator_ids=np.array(act_ids, dtype=int),
            scene=scene,
            ft_adr=ft_adr,
        )

    @property
    def mj_model(self) -> mujoco.MjModel:
        """The robot alone in MuJoCo (no scene), compiled once and cached."""
        if self._mj_model is None:
            self._mj_model = self.build_mujoco().model
        return self._mj_model

    def random_configuration(self, rng: np.random.Generator) -> np.ndarray:
        """Uniform sample inside the joint limits (clipped to ±π); a floating base gets a position
        in [−1, 1]³ m and a uniformly random unit quaternion."""
        lo = np.maximum(self.q_lower, -np.pi)
        hi = np.minimum(self.q_upper, np.pi)
        joints = rng.uniform(lo, hi)
        if not self.floating_base:
            return joints
        quat = rng.normal(size=4)
        return np.concatenate([rng.uniform(-1.0, 1.0, 3), quat / np.linalg.norm(quat), joints])

    def __repr__(self) -> str:
        return f"Robot({self.name!r}, nq={self.nq}, nv={self.nv}, na={self.na}, tool_frame={self.tool_frame!r})"
