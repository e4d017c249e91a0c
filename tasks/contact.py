"""Contacts: the wrench variables λ of the QP, their friction cones and their motion.

Sign convention (the same for every contact): ``λ`` is the wrench the **environment
applies to the robot**, expressed in **world axes** at the contact point
(``[force; torque about the point]``), so the dynamics read

    M q̈ + h = Sᵀ τ + Σ J_cᵀ λ_c ,    J_c = LOCAL_WORLD_ALIGNED Jacobian of the contact point.

The force the robot applies to the environment is ``−λ``. With ``n`` the surface's outward
normal (pointing from the surface towards the robot), the normal force the robot pushes
with is ``f_n = n · λ`` (positive when pushing into the surface).

:class:`PointContact` (3-D force) and :class:`SurfaceContact` (6-D wrench of a
rectangular sole) carry:

* a linearised friction pyramid ``|d_k · λ_t| ≤ μ cos(π/m) f_n`` over ``m`` facet directions
  ``d_k`` of the tangent plane (an inner approximation of the cone);
* unilateral normal bounds ``f_min ≤ f_n ≤ f_max``;
* for a surface, centre-of-pressure bounds ``|τ·y_s| ≤ l_x f_n``, ``|τ·x_s| ≤ l_y f_n`` (sole axes);
* optionally a rigid-contact acceleration constraint
  ``J_c q̈ + J̇_c v = K_P e − K_D J_c v`` (stabilisation towards the placement at activation);
* switching on/off with a linear ramp of the normal-force bound over ``transition`` seconds,
  from the force of the last tick down to zero (or from zero up), so the force has no jump.

A contact can instead be *pinned*: its λ is set every tick by the task that owns it
(force and impedance tasks), without cone rows. The rows are computed by the compiled core
(``src/qposc_core/contact.cpp``); the objects here hold no state of their own.
"""

from __future__ import annotations

import numbers
from typing import TYPE_CHECKING, Any

import numpy as np
import pinocchio as pin

from osc import _core

from .base import (
    Compiled,
    Constraint,
    Task,
    check_bool,
    check_gains,
    check_name,
    check_real,
    check_scalar,
    check_vector,
    construction_only,
    given,
)

if TYPE_CHECKING:  # pragma: no cover
    from numpy.typing import ArrayLike

__all__ = ["Contact", "PointContact", "SurfaceContact", "friction_pyramid", "tangent_basis"]


def tangent_basis(normal) -> np.ndarray:
    """3 × 3 rotation whose columns are ``(t1, t2, n)`` for a unit normal ``n``."""
    return _core.tangent_basis(_checked_normal("tangent_basis: contact", normal))


def friction_pyramid(normal, mu: float, facets: int = 4) -> np.ndarray:
    """Rows ``G`` (facets × 3) with ``G f ≤ 0`` ⇔ ``f`` inside the inner pyramid of the cone.

    Facet ``k`` has tangent direction ``d_k = cos θ_k t1 + sin θ_k t2`` (θ_k = 2πk/m) and
    row ``d_k − μ cos(π/m) n``; the polygon of the ``m`` half-planes is inscribed in the circle
    of radius ``μ f_n``, so every force it admits is inside the true cone.
    """
    mu = check_scalar("friction_pyramid: friction coefficient mu", mu)
    facets = _checked_facets("friction_pyramid", facets)
    return _core.friction_pyramid(_checked_normal("friction_pyramid", normal), mu, facets)


def _checked_normal(name: str, normal) -> np.ndarray:
    n = check_vector(f"{name}: normal", normal, 3)
    if np.linalg.norm(n) <= 1e-12:
        raise ValueError(f"{name}: normal must be a non-zero finite 3-vector, got {n}")
    return n


def _checked_mu(name: str, mu, rigid: bool) -> float:
    """μ finite and ≥ 0; > 0 for a rigid contact (μ = 0 forbids any tangential force, which a contact holding
    its placement needs); μ = 0 is a frictionless contact otherwise."""
    return check_scalar(f"{name}: friction coefficient mu" + (" of a rigid contact" if rigid else ""), mu,
                        positive=rigid)


