"""Collision avoidance: distances between convex shapes on the robot and in the world as inequality rows on q̈.

Shapes (:class:`Sphere`, :class:`Capsule`, :class:`Box`) are attached to a robot frame (``frame=`` a frame
name, the shape's placement in that frame) or to the world (an obstacle, ``frame=None``, moved with
:meth:`Shape.set_pose`, its velocity and acceleration entering the rows). Distances and witness points come
from coal (the collision library pinocchio is built on: exact GJK/EPA distances between convex primitives
and meshes, µs per pair); they are checked against MuJoCo's own ``mj_geomDistance`` in the tests.

For a pair (a, b) at distance d with witness points p_a, p_b and normal n = (p_b − p_a)/d (from a to b), the
distance's acceleration is ``d̈ = nᵀ (p̈_b − p̈_a)`` (the normal's own rotation neglected), p̈ = J_p q̈ + J̇_p v
for a point p of a robot frame (J_p = J_lin − [p − o]× J_ang, the classical acceleration of the material
point) and the obstacle's acceleration for a world shape. The row keeps a second-order damper on the
distance (a control-barrier form):

    d̈ ≥ −k_d ḋ − k_p (d − d_m)        (d_m = margin)

so that d → d_m with the damped dynamics of ``d̈ + k_d ḋ + k_p (d − d_m) = 0`` at worst, never below d_m
when the bound is met. The row is faded in over the first ``fade`` of the activation band: with
s = (d_a − d)/(fade · (d_a − d_m)) clipped to [0, 1] and σ = 3s² − 2s³, the lower bound is ``σ · bound + (1 − σ) · (−FADE_FLOOR)``: no step in the QP's
data (nor in τ) when a pair enters the band at d_a. Pairs farther than d_a (bounding spheres, a broad
phase before any distance query) write a zero row with no bound. The rows are physics-like: the relaxed QP
of a failed tick keeps them (``relaxable = False``): the margin wins over a hard task.
"""

from __future__ import annotations

import math

import numpy as np
import pinocchio as pin

from .base import Constraint, check_scalar

__all__ = ["Shape", "Sphere", "Capsule", "Box", "CollisionAvoidance", "link_capsules", "self_collision_pairs",
           "FADE_FLOOR"]

#: [m/s²] the loosest lower bound of a row at the edge of its activation band
FADE_FLOOR = 1e3


