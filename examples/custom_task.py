"""Your own task and constraint in a stack, run in MuJoCo.

Two user classes beside the library's tasks, each a few lines of numpy:

* ``ElbowTarget`` (a cost, 1 row on q̈): drive one joint to a target with a critically damped PD,
  ``q̈_j = k_p (q_t − q_j) − 2 √k_p q̇_j``;
* ``ToolAbove`` (a constraint, 1 row on q̈): keep the tool above a height, as a bound on its
  vertical acceleration for the coming ``T`` seconds,
  ``z̈ = J_z q̈ + (J̇ v)_z ≥ 2 (z_min − z − ż T) / T²``.

The controller calls their ``compute(rd)`` from its compiled tick for their rows only: the rest
of the stack stays compiled: a 1-row user task adds about 1 µs to the README reach stack (5.8 against
4.7 µs, ``ctrl.step`` timed back to back on one pinned core). The median tick printed at the end is
this closed loop's, with both user tasks and the reference hook.
"""
import numpy as np

import osc
import robots
import tasks
from osc.validation.harness import Simulation, run_closed_loop


class ElbowTarget(tasks.Task):
    """Drive joint ``joint`` to ``target`` [rad]: one cost row ``q̈_j = k_p e − 2 √k_p q̇_j``, e = target − q_j."""

    def __init__(self, joint: str, target: float, kp: float = 50.0, weight: float = 10.0):
        super().__init__(name=f"elbow-target:{joint}", weight=weight)
        self.joint, self.target, self.kp = joint, float(target), float(kp)
        self.kd = 2.0 * np.sqrt(self.kp)
        self.dim = 1
        self.constant_jacobian = True  # A_qdd never changes: the controller reads it once

    def bind(self, robot, dt):
        self.j = robot.joint_index(self.joint)
        self.A_qdd = np.zeros((1, robot.nv))
        self.A_qdd[0, self.j] = 1.0
        self.b = np.zeros(1)
        self.error = np.zeros(1)

    def compute(self, rd):
        e = self.target - rd.q[self.j]
        self.error[0] = e
        self.b[0] = self.kp * e - self.kd * rd.v[self.j]


class ToolAbove(tasks.Constraint):
    """Keep ``frame`` above the height ``z_min`` [m]: ``z̈ ≥ 2 (z_min − z − ż T) / T²``."""

    def __init__(self, frame: str, z_min: float, horizon: float = 0.05):
        super().__init__(name=f"above:{frame}")
        self.frame, self.z_min, self.T = frame, float(z_min), float(horizon)
        self.dim = 1

    def bind(self, robot, dt):
        self.fid = robot.frame_id(self.frame)
        self.A_qdd = np.zeros((1, robot.nv))
        self.lower, self.upper = np.zeros(1), np.full(1, np.inf)

    def compute(self, rd):
        J = rd.frame_jacobian(self.fid)
        z = rd.frame_placement(self.fid).translation[2]
        zdot = J[2] @ rd.v
        self.A_qdd[0] = J[2]
        T = self.T
        self.lower[0] = 2.0 * (self.z_min - z - zdot * T) / T**2 - rd.frame_drift(self.fid)[2]


panda = robots.load("panda")
tool = tasks.PositionTask("panda_hand_tcp", kp=100.0, weight=10.0)
floor = ToolAbove("panda_hand_tcp", z_min=0.45)
elbow = ElbowTarget("panda_joint3", panda.q_home[2] + 0.3, weight=1.0)  # in the arm's redundancy
ctrl = osc.Controller(panda, [tool, elbow, floor, tasks.PostureTask(weight=1e-3), tasks.TorqueLimit(),
                              tasks.TorqueRateLimit()])
start = tool.reference  # the tool's placement at q_home (the default reference, set when the controller binds it)


def dip(t, _ctrl):  # the tool reference dips 10 cm below the floor of the constraint
    depth = 0.1 * np.sin(np.pi * min(t, 1.0) / 2.0)
    tool.set_position_reference(start.translation - np.array([0.0, 0.0, depth]))


sim = Simulation(panda, [robots.Ground()])
log = run_closed_loop(sim, ctrl, duration=2.0, hook=dip,
                      record=lambda s, res: {"z": s.data.body("panda_hand_tcp").xpos[2]})
print(ctrl.status())
print(f"start height {start.translation[2]:.3f} m, reference down to {start.translation[2] - 0.1:.3f} m, "
      f"floor {floor.z_min:.3f} m: lowest tool height in MuJoCo {log.extra['z'].min():.4f} m, "
      f"final {log.extra['z'][-1]:.4f} m")
print(f"joint 3 moved {log.q[-1][2] - panda.q_home[2]:+.3f} rad (target +0.300)")
print(f"median tick {np.median(log.t_total) * 1e6:.1f} µs")
