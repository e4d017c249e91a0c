"""The README example: a Panda tool tracking a circle, run in MuJoCo."""
import numpy as np

import osc
import robots
import tasks
from osc.validation.harness import Simulation, run_closed_loop

panda = robots.load("panda")
tool = tasks.FrameTask("panda_hand_tcp", kp=100.0, kd=20.0)
stack = [tool, tasks.PostureTask(kp=10.0, weight=1e-3), tasks.TorqueLimit(), tasks.TorqueRateLimit()]
ctrl = osc.Controller(panda, stack)

start = tool.reference


def move(t, _ctrl):
    s, c, w = np.sin(np.pi * t), np.cos(np.pi * t), np.pi
    p = start.translation + 0.05 * np.array([0.0, s, c - 1.0])
    tool.set_position_reference(p, 0.05 * w * np.array([0.0, c, -s]), -0.05 * w**2 * np.array([0.0, s, c]))


sim = Simulation(panda, [robots.Ground()])
log = run_closed_loop(sim, ctrl, duration=2.0, hook=move)
print(ctrl.status())
print("median tick %.1f µs" % (np.median(log.t_total) * 1e6))
