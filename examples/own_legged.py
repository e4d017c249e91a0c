#!/usr/bin/env python
"""A legged robot the catalogue does not have, from its URDF: the Unitree Go1 of example-robot-data stands on
its four feet (found from the description's foot spheres) and sways its CoM ±2 cm at 0.5 Hz, in MuJoCo.

    python examples/own_legged.py [URDF SRDF STATE]      # default: go1.urdf, go1.srdf, "standing"

Printed: the model notes, the CoM tracking error against MuJoCo's own CoM after the first second, the feet's
load and the median compiled tick.
"""
import os
import sys

import mujoco
import numpy as np

import osc
import robots
import tasks
from osc.validation.harness import Simulation, resting_start, run_closed_loop
from robots.urdf import example_robot_data_dir

if len(sys.argv) == 4:
    urdf, srdf, state = sys.argv[1:]
else:
    urdf = os.path.join(example_robot_data_dir(), "go1_description/urdf/go1.urdf")
    srdf, state = os.path.join(example_robot_data_dir(), "go1_description/srdf/go1.srdf"), "standing"
robot = robots.from_urdf(urdf, floating_base=True, feet="auto", q_home=robots.srdf_pose(urdf, srdf, state))

feet = [tasks.PointContact(f.frame, radius=f.radius, mu=0.5, f_min=2.0, kp=10.0) if f.kind == "point" else
        tasks.SurfaceContact(f.frame, f.half_length, f.half_width, mu=0.5, f_min=2.0, kp=10.0) for f in robot.feet]
regularisation = [tasks.ContactForceTask(c, weight=1e-5) for c in feet]
com = tasks.CoMTask(kp=10.0)
base = robot.model.frames[2].name  # the root link
stack = [*feet, *regularisation, com, tasks.OrientationTask(base, kp=10.0),
         tasks.PostureTask(kp=10.0, weight=1e-3), tasks.TorqueLimit()]
ctrl = osc.Controller(robot, stack)

sim = Simulation(robot, [robots.Ground(cone="elliptic", impratio=10.0)])
resting_start(sim)                                    # at rest on MuJoCo's soft floor
c0 = com.c_ref.copy()
w, A, y = np.pi, 0.02, np.array([0.0, 1.0, 0.0])     # 0.5 Hz, 2 cm, sideways


def reference(t):
    s = min(t, 1.0) ** 2 * (3 - 2 * min(t, 1.0))      # eased in over 1 s (feedforward of the steady sway)
    return c0 + A * s * np.sin(w * t) * y, A * s * w * np.cos(w * t) * y, -A * s * w * w * np.sin(w * t) * y


root = sim.model.jnt_bodyid[mujoco.mj_name2id(sim.model, mujoco.mjtObj.mjOBJ_JOINT, "root_joint")]
log = run_closed_loop(sim, ctrl, duration=3.0, hook=lambda t, _c: com.set_reference(*reference(t)),
                      record=lambda s, _r: {"com": s.data.subtree_com[root].copy()})
late = log.t >= 1.0
err = log.extra["com"][late] - np.array([reference(t)[0] for t in log.t[late]])
print(f"{robot.name}: {robot.na} joints, {robot.mass:.1f} kg, feet {[f.frame for f in robot.feet]}")
print(f"CoM error (MuJoCo's CoM) after 1 s: rms {np.sqrt(np.mean(np.sum(err**2, axis=1))) * 1e3:.2f} mm, "
      f"max {np.max(np.linalg.norm(err, axis=1)) * 1e3:.2f} mm")
print(f"feet load at the end: {sim.contact_wrench()[2]:.1f} N (weight {robot.mass * 9.81:.1f} N); "
      f"median tick {np.median(log.t_total) * 1e6:.0f} µs")
