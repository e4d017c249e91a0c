"""Hybrid position/force control in a task frame.

In a task frame with rotation ``R`` (world), the axis ``force_axis`` is force-controlled
(a :class:`~tasks.force.ForceTask` along ``R[:, force_axis]``, the direction the robot
pushes) and the complementary axes are position-controlled:

    S_m Rᵀ (J q̈ + J̇ v) = S_m Rᵀ (ẍ_r + K_P (x_r − x) + K_D (ẋ_r − ẋ))

with ``S_m`` selecting the free axes (the selections are complementary: ``S_m + S_f = I``).
Optionally the frame's orientation is held too (3 more rows, world axes, as an
:class:`~tasks.OrientationTask`). One line::

    HybridTask("panda_hand_tcp", force_axis=2, rotation=R_table, f_d=10.0, kp=400.0)

``force_options`` go to the :class:`~tasks.force.ForceTask` (``law``, ``kp``, ``ki``,
``damping``, ``integral_limit``, ``speed_limit``, ``k_speed``, ``search_distance``,
``contact_threshold``, ``k_e``, ``kpf``, ``kvf``, ``derivative``, ``compensate_tangential``);
the force task is ``hybrid.force`` afterwards. The rows are computed by the compiled core
(``src/qposc_core/tasks/hybrid.cpp``).
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import numpy as np
import pinocchio as pin

from osc import _core

from .base import (
    Compiled,
    Task,
    check_gains,
    check_rotation,
    checked_reference,
    construction_only,
)
from .force import ForceTask

if TYPE_CHECKING:  # pragma: no cover
    from numpy.typing import ArrayLike

__all__ = ["HybridTask", "selection_matrices"]


def selection_matrices(force_axes, n: int = 3) -> tuple[np.ndarray, np.ndarray]:
    """Complementary diagonal selections ``(S_f, S_m)`` with ``S_f + S_m = I``."""
    S_f = np.zeros((n, n))
    for a in force_axes:
        if a not in range(n):
            raise ValueError(f"force axis {a!r} is not in 0..{n - 1}")
        S_f[a, a] = 1.0
    return S_f, np.eye(n) - S_f


class HybridTask(Compiled, Task):
    """Force along one task-frame axis, position along the others (and optional orientation).

    Args:
        frame: the controlled frame (its origin; resolved at bind). The position and orientation references
            default to its placement at the robot's ``q_home``.
        force_axis: the task-frame axis (0, 1, 2) along which the robot pushes with ``f_d`` [N].
        rotation: the task frame's rotation ``R`` (world; a 3×3 matrix or a unit ``pinocchio.Quaternion``);
            default: the world axes.
        f_d: desired force [N] along ``R[:, force_axis]`` (positive: pushing).
        kp: stiffness ``K_P`` [1/s²] of the position rows, finite and ≥ 0: a scalar or one per free axis (2).
        kd: damping ``K_D`` [1/s] of the position rows: one value for both free axes (a scalar, or two equal
            values); default ``2 √kp`` (so two different ``kp`` values need an explicit ``kd``).
        orientation_kp: stiffness [1/s²] of the orientation rows (world axes), a scalar or one per axis (3),
            or ``None`` to leave the orientation free (no orientation rows).
        orientation_kd: damping [1/s] of the orientation rows, a scalar or one per axis; default
            ``2 √orientation_kp``.
        weight: cost weight, finite and > 0 (ignored when hard); the force rows share it.
        hard: an equality constraint instead of a cost.
        priority: 0 = hard constraint, 1, 2, … = strict levels solved lexicographically (default 1).
        name: the task's name, used in status and errors; default (and for an empty name)
            ``"HybridTask:<frame>"``. The force task is ``"<name>:force"``.
        force_options: keyword arguments of the :class:`~tasks.force.ForceTask` (``law``, ``kp``, ``ki``, …;
            not ``weight``, ``hard`` or ``name``, which are the hybrid task's).

    Raises:
        TypeError: when ``frame`` is not a str, ``force_options`` has a key :class:`~tasks.force.ForceTask`
            does not take, a gain is not made of real numbers, or ``hard`` is not a bool.
        ValueError: when ``rotation`` is not a rotation, ``force_axis`` is not 0, 1 or 2, ``force_options``
            sets ``weight``, ``hard`` or ``name``, a gain is negative, not finite or of the wrong size, the two
            free axes' ``kd`` differ, the weight is not finite and > 0, the priority is not an int ≥ 0 (or
            contradicts ``hard``), or the :class:`~tasks.force.ForceTask` refuses one of its options.
        KeyError: at bind, when ``frame`` is not a frame of the robot.
    """

    def __init__(self, frame: str, *, force_axis: int = 2, rotation: ArrayLike | pin.Quaternion | None = None,
                 f_d: float = 10.0, kp: float | np.ndarray = 400.0, kd: float | None = None,
                 orientation_kp: float | np.ndarray | None = 400.0, orientation_kd: float | np.ndarray | None = None,
                 weight: float = 1.0, hard: bool = False, priority: int = 1,
                 name: str | None = None, force_options: dict[str, Any] | None = None) -> None:
        name = name or f"HybridTask:{frame}"
        R = np.eye(3) if rotation is None else check_rotation(f"{name} task frame rotation", rotation)
        selection_matrices([force_axis])  # validates the axis
        force_options = dict(force_options or {})
        for key in ("weight", "hard", "name"):
            if key in force_options:
                raise ValueError(f"{name}: force_options cannot set {key!r}: the force rows are the hybrid task's "
                                 f"(set HybridTask's own {key})")
        self._frame = frame
        self._force = ForceTask(frame, direction=R[:, force_axis], f_d=f_d, name=f"{name}:force", **force_options)
        self._force._part_of = name
        hold = orientation_kp is not None
        super().__init__(name, weight, hard, priority=priority,
                         _impl=_core.HybridTask(self.force._impl, R, int(force_axis), hold))
        self.set_gains(kp, kd)
        if hold:
            self.set_orientation_gains(orientation_kp, orientation_kd)
        self._has_position, self._has_orientation = False, False

    frame = construction_only("frame", "The controlled frame's name.")
    force = construction_only("force", "The force task along the force axis (its parameters are settable).")
    contacts = property(lambda self: self._force.contacts, doc="The contacts the task owns.")

    # ---------------------------------------------------------------- parameters
    R = property(lambda self: self._impl.R, doc="The task frame's rotation (world).")
    force_axis = property(lambda self: self._impl.force_axis, doc="The force-controlled task-frame axis.")
    free_axes = property(lambda self: self._impl.free_axes, doc="The position-controlled axes (3 × 2, world).")
    hold_orientation = property(lambda self: self._impl.hold_orientation, doc="Whether orientation rows are held.")
    n_motion = property(lambda self: self._impl.n_motion, doc="Number of motion rows (2, or 5 with orientation).")
    kp = property(lambda self: self._impl.kp, doc="Stiffness [1/s²] of the two free axes.")
    kd = property(lambda self: self._impl.kd, doc="Damping [1/s] of the two free axes (one value).")
    orientation_kp = property(lambda self: self._impl.orientation_kp, doc="Stiffness [1/s²] of the orientation rows.")
    orientation_kd = property(lambda self: self._impl.orientation_kd, doc="Damping [1/s] of the orientation rows.")

    def set_gains(self, kp, kd=None) -> None:
        """Position gains: ``kp`` [1/s²] (scalar or per free axis), ``kd`` [1/s] (default ``2 √kp``).

        ``K_D`` acts on the world velocity before the projection onto the free axes, so it is exact
        only when both free axes share one value, which is therefore required."""
        kp, kd = check_gains(self.name, kp, kd, 2)
        if not np.allclose(kd, kd[0]):
            raise ValueError(f"{self.name}: the two free axes must share one kd (got {kd})")
        self._impl.kp, self._impl.kd = kp, kd

    def set_orientation_gains(self, kp, kd=None) -> None:
        """Orientation gains ``kp`` [1/s²], ``kd`` [1/s] (scalar or per axis; ``kd`` default ``2 √kp``)."""
        if not self.hold_orientation:
            raise ValueError(f"{self.name}: built with orientation_kp=None, the orientation is free")
        kp, kd = check_gains(self.name, kp, kd, 3, "orientation_kp", "orientation_kd")
        self._impl.orientation_kp, self._impl.orientation_kd = kp, kd

    @property
    def status(self) -> str:
        return self.force.status

    # ---------------------------------------------------------------- references
    def set_reference(self, position, velocity=None, acceleration=None) -> None:
        """Position reference (world) with velocity and acceleration — only their free-axis components
        are used."""
        impl = self._impl
        # fast: finite float64 (3,) arrays; anything else (None included) checked and named
        if position is None or not impl.set_position_reference(position, velocity, acceleration):
            impl.set_position_reference(*checked_reference(self.name, position, velocity, acceleration))
        self._has_position = True

    set_position_reference = set_reference

    def set_orientation_reference(self, rotation) -> None:
        """Orientation held by the task: a 3×3 rotation matrix or a unit ``pinocchio.Quaternion`` (world)."""
        self._impl.R_ref = check_rotation(f"{self.name} orientation reference", rotation)
        self._has_orientation = True

    def set_force_reference(self, f_d: float, fdot: float = 0.0, fddot: float = 0.0) -> None:
        self.force.set_force_reference(f_d, fdot, fddot)

    @property
    def reference(self) -> np.ndarray:
        """The position reference (world)."""
        return self._impl.p_ref

    @property
    def orientation_reference(self) -> np.ndarray:
        return self._impl.R_ref

    def bind(self, robot, dt: float) -> None:
        self._impl.fid = robot.frame_id(self.frame)
        self.force.bind(robot, dt)
        self._bind_sizes(robot)
        if not (self._has_position and self._has_orientation):
            data = robot.model.createData()
            pin.framesForwardKinematics(robot.model, data, robot.q_home)
            oMf = data.oMf[self.frame_id]
            if not self._has_position:
                self.set_reference(oMf.translation.copy())
            if not self._has_orientation:
                self.set_orientation_reference(oMf.rotation.copy())

    @property
    def frame_id(self) -> int:
        return self._impl.fid
