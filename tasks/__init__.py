"""Task families, one per module: each writes rows of the QP over ``x = [q̈, τ, λ]``."""

from .base import Constraint, Task
from .collision import (Box, Capsule, CollisionAvoidance, Mesh, Shape, Sphere, link_capsules, robot_shapes,
                        self_collision_pairs)
from .com import CoMTask
from .contact import Contact, PointContact, SurfaceContact
from .force import ContactForceTask, ForceTask
from .frame import FrameTask, OrientationTask, PositionTask
from .hybrid import HybridTask
from .impedance import ImpedanceTask, JointImpedanceTask, StiffnessTask
from .limits import JointPositionLimit, JointVelocityLimit, TorqueLimit, TorqueRateLimit
from .momentum import MomentumTask
from .posture import PostureTask

__all__ = [
    "Task",
    "Constraint",
    "Contact",
    "PointContact",
    "SurfaceContact",
    "FrameTask",
    "PositionTask",
    "OrientationTask",
    "PostureTask",
    "CoMTask",
    "MomentumTask",
    "ForceTask",
    "ContactForceTask",
    "HybridTask",
    "ImpedanceTask",
    "StiffnessTask",
    "JointImpedanceTask",
    "JointPositionLimit",
    "JointVelocityLimit",
    "TorqueLimit",
    "TorqueRateLimit",
    "CollisionAvoidance",
    "Shape",
    "Sphere",
    "Capsule",
    "Box",
    "Mesh",
    "link_capsules",
    "robot_shapes",
    "self_collision_pairs",
]
