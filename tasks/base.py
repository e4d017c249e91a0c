"""The small interface every task and constraint implements.

Decision variables of the QP (see :class:`osc.Controller`)::

    x = [ q̈ (nv) ,  τ (na) ,  λ (nλ) ]

A :class:`Task` writes ``dim`` rows ``A x ≈ b`` and is used either as a weighted cost
``weight · ‖A x − b‖²`` or, with ``hard=True``, as an equality constraint ``A x = b``.
A :class:`Constraint` writes ``lower ≤ A x ≤ upper``. Tasks know nothing about the solver and
the controller's QP formulation knows nothing about any particular task.

**Your own task.** Subclass :class:`Task` (or :class:`Constraint`), set ``dim`` and implement

* ``bind(robot, dt)``: resolve names (``robot.frame_id(name)``) and allocate the row blocks;
* ``compute(rd)``: fill the rows for the state in ``rd`` (:class:`osc.RobotData`: ``rd.q``,
  ``rd.v``, ``rd.M``, ``rd.frame_jacobian(fid)``, ``rd.frame_drift(fid)``, …), as numpy arrays:

  - ``A_qdd``: ``dim × nv`` block on q̈ (or ``None``);
  - ``A_tau``: ``dim × na`` block on τ (or ``None``);
  - ``lam_blocks``: ``[(contact, B)]`` with ``B`` of ``dim × contact.dim`` on that contact's λ, or
    ``A_lam`` (``dim × nλ``) on the whole λ vector (or ``None``);
  - ``b`` (a task) or ``lower`` / ``upper`` (a constraint), ``dim`` each;
  - ``error``: the task-space error (reference − measured) reported in ``StepResult.task_errors``.

The controller calls ``compute`` from its compiled tick for this task's rows only; the rest of the
stack stays compiled. The blocks a task sets in ``bind`` are the ones it uses (a block ``None`` at
bind stays ``None``); set ``constant_jacobian = True`` if they never change (they are then read
once). A block of the wrong shape, or a ``compute`` that raises, is an error naming the task;
rows that are not finite give the safe hold (``result.fallback = "hold: task '…' wrote
non-finite rows (…)"``). ``examples/custom_task.py`` is a complete example.

The library's own task families (:mod:`tasks.frame`, :mod:`tasks.posture`, …) compute their rows
in the compiled core: their Python classes hold no state of their own, their setters write
through to the compiled object and their attributes read from it. A subclass of one that
overrides nothing stays compiled; it cannot override ``compute`` (derive from :class:`Task` to
write your own rows).

Gains: proportional ``kp`` [1/s²] and derivative ``kd`` [1/s] act on the task error ``e``
(reference minus measured) as ``ẍ* = ẍ_ref + kp e + kd ė``; ``kd`` defaults to the critical
value ``2 √kp``. Both may be scalars or one value per row and may change at any tick.
"""

from __future__ import annotations

import math
import numbers
from typing import TYPE_CHECKING

import numpy as np

from osc import _core

if TYPE_CHECKING:  # pragma: no cover
    from osc.robot_data import RobotData
    from robots import Robot

__all__ = ["Task", "Constraint", "Param", "check_gain", "check_gains", "check_vector", "check_rotation",
           "check_joint_reference", "check_scalar", "check_real", "check_bool", "check_name", "as_float_array"]

#: tolerance of the unit-norm test of a quaternion and of ``RᵀR = I`` for a rotation matrix
ROTATION_TOL = 1e-6


def given(value) -> str:
    """What a caller passed, for an error message: its type and a short repr (an array: its shape too)."""
    if isinstance(value, np.ndarray):
        text = " ".join(np.array2string(value, threshold=12, max_line_width=10_000).split())
        return f"ndarray of shape {value.shape} and dtype {value.dtype}: {text}"
    text = repr(value)
    if len(text) > 120:
        text = text[:117] + "..."
    return f"{type(value).__name__} {text}"


