"""Contacts: the wrench variables λ of the QP, their friction cones and their motion.

Sign convention (the same for every contact): ``λ`` is the wrench the **environment
applies to the robot**, expressed in **world axes** at the contact frame's **origin**
(``[force; torque about the origin]``), so the dynamics read

    M q̈ + h = Sᵀ τ + Σ J_cᵀ λ_c ,    J_c = LOCAL_WORLD_ALIGNED frame Jacobian (3 or 6 rows).

The force the robot applies to the environment is ``−λ``. With ``n`` the surface's outward
normal (pointing from the surface towards the robot), the normal force the robot pushes
with is ``f_n = n · λ`` (positive when pushing into the surface).

:class:`PointContact` (3-D force) and :class:`SurfaceContact` (6-D wrench of a
rectangular sole) carry:

* a linearised friction pyramid ``|d_k · λ_t| ≤ μ cos(π/m) f_n`` over ``m`` facet directions
  ``d_k`` of the tangent plane (an inner approximation of the cone);
* unilateral normal bounds ``f_min ≤ f_n ≤ f_max``;
* for a surface, centre-of-pressure bounds ``|τ_x| ≤ l_y f_n``, ``|τ_y| ≤ l_x f_n`` (sole axes);
* optionally a rigid-contact acceleration constraint
  ``J_c q̈ + J̇_c v = −K_P e − K_D J_c v`` (stabilisation towards the placement at activation);
* switching on/off with a linear ramp of the normal-force bound over ``transition`` seconds,
  from the force of the last tick down to zero (or from zero up), so the force has no jump.

A contact can instead be *pinned*: its λ is set every tick by the task that owns it
(force and impedance tasks), without cone rows.
"""

from __future__ import annotations

import math

import numpy as np
import pinocchio as pin

from .base import Constraint, Task, check_gain, check_vector

__all__ = ["Contact", "PointContact", "SurfaceContact", "friction_pyramid", "tangent_basis"]


