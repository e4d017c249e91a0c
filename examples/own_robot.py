"""Your own arm from a URDF or MJCF file: the README's reach stack with the tool on a 3 cm circle, in MuJoCo.

    python examples/own_robot.py                       # the arms of example-robot-data below, and an MJCF one
    python examples/own_robot.py my_arm.urdf --tool tool0 --q-home 0 -1.3 1.6 -1.87 -1.57 0
    python examples/own_robot.py my_arm.xml --tool hand  # an MJCF file

``robots.from_urdf`` / ``robots.from_mjcf`` give the robot the controller and MuJoCo both use (one
description, checked against MuJoCo at load, its notes printed: Coulomb friction removed, continuous
joints, locked joints, meshes MuJoCo cannot decode). Printed per arm: the tool's RMS
position error after the first second (MuJoCo's body position against the reference) and the median
compiled tick.
"""

from __future__ import annotations

import argparse
import os

import numpy as np

import osc
import robots
import tasks
from osc.validation.harness import Simulation, run_closed_loop

#: arms of example-robot-data: (URDF path inside it, tool frame, joints locked at 0, a start posture)
ARMS = {
    "panda": ("panda_description/urdf/panda.urdf", "panda_hand_tcp", ["panda_finger_joint1", "panda_finger_joint2"],
              [0.0, -0.785398, 0.0, -2.356194, 0.0, 1.570796, 0.785398]),
    "ur3": ("ur_description/urdf/ur3_robot.urdf", "tool0", [], [0.0, -1.3, 1.6, -1.87, -1.57, 0.0]),
    "ur10": ("ur_description/urdf/ur10_robot.urdf", "tool0", [], [0.0, -1.3, 1.6, -1.87, -1.57, 0.0]),
    "xarm7": ("xarm_description/urdf/xarm7.urdf", "link_eef", [], [0.0, 0.0, 0.0, 1.0, 0.0, 1.0, 0.0]),
    "z1": ("z1_description/urdf/z1.urdf", "gripperStator", ["jointGripper"], [0.0, 1.2, -1.2, 0.0, 0.0, 0.0]),
    "kinova": ("kinova_description/robots/kinova.urdf", "j2s6s200_end_effector", [], [4.8, 2.9, 1.0, 4.2, 1.4, 1.3]),
    "so100": ("so_arm_description/urdf/so100.urdf", "jaw", ["gripper"], [0.0, 1.6, -1.4, 0.6, 0.0]),
}

#: an MJCF model: the Panda of example-robot-data as MuJoCo exports it (motors with ctrlrange, armature)
MJCF_ARMS = {"panda-mjcf": (os.path.join(os.path.dirname(os.path.abspath(__file__)), "models", "panda.xml"),
                            "panda_hand_tcp", ARMS["panda"][3])}

RADIUS = 0.03  # [m]
OMEGA = np.pi  # [rad/s]: one turn in 2 s


def track_circle(robot, duration: float = 3.0, settle: float = 1.0) -> dict:
    """Run the reach stack on ``robot`` (tool on a ``RADIUS`` circle in the world y–z plane through its start
    position); the tool's RMS error after ``settle`` [m], its largest error then [m] and the median tick [s]."""
    tool = tasks.FrameTask(robot.tool_frame, kp=100.0, kd=20.0)
    ctrl = osc.Controller(robot, [tool, tasks.PostureTask(kp=10.0, weight=1e-3), tasks.TorqueLimit()])
    start = tool.reference.translation.copy()

    def reference(t):
        s, c = np.sin(OMEGA * t), np.cos(OMEGA * t)
        return (start + RADIUS * np.array([0.0, s, c - 1.0]), RADIUS * OMEGA * np.array([0.0, c, -s]),
                -RADIUS * OMEGA**2 * np.array([0.0, s, c]))

    def move(t, _ctrl):
        tool.set_position_reference(*reference(t))

    sim = Simulation(robot, [])
    body = robot.tool_frame

    def record(s, _res):
        return {"tool": s.data.body(body).xpos.copy()}

    log = run_closed_loop(sim, ctrl, duration, hook=move, record=record)
    after = log.t >= settle
    err = np.linalg.norm(log.extra["tool"][after] - np.array([reference(t)[0] for t in log.t[after]]), axis=1)
    return {"rms": float(np.sqrt(np.mean(err**2))), "max": float(err.max()), "tick": float(np.median(log.t_total))}


def load_arm(name: str) -> robots.Robot:
    """An arm of :data:`ARMS` (from its URDF file, :func:`robots.from_urdf`) or :data:`MJCF_ARMS` (from its MJCF
    file, :func:`robots.from_mjcf`)."""
    from robots.urdf import example_robot_data_dir

    if name in MJCF_ARMS:
        path, tool, q_home = MJCF_ARMS[name]
        return robots.from_mjcf(path, tool_frame=tool, q_home=q_home, name=name)
    path, tool, locked, q_home = ARMS[name]
    return robots.from_urdf(os.path.join(example_robot_data_dir(), path), tool_frame=tool, locked_joints=locked,
                            q_home=q_home, name=name)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("urdf", nargs="?", help="a URDF (.urdf) or MJCF (.xml) file (default: the example arms)")
    ap.add_argument("--tool", help="tool frame (default: the end of the longest chain)")
    ap.add_argument("--lock", nargs="*", default=[], help="joints to weld at 0 (grippers)")
    ap.add_argument("--q-home", nargs="*", type=float, help="start posture (default: zeros within the limits)")
    args = ap.parse_args(argv)
    if args.urdf and args.urdf.endswith(".xml"):
        arms = {os.path.basename(args.urdf): robots.from_mjcf(args.urdf, tool_frame=args.tool, q_home=args.q_home)}
    elif args.urdf:
        arms = {os.path.basename(args.urdf): robots.from_urdf(args.urdf, tool_frame=args.tool, locked_joints=args.lock,
                                                              q_home=args.q_home)}
    else:
        arms = {name: load_arm(name) for name in [*ARMS, *MJCF_ARMS]}
    print(f"{'arm':<10} {'joints':>6} {'tool RMS after 1 s':>20} {'max':>10} {'median tick':>12}")
    worst = 0.0
    for name, robot in arms.items():
        m = track_circle(robot)
        worst = max(worst, m["rms"])
        print(f"{name:<10} {robot.na:>6} {m['rms'] * 1e3:>17.3f} mm {m['max'] * 1e3:>7.3f} mm "
              f"{m['tick'] * 1e6:>9.1f} µs")
    return 0 if worst < 1e-3 else 1


if __name__ == "__main__":
    raise SystemExit(main())
