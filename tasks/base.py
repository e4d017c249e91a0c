"""The small interface every task and constraint implements.

Decision variables of the QP (see :mod:`osc.formulation`)::

    x = [ q̈ (nv) ,  τ (na) ,  λ (nλ) ]

A :class:`Task` writes ``dim`` rows ``A x ≈ b`` as three blocks (``A_qdd``, ``A_tau``,
``A_lam``; a block left ``None`` is zero) and is used either as a weighted cost
``weight · ‖A x − b‖²`` or, with ``hard=True``, as an equality constraint ``A x = b``.
A :class:`Constraint` writes ``lower ≤ A x ≤ upper`` the same way. Tasks know nothing about
the solver and the formulation knows nothing about any particular task.

Gains: proportional ``kp`` [1/s²] and derivative ``kd`` [1/s] act on the task error ``e``
(reference minus measured) as ``ẍ* = ẍ_ref + kp e + kd ė``; ``kd`` defaults to the critical
value ``2 √kp``. Both may be scalars or one value per row and may change at any time.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:  # pragma: no cover
    from osc.robot_data import RobotData
    from robots import Robot

__all__ = ["Task", "Constraint", "check_gain", "check_vector", "check_rotation", "check_joint_reference"]

#: a read-only zero 3-vector (default velocities and accelerations of references)
ZERO3 = np.zeros(3)
ZERO3.flags.writeable = False


class CoreMirror:
    """A task attribute whose newest value the compiled stack may hold (:mod:`osc.core`).

    A fast per-tick setter hands its values to the compiled stack and sets the task's
    ``_refs_in_core`` instead of copying them into the task; reading or assigning the attribute
    then first calls the task's ``_pull_refs()``, which takes them back and clears the flag.
    Stored as ``task._<name>``.
    """

    def __init__(self, doc: str = "") -> None:
        self.__doc__ = doc

    def __set_name__(self, owner, name: str) -> None:
        self.slot = "_" + name

    def __get__(self, obj, objtype=None):
        if obj is None:
            return self
        if obj._refs_in_core:
            obj._pull_refs()
        return obj.__dict__.get(self.slot)

    def __set__(self, obj, value) -> None:
        if obj._refs_in_core:
            obj._pull_refs()
        obj.__dict__[self.slot] = value


#: tolerance of the unit-norm test of a quaternion and of ``RᵀR = I`` for a rotation matrix
ROTATION_TOL = 1e-6


def check_vector(name: str, value, size: int, *, finite: bool = True) -> np.ndarray:
    """``value`` as a new float array of shape ``(size,)``, or a ``ValueError`` that names it.

    Called on every reference update, so the common case (a float64 array of the right
    shape) costs two cheap tests: the shape and ``isfinite(v·v)``.
    """
    if type(value) is np.ndarray and value.dtype == np.float64 and value.shape == (size,):
        arr = value.copy()
    else:
        arr = np.array(value, dtype=float)
        if arr.shape != (size,):
            raise ValueError(f"{name} must have shape ({size},), got {arr.shape}")
    if finite and not math.isfinite(arr @ arr) and not np.all(np.isfinite(arr)):
        raise ValueError(f"{name} must be finite, got {arr}")
    return arr


def check_gain(name: str, value, size: int, *, positive: bool = False) -> np.ndarray:
    """A gain given as a scalar or per-row vector, broadcast to ``(size,)``; finite and ≥ 0 (or > 0)."""
    arr = np.asarray(value, dtype=float)
    if arr.ndim == 0:
        arr = np.full(size, float(arr))
    if arr.shape != (size,):
        raise ValueError(f"{name} must be a scalar or have shape ({size},), got shape {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"{name} must be finite, got {arr}")
    if positive and np.any(arr <= 0):
        raise ValueError(f"{name} must be > 0, got {arr}")
    if np.any(arr < 0):
        raise ValueError(f"{name} must be >= 0, got {arr}")
    return arr


def check_rotation(name: str, value) -> np.ndarray:
    """A rotation given as a 3×3 matrix or a ``pinocchio.Quaternion``, as a new 3×3 matrix.

    Raises ``ValueError`` naming ``name`` for a non-finite value, a quaternion whose norm is
    not 1 (within ``ROTATION_TOL``; it is not normalised silently: a wrong norm usually
    means wrong data) or a matrix with ``RᵀR ≠ I`` or ``det R < 0``. A bare 4-vector is
    refused: its component order (pinocchio ``x, y, z, w`` or MuJoCo ``w, x, y, z``) would be
    a guess; wrap it in ``pinocchio.Quaternion(w, x, y, z)``.
    """
    import pinocchio as pin

    if isinstance(value, pin.Quaternion):
        c = np.array(value.coeffs(), dtype=float)  # x, y, z, w
        if not np.all(np.isfinite(c)):
            raise ValueError(f"{name}: quaternion is not finite: {c} (x, y, z, w)")
        norm = float(np.linalg.norm(c))
        if abs(norm - 1.0) > ROTATION_TOL:
            raise ValueError(f"{name}: quaternion is not unit: norm {norm:.9g} (x, y, z, w = {c}); "
                             f"expected 1 within {ROTATION_TOL:g}")
        return np.array(value.toRotationMatrix())
    R = np.array(value, dtype=float)
    if R.shape == (4,):
        raise ValueError(f"{name}: got a 4-vector; pass a pinocchio.Quaternion(w, x, y, z) or a 3×3 rotation matrix "
                         "(the component order of a bare 4-vector is ambiguous)")
    if R.shape != (3, 3):
        raise ValueError(f"{name}: a rotation must be a 3×3 matrix or a pinocchio.Quaternion, got shape {R.shape}")
    if not np.all(np.isfinite(R)):
        raise ValueError(f"{name}: rotation matrix is not finite: {R}")
    dev = float(np.abs(R.T @ R - np.eye(3)).max())
    if dev > ROTATION_TOL or np.linalg.det(R) < 0:
        raise ValueError(f"{name}: not a rotation matrix (max |RᵀR − I| = {dev:.3g}, det = {np.linalg.det(R):.6g}; "
                         f"expected RᵀR = I within {ROTATION_TOL:g} and det = +1): {R.tolist()}")
    return R


def check_joint_reference(name: str, robot, q) -> np.ndarray:
    """The joint positions ``(na,)`` of ``q`` inside ``robot``'s joint limits, or a ``ValueError``
    naming the joints.

    ``q`` is a whole configuration ``(nq,)`` (a floating base's 7 entries are dropped) or the
    joint positions alone.
    """
    n_joints = robot.nq - robot.nq_base
    arr = np.asarray(q, dtype=float)
    if arr.shape == (robot.nq,):
        q = check_vector(name, q, robot.nq)[robot.q_joints].copy()
    else:
        q = check_vector(name, q, n_joints)
    out = (q < robot.q_lower - 1e-9) | (q > robot.q_upper + 1e-9)
    if np.any(out):
        bad = [f"{robot.joint_names[i]}={q[i]:.4g} not in [{robot.q_lower[i]:.4g}, {robot.q_upper[i]:.4g}]"
               for i in np.flatnonzero(out)]
        raise ValueError(f"{name}: outside the joint limits: {'; '.join(bad)}")
    return q


class _Rows:
    """Storage shared by tasks and constraints: the three column blocks of the rows."""

    dim: int = 0
    name: str = ""

    #: ``dim × nv`` block on q̈ (or ``None``)
    A_qdd: np.ndarray | None = None
    #: ``dim × na`` block on τ (or ``None``)
    A_tau: np.ndarray | None = None
    #: ``dim × nλ`` block on λ (or ``None``)
    A_lam: np.ndarray | None = None
    #: True if the blocks set in ``bind`` never change (the formulation then precomputes them)
    constant_jacobian: bool = False
    #: True if ``A_tau`` is the identity and ``A_qdd``, ``A_lam`` are ``None`` (rows on τ alone)
    tau_identity: bool = False
    #: False for rows that are physics or hardware (torque limits, friction cones): the relaxed
    #: QP of a failed tick (:mod:`osc.safety`) keeps them hard; hard tasks and joint limits
    #: may be violated there, at an exact L1 penalty
    relaxable: bool = True
    #: the controller's compiled stack (:mod:`osc.core`) this item's parameter changes go to, if any
    _core = None

    def bind(self, robot: "Robot", dt: float) -> None:
        """Resolve names against ``robot`` and allocate arrays; called once by the controller."""
        raise NotImplementedError

    def compute(self, rd: "RobotData") -> None:
        """Fill the rows for the state held by ``rd`` (one pinocchio pass, shared by every task)."""
        raise NotImplementedError


class Task(_Rows):
    """Rows ``A x ≈ b``: a weighted cost, or an equality constraint when ``hard``.

    Subclasses set ``dim``, fill ``A_*`` and ``b`` in :meth:`compute`, and keep the current
    task-space error in ``error`` (reference − measured, the task's own units).
    """

    def __init__(self, name: str, weight: float = 1.0, hard: bool = False) -> None:
        self.name = name
        self.weight = weight
        self.hard = bool(hard)
        self.b: np.ndarray = np.zeros(0)
        self.error: np.ndarray = np.zeros(0)

    @property
    def weight(self) -> float:
        """Cost weight ``w`` of ``w ‖A x − b‖²`` (ignored when ``hard``); finite and > 0."""
        return self._weight

    @weight.setter
    def weight(self, value: float) -> None:
        value = float(value)
        if not (math.isfinite(value) and value > 0):
            raise ValueError(f"task {self.name!r}: weight must be finite and > 0, got {value!r}")
        self._weight = value
        owner = getattr(self, "_controller", None)
        ctrl = owner() if owner is not None else None
        if ctrl is not None:  # both paths of the controller that owns the task
            ctrl._weight_changed(self)

    def configure(self, mode: str, weight: float | None = None) -> "Task":
        """PlaCo-style switch: ``configure("hard")`` or ``configure("soft", 10.0)``.

        Changing between hard and soft changes the QP's structure: call it before
        :class:`~osc.Controller` is built, or call ``controller.rebuild()`` afterwards.
        """
        if mode not in ("hard", "soft"):
            raise ValueError(f"task {self.name!r}: mode must be 'hard' or 'soft', got {mode!r}")
        self.hard = mode == "hard"
        if weight is not None:
            self.weight = weight
        return self

    def __repr__(self) -> str:
        mode = "hard" if self.hard else f"soft w={self.weight:g}"
        return f"{type(self).__name__}({self.name!r}, dim={self.dim}, {mode})"


class Constraint(_Rows):
    """Rows ``lower ≤ A x ≤ upper`` (always hard)."""

    def __init__(self, name: str) -> None:
        self.name = name
        self.lower: np.ndarray = np.zeros(0)
        self.upper: np.ndarray = np.zeros(0)

    def __repr__(self) -> str:
        return f"{type(self).__name__}({self.name!r}, dim={self.dim})"