def tangent_basis(normal: np.ndarray) -> np.ndarray:
    """3 × 3 rotation whose columns are ``(t1, t2, n)`` for a unit normal ``n``."""
    n = np.asarray(normal, dtype=float)
    norm = np.linalg.norm(n)
    if not (np.isfinite(norm) and norm > 1e-12):
        raise ValueError(f"contact normal must be a non-zero finite 3-vector, got {normal!r}")
    n = n / norm
    helper = np.array([1.0, 0.0, 0.0]) if abs(n[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
    t1 = np.cross(helper, n)
    t1 /= np.linalg.norm(t1)
    t2 = np.cross(n, t1)
    return np.column_stack([t1, t2, n])


def friction_pyramid(normal: np.ndarray, mu: float, facets: int = 4) -> np.ndarray:
    """Rows ``G`` (facets × 3) with ``G f ≤ 0`` ⇔ ``f`` inside the inner pyramid of the cone.

    Facet ``k`` has tangent direction ``d_k = cos θ_k t1 + sin θ_k t2`` (θ_k = 2πk/m) and
    row ``d_k − μ cos(π/m) n``; the polygon of the ``m`` half-planes is inscribed in the circle
    of radius ``μ f_n``, so every force it admits is inside the true cone.
    """
    if not (np.isfinite(mu) and mu >= 0):
        raise ValueError(f"friction coefficient mu must be finite and >= 0, got {mu!r}")
    if int(facets) != facets or facets < 3:
        raise ValueError(f"a friction pyramid needs at least 3 facets, got {facets!r}")
    R = tangent_basis(normal)
    t1, t2, n = R[:, 0], R[:, 1], R[:, 2]
    m = int(facets)
    mu_in = mu * math.cos(math.pi / m)
    rows = []
    for k in range(m):
        th = 2.0 * math.pi * k / m
        rows.append(math.cos(th) * t1 + math.sin(th) * t2 - mu_in * n)
    return np.array(rows)


class Contact:
    """Base class: owns ``dim`` columns of λ (assigned by the formulation as ``lam_slice``)."""

    dim: int = 3
    name: str = ""
    frame: str = ""
    pinned: bool = False
    #: the controller's compiled stack (:mod:`osc.core`) the activation ramp is pushed to, if any
    _core = None

    def __init__(self, frame: str, name: str | None = None) -> None:
        self.frame = frame
        self.name = name or f"{type(self).__name__}:{frame}"
        self.frame_id = -1
        self.lam_slice = slice(0, 0)
        self._J_tick = None
        self._J = None

    def bind(self, robot, dt: float) -> None:
        self.frame_id = robot.frame_id(self.frame)
        self.robot = robot
        self.dt = float(dt)

    def jacobian(self, rd) -> np.ndarray:
        """``dim × nv`` Jacobian of the contact point (world axes), read once per tick (the
        formulation's λ columns and the contact's motion rows share it)."""
        tick = (id(rd), rd._tick)
        if self._J_tick != tick:
            self._J = self._point_jacobian(rd.frame_jacobian(self.frame_id))
            self._J_tick = tick
        return self._J

    def _point_jacobian(self, J6: np.ndarray) -> np.ndarray:
        """The contact's rows of the frame Jacobian ``J6`` (6 × nv, frame origin)."""
        return J6[:3] if self.dim == 3 else J6

    # rows this contact adds to the stack (constraint on λ, optional motion task)
    def items(self) -> list:
        return []

    def __repr__(self) -> str:
        return f"{type(self).__name__}({self.name!r}, frame={self.frame!r}, dim={self.dim})"


class _ContactRows(Constraint):
    """Friction pyramid, normal bounds (and CoP bounds) of one contact, on its λ block."""

    relaxable = False  # physics: a contact never pulls, not even in the relaxed QP

    def __init__(self, contact: "PointContact") -> None:
        super().__init__(f"{contact.name}:cone")
        self.contact = contact

    def bind(self, robot, dt: float) -> None:
        c = self.contact
        G = c.cone_rows()
        self.dim = G.shape[0]
        self.lam_blocks = [(c, G)]
        self.constant_jacobian = True
        self.lower = np.full(self.dim, -np.inf)
        self.upper = np.zeros(self.dim)
        self._normal_row = c.normal_row_index

    def compute(self, rd) -> None:
        c = self.contact
        alpha = c.activation(rd.t)
        lo, hi = self.lower, self.upper
        i = self._normal_row
        # −f_n ≤ −f_min·α  and  f_n ≤ α f_ramp  (rows i, i+1); f_ramp = f_max once fully active
        lo[i] = -np.inf
        hi[i] = -c.f_min * alpha
        hi[i + 1] = (c.f_max if alpha >= 1.0 else c.ramp_force) * alpha


class _ContactMotion(Task):
    """Rigid-contact acceleration constraint ``J q̈ + J̇ v = −K_P e − K_D J v`` (hard)."""

    def __init__(self, contact: "PointContact", kp, kd) -> None:
        super().__init__(f"{contact.name}:motion", weight=1.0, hard=True)
        self.contact = contact
        self._kp, self._kd = kp, kd

    def bind(self, robot, dt: float) -> None:
        c = self.contact
        self.dim = c.dim
        self.kp = check_gain(f"{self.name} kp", self._kp, self.dim)
        self.kd = 2.0 * np.sqrt(self.kp) if self._kd is None else check_gain(f"{self.name} kd", self._kd, self.dim)
        self.error = np.zeros(self.dim)
        self._ref: pin.SE3 | None = None

    def compute(self, rd) -> None:
        c = self.contact
        fid = c.frame_id
        oMf = rd.frame_placement(fid)
        if self._ref is None:
            self._ref = oMf.copy()  # hold the placement at the first tick the contact is used
        J = c.jacobian(rd)
        if self.dim == 3:
            e = self._ref.translation - oMf.translation
            if c.radius:  # rolling: only the normal position is held
                n = c.basis[:, 2]
                e = (n @ e) * n
            drift = c.contact_drift(rd)
        else:
            drift = rd.frame_drift(fid)
            e = np.empty(6)
            np.subtract(self._ref.translation, oMf.translation, out=e[:3])
            e[3:] = pin.log3(self._ref.rotation @ oMf.rotation.T)
        self.error = e
        active = c.motion_active(rd.t)
        if active:
            self.A_qdd = J
            self.b = self.kp * e - self.kd * (J @ rd.v) - drift
        else:  # released: the rows become 0 = 0 (the QP keeps its size)
            self.A_qdd = np.zeros_like(J)
            self.b = np.zeros(self.dim)

    def reset_reference(self) -> None:
        self._ref = None
        if self._core is not None:
            self._core.reset_motion(self.contact)


class PointContact(Contact):
    """A point contact: 3-D force λ (environment on robot) at ``frame``'s origin, world axes.

    Args:
        frame: contact frame name.
        normal: outward surface normal ``n`` (world), the direction λ pushes the robot.
        mu: friction coefficient; ``facets`` pyramid facets.
        f_min, f_max: bounds on the normal force ``f_n = n · λ`` [N].
        rigid: add the rigid-contact acceleration constraint (hard), with gains ``kp``, ``kd``.
        pinned: λ is fixed every tick by the task owning the contact (no cone, no motion rows).
        transition: ramp duration [s] used by :meth:`activate` / :meth:`deactivate`.
        active: whether the contact starts active.
        radius: ``r`` > 0 for a rolling sphere foot: ``frame`` is the sphere's centre ``c`` and the
            contact point is ``p = c − r n`` (recomputed every tick, not a point fixed to the foot).
            λ acts at ``p``; its Jacobian is the velocity of the foot's material point at ``p``,
            ``J_p = J_lin + r [n]× J_ang``, and the rigid rows are the rolling-without-slipping
            condition ``c̈ + r n × ω̇ = J_p q̈ + J̇_p v = K_P n nᵀ (c_ref − c) − K_D J_p v``
            (position feedback along the normal only: rolling legitimately moves the centre).
    """

    dim = 3

    def __init__(self, frame: str, normal=(0.0, 0.0, 1.0), *, mu: float = 0.5, facets: int = 4,
                 f_min: float = 0.0, f_max: float = 1000.0, rigid: bool = True, kp: float = 0.0,
                 kd: float | None = None, transition: float = 0.1, active: bool = True,
                 pinned: bool = False, radius: float = 0.0, name: str | None = None) -> None:
        super().__init__(frame, name)
        if not (np.isfinite(radius) and radius >= 0):
            raise ValueError(f"{self.name}: radius must be finite and >= 0 [m], got {radius!r}")
        self.radius = float(radius)
        self.pinned = bool(pinned)
        self.normal = check_vector(f"{self.name} normal", normal, 3)
        self.basis = tangent_basis(self.normal)
        friction_pyramid(self.normal, mu, facets)  # validates
        self.mu, self.facets = float(mu), int(facets)
        if not (np.isfinite(f_min) and np.isfinite(f_max) and 0 <= f_min <= f_max):
            raise ValueError(f"{self.name}: need 0 <= f_min <= f_max (finite) [N], got f_min={f_min}, f_max={f_max}")
        self.f_min, self.f_max = float(f_min), float(f_max)
        if not (np.isfinite(transition) and transition >= 0):
            raise ValueError(f"{self.name}: transition must be finite and >= 0 [s], got {transition!r}")
        self.transition = float(transition)
        self.rigid = bool(rigid)
        self._kp, self._kd = kp, kd
        # activation ramp: alpha(t) = clip(a0 + slope (t - t0), 0, 1)
        self._ramp = (0.0, 1.0 if active else 0.0, 0.0)
        #: normal force the ramp scales: the force at the start of a deactivation, ``f_max`` otherwise
        self.ramp_force = self.f_max
        #: λ of this contact at the last solved tick (set by the controller)
        self.last_lambda = np.zeros(self.dim)
        n = self.basis[:, 2]
        #: r [n]× (the rolling offset of a sphere foot's contact point; zero for a plain point)
        self._rNx = self.radius * np.array([[0.0, -n[2], n[1]], [n[2], 0.0, -n[0]], [-n[1], n[0], 0.0]])
        self._rows = _ContactRows(self)
        self._motion = _ContactMotion(self, kp, kd) if rigid else None

    def _point_jacobian(self, J6: np.ndarray) -> np.ndarray:
        """For a sphere foot, the velocity Jacobian of its material point at the contact point,
        ``J_lin + r [n]× J_ang``; otherwise the frame origin's rows."""
        if self.radius == 0.0:
            return super()._point_jacobian(J6)
        return J6[:3] + self._rNx @ J6[3:]

    def contact_drift(self, rd) -> np.ndarray:
        """``J̇ v`` of the contact point's rows: the centre's classical acceleration plus
        ``r n × ω̇`` at ``q̈ = 0`` for a sphere foot."""
        d6 = rd.frame_drift(self.frame_id)
        if self.radius == 0.0:
            return d6[:3]
        return d6[:3] + self._rNx @ d6[3:]

    def contact_point(self, rd) -> np.ndarray:
        """World position of the contact point (the frame origin, or ``c − r n``)."""
        c = rd.frame_placement(self.frame_id).translation
        return c if self.radius == 0.0 else c - self.radius * self.basis[:, 2]

    @property
    def normal_row_index(self) -> int:
        return self.facets

    def cone_rows(self) -> np.ndarray:
        n = self.basis[:, 2]
        return np.vstack([friction_pyramid(n, self.mu, self.facets), -n, n])

    def items(self) -> list:
        if self.pinned:  # λ is set by the owning task's rows: no cone, no motion constraint
            return []
        return [self._rows] + ([self._motion] if self._motion is not None else [])

    # --------------------------------------------------------------- switching
    def activation(self, t: float) -> float:
        """Ramp factor α(t) ∈ [0, 1] scaling the admissible normal force."""
        t0, a0, slope = self._ramp
        return min(1.0, max(0.0, a0 + slope * (t - t0)))

    def motion_active(self, t: float) -> bool:
        """The rigid motion constraint holds while α > 0 (until the force has ramped to zero)."""
        return self.activation(t) > 0.0

    def activate(self, t: float, duration: float | None = None, force: float | None = None) -> None:
        """Start ramping the force bound up at time ``t`` [s] (over ``duration``, default ``transition``).

        The bound grows from 0 to ``force`` (default ``f_max``), so the normal force changes by at
        most ``force · Δt / duration`` per tick; once fully active the bound is ``f_max``.
        """
        T = self.transition if duration is None else float(duration)
        a = self.activation(t)
        self.ramp_force = self.f_max if force is None else min(self.f_max, max(0.0, float(force)))
        if self._motion is not None and a == 0.0:
            self._motion.reset_reference()
        self._ramp = (t, a, math.inf if T == 0 else 1.0 / T)
        if self._core is not None:
            self._core.push(self)

    def deactivate(self, t: float, duration: float | None = None) -> None:
        """Ramp the force bound down to zero from time ``t``, starting at the normal force of the
        last solved tick (so the force decreases linearly, no jump); the motion rows are released
        when it reaches zero."""
        T = self.transition if duration is None else float(duration)
        a = self.activation(t)
        self.ramp_force = min(self.f_max, max(self.normal_force(self.last_lambda), 0.0)) / max(a, 1e-12)
        self._ramp = (t, a, -math.inf if T == 0 else -1.0 / T)
        if self._core is not None:
            self._core.push(self)

    def normal_force(self, lam: np.ndarray) -> float:
        """``f_n = n · λ``: the normal force the robot pushes with [N]."""
        return float(self.basis[:, 2] @ lam[:3])


class SurfaceContact(PointContact):
    """A rectangular sole: 6-D wrench λ = [f; τ] at the sole frame origin (world axes).

    ``half_length`` (along the sole's x axis ``x_s``) and ``half_width`` (along ``y_s``) [m]
    bound the centre of pressure and the yaw moment::

        |τ · y_s| ≤ half_length · f_n     (CoP along x_s)
        |τ · x_s| ≤ half_width  · f_n     (CoP along y_s)
        |τ · n|   ≤ μ · min(half_length, half_width) · f_n   (yaw; a conservative bound)

    with ``n`` the surface normal and ``x_s`` the sole frame's x axis at the robot's ``q_home``
    projected on the surface (``y_s = n × x_s``), unless ``sole_x`` gives it (world).
    The friction pyramid acts on the force part.
    """

    dim = 6

    def __init__(self, frame: str, half_length: float, half_width: float, normal=(0.0, 0.0, 1.0), *,
                 sole_x=None, **kw) -> None:
        super().__init__(frame, normal, **kw)
        for label, val in (("half_length", half_length), ("half_width", half_width)):
            if not (np.isfinite(val) and val > 0):
                raise ValueError(f"{self.name}: half_length and half_width must be finite and > 0 [m], "
                                 f"got {label}={val!r}")
        self.half_length, self.half_width = float(half_length), float(half_width)
        self._sole_x_in = None if sole_x is None else check_vector(f"{self.name} sole_x", sole_x, 3)
        if sole_x is not None:
            self._set_sole_axes(self._sole_x_in)

    def bind(self, robot, dt: float) -> None:
        super().bind(robot, dt)
        if self._sole_x_in is None:
            data = robot.model.createData()
            pin.framesForwardKinematics(robot.model, data, robot.q_home)
            self._set_sole_axes(data.oMf[self.frame_id].rotation[:, 0])

    def _set_sole_axes(self, x: np.ndarray) -> None:
        n = self.basis[:, 2]
        x = x - (x @ n) * n
        norm = np.linalg.norm(x)
        if norm < 1e-6:
            raise ValueError(f"{self.name}: the sole x axis is parallel to the contact normal {n}")
        x = x / norm
        y = np.array([n[1] * x[2] - n[2] * x[1], n[2] * x[0] - n[0] * x[2], n[0] * x[1] - n[1] * x[0]])
        self.basis = np.column_stack([x, y, n])

    def cone_rows(self) -> np.ndarray:
        base = super().cone_rows()  # friction pyramid and normal bounds on the force part
        xs, ys, n = self.basis[:, 0], self.basis[:, 1], self.basis[:, 2]
        r = base.shape[0]
        G = np.zeros((r + 6, 6))
        G[:r, :3] = base
        yaw = self.mu * min(self.half_length, self.half_width)
        # ±τ·y_s ≤ half_length f_n (CoP along x_s); ±τ·x_s ≤ half_width f_n; ±τ·n ≤ yaw f_n
        for k, (axis, arm) in enumerate(((ys, self.half_length), (xs, self.half_width), (n, yaw))):
            G[r + 2 * k, 3:] = axis
            G[r + 2 * k + 1, 3:] = -axis
            G[r + 2 * k, :3] = -arm * n
            G[r + 2 * k + 1, :3] = -arm * n
        return G
