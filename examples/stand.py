#!/usr/bin/env python
"""Whole-body balance in a few lines: Talos on two sole contacts sways its CoM ±3 cm at 0.5 Hz.

    python examples/stand.py

The same stack as ``osc validate talos-stand``, written out with the public API: one rigid
6-D contact per sole (friction pyramid μ = 0.3, CoP and yaw bounds), a regularisation of the
sole wrenches, a CoM task with feedforward, the pelvis kept upright, a weak joint posture and
the torque limits; MuJoCo runs the same robot on its floor.
"""
import numpy as np

import osc
import robots
import tasks
from osc.validation.harness import Simulation, run_closed_loop
from osc.validation.harness import resting_start

talos = robots.load("talos")
soles = [tasks.SurfaceContact(f.frame, f.half_length, f.half_width, mu=0.3, f_min=5.0, kp=10.0) for f in talos.feet]
wrench_reg = [tasks.ContactForceTask(c, weight=1e-5, scale=np.sqrt([1, 1, 1e-3, 2, 2, 2])) for c in soles]
com = tasks.CoMTask(kp=10.0)
stack = [*soles, *wrench_reg, com, tasks.OrientationTask("base_link", kp=10.0),
         tasks.PostureTask(kp=10.0, weight=1e-3), tasks.TorqueLimit()]
ctrl = osc.Controller(talos, stack)

c0 = com.c_ref.copy()
w, A = np.pi, 0.03                                   # 0.5 Hz, 3 cm


def sway(t, _ctrl):
    s = min(t, 1.0) ** 2 * (3 - 2 * min(t, 1.0))     # amplitude eased in over 1 s
    y = np.array([0.0, 1.0, 0.0])
    # (the easing's own derivatives are left out of the feedforward during the first second;
    # osc.validation.scenarios.stand.sway has the exact ones)
    com.set_reference(c0 + A * s * np.sin(w * t) * y, A * s * w * np.cos(w * t) * y,
                      -A * s * w * w * np.sin(w * t) * y)


sim = Simulation(talos, [robots.Ground(cone="elliptic", impratio=10.0)])
resting_start(sim)                                   # start at rest on MuJoCo's soft floor
log = run_closed_loop(sim, ctrl, duration=3.0, hook=sway)
late = log.after(1.5)
print(ctrl.status())
print(f"CoM error (controller's view) after 1.5 s: rms {np.sqrt(np.mean(log.task_errors['com'][late] ** 2)) * 1e3:.2f} mm")
print(f"sole forces at the end: {[round(float(c.normal_force(c.last_lambda)), 1) for c in soles]} N "
      f"(weight {talos.mass * 9.81:.1f} N); median tick {np.median(log.t_total) * 1e6:.0f} µs")