def as_float_array(name: str, value, expected: str) -> np.ndarray:
    """``value`` as a **new** float64 array (never a view of the caller's), or an error naming ``name``,
    ``expected`` and what was given.

    Refused with ``TypeError``: ``None``, a ``str`` / ``bytes``, a ``dict`` / ``set``, a ``bool`` and anything
    numpy does not read as real numbers (bool, complex, object or string entries: a silent cast would drop
    or invent data). A ragged nesting is a ``ValueError``.
    """
    if value is None or isinstance(value, (str, bytes, dict, set, frozenset, bool, np.bool_)):
        raise TypeError(f"{name} must be {expected}, got {given(value)}")
    try:
        arr = np.array(value)  # a copy: later changes of the caller's array never reach the controller
    except ValueError as exc:  # a ragged sequence
        raise ValueError(f"{name} must be {expected}, got {given(value)} ({exc})") from None
    except TypeError as exc:
        raise TypeError(f"{name} must be {expected}, got {given(value)} ({exc})") from None
    if arr.dtype.kind not in "iuf":  # b: bool, c: complex, O: objects (None, dicts, …), U/S: strings
        raise TypeError(f"{name} must be {expected} of real numbers, got {given(value)}")
    return arr if arr.dtype == np.float64 else arr.astype(np.float64)


def check_vector(name: str, value, size: int, *, finite: bool = True) -> np.ndarray:
    """``value`` as a new float array of shape ``(size,)`` (a copy, never the caller's array), or a
    ``TypeError`` / ``ValueError`` that names it, the shape expected and what was given."""
    if type(value) is np.ndarray and value.dtype == np.float64 and value.shape == (size,):
        arr = value.copy()
    else:
        arr = as_float_array(name, value, f"a vector of shape ({size},)")
        if arr.shape != (size,):
            raise ValueError(f"{name} must have shape ({size},), got {arr.shape}: {given(value)}")
    if finite and not math.isfinite(arr @ arr) and not np.all(np.isfinite(arr)):
        raise ValueError(f"{name} must be finite, got {arr}")
    return arr


def optional_vector(name: str, value, size: int) -> np.ndarray:
    """:func:`check_vector`, with ``None`` read as zeros (a reference's velocity, acceleration)."""
    return np.zeros(size) if value is None else check_vector(name, value, size)


def checked_reference(name: str, x, v, a, labels=("position", "velocity", "acceleration"), size: int = 3):
    """A reference ``x`` with its velocity ``v`` and acceleration ``a`` (``None``: zeros), each converted to
    a float ``(size,)`` array or a ``ValueError`` naming ``name`` and the quantity: the checked path of a
    compiled setter's fast call (which takes finite float64 arrays and refuses anything else)."""
    return (check_vector(f"{name} {labels[0]}", x, size), optional_vector(f"{name} {labels[1]}", v, size),
            optional_vector(f"{name} {labels[2]}", a, size))


def check_gain(name: str, value, size: int, *, positive: bool = False) -> np.ndarray:
    """A gain given as a scalar or per-row vector, broadcast to a new ``(size,)`` array (a copy, never the
    caller's); finite and ≥ 0 (or > 0). Errors name ``name``, what is accepted and what was given."""
    sign = "> 0" if positive else ">= 0"
    arr = as_float_array(name, value, f"a scalar or a vector of shape ({size},) (finite, {sign})")
    if arr.ndim == 0:
        arr = np.full(size, float(arr))
    if arr.shape != (size,):
        raise ValueError(f"{name} must be a scalar or have shape ({size},), got shape {arr.shape}: {given(value)}")
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"{name} must be finite, got {arr}")
    if positive and np.any(arr <= 0):
        raise ValueError(f"{name} must be > 0, got {arr}")
    if np.any(arr < 0):
        raise ValueError(f"{name} must be >= 0, got {arr}")
    return arr


def check_gains(name: str, kp, kd, size: int, kp_label: str = "kp", kd_label: str = "kd"):
    """``(K_P, K_D)`` per row: each a scalar or ``(size,)``, finite and ≥ 0; ``kd`` ``None`` gives the critical
    damping ``2 √kp`` of a unit-mass row. Errors name ``name`` and the gain."""
    kp = check_gain(f"{name} {kp_label}", kp, size)
    kd = 2.0 * np.sqrt(kp) if kd is None else check_gain(f"{name} {kd_label}", kd, size)
    return kp, kd


