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
  cancels it: this is seed 000's impedance law ``u = B y + C q̇ + G − Jᵀ f_e``.
* **without inertia shaping** (``inertia=None``; no force sensing): ``ẍ* = ẍ_r − Λ⁻¹ (K_D ė +
  K_P e)`` with ``Λ⁻¹ = D ᵀJ M⁻¹ Jᵀ D``, which gives ``Λ(q) ë + K_D ė + K_P e = F_ext`` with the
  robot's own task-space inertia ``Λ``.

**Stiffness control** (seed 001: PD + gravity compensation, ``τ = Jᵀ(K_P (x_d − x) − K_v ẋ) + G``)
is an impedance without force sensing: :class:`StiffnessTask` is ``ImpedanceTask`` with
``inertia=None``. For the seed's 1-DOF and Cartesian robots it is exactly the seed's law
(``J`` constant, no Coriolis terms); its static equilibrium against an environment of
stiffness ``k_e`` is ``x̄ = (k_p x_d + k_e x_e)/(k_p + k_e)``, ``f̄ = k_p k_e (x_d − x_e)/(k_p + k_e)``.

Damping: ``damping`` [N·s/m] per axis, or ``damping_ratio`` ζ: with inertia shaping
``K_D = 2ζ √(K_P M_d)`` per axis; without, ``K_D = ζ (Λ^{½} K_P^{½} + K_P^{½} Λ^{½})``
recomputed every tick (exactly ζ on every mode when ``K_P`` is isotropic).

Joint space (:class:`JointImpedanceTask`, seed 002): ``τ = M q̈_r + K_D (q̇_r − q̇) + K_P (q_r −
q) + C q̇ + g`` written as the rows ``M q̈ = M q̈_r + K_D ė + K_P e`` (``e = q_r − q``), giving
``M ë + K_D ė + K_P e = Jᵀ F`` for a force ``F`` the robot applies to the environment.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from .base import Task, check_gain, check_joint_reference, check_rotation, check_vector
from .contact import PointContact

__all__ = ["ImpedanceTask", "StiffnessTask", "JointImpedanceTask"]


def _axes_matrix(rotation, axes) -> np.ndarray:
    R = np.eye(3) if rotation is None else check_rotation("task frame rotation", rotation)
    axes = list(axes)
    if not axes or any(a not in (0, 1, 2) for a in axes) or len(set(axes)) != len(axes):
        raise ValueError(f"axes must be distinct indices among 0, 1, 2 (x, y, z of the task frame), got {axes!r}")
    return R[:, axes].copy()


class ImpedanceTask(Task):
    """Cartesian impedance of ``frame`` along ``axes`` of a task frame; see the module docstring.

    Args:
        frame: controlled frame (its origin).
        stiffness: ``K_P`` [N/m], scalar or one per axis.
        damping: ``K_D`` [N·s/m], scalar or per axis (or use ``damping_ratio``).
        damping_ratio: ζ, used when ``damping`` is ``None`` (default 1).
        inertia: ``M_d`` [kg], scalar or per axis, for inertia shaping (needs force sensing).
        rotation: task frame rotation (world); ``axes``: its axes the task acts on.
    """

    def __init__(self, frame: str, stiffness, *, damping=None, damping_ratio: float | None = None,
                 inertia=None, rotation=None, axes=(0, 1, 2), weight: float = 1.0, hard: bool = False,
                 name: str | None = None) -> None:
        super().__init__(name or f"{type(self).__name__}:{frame}", weight, hard)
        self.frame = frame
        self.D = _axes_matrix(rotation, axes)
        k = self.D.shape[1]
        self.k = k
        self.stiffness = check_gain(f"{self.name} stiffness", stiffness, k)
        self.damping = None if damping is None else check_gain(f"{self.name} damping", damping, k)
        zeta = 1.0 if damping_ratio is None else float(damping_ratio)
        if damping is not None and damping_ratio is not None:
            raise ValueError(f"{self.name}: give damping or damping_ratio, not both")
        if not (np.isfinite(zeta) and zeta >= 0):
            raise ValueError(f"{self.name}: damping_ratio must be finite and >= 0, got {zeta!r}")
        self.damping_ratio = zeta
        self.inertia = None if inertia is None else check_gain(f"{self.name} inertia", inertia, k, positive=True)
        self.shaping = self.inertia is not None
        self.uses_wrench = self.shaping
        self.contacts = [PointContact(frame, pinned=True, rigid=False, name=f"{self.name}:wrench")] if self.shaping else []
        self.dim = k + (3 if self.shaping else 0)
        self.error = np.zeros(k)
        self._x_ref: np.ndarray | None = None
        self._v_ref = np.zeros(3)
        self._a_ref = np.zeros(3)
        if self.shaping and self.damping is None:
            self.damping = 2.0 * zeta * np.sqrt(self.stiffness * self.inertia)

    def set_reference(self, position, velocity=None, acceleration=None) -> None:
        """Equilibrium ``x_r`` (world, [m]) with optional ``ẋ_r``, ``ẍ_r``."""
        self._x_ref = check_vector(f"{self.name} position", position, 3)
        self._v_ref = np.zeros(3) if velocity is None else check_vector(f"{self.name} velocity", velocity, 3)
        self._a_ref = np.zeros(3) if acceleration is None else check_vector(f"{self.name} acceleration", acceleration, 3)
        if self._core is not None:
            self._core.push(self)

    @property
    def reference(self) -> np.ndarray | None:
        return None if self._x_ref is None else self._x_ref.copy()

    def bind(self, robot, dt: float) -> None:
        self.robot = robot
        self.frame_id = robot.frame_id(self.frame)
        if self._x_ref is None:
            data = robot.model.createData()
            pin.framesForwardKinematics(robot.model, data, robot.q_home)
            self._x_ref = data.oMf[self.frame_id].translation.copy()
        nv = robot.nv
        self.A_qdd = np.zeros((self.dim, nv))
        if self.shaping:
            B = np.zeros((self.dim, 3))
            B[self.k:, :] = np.eye(3)
            self.lam_blocks = [(self.contacts[0], B)]

    def compute(self, rd) -> None:
        fid = self.frame_id
        D = self.D
        k = self.k
        J = rd.frame_jacobian(fid)[:3]
        JD = D.T @ J
        x = rd.frame_placement(fid).translation
        xdot = J @ rd.v
        e = D.T @ (x - self._x_ref)
        edot = D.T @ (xdot - self._v_ref)
        self.error = -e  # reference − measured, like every task
        a_ref = D.T @ self._a_ref
        if self.shaping:
            if rd.wrench is None:
                raise ValueError(f"{self.name}: inertia shaping needs the measured wrench (pass the F/T sensors to step)")
            F_ext = -rd.wrench[:3]  # environment on robot
            a = a_ref + (D.T @ F_ext - self.damping * edot - self.stiffness * e) / self.inertia
        else:
            Minv_JT = np.linalg.solve(rd.M, JD.T)
            Linv = JD @ Minv_JT  # Λ⁻¹ along the axes
            if self.damping is None:
                w, V = np.linalg.eigh(Linv)
                s = np.where(w > 1e-12 * max(w.max(), 1e-300), 1.0 / np.sqrt(np.maximum(w, 1e-300)), 0.0)
                L_half = (V * s) @ V.T
                Kp_half = np.sqrt(self.stiffness)
                KD = self.damping_ratio * (L_half * Kp_half + Kp_half[:, None] * L_half)
                damp = KD @ edot
            else:
                damp = self.damping * edot
            a = a_ref - Linv @ (damp + self.stiffness * e)
        drift = D.T @ rd.frame_drift(fid)[:3]
        self.A_qdd[:k] = JD
        b = np.empty(self.dim)
        b[:k] = a - drift
        if self.shaping:
            b[k:] = -rd.wrench[:3]
        self.b = b