def _checked_facets(name: str, facets) -> int:
    if isinstance(facets, (bool, np.bool_)) or not isinstance(facets, numbers.Real):
        raise TypeError(f"{name}: friction pyramid facets must be a whole number >= 3, got {given(facets)}")
    if not (float(facets).is_integer() and facets >= 3):
        raise ValueError(f"{name}: friction pyramid facets must be a whole number >= 3, got {facets!r}")
    return int(facets)


class Contact:
    """Base class of the contacts: a compiled contact owning ``dim`` columns of λ."""

    _impl = None
    _controller = None

    @property
    def name(self) -> str:
        return self._impl.name

    @property
    def dim(self) -> int:
        """Number of λ components: 3 (point) or 6 (sole)."""
        return self._impl.dim

    @property
    def frame_id(self) -> int:
        return self._impl.fid

    @property
    def lam_slice(self) -> slice:
        """This contact's columns in ``StepResult.lam`` (set when a controller is built)."""
        start = self._impl.lam0
        return slice(start, start + self._impl.dim)

    @property
    def last_lambda(self) -> np.ndarray:
        """λ of this contact at the last solved tick (environment on robot, world axes)."""
        return self._impl.last_lambda

    frame = construction_only("frame", "The contact frame's name.")

    def bind(self, robot, dt: float) -> None:
        self._impl.fid = robot.frame_id(self.frame)

    def jacobian(self, rd) -> np.ndarray:
        """``dim × nv`` Jacobian of the contact point (world axes) at the state of ``rd``."""
        return self._impl.jacobian(rd)

    # rows this contact adds to the stack (constraint on λ, optional motion task)
    def items(self) -> list:
        return []

    def __repr__(self) -> str:
        return f"{type(self).__name__}({self.name!r}, frame={self.frame!r}, dim={self.dim})"


class _ContactRows(Compiled, Constraint):
    """Friction pyramid, normal bounds (and CoP bounds) of one contact, on its λ block."""

    def __init__(self, contact: "PointContact") -> None:
        super().__init__(f"{contact.name}:cone", _impl=_core.ContactCone(contact._impl))
        self._contact = contact

    contact = construction_only("contact", "The contact these rows bound.")

    def bind(self, robot, dt: float) -> None:
        self._bind_sizes(robot)


class _ContactMotion(Compiled, Task):
    """Rigid-contact acceleration constraint ``J q̈ + J̇ v = K_P e − K_D J v`` (hard)."""

    def __init__(self, contact: "PointContact", kp, kd) -> None:
        super().__init__(f"{contact.name}:motion", 1.0, True, _impl=_core.ContactMotion(contact._impl))
        self._contact = contact
        self.set_gains(kp, kd)

    contact = construction_only("contact", "The contact whose motion these rows hold.")
    kp = property(lambda self: self._impl.kp, doc="Stiffness ``K_P`` [1/s²] per row.")
    kd = property(lambda self: self._impl.kd, doc="Damping ``K_D`` [1/s] per row.")

    def set_gains(self, kp, kd=None) -> None:
        n = self.contact.dim
        kp, kd = check_gains(self.name, kp, kd, n)
        self._impl.kp, self._impl.kd = kp, kd

    def bind(self, robot, dt: float) -> None:
        self._bind_sizes(robot)