def real_number(name: str, value, expected: str = "a real number") -> float:
    """``value`` as a float if it is one real number (a Python or numpy int / float, or a 0-d array of one),
    else a ``TypeError`` naming ``name``, ``expected`` and what was given: ``None``, a string, a bool, an
    array of any shape ``(n,)`` (even ``(1,)``), a complex number."""
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, (numbers.Real, np.ndarray)):
        raise TypeError(f"{name} must be {expected}, got {given(value)}")
    if isinstance(value, np.ndarray) and (value.ndim != 0 or value.dtype.kind not in "iuf"):
        raise TypeError(f"{name} must be {expected}, not an array, got {given(value)}")
    try:
        return float(value)
    except OverflowError:  # an int beyond the float range
        return math.inf if value > 0 else -math.inf


def check_real(name: str, value) -> float:
    """A finite float of any sign (a time, a signed force, a joint position), or an error that names it."""
    x = real_number(name, value, "a finite real number")
    if not math.isfinite(x):
        raise ValueError(f"{name} must be finite, got {value!r}")
    return x


def check_scalar(name: str, value, *, positive: bool = False) -> float:
    """A finite float ≥ 0 (or > 0), or an error that names it: ``TypeError`` for what is not one real number
    (``None``, a string, a bool, an array), ``ValueError`` for a value out of range."""
    sign = "> 0" if positive else ">= 0"
    x = real_number(name, value, f"a real number (finite and {sign})")
    if not math.isfinite(x) or (x <= 0 if positive else x < 0):
        raise ValueError(f"{name} must be finite and {sign}, got {value!r}")
    return x


def check_bool(name: str, value) -> bool:
    """A flag: ``True`` / ``False`` (or a numpy bool, or the integers 0 / 1); anything else — a string such
    as ``"no"``, ``None``, a number, an array — is a ``TypeError`` naming it (``bool()`` of it would guess)."""
    if isinstance(value, (bool, np.bool_)):
        return bool(value)
    if isinstance(value, (int, np.integer)) and value in (0, 1):
        return bool(value)
    raise TypeError(f"{name} must be True or False, got {given(value)}")


def check_name(what: str, value) -> str:
    """A non-empty ``str`` (a task's or a frame's name), or a ``TypeError`` / ``ValueError`` naming ``what``."""
    if not isinstance(value, str):
        raise TypeError(f"{what} must be a str, got {given(value)}")
    if not value:
        raise ValueError(f"{what} must be a non-empty str")
    return str(value)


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
    R = as_float_array(name, value, "a 3×3 rotation matrix or a pinocchio.Quaternion")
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
    shapes = f"({n_joints},)" + ("" if robot.nq == n_joints else f" (the joints) or ({robot.nq},) (a whole q)")
    arr = as_float_array(name, q, f"a vector of shape {shapes}")
    if arr.shape == (robot.nq,):
        q = check_vector(name, arr, robot.nq)[robot.q_joints].copy()
    elif arr.shape == (n_joints,):
        q = check_vector(name, arr, n_joints)
    else:
        raise ValueError(f"{name} must have shape {shapes}, got {arr.shape}: {given(q)}")
    out = (q < robot.q_lower - 1e-9) | (q > robot.q_upper + 1e-9)
    if np.any(out):
        bad = [f"{robot.joint_names[i]}={q[i]:.4g} not in [{robot.q_lower[i]:.4g}, {robot.q_upper[i]:.4g}]"
               for i in np.flatnonzero(out)]
        raise ValueError(f"{name}: outside the joint limits: {'; '.join(bad)}")
    return q


def pending_gain(name: str, value) -> np.ndarray | None:
    """A gain given before the robot (and so its size) is known: checked as far as it can be now — one number
    or a 1-D array, finite and ≥ 0 — and copied (the size is checked at bind). ``None`` stays ``None``."""
    if value is None:
        return None
    arr = as_float_array(name, value, "a scalar or a vector of one value per joint (finite, >= 0)")
    if arr.ndim > 1:
        raise ValueError(f"{name} must be a scalar or a vector of one value per joint, got shape {arr.shape}: "
                         f"{given(value)}")
    check_gain(name, arr, arr.size if arr.ndim else 1)
    return arr


