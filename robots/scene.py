"""Scene objects added to a robot's MuJoCo model: ground and compliant surfaces.

A compliant surface is a rigid plate on a spring joint: the plate slides along the
surface normal ``n`` with joint stiffness ``k_e`` [N/m] and damping ``d_e`` [N·s/m], and
is gravity-compensated so that it rests exactly at its nominal position. The contact
between the robot's tool sphere and the plate is made very stiff (penetration of
micrometres), so the contact force obeys the environment model of the force control laws

    f = k_e · (x − x_e)        (static),  with  x − x_e = n · (p_e − p_tool) ≥ 0,

where ``p_tool`` is the tool frame origin (the centre of the robot's contact sphere),
``p_e`` the surface's nominal point and ``f`` the normal force the robot applies to the
surface, **positive when pushing into the surface**. The plate face is set back by the
tool-sphere radius so that contact begins exactly when ``n · (p_e − p_tool) = 0``. The
law is measured in ``tests/test_scene.py``, not assumed.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import mujoco
import numpy as np

if TYPE_CHECKING:
    from .robot import Robot

__all__ = ["Ground", "CompliantSurface", "SphereObstacle", "BoxObstacle", "CapsuleObstacle", "MeshObstacle", "RobotShapes",
           "table", "wall", "slanted_plane",
           "quat_from_normal"]


def quat_from_normal(normal: np.ndarray, spin: float = 0.0) -> np.ndarray:
    """Unit quaternion (w, x, y, z) rotating the z axis onto ``normal``, then ``spin`` [rad] about it.

    Args:
        normal: the direction the z axis is turned onto ``(3,)`` (world axes; normalised here).
        spin: rotation about the new z axis [rad], applied after (turns the x and y axes).

    Returns:
        The quaternion ``(4,)`` in MuJoCo's order ``(w, x, y, z)``.

    Raises:
        ValueError: when ``normal`` is zero or not finite.
    """
    n = np.asarray(normal, dtype=float)
    norm = np.linalg.norm(n)
    if not np.isfinite(norm) or norm < 1e-12:
        raise ValueError(f"surface normal must be a non-zero finite 3-vector, got {normal!r}")
    n = n / norm
    z = np.array([0.0, 0.0, 1.0])
    c = float(np.dot(z, n))
    axis = np.cross(z, n)
    s = np.linalg.norm(axis)
    if s < 1e-12:
        q = np.array([1.0, 0.0, 0.0, 0.0]) if c > 0 else np.array([0.0, 1.0, 0.0, 0.0])
    else:
        angle = np.arctan2(s, c)
        axis = axis / s
        q = np.concatenate([[np.cos(angle / 2)], np.sin(angle / 2) * axis])
    if spin:
        qs = np.array([np.cos(spin / 2), 0.0, 0.0, np.sin(spin / 2)])
        q = _quat_mul(q, qs)
    return q


def _quat_mul(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    w1, x1, y1, z1 = a
    w2, x2, y2, z2 = b
    return np.array([
        w1 * w2 - x1 * x2 - y1 * y2 - z1 * z2,
        w1 * x2 + x1 * w2 + y1 * z2 - z1 * y2,
        w1 * y2 - x1 * z2 + y1 * w2 + z1 * x2,
        w1 * z2 + x1 * y2 - y1 * x2 + z1 * w2,
    ])


@dataclass
class Ground:
    """A horizontal plane at ``z = height``: the floor the floating-base robots stand on.

    ``friction`` is MuJoCo's sliding friction coefficient of the floor (the controllers' cones
    use a smaller μ, so whether their forces stay inside them is a measurement, not a given);
    ``solref`` = (time constant [s], damping ratio) of MuJoCo's contact, stiff by default
    (2 ms: sub-millimetre penetration under a 90 kg robot) so it is close to the controller's
    rigid-contact model.

    Args:
        height: the floor's height ``z`` [m] (world).
        name: the MuJoCo geom's name.
        friction: MuJoCo's sliding friction coefficient μ of the floor [-] (its torsional and rolling
            coefficients are fixed at 0.005 and 0.0001).
        solref: MuJoCo's contact ``solref``: (time constant [s], damping ratio [-]).
        solimp: MuJoCo's contact ``solimp``: (d_min, d_max [-], width [m], midpoint, power [-]).
        impratio: MuJoCo's ``impratio`` [-] (frictional-to-normal impedance; > 1 reduces the creep of its
            soft friction), set on the whole model.
        cone: MuJoCo's friction cone, ``"pyramidal"`` (default) or ``"elliptic"``, set on the whole model.

    Raises:
        ValueError: when ``cone`` is neither ``"pyramidal"`` nor ``"elliptic"`` (raised by :meth:`add_to`,
            when the model is built).
    """

    height: float = 0.0
    name: str = "ground"
    friction: float = 1.0
    solref: tuple[float, float] = (0.002, 1.0)
    solimp: tuple[float, float, float, float, float] = (0.9, 0.95, 0.001, 0.5, 2.0)
    #: MuJoCo's ``impratio`` (frictional-to-normal impedance; > 1 reduces the creep of its soft
    #: friction) and ``cone`` (``"pyramidal"`` or ``"elliptic"``), set on the whole model
    impratio: float = 1.0
    cone: str = "pyramidal"

    def add_to(self, spec: mujoco.MjSpec, robot: Robot) -> "Ground":
        """Add the floor (a plane geom) to ``spec`` and set the model's ``impratio`` and ``cone``.

        Args:
            spec: the robot's MuJoCo spec, not compiled yet.
            robot: the robot (unused: the floor is the same for every robot).

        Returns:
            This object.

        Raises:
            ValueError: when ``cone`` is neither ``"pyramidal"`` nor ``"elliptic"``.
        """
        spec.worldbody.add_geom(
            name=self.name,
            type=mujoco.mjtGeom.mjGEOM_PLANE,
            size=[5.0, 5.0, 0.1],
            pos=[0.0, 0.0, self.height],
            rgba=[0.8, 0.85, 0.8, 1.0],
            friction=[float(self.friction), 0.005, 0.0001],
            solref=[float(x) for x in self.solref],
            solimp=[float(x) for x in self.solimp],
        )
        spec.option.impratio = float(self.impratio)
        cones = {"pyramidal": mujoco.mjtCone.mjCONE_PYRAMIDAL, "elliptic": mujoco.mjtCone.mjCONE_ELLIPTIC}
        if self.cone not in cones:
            raise ValueError(f"Ground cone must be one of {sorted(cones)}, got {self.cone!r}")
        spec.option.cone = cones[self.cone]
        return self

    def resolve(self, model: mujoco.MjModel) -> None:
        """Look up the floor's geom id (``geom_id``) in the compiled ``model``.

        Args:
            model: the compiled model the floor was added to.
        """
        self.geom_id = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_GEOM, self.name)


@dataclass
class CompliantSurface:
    """A flat surface of known stiffness, placed at a given pose.

    Args:
        position: a point ``p_e`` of the surface at rest, world frame [m].
        normal: outward normal ``n`` (pointing from the surface towards the robot), world frame.
        stiffness: environment stiffness ``k_e`` along ``n`` [N/m], > 0.
        damping: environment damping ``d_e`` along ``n`` [N·s/m], ≥ 0.
        size: half-extents of the face in its own x and y [m].
        friction: Coulomb friction coefficient of the face; 0 gives a frictionless contact.
        friction_model: ``"coulomb"`` (default): MuJoCo's contact stays frictionless and the
            simulation applies ``F_t = −μ N v_t / max(|v_t|, v_ε)`` at the contact point every
            physics step (:meth:`friction_wrenches`), because MuJoCo's frictional contacts make the
            normal force chatter while sliding (contacts appear and disappear every few steps,
            measured on MuJoCo 4.0.1; cf. google-deepmind/mujoco#1768); ``"mujoco"``: MuJoCo's
            own frictional contact (condim 3).
        friction_eps: ``v_ε`` [m/s], below which the friction is viscous (regularised Coulomb).
        tool_radius: radius of the robot's contact sphere [m]; ``None`` takes the robot's first (0 if it has
            none).
        mass: plate mass [kg]; ``None`` picks ``max(0.005, k_e (4 Δt)², 4 d_e Δt)`` for the
            simulation step ``Δt``, which keeps the plate's own spring mode (ω Δt ≤ 1/4) and its
            damping (d_e Δt / m ≤ 1/4) well inside what the integrator resolves. With the default
            Δt = 0.5 ms that is 5 g for k_e ≤ 1.25e3 N/m and 0.4 kg for k_e = 1e5 N/m; the plate
            mass adds to the robot's inertia while in contact (scenarios account for it).
        spin: rotation of the face about ``n`` [rad] (turns its x and y axes, hence ``size``); default 0.
        thickness: thickness of the plate behind the face [m] (its box geom).
        contact_impedance: MuJoCo ``solimp`` impedance of the tool–plate contact, in (0, 1);
            closer to 1 is harder (less penetration).
        name: the MuJoCo body's name (its joint is ``<name>_spring``, its geom ``<name>_face``): unique
            in a scene.

    Raises:
        ValueError: when ``stiffness`` is not finite and > 0, ``damping`` not finite and ≥ 0, ``friction``
            not finite and ≥ 0, ``friction_model`` neither ``"coulomb"`` nor ``"mujoco"``, ``friction_eps``
            not finite and > 0, ``contact_impedance`` not in (0, 1), or ``normal`` zero or not finite.
    """

    position: tuple[float, float, float]
    normal: tuple[float, float, float]
    stiffness: float
    damping: float = 0.0
    size: tuple[float, float] = (0.3, 0.3)
    friction: float = 0.0
    friction_model: str = "coulomb"
    friction_eps: float = 1e-3
    tool_radius: float | None = None
    mass: float | None = None
    spin: float = 0.0
    thickness: float = 0.02
    contact_impedance: float = 0.999
    name: str = "surface"
    # resolved after compilation
    joint_qpos_adr: int = field(default=-1, init=False)
    joint_dof_adr: int = field(default=-1, init=False)
    geom_id: int = field(default=-1, init=False)

    def __post_init__(self) -> None:
        if not (np.isfinite(self.stiffness) and self.stiffness > 0):
            raise ValueError(f"CompliantSurface stiffness must be finite and > 0 [N/m], got {self.stiffness!r}")
        if not (0.0 < self.contact_impedance < 1.0):
            raise ValueError(f"CompliantSurface contact_impedance must be in (0, 1), got {self.contact_impedance!r}")
        if not (np.isfinite(self.damping) and self.damping >= 0):
            raise ValueError(f"CompliantSurface damping must be finite and >= 0 [N·s/m], got {self.damping!r}")
        if not (np.isfinite(self.friction) and self.friction >= 0):
            raise ValueError(f"CompliantSurface friction must be >= 0, got {self.friction!r}")
        if self.friction_model not in ("coulomb", "mujoco"):
            raise ValueError(f"CompliantSurface friction_model must be 'coulomb' or 'mujoco', got {self.friction_model!r}")
        if not (np.isfinite(self.friction_eps) and self.friction_eps > 0):
            raise ValueError(f"CompliantSurface friction_eps must be > 0 [m/s], got {self.friction_eps!r}")
        n = np.asarray(self.normal, dtype=float)
        self.unit_normal = n / np.linalg.norm(n) if np.linalg.norm(n) > 0 else n
        quat_from_normal(n)  # validates

    def plate_mass_for(self, timestep: float) -> float:
        """The plate's mass [kg] for the simulation step ``timestep`` [s]: ``mass`` if given, else the rule
        of ``mass`` above.

        Args:
            timestep: MuJoCo's integration step [s].

        Returns:
            The mass [kg].
        """
        if self.mass is not None:
            return float(self.mass)
        return max(0.005, self.stiffness * (4.0 * timestep) ** 2, 4.0 * self.damping * timestep)

    def add_to(self, spec: mujoco.MjSpec, robot: Robot) -> "CompliantSurface":
        """Add the plate (a gravity-compensated body on a spring slide joint along ``n``, and its face) to
        ``spec``; fixes ``tool_radius`` (when ``None``) and the plate mass (``plate_mass``) for the spec's
        timestep.

        Args:
            spec: the robot's MuJoCo spec, not compiled yet (its ``option.timestep`` already set).
            robot: the robot whose first contact sphere gives ``tool_radius`` when it is ``None``.

        Returns:
            This object.
        """
        radius = self.tool_radius
        if radius is None:
            radius = robot.contact_spheres[0].radius if robot.contact_spheres else 0.0
        self.tool_radius = float(radius)
        self.plate_mass = self.plate_mass_for(spec.option.timestep)
        quat = quat_from_normal(np.asarray(self.normal, dtype=float), self.spin)
        body = spec.worldbody.add_body(name=self.name, pos=list(map(float, self.position)), quat=list(quat))
        body.gravcomp = 1.0
        body.add_joint(
            name=f"{self.name}_spring",
            type=mujoco.mjtJoint.mjJNT_SLIDE,
            axis=[0.0, 0.0, 1.0],
            stiffness=float(self.stiffness),
            damping=float(self.damping),
            springref=0.0,
        )
        geom = body.add_geom(
            name=f"{self.name}_face",
            type=mujoco.mjtGeom.mjGEOM_BOX,
            size=[self.size[0], self.size[1], self.thickness / 2],
            pos=[0.0, 0.0, -self.tool_radius - self.thickness / 2],
            mass=self.plate_mass,
            rgba=[0.3, 0.5, 0.8, 0.6],
        )
        # A nearly hard contact: the shortest stable time constant (2 steps), critically damped,
        # and an impedance of 0.999, so that the static penetration is (1 - d)/d · a0 / k ≈ µm.
        # priority makes these parameters (not the tool geom's) govern the contact.
        geom.solref = [2.0 * float(spec.option.timestep), 1.0]
        geom.solimp = [self.contact_impedance, self.contact_impedance, 0.001, 0.5, 2.0]
        geom.priority = 1
        if self.friction > 0 and self.friction_model == "mujoco":
            geom.condim = 3
            geom.friction = [float(self.friction), 0.005, 0.0001]
        else:
            geom.condim = 1
        return self

    def resolve(self, model: mujoco.MjModel) -> None:
        """Look up the spring joint's ``qpos`` / ``qvel`` addresses and the face's geom id in the compiled
        ``model``.

        Args:
            model: the compiled model the surface was added to.
        """
        jid = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, f"{self.name}_spring")
        self.joint_qpos_adr = int(model.jnt_qposadr[jid])
        self.joint_dof_adr = int(model.jnt_dofadr[jid])
        self.geom_id = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_GEOM, f"{self.name}_face")

    @property
    def applies_friction(self) -> bool:
        """Whether the simulation applies this surface's friction itself (``friction > 0`` with
        ``friction_model="coulomb"``: :meth:`friction_wrenches`)."""
        return self.friction > 0 and self.friction_model == "coulomb"

    def friction_wrenches(self, model: mujoco.MjModel, data: mujoco.MjData) -> np.ndarray:
        """Coulomb friction on the robot bodies touching the face, as ``xfrc_applied`` rows
        (nbody × 6: force at the body COM and torque, world axes), so that the robot's own force
        sensors feel it as they would a contact force.

        Args:
            model: the compiled model.
            data: its data at the current state (contacts up to date).

        Returns:
            The wrenches ``(nbody, 6)``: ``F_t = −μ N v_t / max(|v_t|, v_ε)`` at each contact point, on the
            robot body touching the face (zero rows elsewhere).
        """
        out = np.zeros((model.nbody, 6))
        buf = np.zeros(6)
        vel = np.zeros(6)
        n = self.unit_normal
        for i in range(data.ncon):
            con = data.contact[i]
            if con.geom1 == self.geom_id:
                other = con.geom2
            elif con.geom2 == self.geom_id:
                other = con.geom1
            else:
                continue
            mujoco.mj_contactForce(model, data, i, buf)
            N = buf[0]
            if N <= 0.0:
                continue
            body = int(model.geom_bodyid[other])
            p = con.pos
            # mjOBJ_BODY gives the velocity at the body's centre of mass (xipos), world axes
            mujoco.mj_objectVelocity(model, data, mujoco.mjtObj.mjOBJ_BODY, body, vel, 0)
            w, v = vel[:3], vel[3:]
            r = p - data.xipos[body]
            v_p = v + np.array([w[1] * r[2] - w[2] * r[1], w[2] * r[0] - w[0] * r[2], w[0] * r[1] - w[1] * r[0]])
            v_t = v_p - (v_p @ n) * n
            speed = float(np.linalg.norm(v_t))
            F = -self.friction * N * v_t / max(speed, self.friction_eps)
            out[body, :3] += F
            out[body, 3:] += np.cross(p - data.xipos[body], F)
        return out

    def set_enabled(self, model: mujoco.MjModel, enabled: bool) -> None:
        """Make the face collide (default) or not: ``False`` removes the surface from under the
        tool at once (a fault scenario: contact lost); the plate keeps simulating, untouched.

        Args:
            model: the compiled model (its ``geom_contype`` / ``geom_conaffinity`` are changed).
            enabled: ``True``: the face collides; ``False``: it does not.
        """
        flag = 1 if enabled else 0
        model.geom_contype[self.geom_id] = flag
        model.geom_conaffinity[self.geom_id] = flag

    # ----------------------------------------------------------- measurements
    def penetration(self, tool_position: np.ndarray) -> float:
        """``x − x_e = n · (p_e − p_tool)``: how far the tool frame is past the rest surface [m].

        Args:
            tool_position: the tool frame origin ``p_tool`` ``(3,)``, world frame [m].

        Returns:
            The penetration [m]: positive when the tool is past the rest surface, negative before it.
        """
        return float(np.dot(self.unit_normal, np.asarray(self.position) - tool_position))

    def plate_displacement(self, data: mujoco.MjData) -> float:
        """How far the plate has been pushed in from rest along ``−n`` [m] (≥ 0 when pushed).

        Args:
            data: the MuJoCo data (the spring joint's ``qpos``).
        """
        return -float(data.qpos[self.joint_qpos_adr])

    def contact_force(self, model: mujoco.MjModel, data: mujoco.MjData) -> np.ndarray:
        """Total force the robot applies to this surface, world frame [N] (MuJoCo's contacts).

        Args:
            model: the compiled model.
            data: its data at the current state (contacts up to date).

        Returns:
            The force ``(3,)`` on the surface (pushing into it: along ``−n``).
        """
        total = np.zeros(3)
        buf = np.zeros(6)
        for i in range(data.ncon):
            con = data.contact[i]
            if con.geom1 == self.geom_id or con.geom2 == self.geom_id:
                mujoco.mj_contactForce(model, data, i, buf)
                # buf is the force of geom1 on geom2, in the contact frame (rows of con.frame).
                f_world = con.frame.reshape(3, 3).T @ buf[:3]
                total += f_world if con.geom2 == self.geom_id else -f_world
        return total

    def normal_force(self, model: mujoco.MjModel, data: mujoco.MjData) -> float:
        """Normal force the robot applies to the surface [N], positive pushing into it.

        Args:
            model: the compiled model.
            data: its data at the current state (contacts up to date).

        Returns:
            ``−n · f`` of :meth:`contact_force` [N]: 0 without contact.
        """
        return float(-np.dot(self.unit_normal, self.contact_force(model, data)))


def table(height: float, center: tuple[float, float] = (0.5, 0.0), stiffness: float = 1e4,
          **kw: Any) -> CompliantSurface:
    """A horizontal compliant table top at ``z = height`` with upward normal.

    Args:
        height: the table top's height ``z`` at rest [m] (world).
        center: the ``(x, y)`` of the top's centre [m] (world).
        stiffness: its stiffness ``k_e`` [N/m], > 0.
        **kw: further :class:`CompliantSurface` fields (``damping``, ``size``, ``friction``, ``name``, …).

    Returns:
        The surface (normal ``(0, 0, 1)``).

    Raises:
        ValueError: when a parameter is invalid (see :class:`CompliantSurface`).
    """
    return CompliantSurface(position=(center[0], center[1], height), normal=(0.0, 0.0, 1.0), stiffness=stiffness, **kw)


def wall(x: float, stiffness: float = 1e4, y: float = 0.0, z: float = 0.0, **kw: Any) -> CompliantSurface:
    """A vertical wall at world ``x = x`` facing −x (the robot pushes it along +x).

    Args:
        x: the wall's position along world x at rest [m].
        stiffness: its stiffness ``k_e`` [N/m], > 0.
        y: the y of the face's centre [m] (world).
        z: the z of the face's centre [m] (world).
        **kw: further :class:`CompliantSurface` fields (``damping``, ``size``, ``friction``, ``name``, …).

    Returns:
        The surface (normal ``(−1, 0, 0)``).

    Raises:
        ValueError: when a parameter is invalid (see :class:`CompliantSurface`).
    """
    return CompliantSurface(position=(x, y, z), normal=(-1.0, 0.0, 0.0), stiffness=stiffness, **kw)


def slanted_plane(position: tuple[float, float, float], angle: float, stiffness: float = 1e3,
                  **kw: Any) -> CompliantSurface:
    """A plane whose outward normal lies in the world x–z plane, ``angle`` [rad] from −x towards +z.

    ``angle = 0`` is a wall facing −x, ``angle = π/2`` a table; ``angle = π/4`` is the Cartesian-robot exercise's
    45° surface for the Cartesian robot (normal force along ``u = (x − z)/√2``).

    Args:
        position: a point ``p_e`` of the plane at rest [m] (world).
        angle: the normal's angle from −x towards +z [rad]: normal ``(−cos angle, 0, sin angle)``.
        stiffness: its stiffness ``k_e`` [N/m], > 0.
        **kw: further :class:`CompliantSurface` fields (``damping``, ``size``, ``friction``, ``name``, …).

    Returns:
        The surface.

    Raises:
        ValueError: when a parameter is invalid (see :class:`CompliantSurface`).
    """
    normal = (-np.cos(angle), 0.0, np.sin(angle))
    return CompliantSurface(position=tuple(position), normal=normal, stiffness=stiffness, **kw)


@dataclass
class SphereObstacle:
    """A sphere of ``radius`` [m] in the world (a mocap body, moved with :meth:`move`), for collision-avoidance
    runs: drawn, never in contact (``contype`` 0), its distance to the robot's shapes measured with MuJoCo's
    ``mj_geomDistance`` (:class:`RobotShapes`).

    Args:
        position: the sphere's centre [m] (world), until moved.
        radius: its radius [m], finite and > 0.
        name: the MuJoCo body's name (its geom is ``<name>_geom``): unique in a scene.

    Raises:
        ValueError: when ``radius`` is not finite and > 0.
    """

    position: tuple[float, float, float]
    radius: float
    name: str = "obstacle"
    geom_id: int = field(default=-1, init=False)
    mocap_id: int = field(default=-1, init=False)

    def __post_init__(self) -> None:
        if not (np.isfinite(self.radius) and self.radius > 0):
            raise ValueError(f"SphereObstacle radius must be finite and > 0 [m], got {self.radius!r}")

    def _geom(self, spec: mujoco.MjSpec) -> dict:
        """The geom's type and size (the obstacle kinds differ only in it)."""
        return {"type": mujoco.mjtGeom.mjGEOM_SPHERE, "size": [float(self.radius), 0.0, 0.0]}

    def add_to(self, spec: mujoco.MjSpec, robot: Robot) -> "SphereObstacle":
        """Add the obstacle (a mocap body and its non-colliding geom) to ``spec``.

        Args:
            spec: the robot's MuJoCo spec, not compiled yet.
            robot: the robot (unused).

        Returns:
            This object.
        """
        body = spec.worldbody.add_body(name=self.name, pos=list(map(float, self.position)), mocap=True)
        body.add_geom(name=f"{self.name}_geom", contype=0, conaffinity=0, rgba=[0.85, 0.2, 0.2, 0.5],
                      **self._geom(spec))
        return self

    def resolve(self, model: mujoco.MjModel) -> None:
        """Look up the geom id (``geom_id``) and the mocap index (``mocap_id``) in the compiled ``model``.

        Args:
            model: the compiled model the obstacle was added to.
        """
        self.geom_id = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_GEOM, f"{self.name}_geom")
        self.mocap_id = int(model.body_mocapid[mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, self.name)])

    def move(self, data: mujoco.MjData, position: tuple[float, float, float]) -> None:
        """Move the obstacle (its mocap body) to ``position``; it takes effect at the next ``mj_forward``
        or step.

        Args:
            data: the MuJoCo data.
            position: the new centre [m] (world).
        """
        data.mocap_pos[self.mocap_id] = np.asarray(position, dtype=float)


