"""One robot description → a pinocchio ``Model`` and a MuJoCo ``MjModel``.

:class:`Robot` holds the geometry-free URDF text, the pinocchio model built from it, and
builds MuJoCo models from the *same* text with ``mujoco.MjSpec`` (:mod:`robots.mujoco_model`,
imported only when a simulation asks for it: the controller needs no MuJoCo), adding one torque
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
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
import pinocchio as pin

if TYPE_CHECKING:
    import mujoco

    from .mujoco_model import MujocoRobot
    from .payload import Payload

__all__ = ["ContactSphere", "Foot", "MJCFSource", "Robot", "close_matches_message"]


def close_matches_message(kind: str, name: str, candidates: Iterable[str]) -> str:
    """Error text for an unknown name that lists the closest valid names.

    Args:
        kind: what the name is of (``"frame"``, ``"joint"``), as the message says it.
        name: the unknown name.
        candidates: the valid names (up to five closest are listed).

    Returns:
        The message (for a ``KeyError``).
    """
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

    Args:
        body: the MuJoCo body (a URDF link, an MJCF body) the sphere is fixed to.
        radius: the sphere's radius [m].
        pos: the sphere's centre in the body frame [m]; default the body frame's origin.
    """

    body: str
    radius: float
    pos: tuple[float, float, float] = (0.0, 0.0, 0.0)


@dataclass(frozen=True)
class MJCFSource:
    """An MJCF file a robot's MuJoCo model is built from (:func:`robots.from_mjcf`), and what the loader
    changes in it each time: ``strip_friction`` sets every joint's ``frictionloss`` to 0.

    Args:
        path: the MJCF file's path.
        strip_friction: set every joint's ``frictionloss`` to 0 (default ``True``: the controller's model
            has no dry friction).
    """

    path: str
    strip_friction: bool = True


