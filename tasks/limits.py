"""Joint position, joint velocity and torque limits as hard inequality constraints.

Position and velocity limits become bounds on q̈ for the coming tick:

* velocity, horizon ``T_v``:  ``(−v_max − v)/T_v ≤ q̈ ≤ (v_max − v)/T_v``
* position, horizon ``T_p``:  a constant q̈ held for ``T_p`` must not carry ``q`` past its
  limit, ``q + v T_p + ½ q̈ T_p² ≤ q_max`` (and symmetrically for ``q_min``), i.e.
  ``2 (q_min − q − v T_p)/T_p² ≤ q̈ ≤ 2 (q_max − q − v T_p)/T_p²``.

Each bound is a non-empty interval (``q_min < q_max``, ``v_max > 0``); outside the position
range both of its ends push back towards the range. Torque limits bound τ directly, and so
does the torque-rate limit, around the previous tick's returned torque:
``τ_prev − τ̇_max Δt ≤ τ ≤ τ_prev + τ̇_max Δt`` (a robot interface rejects faster changes:
libfranka's ``kMaxTorqueRate`` is 1000 N·m/s, i.e. 1 N·m per 1 ms tick). The
intersection with the torque limits may be empty (a joint too fast to stop in time): the
QP is then infeasible and the controller's documented fallback applies. The rows are computed
by the compiled core (``src/qposc_core/tasks/limits.cpp``).
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from osc import _core

from .base import (
    Compiled,
    Constraint,
    Param,
    check_gain,
    check_scalar,
    construction_only,
    pending_gain,
    positive,
)

if TYPE_CHECKING:  # pragma: no cover
    from numpy.typing import ArrayLike

__all__ = ["JointPositionLimit", "JointVelocityLimit", "TorqueLimit", "TorqueRateLimit"]


class JointPositionLimit(Compiled, Constraint):
    """``q_min ≤ q ≤ q_max`` (URDF limits by default, shrunk by ``margin`` [rad or m]).

    Args:
        horizon: ``T_p`` [s], finite and > 0: the time a constant q̈ must not carry q past its limit.
        margin: how much each end of the URDF range is shrunk [rad or m], finite and ≥ 0.
        name: the constraint's name, used in status and errors.

    Raises:
        TypeError: when ``name`` is not a str, or ``horizon`` or ``margin`` is not a real number.
        ValueError: when ``name`` is empty, ``horizon`` is not finite and > 0 or ``margin`` is negative or not
            finite; at bind, when ``margin`` leaves an empty joint range.
    """

    def __init__(self, horizon: float = 0.05, margin: float = 0.0, name: str = "joint_position_limit") -> None:
        super().__init__(name, _impl=_core.JointPositionLimit())
        self.horizon = horizon
        self._margin = check_scalar(f"{name} margin", margin)

    horizon = Param("``T_p`` [s]: the time a constant q̈ must not carry q past its limit.", positive("horizon [s]"))

    margin = construction_only("margin", "Shrinks the URDF range [rad or m].")
    q_min = property(lambda self: self._impl.q_min, doc="Lower joint bounds (``na``).")
    q_max = property(lambda self: self._impl.q_max, doc="Upper joint bounds (``na``).")

    def bind(self, robot, dt: float) -> None:
        self._bind_sizes(robot)
        q_min, q_max = robot.q_lower + self.margin, robot.q_upper - self.margin
        if np.any(q_min > q_max):
            raise ValueError(f"{self.name}: margin {self.margin} leaves an empty joint range")
        self._impl.q_min, self._impl.q_max = q_min, q_max


class JointVelocityLimit(Compiled, Constraint):
    """``|v| ≤ scale · v_max`` (URDF velocity limits), reached within ``horizon`` [s] (default 10 dt).

    Args:
        horizon: ``T_v`` [s], finite and > 0: the time to reach the velocity limit; default ``None``: 10
            controller periods ``dt``.
        scale: the fraction of the URDF velocity limits kept, finite and > 0.
        name: the constraint's name, used in status and errors.

    Raises:
        TypeError: when ``name`` is not a str, or ``horizon`` or ``scale`` is not a real number.
        ValueError: when ``name`` is empty, or ``horizon`` or ``scale`` is not finite and > 0; at bind, when a
            URDF velocity limit is not finite and > 0.
    """

    def __init__(self, horizon: float | None = None, scale: float = 1.0, name: str = "joint_velocity_limit") -> None:
        super().__init__(name, _impl=_core.JointVelocityLimit())
        self._horizon_given = False  # else bind sets 10 dt
        if horizon is not None:
            self.horizon = horizon
        self._scale = check_scalar(f"{name} scale", scale, positive=True)

    def _given_horizon(self, value) -> float:
        value = positive("horizon [s]")(self, value)
        self._horizon_given = True
        return value

    horizon = Param("``T_v`` [s]: the time to reach the velocity limit (default 10 dt).", _given_horizon)

    scale = construction_only("scale", "Fraction of the URDF velocity limits.")
    v_max = property(lambda self: self._impl.v_max, doc="Velocity bounds (``na``).")
    #: the old name of the horizon
    T = horizon

    def bind(self, robot, dt: float) -> None:
        self._bind_sizes(robot)
        self._impl.v_max = self._scale * check_gain(f"{self.name} v_max", robot.velocity_limit, robot.na, positive=True)
        if not self._horizon_given:
            self._impl.horizon = 10.0 * dt


class TorqueLimit(Compiled, Constraint):
    """``−τ_max ≤ τ ≤ τ_max`` with the URDF effort limits (times ``scale``) or given limits.

    Hardware: kept hard by the relaxed QP of a failed tick.

    Args:
        limits: ``τ_max`` [N·m or N] per actuated joint (``na``) or one scalar for all, finite and > 0;
            default ``None``: the robot's URDF effort limits.
        scale: the fraction of the limits kept, finite and > 0.
        name: the constraint's name, used in status and errors.

    Raises:
        TypeError: when ``name`` is not a str, or ``limits`` or ``scale`` is not made of real numbers.
        ValueError: when ``name`` is empty, ``limits`` is negative, not finite or not a scalar or vector, or
            ``scale`` is not finite and > 0; at bind, when the limits are not > 0 or have the wrong size.
    """

    def __init__(self, limits: float | ArrayLike | None = None, scale: float = 1.0, name: str = "torque_limit") -> None:
        super().__init__(name, _impl=_core.TorqueLimit())
        self._limits_in = pending_gain(f"{name} limits", limits)
        self._scale = check_scalar(f"{name} scale", scale, positive=True)

    scale = construction_only("scale", "Fraction of the limits.")
    tau_max = property(lambda self: self._impl.tau_max, doc="Torque limits (``na``) [N·m or N].")

    def bind(self, robot, dt: float) -> None:
        lim = robot.effort_limit if self._limits_in is None else self._limits_in
        self._impl.tau_max = self._scale * check_gain(f"{self.name} limits", lim, robot.na, positive=True)
        self._bind_sizes(robot)


class TorqueRateLimit(Compiled, Constraint):
    """``|τ − τ_prev| ≤ τ̇_max Δt`` per actuated joint, as rows on τ of the QP (τ is a variable: the limit
    is part of the optimisation, not a clip after it).

    ``τ_prev`` is the torque the controller returned at the previous tick and ``Δt`` its period; the
    first tick (or the first after :meth:`osc.Controller.reset`) has no rows. Hardware: kept hard by
    the relaxed QP of a failed tick, and the safe hold's torque is clamped to the same band (its
    ``fallback`` text says when that changed it); the final clamp of every returned τ keeps the band
    too. Add it to the stack of a robot whose interface limits the rate (the Panda's does).

    A controller period ``Δt`` longer than the interface's (``robot.torque_rate_period``: the Panda's
    1 ms) gets the band ``τ̇_max · torque_rate_period``: the interface sees each step at once.

    Args:
        rate: ``τ̇_max`` [N·m/s or N/s], a scalar or one per actuated joint; default: the robot's
            ``torque_rate_limit`` (the catalogue knows the Panda's 1000 N·m/s; a robot without one
            needs ``rate``).
        scale: fraction of ``rate`` (a margin below the interface's limit), in (0, 1].
        name: the constraint's name, used in status and errors.

    Raises:
        TypeError: when ``name`` is not a str, or ``rate`` or ``scale`` is not made of real numbers.
        ValueError: when ``name`` is empty, ``rate`` is negative, not finite or not a scalar or vector, or
            ``scale`` is not in (0, 1]; at bind, when the rate is not > 0 or has the wrong size, or neither
            ``rate`` nor the robot's ``torque_rate_limit`` gives it.
    """

    def __init__(self, rate: float | ArrayLike | None = None, scale: float = 1.0,
                 name: str = "torque_rate_limit") -> None:
        super().__init__(name, _impl=_core.TorqueRateLimit())
        self._rate_in = pending_gain(f"{name} rate", rate)
        self._scale = check_scalar(f"{name} scale", scale, positive=True)
        if self._scale > 1.0:
            raise ValueError(f"{name} scale must be in (0, 1], got {scale!r}")

    scale = construction_only("scale", "Fraction of the rate.")
    rate = property(lambda self: self._impl.rate, doc="Torque-rate limits ``τ̇_max`` (``na``) [N·m/s or N/s] the band "
                    "``τ_prev ± rate · dt`` is made of (lowered for a controller slower than the interface).")

    def bind(self, robot, dt: float) -> None:
        rate = self._rate_in
        if rate is None:
            rate = getattr(robot, "torque_rate_limit", None)
            if rate is None:
                raise ValueError(f"{self.name}: robot {robot.name!r} has no torque_rate_limit; "
                                 "give TorqueRateLimit(rate=…) [N·m/s]")
        rate = self._scale * check_gain(f"{self.name} rate", rate, robot.na, positive=True)
        # a controller slower than the interface: its one step is what the interface sees within its period
        period = getattr(robot, "torque_rate_period", None)
        if period is not None and dt > period:
            rate = rate * (period / dt)
        self._impl.rate = rate
        self._bind_sizes(robot)
