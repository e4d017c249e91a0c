"""The Unitree G1 walks 60 cm in MuJoCo: footsteps, the pendulum's CoM, swing feet, contact ramps, one QP."""
import numpy as np
import pinocchio as pin

import osc
import robots
import tasks
from osc.validation.harness import Simulation, resting_start, run_closed_loop
from osc.walking import Walker, WalkingPattern, plan_walk

g1 = robots.load("g1")
soles = [tasks.SurfaceContact(f.frame, 0.8 * f.half_length, 0.8 * f.half_width, mu=0.3, f_min=5.0, kp=10.0)
         for f in g1.feet]                                                  # CoP bounds 80 % of the sole
forces = [tasks.ContactForceTask(c, weight=1e-5) for c in soles]
com, base = tasks.CoMTask(kp=40.0), tasks.OrientationTask("pelvis", kp=40.0)
feet = [tasks.FrameTask(f.frame, kp=400.0, weight=1e-3) for f in g1.feet]
ctrl = osc.Controller(g1, [*soles, *forces, com, base, *feet, tasks.PostureTask(weight=1e-3), tasks.TorqueLimit()],
                      solver=osc.ProxQPSolver(eps_infeasible=1e-10))  # no false "infeasible" at a touch-down

sim = Simulation(g1, [robots.Ground(cone="elliptic", impratio=10.0, solimp=(0.99, 0.99, 0.001, 0.5, 2.0))])
q0 = resting_start(sim)                                                     # at rest on the floor
data = g1.model.createData()
pin.framesForwardKinematics(g1.model, data, q0)
start = [(*data.oMf[g1.frame_id(f.frame)].translation[:2], 0.0, 0.0) for f in g1.feet]   # x, y, z, yaw
steps = plan_walk(start, distance=0.6, step_length=0.12, t_single=0.63, t_double=0.27, t_start=1.0)
walk = WalkingPattern(start, steps, pin.centerOfMass(g1.model, data, q0), dt=ctrl.dt, height=0.05)
hook = Walker(walk, com, feet, soles, g1.mass * 9.81, base=base, forces=forces)

log = run_closed_loop(sim, ctrl, walk.duration, hook=hook)
print(f"{len(steps)} steps: the pelvis moved {sim.data.qpos[0] - q0[0]:.3f} m forward "
      f"(plan {np.mean([f[0] for f in walk.final_placements]) - np.mean([f[0] for f in start]):.3f} m), "
      f"median tick {np.median(log.t_total) * 1e6:.0f} µs, {int(np.sum(log.fallback > 0))} fallback ticks")