@dataclass(frozen=True)
class Foot:
    """A foot of a floating-base robot, as the controller's contact model sees it.

    ``kind="surface"``: a rectangular sole, ``frame`` at the centre of its bottom face (z = outward
    normal when flat), half extents ``half_length`` (frame x) × ``half_width`` (frame y) [m], for
    a :class:`tasks.SurfaceContact`; in MuJoCo four spheres at its corners. ``kind="point"``: a
    point foot, a sphere of ``radius`` [m] centred on ``frame``, for a rolling
    :class:`tasks.PointContact` (``radius=``); its contact point is the sphere's lowest point.
    ``body`` is the MuJoCo body carrying the frame (default ``frame``).

    Args:
        frame: the contact frame (a frame of the pinocchio model): the centre of a sole's bottom face, its
            z axis along the floor's outward normal (up) when the foot stands flat; or a point foot's sphere
            centre.
        kind: ``"surface"`` (default) or ``"point"``.
        half_length: a sole's half extent along the frame's x axis [m] (surface feet).
        half_width: a sole's half extent along the frame's y axis [m] (surface feet).
        radius: a point foot's sphere radius [m] (point feet; 0: a sharp point).
        body: the MuJoCo body carrying the frame, when the frame is not a body itself (default ``frame``).

    Raises:
        ValueError: when ``kind`` is neither ``"surface"`` nor ``"point"``.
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


class Robot:
    """A robot described once, available to pinocchio and MuJoCo.

    Usually made by :func:`robots.load`, :func:`robots.from_urdf` or :func:`robots.from_mjcf`, which
    prepare the description and the arguments below.

    Args:
        name: the robot's name (the catalogue's, or the description's).
        urdf: the geometry-free URDF text both models are built from; ``None`` for a robot made from an
            MJCF file (``mjcf``) or a pinocchio model (``model`` is then required).
        tool_frame: the frame scenarios use as end effector (the centre of its contact sphere), or ``None``.
        q_home: the default configuration ``(nq,)``, pinocchio order (a floating base first: position
            [m] and quaternion ``(x, y, z, w)``, normalised here).
        contact_spheres: the collision spheres added to the MuJoCo model.
        ft_sensor_link: the link carrying a wrist force/torque sensor (MuJoCo site ``ft_site`` at its
            origin), or ``None`` (default).
        description: one line about the robot.
        floating_base: the root is a free-flyer base (pinocchio's ``JointModelFreeFlyer``, MuJoCo's free
            joint); default ``False``.
        feet: the feet of a floating-base robot (contact frames and their geometry).
        model: the pinocchio model, when already built (default: built from ``urdf``).
        torque_rate_limit: the robot interface's torque-rate limit [N·m/s or N/s], one value for every
            actuated joint or one per joint, finite and > 0; ``None`` (default): not known.
        torque_rate_period: the period at which the interface checks that rate [s], finite and > 0;
            ``None`` (default): the controller's period.
        mjcf: the MJCF file MuJoCo builds the robot from (:func:`robots.from_mjcf`), or ``None``.
        payload: the rigid payload beyond ``ft_sensor_link`` (default: computed from ``urdf``,
            :func:`robots.payload.payload_beyond`).

    Attributes:
        name: catalogue name.
        urdf: the geometry-free URDF text both models are built from.
        model: pinocchio ``Model`` (fixed base).
        joint_names: names of the moving joints in pinocchio's order.
        actuated_joints: names of the actuated joints (all of them for fixed-base robots).
        selection: ``S`` (na × nv) with ``v_actuated = S v``; ``Sᵀ τ`` is the generalised force.
        effort_limit: from the URDF, per actuated joint [N·m or N].
        velocity_limit: from the URDF, per actuated joint [rad/s or m/s].
        q_lower: from the URDF, per joint (base excluded) [rad or m].
        q_upper: from the URDF, per joint (base excluded) [rad or m].
        q_home: a default configuration.
        tool_frame: the frame name scenarios use as end effector.
        contact_spheres: collision spheres added to the MuJoCo model.
        torque_rate_limit: the robot interface's torque-rate limit [N·m/s or N/s] (scalar or per
            joint), or ``None`` if not known.
        torque_rate_period: [s] the period at which the interface checks the torque rate (``None``: the
            controller's period).

    Raises:
        ValueError: when an actuated joint has no finite positive effort limit, ``q_home`` has not ``nq``
            values, ``torque_rate_limit`` (or its length) or ``torque_rate_period`` is invalid, or
            ``ft_sensor_link`` is given with neither ``urdf`` nor ``payload``.
        KeyError: when ``tool_frame``, a foot's frame or ``ft_sensor_link`` is not a frame of the model, or
            ``ft_sensor_link`` is not a link of ``urdf`` (closest names listed).
        NotImplementedError: when a joint below the root is not a 1-DoF revolute or prismatic joint.
    """

    def __init__(
        self,
        name: str,
        urdf: str | None,
        *,
        tool_frame: str | None,
        q_home: Sequence[float],
        contact_spheres: Sequence[ContactSphere] = (),
        ft_sensor_link: str | None = None,
        description: str = "",
        floating_base: bool = False,
        feet: Sequence[Foot] = (),
        model: pin.Model | None = None,
        torque_rate_limit: float | Sequence[float] | None = None,
        torque_rate_period: float | None = None,
        mjcf: "MJCFSource | None" = None,
        payload: Payload | None = None,
    ) -> None:
        self.name = name
        self.description = description
        #: the geometry-free URDF text (``None`` for a robot made from an MJCF file or a pinocchio model)
        self.urdf = urdf
        #: the MJCF file MuJoCo builds this robot from and what the loader changes in it (``None`` for a URDF)
        self.mjcf = mjcf
        self.floating_base = bool(floating_base)
        if model is not None:
            self.model = model
        elif self.floating_base:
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
        if not np.all(np.isfinite(self.effort_limit) & (self.effort_limit > 0)):
            raise ValueError(f"robot {name!r}: every actuated joint needs a finite positive effort limit, "
                             f"got {self.effort_limit}")
        #: the robot interface's torque-rate limit [N·m/s or N/s] per actuated joint (``None``: not known);
        #: a :class:`~tasks.TorqueRateLimit` in a controller's stack keeps every returned τ within it
        self.torque_rate_limit: np.ndarray | None = None
        #: [s] the period at which the interface checks that rate (``None``: the controller's period); a
        #: controller slower than it may change τ by only ``torque_rate_limit · torque_rate_period`` a tick
        self.torque_rate_period: float | None = None
        if torque_rate_period is not None:
            if not (np.isfinite(torque_rate_period) and torque_rate_period > 0):
                raise ValueError(f"robot {name!r}: torque_rate_period must be finite and > 0 [s], "
                                 f"got {torque_rate_period!r}")
            self.torque_rate_period = float(torque_rate_period)
        if torque_rate_limit is not None:
            rate = np.broadcast_to(np.asarray(torque_rate_limit, dtype=float), (self.na,)).copy()
            if not np.all(np.isfinite(rate) & (rate > 0)):
                raise ValueError(f"robot {name!r}: torque_rate_limit must be finite and > 0, got {torque_rate_limit!r}")
            self.torque_rate_limit = rate
        self.q_home = np.asarray(q_home, dtype=float).copy()
        if self.q_home.shape != (self.nq,):
            raise ValueError(f"robot {name!r}: q_home has shape {self.q_home.shape}, expected ({self.nq},)")
        if self.floating_base:
            self.q_home[3:7] /= np.linalg.norm(self.q_home[3:7])
        self.tool_frame = tool_frame
        if tool_frame is not None:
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
            if payload is not None:
                self.payload = payload
            elif urdf is None:
                raise ValueError(f"robot {name!r}: a wrist F/T sensor needs the URDF (its payload's inertia)")
            else:
                self.payload = payload_beyond(urdf, ft_sensor_link)
        #: what the loader changed in the description or what the two models differ in (see robots.loaders)
        self.model_notes: list[str] = []
        #: the description with its visual meshes only (paths resolved), for rendering; ``None``: none
        self.visual_urdf: str | None = None
        #: the description's collision elements (robots.loaders.collision_geometry), for collision-avoidance shapes
        self.collision_geometry: list[dict] = []
        #: where the simulated robot differs from the controller's model (printed when a simulation is built)
        self.simulation_differences: list[str] = []
        self._mj_model = None

    @classmethod
    def from_pinocchio(cls, model: pin.Model, *, name: str | None = None, tool_frame: str | None = None,
                       q_home: Sequence[float] | None = None) -> "Robot":
        """A robot for the controller alone, from a pinocchio ``Model`` (no URDF: nothing to simulate).

        A first joint ``JointModelFreeFlyer`` is a floating base; the effort limits are the model's;
        ``q_home`` defaults to ``pinocchio.neutral(model)``.

        Args:
            model: the pinocchio model (1-DoF revolute and prismatic joints below an optional free flyer).
            name: the robot's name (default: the model's, else ``"robot"``).
            tool_frame: the end-effector frame, or ``None`` (default).
            q_home: the default configuration ``(nq,)``, pinocchio order; default ``pinocchio.neutral(model)``.

        Returns:
            The robot (``urdf`` is ``None``: it cannot be simulated).

        Raises:
            KeyError: when ``tool_frame`` is not a frame of the model.
            ValueError: when ``q_home`` has not ``nq`` values, or a joint has no finite positive effort limit.
            NotImplementedError: when a joint below the root is not a 1-DoF joint.
        """
        floating = model.njoints > 1 and model.joints[1].shortname() == "JointModelFreeFlyer"
        q0 = pin.neutral(model) if q_home is None else q_home
        return cls(name or model.name or "robot", None, tool_frame=tool_frame, q_home=q0, floating_base=floating,
                   model=model, description="from a pinocchio model")

    # ------------------------------------------------------------------ frames
    def frame_names(self) -> list[str]:
        """Names of every frame of the pinocchio model (bodies, joints, fixed frames), in index order."""
        return [f.name for f in self.model.frames]

    def frame_id(self, name: str) -> int:
        """pinocchio frame index of ``name``; ``KeyError`` listing close matches if unknown.

        Args:
            name: the frame's name; a link and a joint of the same name give the link's (body) frame.

        Returns:
            The index into ``model.frames``.

        Raises:
            KeyError: when the model has no frame ``name`` (closest names listed).
            TypeError: when ``name`` is not a ``str``.
        """
        if not isinstance(name, str):
            raise TypeError(f"frame name must be a str, got {type(name).__name__}")
        if not self.model.existFrame(name):
            raise KeyError(close_matches_message("frame", name, self.frame_names()))
        try:
            return self.model.getFrameId(name)
        except ValueError:  # a link and a joint of the same name (z1's gripperStator): the link's frame
            return self.model.getFrameId(name, pin.FrameType.BODY)

    def joint_index(self, name: str) -> int:
        """Index of joint ``name`` among the joints (= its index in ``q[q_joints]``, ``v[v_joints]``,
        ``τ``; for a fixed-base robot also in ``q`` and ``v``).

        Args:
            name: the joint's name (one of :attr:`joint_names`).

        Returns:
            Its index, from 0.

        Raises:
            KeyError: when ``name`` is not a moving joint of the robot (closest names listed).
        """
        if name not in self.joint_names:
            raise KeyError(close_matches_message("joint", name, self.joint_names))
        return self.joint_names.index(name)

    @property
    def mass(self) -> float:
        """Total mass [kg]."""
        return float(sum(inertia.mass for inertia in self.model.inertias))

    # ------------------------------------------------------------------ MuJoCo (validation side)
    def mujoco_spec(self, visual: bool = False) -> mujoco.MjSpec:
        """A fresh ``mujoco.MjSpec`` of the robot: URDF + motors + contact spheres (:mod:`robots.mujoco_model`);
        ``visual``: with the visual meshes (rendering only: they do not collide).

        Args:
            visual: add the visual meshes (default ``False``).

        Returns:
            A new spec, not compiled.

        Raises:
            ValueError: when the robot was made from a pinocchio model (no description to simulate).
            KeyError: when a contact sphere's body is not a body of the MuJoCo model.
        """
        from .mujoco_model import mujoco_spec

        return mujoco_spec(self, visual)

    def build_mujoco(self, scene: Sequence = (), timestep: float = 5e-4, visual: bool = False) -> MujocoRobot:
        """Compile the robot with the given scene objects into a :class:`~robots.mujoco_model.MujocoRobot`
        (see :mod:`robots.scene`); ``timestep`` is MuJoCo's integration step [s]; ``visual``: with the
        visual meshes (rendering only).

        Args:
            scene: scene objects (:class:`~robots.scene.Ground`, :class:`~robots.scene.CompliantSurface`,
                obstacles, …), each added to the model, then given its MuJoCo ids.
            timestep: MuJoCo's integration step [s], > 0; default 0.5 ms.
            visual: with the visual meshes (default ``False``).

        Returns:
            The compiled model and its mapping of pinocchio's ``q`` / ``v`` to MuJoCo's ``qpos`` / ``qvel``.

        Raises:
            ValueError: when ``timestep`` is not > 0, a scene object is invalid, or the robot has no
                description to simulate.
            KeyError: when a contact sphere's body is not a body of the MuJoCo model.
        """
        from .mujoco_model import build_mujoco

        return build_mujoco(self, scene, timestep, visual)

    @property
    def mj_model(self):
        """The robot alone in MuJoCo (no scene), compiled once and cached."""
        if self._mj_model is None:
            self._mj_model = self.build_mujoco().model
        return self._mj_model

    def random_configuration(self, rng: np.random.Generator) -> np.ndarray:
        """Uniform sample inside the joint limits (clipped to ±π); a floating base gets a position
        in [−1, 1]³ m and a uniformly random unit quaternion.

        Args:
            rng: the random generator (e.g. ``numpy.random.default_rng(seed)``).

        Returns:
            A configuration ``(nq,)``, pinocchio order (quaternion ``(x, y, z, w)``).
        """
        lo = np.maximum(self.q_lower, -np.pi)
        hi = np.minimum(self.q_upper, np.pi)
        joints = rng.uniform(lo, hi)
        if not self.floating_base:
            return joints
        quat = rng.normal(size=4)
        return np.concatenate([rng.uniform(-1.0, 1.0, 3), quat / np.linalg.norm(quat), joints])

    def __repr__(self) -> str:
        return f"Robot({self.name!r}, nq={self.nq}, nv={self.nv}, na={self.na}, tool_frame={self.tool_frame!r})"