def _cross(a, b) -> np.ndarray:
    """a × b of two 3-vectors (numpy's ``cross`` costs ~10 µs a call)."""
    return np.array([a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]])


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
    (``frame=None``; ``placement`` its world pose, moved by :meth:`set_pose`)."""

    def __init__(self, geometry, frame: str | None, placement, bounding_radius: float, name: str) -> None:
        import coal

        self._coal = coal
        self.geometry = geometry
        self.frame = frame
        self.placement = _as_se3(placement)
        self._R, self._p = self.placement.rotation.copy(), self.placement.translation.copy()  # (numpy, read fast)
        self._tf = coal.Transform3s()
        self.bounding_radius = float(bounding_radius)
        self.name = name
        self.velocity = np.zeros(3)
        self.acceleration = np.zeros(3)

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
        self.velocity = np.asarray(velocity, dtype=float).reshape(3).copy()
        self.acceleration = np.asarray(acceleration, dtype=float).reshape(3).copy()

    def world(self, placement) -> tuple[np.ndarray, np.ndarray]:
        """(R, p): the shape's world rotation and position, its frame at ``placement`` ((R_f, p_f), or None for
        a world shape)."""
        if placement is None:
            return self._R, self._p
        Rf, pf = placement
        return Rf @ self._R, Rf @ self._p + pf

    def sync(self, R: np.ndarray, p: np.ndarray) -> None:
        """Place the coal geometry at (R, p)."""
        self._tf.setRotation(R)
        self._tf.setTranslation(p)


class Sphere(Shape):
    """A sphere of ``radius`` [m] centred at ``center`` (in ``frame``, or the world)."""

    def __init__(self, radius: float, center=(0.0, 0.0, 0.0), frame: str | None = None, name: str | None = None):
        import coal

        r = check_scalar("Sphere radius [m]", radius, positive=True)
        super().__init__(coal.Sphere(r), frame, center, r, name or f"sphere@{frame or 'world'}")
        self.radius = r


class Capsule(Shape):
    """The points within ``radius`` [m] of the segment ``p0``–``p1`` (in ``frame``, or the world)."""

    def __init__(self, radius: float, p0, p1, frame: str | None = None, name: str | None = None):
        import coal

        r = check_scalar("Capsule radius [m]", radius, positive=True)
        a, b = np.asarray(p0, dtype=float), np.asarray(p1, dtype=float)
        axis = b - a
        L = float(np.linalg.norm(axis))
        z = axis / L if L > 1e-12 else np.array([0.0, 0.0, 1.0])
        # coal's capsule lies along its z axis, centred: a rotation taking z to the segment's direction
        x = _cross(z, [1.0, 0.0, 0.0]) if abs(z[0]) < 0.9 else _cross(z, [0.0, 1.0, 0.0])
        x /= np.linalg.norm(x)
        R = np.column_stack([x, _cross(z, x), z])
        super().__init__(coal.Capsule(r, L), frame, pin.SE3(R, 0.5 * (a + b)), r + 0.5 * L,
                         name or f"capsule@{frame or 'world'}")
        self.radius, self.p0, self.p1 = r, a, b


class Box(Shape):
    """A box of ``half_extents`` [m] at ``placement`` (a pinocchio ``SE3`` or a centre, in ``frame`` or the world)."""

    def __init__(self, half_extents, placement=None, frame: str | None = None, name: str | None = None):
        import coal

        h = np.asarray(half_extents, dtype=float)
        if h.shape != (3,) or not np.all(h > 0):
            raise ValueError(f"Box half_extents must be 3 positive numbers [m], got {half_extents!r}")
        super().__init__(coal.Box(*(2 * h)), frame, placement, float(np.linalg.norm(h)),
                         name or f"box@{frame or 'world'}")
        self.half_extents = h


def link_capsules(robot, frames, radius: float, *, prefix: str = "capsule") -> list[Capsule]:
    """One capsule per frame in ``frames``: from the frame's origin to the origin of the next frame of the list
    (placements at ``robot.q_home``, constant when the two frames are on one rigid body or the next frame's joint
    is a revolute about an axis through its origin); the last frame, or one at the next one's origin, gets a sphere
    (a 1 mm capsule)."""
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


def self_collision_pairs(robot, shapes, *, exclude_adjacent: bool = True, clearance: float = 0.0,
                         q=None) -> list[tuple[Shape, Shape]]:
    """Every pair of robot shapes that can collide: on different bodies (joints), with ``exclude_adjacent`` not
    on a parent–child pair of joints, and not closer than ``clearance`` [m] at the configuration ``q`` (default
    ``robot.q_home``): shapes that overlap there by construction (a hand sphere at the end of its forearm's
    capsule) are the description's, not a collision (as a collision matrix's "default" pairs)."""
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


class CollisionAvoidance(Constraint):
    """Keep each pair ``(a, b)`` of :class:`Shape` at least ``margin`` [m] apart: one row per pair (see the
    module), active within ``activation`` [m] (faded in over the first ``fade`` of the band), ``kp`` [1/s²]
    and ``kd`` [1/s] (default ``2 √kp``) the distance damper's gains. ``error`` is each pair's distance [m] (``inf`` outside
    the band); ``witness`` the last witness points."""

    def __init__(self, pairs, *, margin: float = 0.02, activation: float = 0.1, kp: float = 100.0,
                 kd: float | None = None, fade: float = 0.25, name: str = "collision") -> None:
        super().__init__(name)
        self.pairs = [tuple(p) for p in pairs]
        for p in self.pairs:
            if len(p) != 2 or not all(isinstance(s, Shape) for s in p):
                raise TypeError(f"{name}: pairs must be (Shape, Shape) tuples, got {p!r}")
            if p[0].frame is None and p[1].frame is None:
                raise ValueError(f"{name}: pair {p[0].name!r}–{p[1].name!r} has no robot shape")
        self.margin = check_scalar(f"{name} margin [m]", margin)
        self.activation = check_scalar(f"{name} activation [m]", activation, positive=True)
        if not self.activation > self.margin:
            raise ValueError(f"{name}: activation ({activation!r} m) must exceed margin ({margin!r} m)")
        self.kp = check_scalar(f"{name} kp [1/s^2]", kp, positive=True)
        self.kd = 2.0 * np.sqrt(self.kp) if kd is None else check_scalar(f"{name} kd [1/s]", kd)
        self.fade = check_scalar(f"{name} fade", fade, positive=True)
        if self.fade > 1:
            raise ValueError(f"{name}: fade must be in (0, 1] (a fraction of the activation band), got {fade!r}")
        self.dim = len(self.pairs)
        self.relaxable = False

    def bind(self, robot, dt: float) -> None:
        import coal

        self._fid = {s.frame: robot.frame_id(s.frame) for p in self.pairs for s in p if s.frame is not None}
        self.A_qdd = np.zeros((self.dim, robot.nv))
        self.lower = np.full(self.dim, -np.inf)
        self.upper = np.full(self.dim, np.inf)
        self.error = np.full(self.dim, np.inf)
        self.witness = np.full((self.dim, 2, 3), np.nan)
        self._req = coal.DistanceRequest()
        self._res = coal.DistanceResult()
        # the distinct shapes, and each pair as two indices into them (the broad phase is one numpy expression)
        shapes: list[Shape] = []
        index = {}
        for pair in self.pairs:
            for sh in pair:
                if id(sh) not in index:
                    index[id(sh)] = len(shapes)
                    shapes.append(sh)
        self._shapes = shapes
        self._ia = np.array([index[id(a)] for a, _ in self.pairs], dtype=int)
        self._ib = np.array([index[id(b)] for _, b in self.pairs], dtype=int)
        radii = np.array([sh.bounding_radius for sh in shapes])
        self._reach = radii[self._ia] + radii[self._ib] + self.activation
        self._centres = np.zeros((len(shapes), 3))

    def _point(self, rd, shape: Shape, p: np.ndarray, cache: dict):
        """(J_p (3 × nv) or None, velocity, J̇_p v) of the material point at p of the shape's frame."""
        if shape.frame is None:
            return None, shape.velocity, shape.acceleration
        fid = self._fid[shape.frame]
        o, J, a, v = cache[fid]
        if J is None:
            J, a, v = rd.frame_jacobian(fid), rd.frame_drift(fid), rd.frame_velocity(fid)
            cache[fid] = (o, J, a, v)
        r = p - o
        w = v[3:]
        Jp = J[:3] - pin.skew(r) @ J[3:]
        return Jp, v[:3] + _cross(w, r), a[:3] + _cross(a[3:], r) + _cross(w, _cross(w, r))

    def compute(self, rd) -> None:
        band = self.activation - self.margin
        # every shape's pose once (each frame's placement once)
        cache: dict = {}
        placements: dict = {}
        poses = []
        for j, sh in enumerate(self._shapes):
            fid = self._fid.get(sh.frame)
            if fid is not None and fid not in placements:
                placements[fid] = rd._placement(fid)
                cache[fid] = (placements[fid][1], None, None, None)
            pose = sh.world(None if fid is None else placements[fid])
            poses.append(pose)
            self._centres[j] = pose[1]
        # broad phase: the pairs whose bounding spheres are within the activation distance
        gap = np.linalg.norm(self._centres[self._ib] - self._centres[self._ia], axis=1)
        near = gap < self._reach
        self.A_qdd[:] = 0.0
        self.lower[:] = -np.inf
        self.error[:] = np.inf
        synced = set()
        for k in np.flatnonzero(near):
            sa, sb = self.pairs[k]
            for j in (self._ia[k], self._ib[k]):
                if j not in synced:
                    self._shapes[j].sync(*poses[j])
                    synced.add(j)
            self._res.clear()
            d = sa._coal.distance(sa.geometry, sa._tf, sb.geometry, sb._tf, self._req, self._res)
            self.error[k] = d
            if d > self.activation:
                continue
            pa, pb = np.array(self._res.getNearestPoint1()), np.array(self._res.getNearestPoint2())
            self.witness[k] = pa, pb
            n = pb - pa
            nn = math.sqrt(n @ n)
            n = n / nn if nn > 1e-9 else -np.asarray(self._res.normal)  # touching or penetrating: coal's normal
            Ja, va, aa = self._point(rd, sa, pa, cache)
            Jb, vb, ab = self._point(rd, sb, pb, cache)
            row = self.A_qdd[k]
            if Jb is not None:
                row += n @ Jb
            if Ja is not None:
                row -= n @ Ja
            d_dot = float(n @ (vb - va))
            bound = -self.kd * d_dot - self.kp * (d - self.margin) - float(n @ (ab - aa))
            s = min(1.0, max(0.0, (self.activation - d) / (self.fade * band)))
            sigma = s * s * (3.0 - 2.0 * s)
            self.lower[k] = sigma * bound - (1.0 - sigma) * FADE_FLOOR
