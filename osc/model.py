"""The robot model of the compiled core, made from a pinocchio model.

:func:`kinematics` rebuilds the pinocchio model inside ``osc._core`` from its parameters (joints,
placements, inertias, frames, damping, armature, gravity), so the compiled core shares no object
with the Python pinocchio and works with whichever pinocchio is installed at run time. Frame ids
are the same on both sides.
"""

from __future__ import annotations

import numpy as np

from . import _core

__all__ = ["JOINT_TYPES", "kinematics", "model_sizes"]

#: pinocchio joint short names the compiled core knows
JOINT_TYPES = {"JointModelRX": 0, "JointModelRY": 1, "JointModelRZ": 2, "JointModelPX": 3, "JointModelPY": 4,
               "JointModelPZ": 5, "JointModelFreeFlyer": 6, "JointModelRevoluteUnaligned": 7,
               "JointModelPrismaticUnaligned": 8, "JointModelRUBX": 9, "JointModelRUBY": 10, "JointModelRUBZ": 11}


def kinematics(model) -> "_core.Kinematics":
    """A ``_core.Kinematics`` with the joints, inertias, frames, damping, armature and gravity of the
    pinocchio ``model``; ``ValueError`` naming a joint whose type it does not know."""
    joints = []
    for i in range(1, model.njoints):
        jm = model.joints[i]
        kind = jm.shortname()
        if kind not in JOINT_TYPES:
            raise ValueError(f"joint {model.names[i]!r} is of type {kind}, which the controller does not support "
                             f"(supported: {', '.join(sorted(JOINT_TYPES))})")
        s = _core.JointSpec()
        s.type = JOINT_TYPES[kind]
        if kind in ("JointModelRevoluteUnaligned", "JointModelPrismaticUnaligned"):
            s.axis = np.array(jm.extract().axis, dtype=float)
        s.parent = int(model.parents[i])
        M = model.jointPlacements[i]
        s.R, s.p = np.array(M.rotation), np.array(M.translation)
        Y = model.inertias[i]
        s.mass, s.lever, s.inertia = float(Y.mass), np.array(Y.lever), np.array(Y.inertia)
        s.name = model.names[i]
        joints.append(s)
    frames = []
    for f in model.frames:
        s = _core.FrameSpec()
        s.name, s.parent_joint, s.parent_frame = f.name, int(f.parentJoint), int(f.parentFrame)
        s.R, s.p, s.type = np.array(f.placement.rotation), np.array(f.placement.translation), int(f.type)
        frames.append(s)
    return _core.Kinematics(joints, frames, np.array(model.damping, dtype=float),
                            np.array(model.armature, dtype=float), np.array(model.gravity.linear, dtype=float))


def model_sizes(robot) -> "_core.ModelSizes":
    """nq, nv, na, the base's nu = nv − na and nq_base = nq − na of a :class:`robots.Robot`."""
    s = _core.ModelSizes()
    s.nq, s.nv, s.na = int(robot.nq), int(robot.nv), int(robot.na)
    s.nu, s.nq_base = s.nv - s.na, s.nq - s.na
    return s
