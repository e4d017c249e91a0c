"""Centre-of-mass task.

With ``c`` the centre of mass (world frame), ``ċ = J_com v`` and ``c̈ = J_com q̈ + J̇_com v``,
the task asks::

    J_com q̈ = c̈_r + K_P (c_r − c) + K_D (ċ_r − ċ) − J̇_com v

(``error = c_r − c`` [m]). ``axes`` keeps a subset of the world axes (``"xy"`` for a
horizontal CoM task, leaving the height to a posture). The Jacobian and the drift come from
the tick's one pinocchio pass; the rows are computed by the compiled core
(``src/qposc_core/tasks/com.cpp``).
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from osc import _core

from .base import Compiled, Task, check_gains, checked_reference, given

if TYPE_CHECKING:  # pragma: no cover
    import numpy as np
    from numpy.typing import ArrayLike

__all__ = ["CoMTask"]

_AXES = {"x": 0, "y": 1, "z": 2}


class CoMTask(Compiled, Task):
    """Track a centre-of-mass reference ``c_r`` (with ``ċ_r``, ``c̈_r`` feedforward).

    Args:
        kp: stiffness ``K_P`` [1/s²], finite and ≥ 0: a scalar or one per kept axis.
        kd: damping ``K_D`` [1/s], a scalar or one per kept axis; default ``2 √kp`` (critical).
        weight: cost weight, finite and > 0 (ignored when hard).
        hard: an equality constraint instead of a cost.
        priority: 0 = hard constraint, 1, 2, … = strict levels solved lexicographically (default 1).
        reference: initial ``c_r`` [m], a 3-vector in world axes (only the kept axes are tracked); default:
            the CoM at the robot's ``q_home``.
        axes: world axes to control, distinct letters of ``"xyz"``, e.g. ``"xyz"`` (default) or ``"xy"``.
        name: the task's name, used in status and errors.

    Raises:
        TypeError: when ``axes`` or ``name`` is not a str, a gain, the weight or the reference is not made of
            real numbers, or ``hard`` is not a bool.
        ValueError: when ``axes`` is not distinct letters of ``"xyz"``, ``name`` is empty, a gain is negative,
            not finite or of the wrong size, the weight is not finite and > 0, the priority is not an int ≥ 0
            (or contradicts ``hard``), or the reference is not a finite 3-vector.
    """

    def __init__(self, *, kp: float | np.ndarray = 10.0, kd: float | np.ndarray | None = None, weight: float = 1.0,
                 hard: bool = False, priority: int = 1, reference: ArrayLike | None = None,
                 axes: str = "xyz", name: str = "com") -> None:
        if not isinstance(axes, str):
            raise TypeError(f"{name}: axes must be a str of distinct letters of 'xyz' (e.g. 'xy'), got {given(axes)}")
        if not axes or any(a not in _AXES for a in axes) or len(set(axes)) != len(axes):
            raise ValueError(f"{name}: axes must be distinct letters of 'xyz', got {axes!r}")
        super().__init__(name, weight, hard, priority=priority, _impl=_core.CoMTask([_AXES[a] for a in axes]))
        self.set_gains(kp, kd)
        self._has_reference = False
        if reference is not None:
            self.set_reference(reference)

    axes = property(lambda self: list(self._impl.axes), doc="The kept world axes (0, 1, 2), set at construction.")
    kp = property(lambda self: self._impl.kp, doc="Stiffness ``K_P`` [1/s²] per kept axis.")
    kd = property(lambda self: self._impl.kd, doc="Damping ``K_D`` [1/s] per kept axis.")
    c_ref = property(lambda self: self._impl.c_ref, doc="Reference CoM position [m] (world).")
    v_ref = property(lambda self: self._impl.v_ref, doc="Reference CoM velocity [m/s].")
    a_ref = property(lambda self: self._impl.a_ref, doc="Reference CoM acceleration [m/s²].")

    def set_gains(self, kp, kd=None) -> None:
        n = len(self.axes)
        kp, kd = check_gains(self.name, kp, kd, n)
        self._impl.kp, self._impl.kd = kp, kd

    def bind(self, robot, dt: float) -> None:
        import pinocchio as pin

        self._bind_sizes(robot)
        if not self._has_reference:
            self.set_reference(pin.centerOfMass(robot.model, robot.model.createData(), robot.q_home))

    def set_reference(self, c, v=None, a=None) -> None:
        """CoM position [m], velocity [m/s] and acceleration [m/s²] references (world, 3 each)."""
        impl = self._impl
        if c is None or not impl.set_reference(c, v, a):  # fast: finite float64 (3,) arrays
            impl.set_reference(*checked_reference(self.name, c, v, a,
                                                  ("reference", "reference velocity", "reference acceleration")))
        self._has_reference = True