def pending_vector(name: str, value) -> np.ndarray | None:
    """A joint vector given before the robot is known: a finite 1-D float array (a copy; its size and the
    joint limits are checked at bind). ``None`` stays ``None``."""
    if value is None:
        return None
    arr = as_float_array(name, value, "a vector of one value per joint (or a whole configuration)")
    if arr.ndim != 1:
        raise ValueError(f"{name} must be a vector (one value per joint, or a whole q), got shape {arr.shape}: "
                         f"{given(value)}")
    return check_vector(name, arr, arr.size)


def model_sizes(robot) -> "_core.ModelSizes":
    """The sizes a compiled task binds to."""
    from osc.model import model_sizes as sizes

    return sizes(robot)


class Param:
    """A parameter the compiled task object holds: read from it, checked and written through to it.

    ``check(task, value)`` returns the value to store (or raises a ``ValueError`` naming the task);
    without a check the parameter is read-only. A write takes effect at the next tick.
    """

    def __init__(self, doc: str = "", check=None, attr: str | None = None) -> None:
        self.__doc__ = doc
        self.check = check
        self.attr = attr

    def __set_name__(self, owner, name: str) -> None:
        self.name = name
        if self.attr is None:
            self.attr = name

    def __get__(self, obj, objtype=None):
        return self if obj is None else getattr(obj._impl, self.attr)

    def __set__(self, obj, value) -> None:
        if self.check is None:
            raise AttributeError(f"{obj.name!r}: {self.name} is set at construction only")
        setattr(obj._impl, self.attr, self.check(obj, value))


def construction_only(name: str, doc: str = "") -> property:
    """A read-only attribute ``name`` stored as ``_name``: a structural choice made at construction (assigning
    it later would change nothing, so it raises instead)."""
    slot = "_" + name

    def get(self):
        return getattr(self, slot)

    def set_(self, value):
        raise AttributeError(f"{self.name!r}: {name} is set at construction only (make a new task to change it)")

    return property(get, set_, doc=doc)


def nonnegative(label: str):
    """A :class:`Param` check: a finite float ≥ 0."""
    return lambda task, value: check_scalar(f"{task.name} {label}", value)


def positive(label: str):
    """A :class:`Param` check: a finite float > 0."""
    return lambda task, value: check_scalar(f"{task.name} {label}", value, positive=True)


class _Rows:
    """What tasks and constraints share: a name, a size, the row blocks and the compiled object."""

    #: number of rows
    dim: int = 0
    #: ``dim × nv`` block on q̈ (or ``None``)
    A_qdd: np.ndarray | None = None
    #: ``dim × na`` block on τ (or ``None``)
    A_tau: np.ndarray | None = None
    #: ``dim × nλ`` block on the whole λ vector (or ``None``)
    A_lam: np.ndarray | None = None
    #: ``[(contact, B)]`` blocks on one contact's λ each (or ``None``)
    lam_blocks: list | None = None
    #: the blocks set in ``bind`` never change (they are read once)
    constant_jacobian: bool = False
    #: the rows are τ itself (``A_tau = I``, ``dim = na``, no other block): torque limits
    tau_identity: bool = False
    #: False for rows that are physics or hardware (torque limits, friction cones): the relaxed QP
    #: of a failed tick keeps them hard; hard tasks and joint limits may be violated there, at an
    #: exact L1 penalty
    relaxable: bool = True
    #: the task uses the measured wrench (``rd.wrench``): the controller then needs the F/T reading
    uses_wrench: bool = False
    _impl = None
    _controller = None

    @property
    def name(self) -> str:
        """The task's name (unique in a controller; the key of ``StepResult.task_errors``)."""
        return self._impl.name

    @name.setter
    def name(self, value: str) -> None:
        if self._owner() is not None:
            raise AttributeError(f"{self._impl.name!r}: a task's name cannot change once it belongs to a controller")
        self._impl.name = check_name(f"{type(self).__name__}: name", value)

    def bind(self, robot: "Robot", dt: float) -> None:
        """Resolve names against ``robot`` and allocate arrays; called once by the controller."""
        raise NotImplementedError

    def compute(self, rd: "RobotData") -> None:
        """Fill the rows for the state held by ``rd`` (one pinocchio pass, shared by every task)."""
        raise NotImplementedError

    def _check_compiled(self) -> None:
        """Called by the controller: a user's rows need a compute of their own (nothing to check here)."""

    def _owner(self):
        ref = self._controller
        return None if ref is None else ref()


