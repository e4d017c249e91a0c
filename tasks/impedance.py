"""Impedance and stiffness control: the robot behaves as a chosen mass–spring–damper.

Cartesian (:class:`ImpedanceTask`), along the selected axes ``D = R[:, axes]`` of a task
frame (rotation ``R``, world), for the frame origin ``x`` and its reference ``x_r``
(``e = x − x_r``, the displacement)::

    M_d ë + K_D ė + K_P e = F_ext

``F_ext`` is the force the environment applies to the robot at the frame (the opposite of
the force the robot applies, which the wrist sensor reports).

* **with inertia shaping** (``inertia=M_d`` given; needs the wrist F/T sensor): desired
  acceleration ``ẍ* = ẍ_r + M_d⁻¹ (F_ext − K_D ė − K_P e)``, and the measured ``F_ext`` is
  put into the dynamics as a pinned contact wrench (``λ = F_ext``), so inverse dynamics
  cancels it: the impedance law ``u = B(q) y + C q̇ + G − Jᵀ f_e`` with
  ``y = J⁻¹ (ẍ* − J̇ q̇)``.
* **without inertia shaping** (``inertia=None``; no force sensing): ``ẍ* = ẍ_r − Λ⁻¹ (K_D ė +
  K_P e)`` with ``Λ⁻¹ = Dᵀ J M⁻¹ Jᵀ D``, which gives ``Λ(q) ë + K_D ė + K_P e = F_ext`` with the
  robot's own task-space inertia ``Λ``.

**Stiffness control** (PD plus gravity compensation, ``τ = Jᵀ(K_P (x_d − x) − K_v ẋ) + G``)
is an impedance without force sensing: :class:`StiffnessTask` is ``ImpedanceTask`` with
``inertia=None``. For a 1-DoF and a Cartesian robot it is exactly that law (``J`` constant, no
Coriolis terms); its static equilibrium against an environment of stiffness ``k_e`` is
``x̄ = (k_p x_d + k_e x_e)/(k_p + k_e)``, ``f̄ = k_p k_e (x_d − x_e)/(k_p + k_e)``.

Damping: ``damping`` [N·s/m] per axis, or ``damping_ratio`` ζ (``damping=None``): with inertia
shaping ``K_D = 2ζ √(K_P M_d)`` per axis; without, ``K_D = ζ (Λ^{½} K_P^{½} + K_P^{½} Λ^{½})``,
recomputed every tick (exactly ζ on every mode when ``K_P`` is isotropic).

Joint space (:class:`JointImpedanceTask`): ``τ = M q̈_r + K_D (q̇_r − q̇) + K_P (q_r − q) + C q̇ + g``
written as the rows ``M q̈ = M q̈_r + K_D ė + K_P e`` (``e = q_r − q``), giving
``M ë + K_D ė + K_P e = Jᵀ F`` for a force ``F`` the robot applies to the environment.
The rows are computed by the compiled core (``src/qposc_core/tasks/impedance.cpp``).
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import numpy as np
import pinocchio as pin

from osc import _core

from .base import (
    Compiled,
    Task,
    check_gain,
    check_gains,
    check_joint_reference,
    check_name,
    check_rotation,
    check_scalar,
    check_vector,
    construction_only,
    given,
    optional_vector,
    pending_gain,
    pending_vector,
)
from .contact import PointContact

if TYPE_CHECKING:  # pragma: no cover
    from collections.abc import Sequence

    from numpy.typing import ArrayLike

__all__ = ["ImpedanceTask", "StiffnessTask", "JointImpedanceTask"]


def _axes_matrix(name: str, rotation, axes) -> np.ndarray:
    R = np.eye(3) if rotation is None else check_rotation(f"{name} task frame rotation", rotation)
    expected = "distinct indices among 0, 1, 2 (x, y, z of the task frame)"
    if isinstance(axes, (str, bytes, dict)) or not np.iterable(axes):
        raise TypeError(f"{name}: axes must be a sequence of {expected}, got {given(axes)}")
    axes = list(axes)
    if any(isinstance(a, (bool, np.bool_)) or not isinstance(a, (int, np.integer)) for a in axes):
        raise TypeError(f"{name}: axes must be {expected} (ints), got {axes!r}")
    if not axes or any(a not in (0, 1, 2) for a in axes) or len(set(axes)) != len(axes):
        raise ValueError(f"{name}: axes must be {expected}, got {axes!r}")
    return R[:, [int(a) for a in axes]].copy()


class ImpedanceTask(Compiled, Task):
    """Cartesian impedance of ``frame`` along ``axes`` of a task frame; see the module docstring.

    Args:
        frame: controlled frame (its origin; resolved at bind). The reference ``x_r`` defaults to its position
            at the robot's ``q_home``.
        stiffness: ``K_P`` [N/m], finite and ≥ 0: a scalar or one per axis.
        damping: ``K_D`` [N·s/m], finite and ≥ 0: a scalar or one per axis; default ``None``: from
            ``damping_ratio``.
        damping_ratio: ζ [-], ≥ 0, used when ``damping`` is ``None`` (default 1); not both.
        inertia: ``M_d`` [kg], > 0: a scalar or one per axis, for inertia shaping (needs the wrist F/T sensor:
            the task then owns a pinned contact ``"<name>:wrench"``); default ``None``: no inertia shaping.
        rotation: the task frame's rotation ``R`` (world; a 3×3 matrix or a unit ``pinocchio.Quaternion``);
            default: the world axes.
        axes: the task-frame axes the task acts on, distinct indices among 0, 1, 2 (default all three).
        weight: cost weight, finite and > 0 (ignored when hard).
        hard: an equality constraint instead of a cost.
        priority: 0 = hard constraint, 1, 2, … = strict levels solved lexicographically (default 1).
        name: the task's name, used in status and errors; default ``"ImpedanceTask:<frame>"`` (the class name
            and the frame).

    Raises:
        TypeError: when ``frame`` or ``name`` is not a str, ``axes`` is not a sequence of ints, a gain or the
            weight is not made of real numbers, or ``hard`` is not a bool.
        ValueError: when ``frame`` or ``name`` is empty, both ``damping`` and ``damping_ratio`` are given,
            ``axes`` is empty or not distinct indices among 0, 1, 2, ``rotation`` is not a rotation,
            ``stiffness``, ``damping`` or ``damping_ratio`` is negative, not finite or of the wrong size,
            ``inertia`` is not finite and > 0, the weight is not finite and > 0, or the priority is not an
            int ≥ 0 (or contradicts ``hard``).
        KeyError: at bind, when ``frame`` is not a frame of the robot.
    """

    def __init__(self, frame: str, stiffness: float | ArrayLike, *, damping: float | ArrayLike | None = None,
                 damping_ratio: float | None = None, inertia: float | ArrayLike | None = None,
                 rotation: ArrayLike | pin.Quaternion | None = None, axes: Sequence[int] = (0, 1, 2),
                 weight: float = 1.0, hard: bool = False, priority: int = 1,
                 name: str | None = None) -> None:
        check_name(f"{type(self).__name__}: frame", frame)
        name = f"{type(self).__name__}:{frame}" if name is None else check_name(f"{type(self).__name__}: name", name)
        if damping is not None and damping_ratio is not None:
            raise ValueError(f"{name}: give damping or damping_ratio, not both")
        D = _axes_matrix(name, rotation, axes)
        self._frame = frame
        shaping = inertia is not None
        self._contacts = [PointContact(frame, pinned=True, rigid=False, name=f"{name}:wrench")] if shaping else []
        super().__init__(name, weight, hard, priority=priority,
                         _impl=_core.ImpedanceTask(D, self._contacts[0]._impl if shaping else None))
        self.stiffness = stiffness
        self.damping = damping
        self.damping_ratio = 1.0 if damping_ratio is None else damping_ratio
        if shaping:
            self.inertia = inertia
        self._has_reference = False

    # ---------------------------------------------------------------- parameters (next tick)
    frame = construction_only("frame", "The controlled frame's name.")
    contacts = property(lambda self: list(self._contacts), doc="The pinned contact of inertia shaping, if any.")
    D = property(lambda self: self._impl.D, doc="The task axes (3 × k, world).")
    k = property(lambda self: self._impl.k, doc="Number of axes.")
    shaping = property(lambda self: self._impl.shaping, doc="Inertia shaping (with the measured wrench).")

    @property
    def stiffness(self) -> np.ndarray:
        """``K_P`` [N/m] per axis."""
        return self._impl.stiffness

    @stiffness.setter
    def stiffness(self, value) -> None:
        self._impl.stiffness = check_gain(f"{self.name} stiffness", value, self.k)

    @property
    def damping(self) -> np.ndarray | None:
        """``K_D`` [N·s/m] per axis, or ``None``: from ``damping_ratio``."""
        d = self._impl.damping
        return d if d.size else None

    @damping.setter
    def damping(self, value) -> None:
        self._impl.damping = np.zeros(0) if value is None else check_gain(f"{self.name} damping", value, self.k)

    @property
    def damping_ratio(self) -> float:
        """ζ of the damping when ``damping`` is ``None``."""
        return self._impl.damping_ratio

    @damping_ratio.setter
    def damping_ratio(self, value: float) -> None:
        self._impl.damping_ratio = check_scalar(f"{self.name}: damping_ratio", value)

    @property
    def inertia(self) -> np.ndarray | None:
        """``M_d`` [kg] per axis (inertia shaping), or ``None``."""
        return self._impl.inertia if self.shaping else None

    @inertia.setter
    def inertia(self, value) -> None:
        if not self.shaping:
            raise ValueError(f"{self.name}: built without inertia shaping (inertia=None)")
        self._impl.inertia = check_gain(f"{self.name} inertia", value, self.k, positive=True)

    # ---------------------------------------------------------------- reference
    def set_reference(self, position, velocity=None, acceleration=None) -> None:
        """Equilibrium ``x_r`` (world, [m]) with optional ``ẋ_r``, ``ẍ_r``."""
        p = check_vector(f"{self.name} position", position, 3)
        v = optional_vector(f"{self.name} velocity", velocity, 3)
        a = optional_vector(f"{self.name} acceleration", acceleration, 3)
        impl = self._impl  # all checked first: a refused value changes nothing
        impl.p_ref, impl.v_ref, impl.a_ref = p, v, a
        self._has_reference = True

    @property
    def reference(self) -> np.ndarray | None:
        return self._impl.p_ref if self._has_reference else None

    @property
    def frame_id(self) -> int:
        return self._impl.fid

    def bind(self, robot, dt: float) -> None:
        self._impl.fid = robot.frame_id(self.frame)
        self._bind_sizes(robot)
        if not self._has_reference:
            data = robot.model.createData()
            pin.framesForwardKinematics(robot.model, data, robot.q_home)
            self.set_reference(data.oMf[self.frame_id].translation.copy())


class StiffnessTask(ImpedanceTask):
    """Stiffness control: an :class:`ImpedanceTask` without force sensing.

    ``StiffnessTask(frame, k_p, damping=k_v)`` gives ``τ = Jᵀ(k_p (x_d − x) − k_v ẋ) + G`` on the
    1-DoF and Cartesian robots; the equilibrium against a spring environment is
    ``x̄ = (k_p x_d + k_e x_e)/(k_p + k_e)``.

    Args:
        frame: controlled frame (its origin; resolved at bind).
        stiffness: ``K_P`` [N/m], finite and ≥ 0: a scalar or one per axis.
        **kw: the keyword arguments of :class:`ImpedanceTask` except ``inertia`` (below).

    Other Parameters:
        damping (float | ArrayLike | None): ``K_D`` [N·s/m] (the ``k_v`` of the law), finite and ≥ 0: a scalar
            or one per axis; default ``None``: from ``damping_ratio``.
        damping_ratio (float | None): ζ [-], ≥ 0, used when ``damping`` is ``None`` (default 1); not both.
        rotation (ArrayLike | pinocchio.Quaternion | None): the task frame's rotation (world); default: the
            world axes.
        axes (Sequence[int]): the task-frame axes the task acts on, distinct indices among 0, 1, 2 (default all).
        weight (float): cost weight, finite and > 0 (ignored when hard); default 1.
        hard (bool): an equality constraint instead of a cost; default ``False``.
        priority (int): 0 = hard constraint, 1, 2, … = strict levels solved lexicographically (default 1).
        name (str | None): the task's name, used in status and errors; default ``"StiffnessTask:<frame>"``.

    Raises:
        ValueError: when ``inertia`` is given, or as :class:`ImpedanceTask`.
        TypeError: as :class:`ImpedanceTask`.
        KeyError: at bind, when ``frame`` is not a frame of the robot.
    """

    def __init__(self, frame: str, stiffness: float | ArrayLike, **kw: Any) -> None:
        if kw.get("inertia") is not None:
            raise ValueError("StiffnessTask has no inertia shaping (use ImpedanceTask with inertia=…)")
        super().__init__(frame, stiffness, **kw)


class JointImpedanceTask(Compiled, Task):
    """Joint-space impedance with feedforward dynamics: ``M ë + K_D ė + K_P e = Jᵀ F``.

    ``damping`` defaults to ``2 √K_P`` (critical for unit inertia); give it for the joint
    inertias you have (``2 ζ √(K_P M_ii)``). For fixed-base robots only.

    Args:
        stiffness: ``K_P`` [N·m/rad] (a prismatic joint: [N/m]), finite and ≥ 0: a scalar or one per joint.
        damping: ``K_D`` [N·m·s/rad] (prismatic: [N·s/m]), finite and ≥ 0: a scalar or one per joint; default
            ``2 √K_P``.
        weight: cost weight, finite and > 0 (ignored when hard).
        hard: an equality constraint instead of a cost.
        priority: 0 = hard constraint, 1, 2, … = strict levels solved lexicographically (default 1).
        reference: the reference joint positions ``q_r`` [rad or m] inside the joint limits, a whole ``q`` or
            the joints'; default: the robot's ``q_home``.
        name: the task's name, used in status and errors.

    Raises:
        TypeError: when ``name`` is not a str, a gain, the weight or the reference is not made of real
            numbers, or ``hard`` is not a bool.
        ValueError: when ``name`` is empty, a gain is negative, not finite or not a scalar or vector, the weight
            is not finite and > 0, the priority is not an int ≥ 0 (or contradicts ``hard``), or the reference
            is not a finite vector; at bind, when a gain or the reference has the wrong size or the reference
            is outside the joint limits.
        NotImplementedError: at bind, for a robot with a floating base.
    """

    def __init__(self, *, stiffness: float | ArrayLike = 50.0, damping: float | ArrayLike | None = None,
                 weight: float = 1.0, hard: bool = False, priority: int = 1, reference: ArrayLike | None = None,
                 name: str = "joint_impedance") -> None:
        super().__init__(name, weight, hard, priority=priority, _impl=_core.JointImpedanceTask())
        self._robot = None
        self._gains_in = self._ref_in = None
        # checked now as far as they can be without the robot, and copied (sizes, joint limits: at bind)
        self.set_gains(stiffness, damping)
        if reference is not None:
            self.set_reference(reference)

    stiffness = property(lambda self: self._impl.stiffness, doc="``K_P`` [N·m/rad] per joint.")
    damping = property(lambda self: self._impl.damping, doc="``K_D`` [N·m·s/rad] per joint.")
    q_ref = property(lambda self: self._impl.q_ref, doc="Reference joint positions.")
    v_ref = property(lambda self: self._impl.v_ref, doc="Reference joint velocities.")
    a_ref = property(lambda self: self._impl.a_ref, doc="Reference joint accelerations.")

    def set_gains(self, stiffness, damping=None) -> None:
        """``K_P`` and ``K_D`` (scalar or per joint; ``K_D`` defaults to ``2 √K_P``)."""
        if self._robot is None:  # not bound yet: check what can be checked, remember a copy
            self._gains_in = (pending_gain(f"{self.name} stiffness", stiffness),
                              pending_gain(f"{self.name} damping", damping))
            return
        n = self._robot.nv
        kp, kd = check_gains(self.name, stiffness, damping, n, "stiffness", "damping")
        self._impl.stiffness, self._impl.damping = kp, kd

    def bind(self, robot, dt: float) -> None:
        if robot.floating_base:
            raise NotImplementedError(
                f"{self.name}: JointImpedanceTask is for fixed-base robots (robot {robot.name!r} has a floating "
                "base); use PostureTask for the joints and CoM / frame tasks for the base")
        self._robot = robot
        self._bind_sizes(robot)
        if self._gains_in is not None:
            self.set_gains(*self._gains_in)
            self._gains_in = None
        if self._ref_in is not None or not self._impl.q_ref.size:
            ref = (robot.q_home, None, None) if self._ref_in is None else self._ref_in
            self._ref_in = None
            self.set_reference(*ref)

    def set_reference(self, q, v=None, a=None) -> None:
        """Reference joint positions (inside the joint limits), velocities and accelerations."""
        if self._robot is None:  # not bound yet: check what can be checked, remember a copy
            self._ref_in = (pending_vector(f"{self.name} q", q), pending_vector(f"{self.name} v", v),
                            pending_vector(f"{self.name} a", a))
            return
        n = self._robot.nv
        q = check_joint_reference(f"{self.name} q", self._robot, q)
        v = optional_vector(f"{self.name} v", v, n)
        a = optional_vector(f"{self.name} a", a, n)
        impl = self._impl  # all checked first: a refused value changes nothing
        impl.q_ref, impl.v_ref, impl.a_ref = q, v, a