class StiffnessTask(ImpedanceTask):
    """Stiffness control (seed 001): an :class:`ImpedanceTask` without force sensing.

    ``StiffnessTask(frame, k_p, damping=k_v)`` gives ``τ = Jᵀ(k_p (x_d − x) − k_v ẋ) + G`` on the
    seed's robots; the equilibrium against a spring environment is the seed's ``x̄``, ``f̄``.
    """

    def __init__(self, frame: str, stiffness, **kw) -> None:
        if kw.get("inertia") is not None:
            raise ValueError("StiffnessTask has no inertia shaping (use ImpedanceTask with inertia=…)")
        super().__init__(frame, stiffness, **kw)


class JointImpedanceTask(Task):
    """Joint-space impedance with feedforward dynamics (seed 002): ``M ë + K_D ė + K_P e = Jᵀ F``.

    ``damping`` defaults to ``2 √K_P`` (critical for unit inertia); give it for the joint
    inertias you have (``2 ζ √(K_P M_ii)``).
    """

    def __init__(self, *, stiffness=50.0, damping=None, weight: float = 1.0, hard: bool = False,
                 reference=None, name: str = "joint_impedance") -> None:
        super().__init__(name, weight, hard)
        self._k_in, self._d_in, self._ref_in = stiffness, damping, reference
        self.dim = 0

    def bind(self, robot, dt: float) -> None:
        if robot.floating_base:
            raise NotImplementedError(
                f"{self.name}: JointImpedanceTask is for fixed-base robots (robot {robot.name!r} has a floating "
                "base); use PostureTask for the joints and CoM / frame tasks for the base")
        self.robot = robot
        self.dim = robot.nv
        self.kp = check_gain(f"{self.name} stiffness", self._k_in, self.dim)
        self.kd = 2.0 * np.sqrt(self.kp) if self._d_in is None else check_gain(f"{self.name} damping", self._d_in, self.dim)
        self.q_ref = robot.q_home.copy() if self._ref_in is None else check_joint_reference(f"{self.name} q", robot, self._ref_in)
        self.v_ref = np.zeros(robot.nv)
        self.a_ref = np.zeros(robot.nv)
        self.error = np.zeros(self.dim)

    def set_reference(self, q, v=None, a=None) -> None:
        self.q_ref = check_joint_reference(f"{self.name} q", self.robot, q)
        self.v_ref = np.zeros(self.dim) if v is None else check_vector(f"{self.name} v", v, self.dim)
        self.a_ref = np.zeros(self.dim) if a is None else check_vector(f"{self.name} a", a, self.dim)
        if self._core is not None:
            self._core.push(self)

    def compute(self, rd) -> None:
        e = self.q_ref - rd.q
        self.error = e
        self.A_qdd = rd.M
        self.b = rd.M @ self.a_ref + self.kd * (self.v_ref - rd.v) + self.kp * e
