"""Force control along a direction: the explicit law of seed 002 and the environment-model
laws of seed 000, plus a plain reference for a contact's wrench.

Signs: ``d`` (unit, world) is the direction the robot pushes along; ``f = d · f_robot`` is the
measured force the robot applies to the environment along ``d`` (from the wrist F/T sensor,
:mod:`osc.sensing`), positive when pushing. The task owns a *pinned* contact wrench ``λ`` at
the frame (environment on robot, world axes): it states which force the inverse dynamics
should assume the environment exerts, and one motion row states the acceleration along ``d``.

Laws (``law=``):

``"explicit"`` (seed 002, on the measured wrench)
    ``F_cmd = f_d + K_P (f_d − f) + K_I ∫(f_d − f) dt``; ``λ·d = −F_cmd`` and ``d·ẍ = −k_damp d·ẋ``,
    so ``τ = Jᵀ F_cmd d + h − (motion damping)``: the seed's ``τ = g + Jᵀ(F_d + K_P e + K_I ∫e)``
    with the rest of the dynamics compensated. The integral is clamped to ``±integral_limit``
    (anti-windup) and frozen while the speed limit acts.
    The integral only runs while the force is felt (≥ ``contact_threshold``) and the reading
    is fresh (``rd.wrench_stale == 0``: it is frozen during an F/T dropout).
    *Runaway protection* (the seed's "if nothing to push against, robot accelerates"): when the
    speed along ``d`` expected two ticks ahead (measured speed plus twice its last change)
    exceeds 90 % of ``speed_limit`` the row becomes a velocity regulator
    ``d·ẍ = k_speed (0.9 v_max − d·ẋ)`` with ``λ·d = −f`` (only the force really measured),
    until the speed drops below 70 % of the limit; if the
    tool then travels ``search_distance`` along ``d`` without feeling ``contact_threshold`` of
    force, the task stops (holds its position, commands no force) and reports
    ``status == "no_contact"`` until :meth:`reset`.
``"fe"`` / ``"fd"`` (seed 000, environment model ``f = k_e x``)
    ``d·ẍ = (1/k_e)(f̈_d + k_vf ė_f + k_pf e_f)`` with ``e_f = f_d − f`` and feedforward
    ``λ·d = −f`` (``"fe"``) or ``λ·d = −f_d`` (``"fd"``). For a mass ``m`` this is the seed's
    ``f = (m/k_e)(f̈_d + k_vf ė_f + k_pf e_f) + f_e`` (or ``+ f_d``). Under an unknown constant
    disturbance force the steady-state errors are ``e_f = k_e f_dist/(k_pf m)`` (fe) and
    ``e_f = f_dist/(k_pf m/k_e + 1)`` (fd); for ``fd`` the error dynamics has stiffness
    ``k_pf + k_e/m``. ``ė_f`` uses ``ḟ = k_e d·ẋ`` (``derivative="velocity"``, the seed's variant
    that avoids differentiating a noisy force) or the difference of the measured force
    (``derivative="force"``).

The tangential part of λ is pinned to the measured tangential force (``compensate_tangential``,
default on), so friction the sensor feels is fed forward instead of fought by the motion rows.
"""

from __future__ import annotations

import math

import numpy as np

from .base import CoreMirror, Task, check_vector, check_gain
from .contact import PointContact

__all__ = ["ForceTask", "ContactForceTask", "FORCE_LAWS"]

FORCE_LAWS = ("explicit", "fe", "fd")


def _nonneg(name: str, value) -> float:
    value = float(value)
    if not (math.isfinite(value) and value >= 0):
        raise ValueError(f"{name} must be finite and >= 0, got {value!r}")
    return value