class Task(_Rows):
    """Rows ``A x ≈ b``: a weighted cost, or an equality constraint when ``hard``.

    Subclasses set ``dim``, fill the row blocks and ``b`` in :meth:`compute`, and keep the
    current task-space error in ``error`` (reference − measured, the task's own units).

    Args:
        name: the task's name, unique in a controller (the key of ``StepResult.task_errors``, used in its
            status and in errors).
        weight: cost weight ``w`` of ``w ‖A x − b‖²``, finite and > 0 (ignored when hard).
        hard: an equality constraint ``A x = b`` instead of a cost (the same as ``priority=0``).
        priority: 0 = hard constraint, 1, 2, … = strict levels solved lexicographically (default 1: one QP).

    Raises:
        TypeError: when ``name`` is not a str, ``weight`` not a real number or ``hard`` not a bool.
        ValueError: when ``name`` is empty, ``weight`` is not finite and > 0, ``priority`` is not an int ≥ 0,
            or ``hard=True`` is given with a ``priority`` other than 0 or 1.
    """

    #: the name of the task whose rows these are part of (a HybridTask's force task), or None
    _part_of: str | None = None

    def _not_a_part(self, what: str) -> None:
        if self._part_of is not None:
            raise AttributeError(f"{self.name!r} is part of {self._part_of!r}, whose rows it writes: set the {what} "
                                 f"of {self._part_of!r}")

    def __init__(self, name: str, weight: float = 1.0, hard: bool = False, *, priority: int = 1,
                 _impl=None) -> None:
        if _impl is None:  # a user's task: its rows are its own attributes, copied by the trampoline
            _impl = _core.PyTask(self, False)
            self.b: np.ndarray = np.zeros(0)
            self.error: np.ndarray = np.zeros(0)
        self._impl = _impl
        self.name = name
        self.weight = weight
        self._impl.hard = check_bool(f"task {self.name!r}: hard", hard)
        level = self._check_priority(priority)
        if level == 0:
            self._impl.hard = True
        elif priority != 1:
            if hard:
                raise ValueError(f"task {self.name!r}: hard=True is priority 0, got priority={priority}")
            self._impl.level = level

    def _check_priority(self, value) -> int:
        if isinstance(value, bool) or not isinstance(value, numbers.Integral) or value < 0:
            raise ValueError(f"task {self.name!r}: priority must be an int >= 0 (0: hard, 1, 2, …: strict levels), "
                             f"got {given(value)}")
        return int(value)

    @property
    def priority(self) -> int:
        """Strict priority: 0 is a hard constraint (``hard=True``), 1, 2, 3 … are levels solved one after the other
        (level k is optimised only among the solutions that keep every level < k at its optimum: lexicographic
        least squares, the physics and hard tasks constraints of every level; see :class:`osc.Controller`).
        Tasks of one level are weighted against each other by ``weight``. A stack whose soft tasks all have the
        same priority is one QP. Changing it re-layouts the owning controller's QP."""
        return 0 if self._impl.hard else self._impl.level

    @priority.setter
    def priority(self, value: int) -> None:
        self._not_a_part("priority")
        level = self._check_priority(value)
        if level == self.priority:
            return
        if level == 0:
            self._impl.hard = True
        else:
            self._impl.hard = False
            self._impl.level = level
        ctrl = self._owner()
        if ctrl is not None:
            ctrl.rebuild()

    @property
    def weight(self) -> float:
        """Cost weight ``w`` of ``w ‖A x − b‖²`` (ignored when ``hard``); finite and > 0."""
        return self._impl.weight

    @weight.setter
    def weight(self, value: float) -> None:
        self._not_a_part("weight")
        self._impl.weight = check_scalar(f"task {self.name!r}: weight", value, positive=True)

    @property
    def hard(self) -> bool:
        """An equality constraint instead of a cost. Changing it re-layouts the owning controller's QP."""
        return self._impl.hard

    @hard.setter
    def hard(self, value: bool) -> None:
        self._not_a_part("mode")
        value = check_bool(f"task {self.name!r}: hard", value)
        if value == self._impl.hard:
            return
        self._impl.hard = value
        ctrl = self._owner()
        if ctrl is not None:
            ctrl.rebuild()

    def configure(self, mode: str, weight: float | None = None) -> "Task":
        """PlaCo-style switch: ``configure("hard")`` or ``configure("soft", 10.0)``."""
        if mode not in ("hard", "soft"):
            raise ValueError(f"task {self.name!r}: mode must be 'hard' or 'soft', got {mode!r}")
        self._not_a_part("mode")
        if weight is not None:
            self.weight = weight
        self.hard = mode == "hard"
        return self

    def __repr__(self) -> str:
        mode = "hard" if self.hard else f"soft w={self.weight:g}" + (f" priority {self.priority}" if self.priority != 1
                                                                       else "")
        return f"{type(self).__name__}({self.name!r}, dim={self.dim}, {mode})"