@dataclass
class BoxObstacle(SphereObstacle):
    """A box of ``half_extents`` [m] in the world at ``position`` (axis-aligned), as :class:`SphereObstacle`.

    Args:
        position: the box's centre [m] (world), until moved.
        radius: unused (default 1.0; it must still be finite and > 0).
        name: the MuJoCo body's name (its geom is ``<name>_geom``): unique in a scene.
        half_extents: the box's half sizes along world x, y and z [m].

    Raises:
        ValueError: when ``radius`` is not finite and > 0.
    """

    half_extents: tuple[float, float, float] = (0.05, 0.05, 0.05)
    radius: float = 1.0  # (unused)

    def _geom(self, spec: mujoco.MjSpec) -> dict:
        return {"type": mujoco.mjtGeom.mjGEOM_BOX, "size": list(map(float, self.half_extents))}


@dataclass
class CapsuleObstacle(SphereObstacle):
    """A capsule of ``radius`` [m] around the segment ``position ± half_length`` along world z, as
    :class:`SphereObstacle`.

    Args:
        position: the capsule's centre [m] (world), until moved.
        radius: its radius [m], finite and > 0.
        name: the MuJoCo body's name (its geom is ``<name>_geom``): unique in a scene.
        half_length: half the length of its axis segment [m] (along world z).

    Raises:
        ValueError: when ``radius`` is not finite and > 0.
    """

    half_length: float = 0.1

    def _geom(self, spec: mujoco.MjSpec) -> dict:
        return {"type": mujoco.mjtGeom.mjGEOM_CAPSULE, "size": [float(self.radius), float(self.half_length), 0.0]}