class ForceTask(Task):
    """Apply ``f_d`` [N] along the world direction ``direction`` at ``frame``; see the module docstring."""

    uses_wrench = True

    def __init__(self, frame: str, direction=(0.0, 0.0, -1.0), f_d: float = 10.0, *, law: str = "explicit",
                 kp: float = 0.5, ki: float = 20.0, damping: float = 50.0, integral_limit: float = 50.0,
                 speed_limit: float = 0.1, k_speed: float = 50.0, search_distance: float = 0.1,
                 contact_threshold: float = 0.5, k_e: float | None = None, kpf: float = 400.0,
                 kvf: float = 30.0, derivative: str = "velocity", compensate_tangential: bool = True,
                 weight: float = 1.0, hard: bool = False, name: str | None = None) -> None:
        super().__init__(name or f"ForceTask:{frame}", weight, hard)
        if law not in FORCE_LAWS:
            raise ValueError(f"{self.name}: law must be one of {FORCE_LAWS}, got {law!r}")
        if derivative not in ("velocity", "force"):
            raise ValueError(f"{self.name}: derivative must be 'velocity' or 'force', got {derivative!r}")
        d = check_vector(f"{self.name} direction", direction, 3)
        nrm = np.linalg.norm(d)
        if nrm < 1e-9:
            raise ValueError(f"{self.name}: direction must be non-zero, got {direction!r}")
        self.frame = frame
        self.d = d / nrm
        self._d6 = np.concatenate([self.d, np.zeros(3)])  # picks the linear part of a twist
        self.law = law
        self.kp_f = _nonneg(f"{self.name} kp", kp)
        self.ki_f = _nonneg(f"{self.name} ki", ki)
        self.damping = _nonneg(f"{self.name} damping", damping)
        self.integral_limit = _nonneg(f"{self.name} integral_limit", integral_limit)
        self.speed_limit = _nonneg(f"{self.name} speed_limit", speed_limit)
        self.k_speed = _nonneg(f"{self.name} k_speed", k_speed)
        self.search_distance = _nonneg(f"{self.name} search_distance", search_distance)
        self.contact_threshold = _nonneg(f"{self.name} contact_threshold", contact_threshold)
        if law in ("fe", "fd"):
            if k_e is None or not (math.isfinite(k_e) and k_e > 0):
                raise ValueError(f"{self.name}: law {law!r} needs the environment stiffness k_e > 0 [N/m], got {k_e!r}")
        self.k_e = None if k_e is None else float(k_e)
        self.kpf = _nonneg(f"{self.name} kpf", kpf)
        self.kvf = _nonneg(f"{self.name} kvf", kvf)
        self.derivative = derivative
        self.compensate_tangential = bool(compensate_tangential)
        self.contact = PointContact(frame, pinned=True, rigid=False, name=f"{self.name}:wrench")
        self.contacts = [self.contact]
        self.dim = 4
        self.set_force_reference(f_d)
        self.reset()

    # ---------------------------------------------------------------- settings
    def set_force_reference(self, f_d: float, fdot: float = 0.0, fddot: float = 0.0) -> None:
        """Desired force [N] along ``d`` and its first two time derivatives."""
        for label, val in (("f_d", f_d), ("fdot", fdot), ("fddot", fddot)):
            if not math.isfinite(float(val)):
                raise ValueError(f"{self.name}: {label} must be finite, got {val!r}")
        self.f_d, self.fdot_d, self.fddot_d = float(f_d), float(fdot), float(fddot)
        if self._core is not None:
            self._core.tick.set_force_reference(self._core_i, self.f_d, self.fdot_d, self.fddot_d)

    # the law's state: held by the compiled stack (osc.core) while one runs the ticks, read from it here
    def _state(self, name: str):
        core = self._core
        if core is not None:
            core.pull_force(self)
        return getattr(self, name)

    status = property(lambda self: self._state("_status"),
                      lambda self, v: setattr(self, "_status", v),
                      doc='"contact", "searching" (explicit law, no force felt yet) or "no_contact" (the search stopped)')
    integral = property(lambda self: self._state("_integral"), lambda self, v: setattr(self, "_integral", v),
                        doc="∫(f_d − f) dt of the explicit law [N·s] (anti-windup clamped)")
    command = property(lambda self: self._state("_command"), lambda self, v: setattr(self, "_command", v),
                       doc="force fed forward as λ at the last tick [N]")
    force = property(lambda self: self._state("_force"), lambda self, v: setattr(self, "_force", v),
                     doc="measured force along d at the last tick [N]")

    def reset(self) -> None:
        """Clear the integrator and the contact-search state."""
        self.integral = 0.0
        self.status = "contact"
        self._limited = False
        self._search_start: float | None = None
        self._hold: np.ndarray | None = None
        self._f_prev: float | None = None
        self._vel_prev: float | None = None
        self.command = 0.0
        self.force = 0.0
        if self._core is not None:
            self._core.push_force(self)

    def bind(self, robot, dt: float) -> None:
        self.frame_id = robot.frame_id(self.frame)
        self.dt = float(dt)
        self.A_qdd = np.zeros((4, robot.nv))
        B = np.zeros((4, 3))
        B[1:, :] = np.eye(3)
        self.lam_blocks = [(self.contact, B)]
        self.error = np.zeros(1)

    # ---------------------------------------------------------------- rows
    def compute(self, rd) -> None:
        fid = self.frame_id
        J6 = rd.frame_jacobian(fid)
        self.compute_from(rd, J6, J6 @ rd.v, rd.frame_placement(fid).translation, rd.frame_drift(fid))

    def compute_from(self, rd, J6, twist, x, drift6) -> None:
        """Rows from this tick's frame quantities (shared with a :class:`~tasks.HybridTask`)."""
        w = rd.wrench
        if w is None:
            raise ValueError(f"{self.name}: force control needs the measured wrench (pass the F/T sensors to step)")
        d = self.d
        d6 = self._d6
        vel = float(d6 @ twist)
        f_vec = w[:3]
        f = float(d @ f_vec)
        self.force = f
        e_f = self.f_d - f
        self.error = np.array((e_f,))
        if self.law == "explicit":
            a, ff = self._explicit(rd, x, vel, f, e_f)
        else:
            if self.derivative == "velocity":
                fdot = self.k_e * vel
            else:
                fdot = 0.0 if self._f_prev is None else (f - self._f_prev) / self.dt
            self._f_prev = f
            edot = self.fdot_d - fdot
            a = (self.fddot_d + self.kvf * edot + self.kpf * e_f) / self.k_e
            ff = f if self.law == "fe" else self.f_d
            self.command = ff
        self.A_qdd[0] = d6 @ J6
        b = np.empty(4)
        b[0] = a - float(d6 @ drift6)
        # λ (environment on robot): −ff along d, and the measured tangential force fed forward
        if self.compensate_tangential:
            b[1:] = (f - ff) * d - f_vec
        else:
            b[1:] = -ff * d
        self.b = b

    def _explicit(self, rd, x, vel, f, e_f):
        dt = self.dt
        if self.status == "no_contact":
            # hold where the search stopped; command no force
            err = float(self.d @ (self._hold - x))
            return 100.0 * err - 20.0 * vel, f
        touching = f >= self.contact_threshold
        if touching:
            self._search_start = None
        elif self._search_start is None:
            self._search_start = float(self.d @ x)
        travelled = 0.0 if self._search_start is None else float(self.d @ x) - self._search_start
        if not touching and travelled > self.search_distance:
            self.status = "no_contact"
            self._hold = x.copy()
            self.integral = 0.0
            return -20.0 * vel, f
        v_reg = 0.9 * self.speed_limit  # regulate 10 % below the limit, so the limit itself holds
        # speed expected two ticks ahead (one of sensing, one of actuation) at the current acceleration
        acc = 0.0 if self._vel_prev is None else (vel - self._vel_prev) / dt
        self._vel_prev = vel
        v_ahead = vel + 2.0 * dt * max(acc, 0.0)
        if self._limited:
            self._limited = v_ahead > 0.7 * self.speed_limit
        else:
            self._limited = v_ahead > v_reg
        self.status = "contact" if touching else "searching"
        if self._limited:  # runaway protection: regulate the speed, assume only the measured force
            self.command = f
            return self.k_speed * (v_reg - vel), f
        # no integration while searching (nothing to wind up against), nor on a stale reading
        # (F/T dropout: the controller rides through on the last valid wrench)
        if touching and not rd.wrench_stale:
            self.integral += e_f * dt
        lim = self.integral_limit
        if self.integral > lim:
            self.integral = lim
        elif self.integral < -lim:
            self.integral = -lim
        F_cmd = self.f_d + self.kp_f * e_f + self.ki_f * self.integral
        self.command = F_cmd
        return -self.damping * vel, F_cmd


