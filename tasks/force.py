"""Force control along a direction: the explicit force law on the measured wrench and the
environment-model laws, plus a plain reference for a contact's wrench.

Signs: ``d`` (unit, world) is the direction the robot pushes along; ``f = d · f_robot`` is the
measured force the robot applies to the environment along ``d`` (from the wrist F/T sensor,
``rd.wrench``), positive when pushing. The task owns a *pinned* contact wrench ``λ`` at the frame
(environment on robot, world axes): it states which force the inverse dynamics should assume the
environment exerts, and one motion row states the acceleration along ``d``.

Laws (``law=``):

``"explicit"`` (explicit force control on the measured wrench)
    ``F_cmd = max(0, f_r + K_P (f_r − f) + K_I ∫(f_r − f) dt)``; ``λ·d = −F_cmd`` and
    ``d·ẍ = −k_damp d·ẋ``, so ``τ = Jᵀ F_cmd d + h − (motion damping)``: the classical
    ``τ = g + Jᵀ(F_d + K_P e + K_I ∫e)`` with the rest of the dynamics compensated. The reference
    ``f_r`` is ``f_d``, except at a contact transition: from the first tick a force is felt it ramps
    linearly from that force to ``f_d`` in ``ramp_time`` (a step would overshoot the impact). The
    integral is clamped to ``±integral_limit`` (anti-windup), reset whenever no force is felt, and
    runs only while the force is felt (≥ ``contact_threshold``), the reading is fresh
    (``rd.wrench_stale == 0``) and the ramp is over — and, until the force first reaches ``f_d``
    (for at most ``ramp_time`` after the ramp), only within ``integral_band · |f_d|`` of the
    reference (conditional integration: the rise of the force would wind it up).
    Contact — "a force is felt" — is the force low-passed over 3 ms reaching ``contact_threshold``; it
    ends after 10 ticks below half of it (a noisy reading around the threshold would switch the law
    every tick). While searching (no force felt) the command rises from 0 over ``ramp_time``
    (stepped, it would accelerate the tool at once); at the first contact it drops to the ramp.
    *Runaway protection* (with nothing to push against the robot would accelerate): while no force
    is felt, when the speed along ``d`` expected two ticks ahead (measured speed plus twice its last
    change) exceeds 90 % of ``speed_limit``, the row becomes a velocity regulator
    ``d·ẍ = k_speed (0.9 v_max − d·ẋ)`` with ``λ·d = −f`` (only the force really measured), until
    the speed drops below 70 % of the limit or a force is felt (``status == "limited"``; latched in
    contact it would drive the tool into the surface at constant speed); if the tool travels ``search_distance`` along
    ``d`` without feeling ``contact_threshold`` of force, the task stops (holds its position,
    commands no force) and reports ``status == "no_contact"`` until :meth:`ForceTask.reset`.
``"fe"`` / ``"fd"`` (force control through the environment model ``f = k_e x``)
    ``d·ẍ = (1/k_e)(f̈_d + k_vf ė_f + k_pf e_f)`` with ``e_f = f_d − f`` and feedforward
    ``λ·d = −f`` (``"fe"``) or ``λ·d = −f_d`` (``"fd"``). For a mass ``m`` this is
    ``f = (m/k_e)(f̈_d + k_vf ė_f + k_pf e_f) + f_e`` (or ``+ f_d``), whose error dynamics is
    ``ë_f + k_vf ė_f + k_pf e_f = 0``. Under an unknown constant disturbance force the
    steady-state errors are ``e_f = k_e f_dist/(k_pf m)`` (fe) and ``e_f = f_dist/(k_pf m/k_e + 1)``
    (fd); for ``fd`` the error dynamics has stiffness ``k_pf + k_e/m``. ``ė_f`` uses
    ``ḟ = k_e d·ẋ`` (``derivative="velocity"``, avoiding the derivative of a noisy force) or the
    difference of the measured force (``derivative="force"``).

The tangential part of λ is pinned to the measured tangential force (``compensate_tangential``,
default on), low-passed (``tangential_filter``, 20 ms), so friction the sensor feels is fed forward
instead of fought by the motion rows.
The rows and the law's state are in the compiled core (``src/qposc_core/tasks/force.cpp``).
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numpy as np

from osc import _core

from .base import (
    Compiled,
    Param,
    Task,
    check_bool,
    check_gain,
    check_real,
    check_vector,
    construction_only,
    nonnegative,
)
from .contact import PointContact

if TYPE_CHECKING:  # pragma: no cover
    from numpy.typing import ArrayLike

__all__ = ["ForceTask", "ContactForceTask", "FORCE_LAWS"]

FORCE_LAWS = ("explicit", "fe", "fd")
_DERIVATIVES = ("velocity", "force")
_STATUS = ("contact", "searching", "no_contact", "limited")


def _positive_k_e(task, value) -> float:
    if value is None or not (math.isfinite(float(value)) and float(value) > 0):
        raise ValueError(f"{task.name}: the environment stiffness k_e must be finite and > 0 [N/m], got {value!r}")
    return float(value)


class ForceTask(Compiled, Task):
    """Apply ``f_d`` [N] along the world direction ``direction`` at ``frame``; see the module docstring.

    Args:
        frame: the frame whose origin pushes (the tool frame; resolved at bind).
        direction: the push direction ``d`` (world axes; normalised), non-zero.
        f_d: desired force [N] along ``d`` (positive: pushing), finite.
        law: ``"explicit"`` (default), ``"fe"`` or ``"fd"`` (these two need ``k_e``).
        kp: the explicit law's proportional force gain ``K_P`` [-], ≥ 0.
        ki: the explicit law's integral force gain ``K_I`` [1/s], ≥ 0.
        damping: motion damping ``k_damp`` [1/s] along ``d`` of the explicit law, ≥ 0.
        integral_limit: anti-windup bound of ``∫(f_d − f) dt`` [N·s], ≥ 0.
        speed_limit: runaway protection: the speed bound ``v_max`` along ``d`` [m/s], ≥ 0.
        k_speed: runaway protection: the speed regulator's gain [1/s], ≥ 0.
        search_distance: travel [m] along ``d`` without contact before the task stops, ≥ 0.
        contact_threshold: force [N] that counts as contact, ≥ 0. Keep it above the F/T reading's noise
            (about 4 σ): a noisy reading that crosses it in the air is a false contact, and the force law
            then winds its integrator before the real touch.
        k_e: environment stiffness [N/m] of the ``fe`` / ``fd`` laws, finite and > 0; default ``None``: not
            given (only the explicit law is available).
        kpf: force-error stiffness ``k_pf`` [1/s²] of the ``fe`` / ``fd`` laws, ≥ 0.
        kvf: force-error damping ``k_vf`` [1/s] of the ``fe`` / ``fd`` laws, ≥ 0.
        derivative: ``"velocity"`` (ḟ = k_e d·ẋ) or ``"force"`` (differenced measured force).
        compensate_tangential: pin λ's tangential part to the measured tangential force, low-passed by
            ``tangential_filter``.
        tangential_filter: the time constant [s] of that low-pass, ≥ 0 (0: the raw reading, which makes
            a regularised Coulomb friction chatter at standstill: it cancels its own damping one tick late).
        tare_filter: explicit law: at the start of each search (no force felt, the push in the first half
            of its rise) the compensated reading should be zero; what it shows — the bias of a wrong payload
            mass or a sensor offset — is low-passed with this time constant [s] and taken off the readings
            until the next search (0, the default: no tare; 0.05 s in the Panda's pressing scenarios). It
            assumes the search starts free and the tool keeps its orientation (the bias of a payload error
            turns with it), and a robot at rest (a balancing humanoid's first transients would be tared).
        ramp_time: explicit law: at the first contact the reference ramps from the force then felt to
            ``f_d`` in this time [s] (0: a step, which overshoots).
        integral_band: explicit law: until the force first reaches ``f_d``, the integrator runs only
            within ``integral_band · |f_d|`` of the reference (1: always; the rise winds it up).
        weight: cost weight, finite and > 0 (ignored when hard).
        hard: an equality constraint instead of a cost.
        priority: 0 = hard constraint, 1, 2, … = strict levels solved lexicographically (default 1).
        name: the task's name, used in status and errors; default (and for an empty name)
            ``"ForceTask:<frame>"``. Its pinned contact is ``"<name>:wrench"``.

    Raises:
        TypeError: when ``frame`` or ``name`` is not a str, ``compensate_tangential`` or ``hard`` is not a
            bool, or a number or the direction is not made of real numbers.
        ValueError: when ``frame`` is empty, ``direction`` is not a finite non-zero 3-vector, ``law`` or
            ``derivative`` is not one of its values, ``law`` is ``"fe"`` / ``"fd"`` without ``k_e``, ``k_e`` is
            not finite and > 0, a gain, limit, distance, threshold or time constant is negative or not finite,
            ``f_d`` is not finite, the weight is not finite and > 0, or the priority is not an int ≥ 0 (or
            contradicts ``hard``).
        KeyError: at bind, when ``frame`` is not a frame of the robot.
    """

    def __init__(self, frame: str, direction: ArrayLike = (0.0, 0.0, -1.0), f_d: float = 10.0, *, law: str = "explicit",
                 kp: float = 0.5, ki: float = 20.0, damping: float = 50.0, integral_limit: float = 50.0,
                 speed_limit: float = 0.1, k_speed: float = 50.0, search_distance: float = 0.1,
                 contact_threshold: float = 0.5, k_e: float | None = None, kpf: float = 400.0,
                 kvf: float = 30.0, derivative: str = "velocity", compensate_tangential: bool = True,
                 tangential_filter: float = 0.02, ramp_time: float = 0.2, integral_band: float = 0.2,
                 tare_filter: float = 0.0, weight: float = 1.0, hard: bool = False, priority: int = 1,
                 name: str | None = None) -> None:
        name = name or f"ForceTask:{frame}"
        self._frame = frame
        self._contact = PointContact(frame, pinned=True, rigid=False, name=f"{name}:wrench")
        super().__init__(name, weight, hard, priority=priority, _impl=_core.ForceTask(self.contact._impl))
        d = check_vector(f"{self.name} direction", direction, 3)
        nrm = np.linalg.norm(d)
        if nrm < 1e-9:
            raise ValueError(f"{self.name}: direction must be non-zero, got {direction!r}")
        self._impl.direction = d / nrm
        if k_e is not None:
            self.k_e = k_e
        self.law = law
        self.derivative = derivative
        for key, value in (("kp", kp), ("ki", ki), ("damping", damping), ("integral_limit", integral_limit),
                           ("speed_limit", speed_limit), ("k_speed", k_speed), ("search_distance", search_distance),
                           ("contact_threshold", contact_threshold), ("kpf", kpf), ("kvf", kvf)):
            setattr(self, key, value)
        self.compensate_tangential = compensate_tangential
        self.tangential_filter = tangential_filter
        self.ramp_time = ramp_time
        self.tare_filter = tare_filter
        self.integral_band = integral_band
        self.set_force_reference(f_d)

    frame = construction_only("frame", "The frame whose origin pushes.")
    contact = construction_only("contact", "The pinned contact whose λ the force rows set.")
    contacts = property(lambda self: [self._contact], doc="The contacts the task owns (join the stack with it).")

    # ---------------------------------------------------------------- parameters
    kp = Param("Proportional force gain K_P of the explicit law [-].", nonnegative("kp"))
    ki = Param("Integral force gain K_I of the explicit law [1/s].", nonnegative("ki"))
    damping = Param("Motion damping along d of the explicit law [1/s].", nonnegative("damping"))
    integral_limit = Param("Anti-windup bound of ∫(f_d − f) dt [N·s].", nonnegative("integral_limit"))
    speed_limit = Param("Runaway protection: the speed bound along d [m/s].", nonnegative("speed_limit"))
    k_speed = Param("Runaway protection: the speed regulator's gain [1/s].", nonnegative("k_speed"))
    search_distance = Param("Travel without contact before the task stops [m].", nonnegative("search_distance"))
    contact_threshold = Param("Force that counts as contact [N].", nonnegative("contact_threshold"))
    k_e = Param("Environment stiffness of the fe / fd laws [N/m] (0: not given).", _positive_k_e)
    kpf = Param("Force-error stiffness k_pf of the fe / fd laws [1/s²].", nonnegative("kpf"))
    kvf = Param("Force-error damping k_vf of the fe / fd laws [1/s].", nonnegative("kvf"))
    compensate_tangential = Param("Pin λ's tangential part to the measured tangential force.",
                                  lambda task, value: check_bool(f"{task.name} compensate_tangential", value))
    tangential_filter = Param("Time constant [s] of the low-pass on the tangential force fed forward (0: raw).",
                              nonnegative("tangential_filter"))
    tare_filter = Param("Explicit law: time constant [s] of the tare of the reading at the start of a search "
                        "(0: no tare).", nonnegative("tare_filter"))
    bias = property(lambda self: self._impl.bias, doc="The tared force bias [N] (world axes).")
    ramp_time = Param("Explicit law: the reference ramps from the force felt at first contact to f_d in this "
                      "time [s] (0: a step).", nonnegative("ramp_time"))
    integral_band = Param("Explicit law: before the force first reaches f_d (at most ramp_time after the ramp), "
                          "the integrator runs only within this fraction of |f_d| of the reference (1: always).",
                          nonnegative("integral_band"))
    f_d = Param("Desired force along d [N] (set_force_reference).")
    fdot_d = Param("Its first time derivative [N/s].")
    fddot_d = Param("Its second time derivative [N/s²].")

    @property
    def direction(self) -> np.ndarray:
        """The push direction ``d`` (unit, world)."""
        return self._impl.direction

    d = direction

    @property
    def law(self) -> str:
        """``"explicit"``, ``"fe"`` or ``"fd"``."""
        return FORCE_LAWS[self._impl.law]

    @law.setter
    def law(self, value: str) -> None:
        if value not in FORCE_LAWS:
            raise ValueError(f"{self.name}: law must be one of {FORCE_LAWS}, got {value!r}")
        if value != "explicit" and not self._impl.k_e > 0:
            raise ValueError(f"{self.name}: law {value!r} needs the environment stiffness k_e > 0 [N/m], got "
                             f"{self._impl.k_e if self._impl.k_e else None!r}")
        self._impl.law = FORCE_LAWS.index(value)

    @property
    def derivative(self) -> str:
        """``"velocity"`` (ḟ = k_e d·ẋ) or ``"force"`` (the difference of the measured force)."""
        return "velocity" if self._impl.derivative_velocity else "force"

    @derivative.setter
    def derivative(self, value: str) -> None:
        if value not in _DERIVATIVES:
            raise ValueError(f"{self.name}: derivative must be 'velocity' or 'force', got {value!r}")
        self._impl.derivative_velocity = value == "velocity"

    def set_force_reference(self, f_d: float, fdot: float = 0.0, fddot: float = 0.0) -> None:
        """Desired force [N] along ``d`` and its first two time derivatives."""
        values = []
        for label, val in (("f_d", f_d), ("fdot", fdot), ("fddot", fddot)):
            values.append(check_real(f"{self.name}: {label}", val))
        impl = self._impl
        impl.f_d, impl.fdot_d, impl.fddot_d = values

    # ---------------------------------------------------------------- state
    @property
    def status(self) -> str:
        """``"contact"`` (a force felt: the force law acts), ``"searching"`` (explicit law, no force felt
        yet: moving along ``d``), ``"limited"`` (no force felt and the runaway protection regulates the
        speed) or ``"no_contact"`` (the search stopped: holding)."""
        return _STATUS[self._impl.state]

    integral = Param("∫(f_d − f) dt of the explicit law [N·s] (anti-windup clamped).",
                     lambda t, v: check_real(f"{t.name} integral", v))
    command = Param("Force fed forward as λ at the last tick [N].")
    limited = property(lambda self: bool(self._impl.limited), doc="Whether the runaway protection acts (no force felt).")
    f_ref = property(lambda self: float(self._impl.f_ref), doc="The ramped force reference at the last tick [N].")
    force = Param("Measured force along d at the last tick [N].")

    def reset(self) -> None:
        """Clear the integrator and the contact-search state."""
        self._impl.reset()

    def bind(self, robot, dt: float) -> None:
        self._impl.fid = robot.frame_id(self.frame)
        self._bind_sizes(robot)


class ContactForceTask(Compiled, Task):
    """Track a reference for a (free) contact's wrench λ (environment on robot, world axes).

    ``weight · ‖S (λ − λ_ref)‖²`` with ``S = diag(scale)`` (default: identity): the regularisation /
    force reference of whole-body stacks. ``scale`` makes the components comparable: for a
    sole, ``[1, 1, 1, 1/l_y, 1/l_x, 1/l]`` prices a moment as the corner forces that would
    produce it, so the cost prefers a centred CoP. ``error`` is ``λ_ref − λ`` of the last tick.

    Args:
        contact: the contact (:class:`~tasks.PointContact` or :class:`~tasks.SurfaceContact`, not pinned)
            whose λ the task pulls.
        reference: the wrench reference ``λ_ref`` (``contact.dim``: ``[force [N]; torque [N·m]]``,
            environment on robot, world axes); default zero.
        weight: cost weight, finite and > 0; small by default, a regulariser. The task is always a cost
            (no ``hard``), except at ``priority=0``.
        name: the task's name, used in status and errors; default (and for an empty name)
            ``"force_ref:<contact name>"``.
        scale: the row scales ``S`` > 0, a scalar or one per component of λ; default: ones.
        priority: 0 = hard constraint, 1, 2, … = strict levels solved lexicographically (default 1).

    Raises:
        TypeError: when ``name`` is not a str, or ``reference``, ``scale`` or the weight is not made of real
            numbers.
        ValueError: when ``scale`` is not finite and > 0 or has the wrong size,
            ``reference`` is not a finite vector of ``contact.dim``, the weight is not finite and > 0, or the
            priority is not an int ≥ 0.
    """

    def __init__(self, contact: PointContact, reference: ArrayLike | None = None, weight: float = 1e-3,
                 name: str | None = None, scale: float | ArrayLike | None = None, priority: int = 1) -> None:
        n = contact.dim
        name = name or f"force_ref:{contact.name}"
        scale = np.ones(n) if scale is None else check_gain(f"{name} scale", scale, n, positive=True)
        super().__init__(name, weight, False, priority=priority, _impl=_core.ContactForceTask(contact._impl, scale))
        self._contact = contact
        self.set_reference(np.zeros(n) if reference is None else reference)

    contact = construction_only("contact", "The contact whose λ the task pulls.")
    scale = Param("The row scales S (set at construction).")
    reference = Param("The wrench reference λ_ref (environment on robot, world axes).")

    def set_reference(self, wrench) -> None:
        impl = self._impl
        if impl.set_reference(wrench):  # a finite float64 (dim,) array: one call
            return
        impl.reference = check_vector(f"{self.name} reference", wrench, impl.dim)

    def bind(self, robot, dt: float) -> None:
        self._bind_sizes(robot)
