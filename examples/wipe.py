"""Hybrid force/position control: press 10 N on a table and slide along x, in MuJoCo."""
import numpy as np
import pinocchio as pin

import osc
import robots
import tasks
from osc.validation.harness import Simulation, run_closed_loop
from robots.ik import solve_posture

panda = robots.load("panda")
down = np.diag([1.0, -1.0, -1.0])                       # tool z axis pointing down
start = pin.SE3(down, np.array([0.5, 0.0, 0.31]))        # 1 cm above the table
q0 = solve_posture(panda, "panda_hand_tcp", start)        # mink IK

# force along the task frame's z (= world −z, into the table), position along its x and y
wipe = tasks.HybridTask("panda_hand_tcp", force_axis=2, rotation=down, f_d=10.0, kp=400.0)
wipe.set_orientation_reference(down)
ctrl = osc.Controller(panda, [wipe, tasks.PostureTask(reference=q0), tasks.TorqueLimit(), tasks.TorqueRateLimit()])

table = robots.table(0.30, center=(0.5, 0.0), stiffness=5000.0, friction=0.2)
sim = Simulation(panda, [table], q0=q0)


def slide(t, _ctrl):  # after 1 s, slide 5 cm along +x at 2.5 cm/s
    x = 0.5 + 0.025 * min(max(t - 1.0, 0.0), 2.0)
    wipe.set_reference([x, 0.0, 0.30], [0.025 if 1.0 < t < 3.0 else 0.0, 0.0, 0.0])


log = run_closed_loop(sim, ctrl, duration=3.5, hook=slide)  # F/T readings passed automatically
print(ctrl.status())
print("table force over the last second: %.3f ± %.3f N" % (log.surface_force[-1000:, 0].mean(),
                                                          log.surface_force[-1000:, 0].std()))