class ContactForceTask(Task):
    """Track a reference for a (free) contact's wrench λ (environment on robot, world axes).

    ``weight · ‖S (λ − λ_ref)‖²`` with ``S = diag(scale)`` (default: identity): the regularisation /
    force reference of whole-body stacks. ``scale`` makes the components comparable: for a
    sole, ``[1, 1, 1, 1/l_y, 1/l_x, 1/l]`` prices a moment as the corner forces that would
    produce it, so the cost prefers a centred CoP (TSID's corner-force regularisation does the
    same implicitly).
    """

    def __init__(self, contact, reference=None, weight: float = 1e-3, name: str | None = None, scale=None) -> None:
        super().__init__(name or f"force_ref:{contact.name}", weight, False)
        self.contact = contact
        self.dim = contact.dim
        self.scale = np.ones(self.dim) if scale is None else check_gain(f"{self.name} scale", scale, self.dim,
                                                                         positive=True)
        self.set_reference(np.zeros(self.dim) if reference is None else reference)
        self.error = np.zeros(self.dim)
        self.constant_jacobian = True

    #: the compiled stack holds the newest reference (a fast update): ``reference`` and ``b`` are
    #: read back from it on first use, not copied at every tick
    _refs_in_core = False

    def _pull_refs(self) -> None:
        """Take the reference the compiled stack holds (see ``_refs_in_core``)."""
        self._refs_in_core = False
        self._reference, self._b = self._core.tick.force_ref(self._core_i)

    reference = CoreMirror("The wrench reference λ_ref (environment on robot, world axes).")
    b = CoreMirror("``S λ_ref``: the target of the rows ``S λ``.")

    def set_reference(self, wrench) -> None:
        core = self._core
        # compiled stack: one call checks the value and updates its copy and this task's reference, b
        if core is not None and core.tick.force_reference(self._core_i, self, wrench):
            return
        self.reference = check_vector(f"{self.name} reference", wrench, self.dim)
        self.b = self.scale * self.reference
        if self._core is not None:
            self._core.push(self)

    def bind(self, robot, dt: float) -> None:
        self.lam_blocks = [(self.contact, np.diag(self.scale))]

    def compute(self, rd) -> None:
        pass