class Constraint(_Rows):
    """Rows ``lower ≤ A x ≤ upper`` (always hard).

    Args:
        name: the constraint's name, unique in a controller (used in status and in errors).

    Raises:
        TypeError: when ``name`` is not a str.
        ValueError: when ``name`` is empty.
    """

    def __init__(self, name: str, *, _impl=None) -> None:
        if _impl is None:  # a user's constraint
            _impl = _core.PyTask(self, True)
            self.lower: np.ndarray = np.zeros(0)
            self.upper: np.ndarray = np.zeros(0)
            self.error = None
        self._impl = _impl
        self.name = name

    def __repr__(self) -> str:
        return f"{type(self).__name__}({self.name!r}, dim={self.dim})"


class Compiled:
    """Mixin of the library's task families: the rows are the compiled object's (read after a tick).

    ``A_qdd``, ``A_tau``, ``A_lam``, ``b``, ``lower``, ``upper``, ``error`` are copies of the rows of
    the last tick (or of the last :meth:`compute`).
    """

    dim = property(lambda self: self._impl.dim, doc="number of rows")
    # the interface flags a user's task declares are the compiled object's here (read-only)
    relaxable = property(lambda self: self._impl.relaxable, doc="the relaxed QP of a failed tick may violate the rows")
    constant_jacobian = property(lambda self: self._impl.constant, doc="the row blocks never change after bind")
    tau_identity = property(lambda self: self._impl.tau_identity, doc="the rows are τ itself")
    uses_wrench = property(lambda self: self._impl.uses_wrench, doc="the rows read the measured wrench")
    A_qdd = property(lambda self: self._impl.A, doc="rows on q̈ (dim × nv) at the last tick, or None")
    A_tau = property(lambda self: self._impl.A_tau, doc="rows on τ (dim × na), or None")
    A_lam = property(lambda self: self._impl.A_lam, doc="rows on the whole λ (dim × nλ), or None")
    lam_blocks = property(lambda self: self._impl.lam_blocks, doc="[(compiled contact, B)] rows on contacts' λ")
    b = property(lambda self: self._impl.b, doc="right-hand side of the rows at the last tick")
    lower = property(lambda self: self._impl.lower, doc="lower bounds at the last tick")
    upper = property(lambda self: self._impl.upper, doc="upper bounds at the last tick")
    error = property(lambda self: self._impl.error, doc="reference − measured at the last tick")

    def compute(self, rd) -> None:
        """The rows at the state of ``rd`` (the compiled core computes them; the controller calls it
        itself every tick, this is for inspection)."""
        self._impl.update(rd)

    def _check_compiled(self) -> None:
        if type(self).compute is not Compiled.compute:
            raise TypeError(f"{type(self).__name__} {self.name!r} overrides compute(): the rows of a library task "
                            f"are computed by the compiled core; derive from tasks.Task to write your own rows")

    def _bind_sizes(self, robot) -> None:
        self._impl.bind(model_sizes(robot))
