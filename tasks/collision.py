"""Collision avoidance: distances between convex shapes on the robot and in the world as inequality rows on q̈.

Shapes (:class:`Sphere`, :class:`Capsule`, :class:`Box`) are attached to a robot frame (``frame=`` a frame
name, the shape's placement in that frame) or to the world (an obstacle, ``frame=None``, moved with
:meth:`Shape.set_pose`, its velocity and acceleration entering the rows). Distances and witness points come
from coal (the collision library pinocchio is built on: exact GJK/EPA distances between convex primitives,
µs per pair), called by the rows in the compiled core (src/qposc_core/tasks/collision.cpp); they are checked
against MuJoCo's own ``mj_geomDistance`` in the tests.

For a pair (a, b) at distance d with witness points p_a, p_b and normal n = (p_b − p_a)/d (from a to b), the
distance's acceleration is ``d̈ = nᵀ (p̈_b − p̈_a)`` (the normal's own rotation neglected),
p̈ = J_p q̈ + J̇_p v for a point p of a robot frame (J_p = J_lin − [p − o]× J_ang, the classical acceleration
of the material point) and the obstacle's acceleration for a world shape. The row keeps a second-order damper on the
distance (a control-barrier form):

    d̈ ≥ −k_d ḋ − k_p (d − d_m)        (d_m = margin)

so that d → d_m with the damped dynamics of ``d̈ + k_d ḋ + k_p (d − d_m) = 0`` at worst, never below d_m
when the bound is met. The row is faded in over the first ``fade`` of the activation band: with
s = (d_a − d)/(fade · (d_a − d_m)) clipped to [0, 1] and σ = 3s² − 2s³, the lower bound is
``σ · bound + (1 − σ) · (−FADE_FLOOR)``: no step in the QP's data (nor in τ) when a pair enters the band
at d_a. Pairs farther than d_a (bounding spheres, a broad
phase before any distance query) write a zero row with no bound. The rows are physics-like: the relaxed QP
of a failed tick keeps them (``relaxable = False``): the margin wins over a hard task.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np
import pinocchio as pin

from osc import _core

from .base import Compiled, Constraint, check_scalar

if TYPE_CHECKING:  # pragma: no cover
    from collections.abc import Iterable, Sequence

    import coal
    from numpy.typing import ArrayLike

    from robots import Robot

__all__ = ["Shape", "Sphere", "Capsule", "Box", "Mesh", "CollisionAvoidance", "link_capsules", "robot_shapes",
           "self_collision_pairs",
           "FADE_FLOOR"]

#: [m/s²] the loosest lower bound of a row at the edge of its activation band
FADE_FLOOR = _core.CollisionAvoidance.FADE_FLOOR


def _as_se3(placement) -> pin.SE3:
    if placement is None:
        return pin.SE3.Identity()
    if isinstance(placement, pin.SE3):
        return placement.copy()
    p = np.asarray(placement, dtype=float)
    if p.shape != (3,):
        raise ValueError(f"a shape placement must be a pinocchio.SE3 or a position (3,), got shape {p.shape}")
    return pin.SE3(np.eye(3), p)


class Shape:
    """A convex shape on a robot frame (``frame``: its name; ``placement`` in that frame) or in the world
    (``frame=None``; ``placement`` its world pose, moved by :meth:`set_pose`).

    The base class of :class:`Sphere`, :class:`Capsule`, :class:`Box` and :class:`Mesh`, which are the ones to
    construct.

    Args:
        geometry: coal's geometry of the shape (used by queries outside the tick, such as
            :func:`self_collision_pairs`).
        impl: the compiled shape the rows read.
        frame: the robot frame the shape is attached to (resolved at bind), or ``None``: a world shape.
        placement: the shape's pose in ``frame`` (or in the world): a ``pinocchio.SE3``, a position [m] (3,)
            (no rotation), or ``None``: the identity.
        name: the shape's name, used in errors.

    Raises:
        ValueError: when ``placement`` is neither a ``pinocchio.SE3`` nor a position of shape (3,).
        KeyError: at bind of a :class:`CollisionAvoidance`, when ``frame`` is not a frame of the robot.
    """

    def __init__(self, geometry: coal.CollisionGeometry, impl: _core.CollisionShape, frame: str | None,
                 placement: pin.SE3 | ArrayLike | None, name: str) -> None:
        self.geometry = geometry  # coal's (Python) geometry, for queries outside the tick (self_collision_pairs)
        self.frame = frame
        self.name = name
        self._impl = impl  # (a _core.CollisionShape: what the compiled rows read)
        self.bounding_radius = self._impl.bounding_radius
        self.placement = _as_se3(placement)
        self._R, self._p = self.placement.rotation.copy(), self.placement.translation.copy()
        self._impl.R, self._impl.p = self._R, self._p

    velocity = property(lambda self: self._impl.vel, doc="velocity of a world shape's points [m/s]")
    acceleration = property(lambda self: self._impl.acc, doc="acceleration of a world shape's points [m/s²]")

    def set_pose(self, position, velocity=(0.0, 0.0, 0.0), acceleration=(0.0, 0.0, 0.0), rotation=None) -> None:
        """Move a world shape (an obstacle): its pose, and the velocity and acceleration of its points [m/s, m/s²]
        (a translating obstacle) that the rows use."""
        if self.frame is not None:
            raise ValueError(f"shape {self.name!r} is attached to frame {self.frame!r}: only world shapes move")
        p = np.asarray(position, dtype=float)
        if p.shape != (3,) or not np.all(np.isfinite(p)):
            raise ValueError(f"shape {self.name!r}: position must be 3 finite numbers, got {position!r}")
        self.placement = pin.SE3(np.eye(3) if rotation is None else np.asarray(rotation, dtype=float), p)
        self._R, self._p = self.placement.rotation.copy(), self.placement.translation.copy()
        self._impl.R, self._impl.p = self._R, self._p
        self._impl.vel = np.asarray(velocity, dtype=float).reshape(3)
        self._impl.acc = np.asarray(acceleration, dtype=float).reshape(3)


class Sphere(Shape):
    """A sphere of ``radius`` [m] centred at ``center`` (in ``frame``, or the world).

    Args:
        radius: the radius [m], finite and > 0.
        center: the centre [m] in ``frame`` (or in the world): a position (3,) or a ``pinocchio.SE3``.
        frame: the robot frame the sphere is attached to (resolved at bind), or ``None``: a world obstacle.
        name: the shape's name, used in errors; default ``"sphere@<frame>"`` (``"sphere@world"``).

    Raises:
        TypeError: when ``radius`` is not a real number.
        ValueError: when ``radius`` is not finite and > 0, or ``center`` is not a position of shape (3,).
        KeyError: at bind of a :class:`CollisionAvoidance`, when ``frame`` is not a frame of the robot.
    """

    def __init__(self, radius: float, center: ArrayLike | pin.SE3 = (0.0, 0.0, 0.0), frame: str | None = None,
                 name: str | None = None):
        import coal

        r = check_scalar("Sphere radius [m]", radius, positive=True)
        impl = _core.CollisionShape(_core.CollisionShape.Kind.SPHERE, np.array([r, 0.0, 0.0]))
        super().__init__(coal.Sphere(r), impl, frame, center, name or f"sphere@{frame or 'world'}")
        self.radius = r


class Capsule(Shape):
    """The points within ``radius`` [m] of the segment ``p0``–``p1`` (in ``frame``, or the world).

    Args:
        radius: the radius [m], finite and > 0.
        p0: one end of the segment [m], a position (3,) in ``frame`` (or in the world).
        p1: the other end of the segment [m], a position (3,) in ``frame`` (or in the world).
        frame: the robot frame the capsule is attached to (resolved at bind), or ``None``: a world obstacle.
        name: the shape's name, used in errors; default ``"capsule@<frame>"`` (``"capsule@world"``).

    Raises:
        TypeError: when ``radius`` is not a real number.
        ValueError: when ``radius`` is not finite and > 0.
        KeyError: at bind of a :class:`CollisionAvoidance`, when ``frame`` is not a frame of the robot.
    """

    def __init__(self, radius: float, p0: ArrayLike, p1: ArrayLike, frame: str | None = None,
                 name: str | None = None):
        import coal

        r = check_scalar("Capsule radius [m]", radius, positive=True)
        a, b = np.asarray(p0, dtype=float), np.asarray(p1, dtype=float)
        axis = b - a
        L = float(np.linalg.norm(axis))
        z = axis / L if L > 1e-12 else np.array([0.0, 0.0, 1.0])
        # coal's capsule lies along its z axis, centred: a rotation taking z to the segment's direction
        x = np.cross(z, [1.0, 0.0, 0.0]) if abs(z[0]) < 0.9 else np.cross(z, [0.0, 1.0, 0.0])
        x /= np.linalg.norm(x)
        R = np.column_stack([x, np.cross(z, x), z])
        impl = _core.CollisionShape(_core.CollisionShape.Kind.CAPSULE, np.array([r, L, 0.0]))
        super().__init__(coal.Capsule(r, L), impl, frame, pin.SE3(R, 0.5 * (a + b)), name or f"capsule@{frame or 'world'}")
        self.radius, self.p0, self.p1 = r, a, b


class Box(Shape):
    """A box of ``half_extents`` [m] at ``placement`` (a pinocchio ``SE3`` or a centre, in ``frame`` or the world).

    Args:
        half_extents: half the box's sizes along its x, y, z axes [m], 3 numbers > 0.
        placement: the box's pose in ``frame`` (or in the world): a ``pinocchio.SE3``, a centre [m] (3,)
            (axes aligned with the frame's), or ``None``: the identity.
        frame: the robot frame the box is attached to (resolved at bind), or ``None``: a world obstacle.
        name: the shape's name, used in errors; default ``"box@<frame>"`` (``"box@world"``).

    Raises:
        ValueError: when ``half_extents`` is not 3 numbers > 0, or ``placement`` is neither a
            ``pinocchio.SE3`` nor a position of shape (3,).
        KeyError: at bind of a :class:`CollisionAvoidance`, when ``frame`` is not a frame of the robot.
    """

    def __init__(self, half_extents: ArrayLike, placement: pin.SE3 | ArrayLike | None = None,
                 frame: str | None = None, name: str | None = None):
        import coal

        h = np.asarray(half_extents, dtype=float)
        if h.shape != (3,) or not np.all(h > 0):
            raise ValueError(f"Box half_extents must be 3 positive numbers [m], got {half_extents!r}")
        super().__init__(coal.Box(*(2 * h)), _core.CollisionShape(_core.CollisionShape.Kind.BOX, 2 * h), frame,
                         placement, name or f"box@{frame or 'world'}")
        self.half_extents = h


class Mesh(Shape):
    """A triangle mesh read from ``path`` (STL, OBJ, …: coal's loader), scaled by ``scale`` (a number or one per
    axis), at ``placement`` (a pinocchio ``SE3`` or a position, in ``frame`` or the world). Its distances are to
    its convex hull (GJK, ~1.5 µs a pair of Panda links, against ~65 µs for the meshes' own BVHs; MuJoCo
    measures a mesh's hull too): a concave obstacle is seen filled in.

    Args:
        path: the mesh file (any format coal's loader reads: STL, OBJ, DAE, …).
        placement: the mesh's pose in ``frame`` (or in the world): a ``pinocchio.SE3``, a position [m] (3,), or
            ``None``: the identity.
        frame: the robot frame the mesh is attached to (resolved at bind), or ``None``: a world obstacle.
        scale: the scale of the file's coordinates [-] (to metres), > 0: a number or one per axis (3,).
        name: the shape's name, used in errors; default ``"mesh:<file name>"``.

    Raises:
        FileNotFoundError: when ``path`` is not a file.
        ValueError: when ``scale`` is not finite and > 0, or ``placement`` is neither a ``pinocchio.SE3`` nor
            a position of shape (3,).
        KeyError: at bind of a :class:`CollisionAvoidance`, when ``frame`` is not a frame of the robot.
    """

    def __init__(self, path: str, placement: pin.SE3 | ArrayLike | None = None, frame: str | None = None,
                 scale: float | ArrayLike = 1.0, name: str | None = None):
        import os

        import coal

        if not os.path.isfile(path):
            raise FileNotFoundError(f"no mesh file {path!r}")
        sc = np.broadcast_to(np.asarray(scale, dtype=float), (3,)).copy()
        if not np.all(np.isfinite(sc) & (sc > 0)):
            raise ValueError(f"Mesh scale must be positive, got {scale!r}")
        mesh = coal.MeshLoader().load(path, sc)
        mesh.buildConvexHull(True, "Qt")
        geometry = mesh.convex
        self.path, self.scale = path, sc
        super().__init__(geometry, _core.CollisionShape(path, sc), frame, placement,
                         name or f"mesh:{os.path.basename(path)}")


def robot_shapes(robot: Robot, links: Iterable[str] | None = None) -> list[Shape]:
    """The robot's collision geometry as shapes (``robot.collision_geometry``, from its description): spheres,
    boxes, cylinders as capsules of the same radius and length (a capsule covers the cylinder), meshes as
    :class:`Mesh`; ``links`` keeps only those links' (default: all).

    Args:
        robot: the robot whose collision geometry is read.
        links: the names of the links to keep; default ``None``: all of them.

    Returns:
        One shape per collision element, attached to its link's frame and named ``"<link>:<type><index>"``.

    Raises:
        FileNotFoundError: when a mesh file of the description is missing.
    """
    out = []
    for item in robot.collision_geometry:
        link = item["link"]
        if links is not None and link not in links:
            continue
        if not robot.model.existFrame(link):
            continue
        M = item["origin"]
        kind = item["type"]
        name = f"{link}:{kind}{len(out)}"
        if kind == "sphere":
            out.append(Sphere(item["size"][0], M.translation, frame=link, name=name))
        elif kind == "box":
            out.append(Box(0.5 * np.asarray(item["size"]), M, frame=link, name=name))
        elif kind == "cylinder":
            r, length = item["size"]
            axis = M.rotation[:, 2] * 0.5 * length
            out.append(Capsule(r, M.translation - axis, M.translation + axis, frame=link, name=name))
        elif kind == "mesh":
            out.append(Mesh(item["path"], M, frame=link, scale=item["scale"], name=name))
    return out


def link_capsules(robot: Robot, frames: Sequence[str], radius: float, *, prefix: str = "capsule") -> list[Capsule]:
    """One capsule per frame in ``frames``: from the frame's origin to the origin of the next frame of the list
    (placements at ``robot.q_home``, constant when the two frames are on one rigid body or the next frame's joint
    is a revolute about an axis through its origin); the last frame, or one at the next one's origin, gets a sphere
    (a 1 mm capsule).

    Args:
        robot: the robot the frames belong to.
        frames: the frame names, in order along the chain.
        radius: the capsules' radius [m], finite and > 0.
        prefix: the shapes' names are ``"<prefix>:<frame>"``.

    Returns:
        One capsule per frame, attached to it.

    Raises:
        KeyError: when a frame is not a frame of the robot.
        ValueError: when ``radius`` is not finite and > 0.
    """
    data = robot.model.createData()
    pin.framesForwardKinematics(robot.model, data, robot.q_home)
    out = []
    for k, f in enumerate(frames):
        Mf = data.oMf[robot.frame_id(f)]
        p1 = np.zeros(3) if k + 1 == len(frames) else Mf.actInv(data.oMf[robot.frame_id(frames[k + 1])]).translation
        if np.linalg.norm(p1) < 1e-3:  # (two frames at one point: a sphere, as a 1 mm capsule)
            p1 = np.array([0.0, 0.0, 1e-3])
        out.append(Capsule(radius, np.zeros(3), p1, frame=f, name=f"{prefix}:{f}"))
    return out


def self_collision_pairs(robot: Robot, shapes: Sequence[Shape], *, exclude_adjacent: bool = True,
                         clearance: float = 0.0, q: ArrayLike | None = None) -> list[tuple[Shape, Shape]]:
    """Every pair of robot shapes that can collide: on different bodies (joints), with ``exclude_adjacent`` not
    on a parent–child pair of joints, and not closer than ``clearance`` [m] at the configuration ``q`` (default
    ``robot.q_home``): shapes that overlap there by construction (a hand sphere at the end of its forearm's
    capsule) are the description's, not a collision (as a collision matrix's "default" pairs).

    Args:
        robot: the robot the shapes are attached to.
        shapes: the robot shapes (each attached to a frame of ``robot``).
        exclude_adjacent: leave out the pairs on a parent–child pair of joints.
        clearance: the pairs closer than this [m] at ``q`` are left out (overlapping by construction).
        q: the configuration ``(nq,)`` the clearance is measured at; default: the robot's ``q_home``.

    Returns:
        The pairs, each once, in the order of ``shapes``.

    Raises:
        KeyError: when a shape's frame is not a frame of the robot.
        TypeError: when a shape is a world shape (``frame=None``).
    """
    import coal

    model = robot.model
    q = robot.q_home if q is None else np.asarray(q, dtype=float)
    data = model.createData()
    pin.framesForwardKinematics(model, data, q)
    poses = []
    for sh in shapes:
        M = data.oMf[robot.frame_id(sh.frame)]
        R, p = M.rotation @ sh._R, M.rotation @ sh._p + M.translation
        t = coal.Transform3s()
        t.setRotation(R)
        t.setTranslation(p)
        poses.append(t)
    joint = [model.frames[robot.frame_id(s.frame)].parentJoint for s in shapes]
    req, res = coal.DistanceRequest(), coal.DistanceResult()
    out = []
    for i in range(len(shapes)):
        for j in range(i + 1, len(shapes)):
            a, b = joint[i], joint[j]
            if a == b:
                continue
            if exclude_adjacent and (model.parents[a] == b or model.parents[b] == a):
                continue
            res.clear()
            if coal.distance(shapes[i].geometry, poses[i], shapes[j].geometry, poses[j], req, res) <= clearance:
                continue
            out.append((shapes[i], shapes[j]))
    return out


class CollisionAvoidance(Compiled, Constraint):
    """Keep each pair ``(a, b)`` of :class:`Shape` at least ``margin`` [m] apart: one row per pair (see the
    module), active within ``activation`` [m] (faded in over the first ``fade`` of the band), ``kp`` [1/s²]
    and ``kd`` [1/s] (default ``2 √kp``) the distance damper's gains. ``error`` is each pair's distance [m]
    (``inf`` where the broad phase dropped it); ``witness`` (pairs × 2 × 3) the last witness points.

    Args:
        pairs: the pairs ``(a, b)`` of shapes to keep apart, at least one of each pair on the robot (the
            normal ``n`` of a pair points from ``a`` to ``b``).
        margin: the smallest distance ``d_m`` kept [m], finite and ≥ 0.
        activation: the distance ``d_a`` [m] below which a pair writes a row, > ``margin``.
        kp: the distance damper's stiffness ``k_p`` [1/s²], one number, finite and > 0.
        kd: the distance damper's damping ``k_d`` [1/s], one number, finite and ≥ 0; default ``2 √kp``.
        fade: the fraction of the activation band ``d_a − d_m`` over which a row fades in, in (0, 1].
        name: the constraint's name, used in status and errors.

    Raises:
        TypeError: when a pair is not a ``(Shape, Shape)`` tuple, ``name`` is not a str, or a number is not a
            real number.
        ValueError: when a pair has no robot shape, ``name`` is empty, ``margin`` or ``kd`` is negative or not
            finite, ``activation``, ``kp`` or ``fade`` is not finite and > 0, ``activation ≤ margin`` or
            ``fade > 1``.
        KeyError: at bind, when a shape's frame is not a frame of the robot.
    """

    def __init__(self, pairs: Iterable[tuple[Shape, Shape]], *, margin: float = 0.02, activation: float = 0.1,
                 kp: float = 100.0, kd: float | None = None, fade: float = 0.25, name: str = "collision") -> None:
        super().__init__(name, _impl=_core.CollisionAvoidance())
        self.pairs = [tuple(p) for p in pairs]
        for p in self.pairs:
            if len(p) != 2 or not all(isinstance(s, Shape) for s in p):
                raise TypeError(f"{name}: pairs must be (Shape, Shape) tuples, got {p!r}")
            if p[0].frame is None and p[1].frame is None:
                raise ValueError(f"{name}: pair {p[0].name!r}–{p[1].name!r} has no robot shape")
        margin = check_scalar(f"{name} margin [m]", margin)
        activation = check_scalar(f"{name} activation [m]", activation, positive=True)
        if not activation > margin:
            raise ValueError(f"{name}: activation ({activation!r} m) must exceed margin ({margin!r} m)")
        kp = check_scalar(f"{name} kp [1/s^2]", kp, positive=True)
        kd = 2.0 * np.sqrt(kp) if kd is None else check_scalar(f"{name} kd [1/s]", kd)
        fade = check_scalar(f"{name} fade", fade, positive=True)
        if fade > 1:
            raise ValueError(f"{name}: fade must be in (0, 1] (a fraction of the activation band), got {fade!r}")
        shapes: list[Shape] = []
        index = {}
        for pair in self.pairs:
            for sh in pair:
                if id(sh) not in index:
                    index[id(sh)] = len(shapes)
                    shapes.append(sh)
        self._shapes = shapes
        impl = self._impl
        impl.shapes = [sh._impl for sh in shapes]
        impl.ia = [index[id(a)] for a, _ in self.pairs]
        impl.ib = [index[id(b)] for _, b in self.pairs]
        impl.margin, impl.activation, impl.kp, impl.kd, impl.fade = margin, activation, kp, kd, fade

    margin = property(lambda self: self._impl.margin, doc="the smallest distance kept [m]")
    activation = property(lambda self: self._impl.activation, doc="pairs closer than this write a row [m]")
    kp = property(lambda self: self._impl.kp, doc="the distance damper's stiffness [1/s²]")
    kd = property(lambda self: self._impl.kd, doc="the distance damper's damping [1/s]")
    fade = property(lambda self: self._impl.fade, doc="the fraction of the band over which a row fades in")

    @property
    def witness(self) -> np.ndarray:
        """The last witness points (pairs × 2 × 3, world) [m]; NaN for a pair never queried."""
        return np.asarray(self._impl.witness).reshape(-1, 2, 3)

    def bind(self, robot, dt: float) -> None:
        for sh in self._shapes:  # (shapes are per robot: a frame's id)
            sh._impl.fid = -1 if sh.frame is None else robot.frame_id(sh.frame)
        self._bind_sizes(robot)
