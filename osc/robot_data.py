"""What every task reads at a tick: the state and the one pinocchio pass of the compiled core.

The controller's :class:`RobotData` (``ctrl.rd``) is filled by each tick before the tasks compute
their rows; a user's own task (:class:`tasks.Task`) receives it in ``compute(rd)``:

* ``rd.q``, ``rd.v``: the state given to ``step`` (pinocchio convention, float64 arrays);
  ``rd.t`` the controller time [s], ``rd.dt`` the control period;
* ``rd.M``, ``rd.h``: the mass matrix and ``h = C(q, v) v + g(q) + D v`` (``D``: the
  description's viscous joint damping) — read-only views, valid until the next tick;
* ``rd.frame_placement(fid)`` (a ``pinocchio.SE3``), ``rd.frame_jacobian(fid)`` (6 × nv),
  ``rd.frame_drift(fid)`` (``J̇ v``, 6), ``rd.frame_velocity(fid)`` (6): ``LOCAL_WORLD_ALIGNED``,
  i.e. ``[linear; angular]`` in world axes at the frame origin; ``J̇ v`` is the *classical*
  acceleration of the frame origin at ``q̈ = 0``, so ``p̈ = J_lin q̈ + (J̇ v)_lin``;
* ``rd.com()``, ``rd.com_velocity()``, ``rd.com_jacobian()``, ``rd.com_drift()``,
  ``rd.centroidal_matrix()`` (``A_G``), ``rd.centroidal_momentum()``, ``rd.centroidal_drift()``;
* ``rd.wrench`` (``[f; m]``, the robot on the environment, world axes about the tool frame
  origin, from the wrist F/T sensor with the payload compensated; ``None`` before a valid
  reading) and ``rd.wrench_stale`` (ticks since the last valid reading), ``rd.sensors``;
* ``rd.pinocchio_data()``: a Python pinocchio ``Data`` at ``(q, v)`` after ``computeAllTerms``,
  made on first request in a tick, for what the list above does not have.

Frame ids are the robot's (``robot.frame_id(name)``). The arrays returned by the methods are new
arrays; ``M`` and ``h`` are views.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from . import _core
from .model import kinematics, model_sizes

if TYPE_CHECKING:
    import robots

__all__ = ["RobotData"]


class RobotData(_core.RobotData):
    """The state and pinocchio pass of one tick (see the module docstring).

    ``RobotData(robot)`` alone is a model evaluator: :meth:`update` runs the pass at ``(q, v)``, and
    a bound task's ``compute(rd)`` fills its rows there (used by the tests' row checks).

    Args:
        robot: the :class:`robots.Robot` (its pinocchio model is compiled into the core's kinematics).
        dt: the control period [s] the tick's integrators and limits use.
    """

    def __init__(self, robot: robots.Robot, dt: float = 1e-3) -> None:
        super().__init__(kinematics(robot.model), model_sizes(robot), robot, float(dt))

    @property
    def model(self):
        """The robot's pinocchio ``Model``."""
        return self.robot.model

    def update(self, q, v, sensors=None, t: float = 0.0) -> None:
        """The pinocchio pass at ``(q, v)`` (CoM and centroidal terms included), outside a controller."""
        q = np.array(q, dtype=float)
        v = np.array(v, dtype=float)
        if q.shape != (self.nq,) or v.shape != (self.nv,):
            raise ValueError(f"q and v must have shapes ({self.nq},), ({self.nv},), got {q.shape}, {v.shape}")
        self._pass(q, v, float(t), True)
        self.q, self.v, self.sensors = q, v, sensors

    def frame_placement(self, frame_id: int):
        """World placement ``oMf`` of frame ``frame_id`` (a ``pinocchio.SE3``)."""
        import pinocchio as pin

        R, p = self._placement(frame_id)
        return pin.SE3(R, p)

    # frame_jacobian(fid) (6 × nv, [v; ω] = J v, world axes at the frame origin), frame_drift(fid) (J̇ v),
    # frame_velocity(fid) ([v; ω]): the compiled RobotData's

    def pinocchio_data(self):
        """A Python pinocchio ``Data`` after ``computeAllTerms`` at this tick's ``(q, v)`` (made once per tick)."""
        data = self._cached_pin_data()
        if data is None:
            import pinocchio as pin

            data = self.model.createData()
            pin.computeAllTerms(self.model, data, np.asarray(self.q, dtype=float), np.asarray(self.v, dtype=float))
            self._cache_pin_data(data)
        return data
