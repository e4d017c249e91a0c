"""One pinocchio pass per control tick, read by every task.

:meth:`RobotData.update` runs ``pinocchio.computeAllTerms`` (mass matrix ``M``, nonlinear
effects ``h = C(q, v) v + g(q) + D v`` with ``D`` the description's viscous joint damping
(zero for most robots; 0.003 N·m·s/rad per Panda joint), joint Jacobians, joint placements, velocities and the
zero-``q̈`` accelerations that give ``J̇ v``). Frame quantities are then read by the
tasks from that pass (a frame placement is one ``updateFramePlacement``).

Frame conventions (pinocchio's ``LOCAL_WORLD_ALIGNED``): a twist or acceleration of a
frame is ``[linear; angular]``, expressed in world axes, at the frame's origin. The
"drift" ``J̇ v`` is the *classical* acceleration of the frame origin when ``q̈ = 0``, so
that ``p̈ = J_lin q̈ + (J̇ v)_lin`` exactly.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin

__all__ = ["RobotData"]

_LWA = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED


class RobotData:
    """pinocchio ``Data`` plus the per-tick state, shared by the tasks of one controller."""

    def __init__(self, robot, dt: float) -> None:
        self.robot = robot
        self.model = robot.model
        self.data = self.model.createData()
        self.dt = float(dt)
        self.nv = robot.nv
        self.na = robot.na
        self.q = robot.q_home.copy()
        self.v = np.zeros(robot.nv)
        self.t = 0.0
        #: latest sensor readings passed to ``Controller.step`` (``None`` if none)
        self.sensors = None
        #: wrench the robot applies to the environment ``[f; m]`` (world axes, moment about the
        #: tool frame origin), from the wrist F/T sensor; ``None`` until a reading arrives
        self.wrench: np.ndarray | None = None
        #: ticks since the last valid wrench reading (0 = fresh)
        self.wrench_stale = 0
        self.M = np.zeros((self.nv, self.nv))
        self.h = np.zeros(self.nv)
        #: viscous joint damping of the description (URDF ``<dynamics damping>``), also
        #: simulated by MuJoCo; it is part of ``h`` so that inverse dynamics cancels it
        self.damping = np.array(self.model.damping, dtype=float)
        self._has_damping = bool(np.any(self.damping != 0.0))
        self._tick = 0
        self._com_tick = self._momentum_tick = -1

    def update(self, q: np.ndarray, v: np.ndarray, sensors=None) -> None:
        """The one pinocchio pass of the tick."""
        model, data = self.model, self.data
        self.q = q
        self.v = v
        self.sensors = sensors
        pin.computeAllTerms(model, data, q, v)
        self.M = data.M  # computeAllTerms fills the full symmetric matrix (pinocchio ≥ 3)
        self.h = data.nle + self.damping * v if self._has_damping else data.nle
        self._tick += 1

    # ------------------------------------------------------------- centre of mass, momentum
    # computeAllTerms already holds c, ċ, J_com, the centroidal momentum matrix A_G and the
    # zero-q̈ accelerations of every body; the drifts below reuse them (no second pass).
    def com(self) -> np.ndarray:
        """Centre of mass ``c`` [m], world frame."""
        return self.data.com[0]

    def com_velocity(self) -> np.ndarray:
        """``ċ = J_com v`` [m/s]."""
        return self.data.vcom[0]

    def com_jacobian(self) -> np.ndarray:
        """3 × nv ``J_com`` with ``ċ = J_com v``."""
        return self.data.Jcom

    def com_drift(self) -> np.ndarray:
        """``J̇_com v``: CoM acceleration at ``q̈ = 0`` [m/s²] (computed once per tick)."""
        if self._com_tick != self._tick:
            pin.centerOfMass(self.model, self.data, pin.KinematicLevel.ACCELERATION, False)
            self._com_tick = self._tick
        return self.data.acom[0]

    def centroidal_matrix(self) -> np.ndarray:
        """6 × nv centroidal momentum matrix ``A_G``: ``h_G = A_G v = [m ċ; k_G]`` (linear; angular
        about the CoM), world axes."""
        return self.data.Ag

    def centroidal_momentum(self) -> np.ndarray:
        """``h_G = [m ċ; k_G]`` (6)."""
        return self.data.hg.vector

    def centroidal_drift(self) -> np.ndarray:
        """``Ȧ_G v``: rate of centroidal momentum at ``q̈ = 0`` (6, computed once per tick)."""
        if self._momentum_tick != self._tick:
            self._dhg = pin.computeCentroidalMomentumTimeVariation(self.model, self.data).vector
            self._momentum_tick = self._tick
        return self._dhg

    # ------------------------------------------------------------- frames
    def frame_placement(self, frame_id: int) -> pin.SE3:
        """World placement ``oMf`` of the frame (updated from the joint placements of this tick)."""
        return pin.updateFramePlacement(self.model, self.data, frame_id)

    def frame_jacobian(self, frame_id: int) -> np.ndarray:
        """6 × nv Jacobian ``J`` with ``[v; ω] = J v`` in world axes at the frame origin."""
        J = pin.getFrameJacobian(self.model, self.data, frame_id, _LWA)
        if self.nv == 1:  # eigenpy returns a 6 × 1 matrix as a flat (6,) array
            J = J.reshape(6, 1)
        return J

    def frame_drift(self, frame_id: int) -> np.ndarray:
        """``J̇ v`` (6): classical acceleration of the frame origin at ``q̈ = 0``, world axes."""
        return pin.getFrameClassicalAcceleration(self.model, self.data, frame_id, _LWA).vector

    def frame_velocity(self, frame_id: int) -> np.ndarray:
        """Twist ``[v; ω]`` of the frame, world axes at its origin."""
        return pin.getFrameVelocity(self.model, self.data, frame_id, _LWA).vector