class PointContact(Contact):
    """A point contact: 3-D force λ (environment on robot) at ``frame``'s origin, world axes.

    Args:
        frame: contact frame name (resolved at bind).
        normal: outward surface normal ``n`` (world axes; normalised), the direction λ pushes the robot.
        mu: friction coefficient [-], finite and ≥ 0 (> 0 for a rigid contact; 0: frictionless).
        facets: number ``m`` ≥ 3 of facets of the friction pyramid.
        f_min: lower bound on the normal force ``f_n = n · λ`` [N], ≥ 0.
        f_max: upper bound on the normal force ``f_n = n · λ`` [N], > 0 and ≥ ``f_min``.
        rigid: add the rigid-contact acceleration constraint (hard) that holds the contact point at its
            placement at activation.
        kp: stiffness ``K_P`` [1/s²] of the rigid rows, a scalar or one per row (``dim``); default 0: no
            position feedback (unused without ``rigid``).
        kd: damping ``K_D`` [1/s] of the rigid rows, a scalar or one per row; default ``2 √kp``.
        transition: ramp duration [s], ≥ 0, used by :meth:`activate` / :meth:`deactivate`.
        active: whether the contact starts active.
        pinned: λ is fixed every tick by the task owning the contact (no cone, no motion rows).
        radius: ``r`` > 0 for a rolling sphere foot [m] (default 0: a point contact): ``frame`` is the
            sphere's centre ``c`` and the contact point is ``p = c − r n`` (recomputed every tick, not a point
            fixed to the foot). λ acts at ``p``; its Jacobian is the velocity of the foot's material point at ``p``,
            ``J_p = J_lin + r [n]× J_ang``, and the rigid rows are the rolling-without-slipping
            condition ``c̈ + r n × ω̇ = J_p q̈ + J̇_p v = K_P n nᵀ (c_ref − c) − K_D J_p v``
            (position feedback along the normal only: rolling legitimately moves the centre).
        name: the contact's name, used in status and errors; default ``"PointContact:<frame>"`` (the class
            name and the frame).

    Raises:
        TypeError: when ``frame`` or ``name`` is not a str, a flag (``rigid``, ``active``, ``pinned``) is
            not a bool, or a number or vector is not made of real numbers.
        ValueError: when ``frame`` or ``name`` is empty, ``normal`` is not a finite non-zero 3-vector, ``mu``,
            ``f_min``, ``transition`` or ``radius`` is negative or not finite, ``mu`` is 0 for a rigid contact,
            ``facets`` is not a whole number ≥ 3, ``f_max`` ≤ 0 or ``f_min > f_max``, or (rigid) a gain is
            negative, not finite or of the wrong size.
        KeyError: at bind, when ``frame`` is not a frame of the robot.
    """

    _dim = 3

    def __init__(self, frame: str, normal: ArrayLike = (0.0, 0.0, 1.0), *, mu: float = 0.5, facets: int = 4,
                 f_min: float = 0.0, f_max: float = 1000.0, rigid: bool = True, kp: float | np.ndarray = 0.0,
                 kd: float | np.ndarray | None = None, transition: float = 0.1, active: bool = True,
                 pinned: bool = False, radius: float = 0.0, name: str | None = None) -> None:
        kind = type(self).__name__
        check_name(f"{kind}: frame", frame)
        name = f"{kind}:{frame}" if name is None else check_name(f"{kind} on {frame!r}: name", name)
        self._frame = frame
        radius = check_scalar(f"{name}: radius [m]", radius)
        normal = _checked_normal(name, normal)
        rigid = check_bool(f"{name}: rigid", rigid)
        mu = _checked_mu(name, mu, rigid)
        facets = _checked_facets(name, facets)
        f_min = check_scalar(f"{name}: f_min [N]", f_min)
        f_max = check_scalar(f"{name}: f_max [N]", f_max, positive=True)
        if f_min > f_max:
            raise ValueError(f"{name}: need 0 <= f_min <= f_max [N], got f_min={f_min!r} > f_max={f_max!r}")
        pinned = check_bool(f"{name}: pinned", pinned)
        active = check_bool(f"{name}: active", active)
        c = self._impl = _core.Contact()
        c.name, c.dim, c.radius, c.pinned = name, self._dim, radius, pinned
        c.basis = tangent_basis(normal)
        c.mu, c.facets, c.f_min, c.f_max = mu, facets, f_min, f_max
        c.last_lambda = np.zeros(self._dim)
        # activation ramp α(t) = clip(a0 + slope (t − t0), 0, 1) scaling the normal force bound
        c.t0, c.a0, c.slope, c.ramp_force = 0.0, 1.0 if active else 0.0, 0.0, f_max
        self.transition = transition
        self._rigid = rigid
        self._rows = _ContactRows(self)
        self._motion = _ContactMotion(self, kp, kd) if rigid else None

    # --------------------------------------------------------------- parameters
    rigid = construction_only("rigid", "Whether the contact holds its placement with rigid motion rows.")

    @property
    def normal(self) -> np.ndarray:
        """The outward surface normal ``n`` (unit, world)."""
        return self._impl.basis[:, 2]

    @property
    def basis(self) -> np.ndarray:
        """Columns ``(t1, t2, n)``: tangents and normal (for a sole, its axes ``x_s``, ``y_s`` and ``n``)."""
        return self._impl.basis

    @property
    def radius(self) -> float:
        return self._impl.radius

    @property
    def pinned(self) -> bool:
        return self._impl.pinned

    @property
    def facets(self) -> int:
        return self._impl.facets

    @property
    def mu(self) -> float:
        """Friction coefficient (takes effect at the next tick)."""
        return self._impl.mu

    @mu.setter
    def mu(self, value: float) -> None:
        self._impl.mu = _checked_mu(self.name, value, self._rigid)

    @property
    def f_min(self) -> float:
        """Lower bound of the normal force [N]."""
        return self._impl.f_min

    @f_min.setter
    def f_min(self, value: float) -> None:
        value = check_scalar(f"{self.name}: f_min [N]", value)
        if value > self._impl.f_max:
            raise ValueError(f"{self.name}: f_min [N] must be <= f_max = {self._impl.f_max!r}, got f_min={value!r}")
        self._impl.f_min = value

    @property
    def f_max(self) -> float:
        """Upper bound of the normal force [N]."""
        return self._impl.f_max

    @f_max.setter
    def f_max(self, value: float) -> None:
        value = check_scalar(f"{self.name}: f_max [N]", value, positive=True)
        if value < self._impl.f_min:
            raise ValueError(f"{self.name}: f_max [N] must be >= f_min = {self._impl.f_min!r}, got f_max={value!r}")
        self._impl.f_max = value

    @property
    def transition(self) -> float:
        """Default ramp duration [s] of :meth:`activate` / :meth:`deactivate`."""
        return self._transition

    @transition.setter
    def transition(self, value: float) -> None:
        self._transition = check_scalar(f"{self.name}: transition [s]", value)

    @property
    def ramp_force(self) -> float:
        """The normal force the ramp scales: the force at the start of a deactivation, ``f_max`` otherwise."""
        return self._impl.ramp_force

    def contact_drift(self, rd) -> np.ndarray:
        """``J̇ v`` of the contact point's rows: the frame's classical acceleration, plus ``r n × ω̇`` at
        ``q̈ = 0`` for a sphere foot."""
        return self._impl.point_drift(rd)

    def contact_point(self, rd) -> np.ndarray:
        """World position of the contact point (the frame origin, or ``c − r n``)."""
        return self._impl.point(rd)

    @property
    def normal_row_index(self) -> int:
        return self.facets

    def cone_rows(self) -> np.ndarray:
        """``G`` with ``G λ ≤ (0, …, −f_min α, f_max α)``: friction pyramid, normal bounds (and CoP bounds)."""
        return self._impl.cone_rows()

    def items(self) -> list:
        if self.pinned:  # λ is set by the owning task's rows: no cone, no motion constraint
            return []
        return [self._rows] + ([self._motion] if self._motion is not None else [])

    # --------------------------------------------------------------- switching
    def activation(self, t: float) -> float:
        """Ramp factor α(t) ∈ [0, 1] scaling the admissible normal force (``t`` [s] finite)."""
        return self._impl.activation(check_real(f"{self.name}: activation time t [s]", t))

    def motion_active(self, t: float) -> bool:
        """The rigid motion constraint holds while α > 0 (until the force has ramped to zero)."""
        return self.activation(t) > 0.0

    def activate(self, t: float, duration: float | None = None, force: float | None = None) -> None:
        """Start ramping the force bound up at time ``t`` [s] (over ``duration``, default ``transition``).

        The bound grows from 0 to ``force`` (default ``f_max``), so the normal force changes by at
        most ``force · Δt / duration`` per tick; once fully active the bound is ``f_max``.

        ``t`` must be finite, ``duration`` finite and ≥ 0 [s], ``force`` finite with
        ``f_min ≤ force ≤ f_max`` [N] (below ``f_min`` the ramp's upper bound would be under its lower one:
        an infeasible QP for the whole ramp); anything else is an error naming the contact and the argument,
        and changes nothing.
        """
        t = check_real(f"{self.name}: activate time t [s]", t)
        T = self.transition if duration is None else check_scalar(f"{self.name}: activate duration [s]", duration)
        if force is None:
            force = self._impl.f_max
        else:
            force = check_scalar(f"{self.name}: activate force [N]", force)
            f_min, f_max = self._impl.f_min, self._impl.f_max
            if not f_min <= force <= f_max:
                raise ValueError(f"{self.name}: activate force [N] must be in [f_min, f_max] = [{f_min!r}, {f_max!r}] "
                                 f"(the ramp's bound grows from 0 to it), got {force!r}")
        self._impl.activate(t, T, force)

    def deactivate(self, t: float, duration: float | None = None) -> None:
        """Ramp the force bound down to zero from time ``t``, starting at the normal force of the
        last solved tick (so the force decreases linearly, no jump); the motion rows are released
        when it reaches zero. ``t`` must be finite and ``duration`` finite and ≥ 0 [s] (else an error
        naming the contact and the argument, and nothing changes)."""
        t = check_real(f"{self.name}: deactivate time t [s]", t)
        T = self.transition if duration is None else check_scalar(f"{self.name}: deactivate duration [s]", duration)
        self._impl.deactivate(t, T)

    def normal_force(self, lam: np.ndarray) -> float:
        """``f_n = n · λ``: the normal force the robot pushes with [N]."""
        return self._impl.normal_force(check_vector(f"{self.name}: normal_force lam", lam, self.dim, finite=False))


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

    Args:
        frame: the sole frame's name (resolved at bind); λ acts at its origin.
        half_length: half the sole's length along ``x_s`` [m], > 0.
        half_width: half the sole's width along ``y_s`` [m], > 0.
        normal: outward surface normal ``n`` (world axes; normalised).
        sole_x: the sole's x axis ``x_s`` (world axes; projected on the surface and normalised); default:
            the sole frame's x axis at the robot's ``q_home``.
        **kw: the keyword arguments of :class:`PointContact` (``mu``, ``facets``, ``f_min``, ``f_max``,
            ``rigid``, ``kp``, ``kd``, ``transition``, ``active``, ``pinned``, ``radius``, ``name``), with the
            same meaning; the gains have one value per row of the 6-D wrench. ``name`` defaults to
            ``"SurfaceContact:<frame>"``.

    Raises:
        TypeError: as :class:`PointContact`, or when ``sole_x`` is not a vector of real numbers.
        ValueError: as :class:`PointContact`, or when ``half_length`` or ``half_width`` is not finite and > 0,
            or ``sole_x`` is not a finite 3-vector or is parallel to the normal (at bind when it comes from
            ``q_home``).
        KeyError: at bind, when ``frame`` is not a frame of the robot.
    """

    _dim = 6

    def __init__(self, frame: str, half_length: float, half_width: float, normal: ArrayLike = (0.0, 0.0, 1.0), *,
                 sole_x: ArrayLike | None = None, **kw: Any) -> None:
        super().__init__(frame, normal, **kw)
        half_length = check_scalar(f"{self.name}: half_length [m]", half_length, positive=True)
        half_width = check_scalar(f"{self.name}: half_width [m]", half_width, positive=True)
        self._impl.half_length, self._impl.half_width = half_length, half_width
        self._sole_x_in = None if sole_x is None else check_vector(f"{self.name} sole_x", sole_x, 3)
        if sole_x is not None:
            self._set_sole_axes(self._sole_x_in)

    @property
    def half_length(self) -> float:
        return self._impl.half_length

    @property
    def half_width(self) -> float:
        return self._impl.half_width

    @property
    def sole_x(self) -> np.ndarray:
        """The sole's x axis ``x_s`` (world axes, on the surface) the CoP bounds use; set it when the foot lands
        with another yaw (a turning walk): a 3-vector, projected on the surface and normalised, effective at the
        next tick (``ValueError`` if it is not finite or is parallel to the normal)."""
        return np.array(self._impl.basis)[:, 0]

    @sole_x.setter
    def sole_x(self, x: ArrayLike) -> None:
        self._set_sole_axes(check_vector(f"{self.name} sole_x", x, 3))

    def bind(self, robot, dt: float) -> None:
        super().bind(robot, dt)
        if self._sole_x_in is None:
            data = robot.model.createData()
            pin.framesForwardKinematics(robot.model, data, robot.q_home)
            self._set_sole_axes(data.oMf[self.frame_id].rotation[:, 0])

    def _set_sole_axes(self, x: np.ndarray) -> None:
        n = self.normal
        x = x - (x @ n) * n
        norm = np.linalg.norm(x)
        if norm < 1e-6:
            raise ValueError(f"{self.name}: the sole x axis is parallel to the contact normal {n}")
        x = x / norm
        self._impl.basis = np.column_stack([x, np.cross(n, x), n])