@dataclass
class MeshObstacle(SphereObstacle):
    """A mesh (``path``, ``scale``) in the world at ``position``, as :class:`SphereObstacle` (mocap, drawn, never
    in contact). MuJoCo measures distances to its convex hull: use a convex mesh where the distances are compared
    with the controller's (coal measures the mesh itself).

    Args:
        position: the mesh frame's origin [m] (world), until moved.
        radius: unused (default 1.0; it must still be finite and > 0).
        name: the MuJoCo body's name (its mesh is ``<name>_mesh``, its geom ``<name>_geom``): unique in a
            scene.
        path: the mesh file (a format MuJoCo reads: ``.stl``, ``.obj``, ``.msh``).
        scale: uniform scale of the mesh's vertices [-].

    Raises:
        ValueError: when ``radius`` is not finite and > 0.
    """

    path: str = ""
    scale: float = 1.0
    radius: float = 1.0  # (unused: the mesh's size is its own)

    def _geom(self, spec: mujoco.MjSpec) -> dict:
        spec.add_mesh(name=f"{self.name}_mesh", file=self.path, scale=[float(self.scale)] * 3)
        return {"type": mujoco.mjtGeom.mjGEOM_MESH, "meshname": f"{self.name}_mesh"}


@dataclass
class RobotShapes:
    """Capsules ``(body, p0, p1, radius)`` (body frame, [m]) added to the robot's bodies as measuring geometry: never
    in contact, drawn in group 3; :meth:`min_distance` is MuJoCo's distance from a geom to the nearest of them.

    Args:
        capsules: the capsules, each ``(body, p0, p1, radius)``: a MuJoCo body name, the segment's ends
            ``p0`` and ``p1`` in the body frame [m], and the radius [m].

    Raises:
        KeyError: when a capsule's body is not a body of the MuJoCo model (raised by :meth:`add_to`).
    """

    capsules: list
    geom_ids: list = field(default_factory=list, init=False)

    def add_to(self, spec: mujoco.MjSpec, robot: Robot) -> "RobotShapes":
        """Add the capsules (geoms ``shape_<k>``) to the robot's bodies in ``spec``.

        Args:
            spec: the robot's MuJoCo spec, not compiled yet.
            robot: the robot (unused: the bodies are named in :attr:`capsules`).

        Returns:
            This object.

        Raises:
            KeyError: when a capsule's body is not a body of the MuJoCo model.
        """
        for k, (body, p0, p1, r) in enumerate(self.capsules):
            b = spec.body(body)
            if b is None:
                raise KeyError(f"RobotShapes: {body!r} is not a body of the MuJoCo model")
            b.add_geom(name=f"shape_{k}", type=mujoco.mjtGeom.mjGEOM_CAPSULE, size=[float(r), 0, 0],
                       fromto=[*map(float, p0), *map(float, p1)], contype=0, conaffinity=0, group=3,
                       mass=0.0, density=0.0, rgba=[0.2, 0.7, 0.3, 0.3])
        return self

    def resolve(self, model: mujoco.MjModel) -> None:
        """Look up the capsules' geom ids (``geom_ids``, in :attr:`capsules` order) in the compiled ``model``.

        Args:
            model: the compiled model the shapes were added to.
        """
        self.geom_ids = [mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_GEOM, f"shape_{k}")
                         for k in range(len(self.capsules))]

    def min_pair_distance(self, model: mujoco.MjModel, data: mujoco.MjData, pairs: list[tuple[int, int]],
                          distmax: float = 1.0) -> float:
        """The smallest MuJoCo distance [m] over ``pairs`` of indices into :attr:`capsules` (self-collision).

        Args:
            model: the compiled model.
            data: its data at the current state (body poses up to date).
            pairs: the pairs ``(i, j)`` of capsule indices to measure (at least one).
            distmax: the largest distance MuJoCo measures [m]; farther pairs count as ``distmax``.

        Returns:
            The smallest distance [m] (negative: penetration depth).
        """
        fromto = np.zeros(6)
        return min(mujoco.mj_geomDistance(model, data, self.geom_ids[i], self.geom_ids[j], distmax, fromto)
                   for i, j in pairs)

    def min_distance(self, model: mujoco.MjModel, data: mujoco.MjData, geom: int, distmax: float = 1.0) -> float:
        """The smallest distance [m] from ``geom`` to these shapes (MuJoCo's ``mj_geomDistance``, capped at distmax).

        Args:
            model: the compiled model.
            data: its data at the current state (body poses up to date).
            geom: the MuJoCo geom id to measure from (e.g. an obstacle's ``geom_id``).
            distmax: the largest distance MuJoCo measures [m]; farther shapes count as ``distmax``.

        Returns:
            The smallest distance [m] (negative: penetration depth).
        """
        fromto = np.zeros(6)
        return min(mujoco.mj_geomDistance(model, data, geom, g, distmax, fromto) for g in self.geom_ids)
