"""Robot loading: one description → a pinocchio model (and, when a simulation asks, a MuJoCo model), plus scenes.

>>> import robots
>>> panda = robots.load("panda")
>>> panda.model.nv, panda.mj_model.nu
(7, 7)

The controller side (``robots.load``, :class:`Robot`) needs pinocchio only; MuJoCo is imported
when a MuJoCo model or a scene is used (:mod:`robots.mujoco_model`, :mod:`robots.scene`).
"""

from typing import TYPE_CHECKING

from .catalog import available, load
from .loaders import DescriptionError, URDFError, from_urdf, srdf_pose
from .mjcf import MJCFError, check_against_mujoco, from_mjcf
from .robot import ContactSphere, Foot, Robot

if TYPE_CHECKING:  # the simulation-side names (imported on first use, see _LAZY), for type checkers and the docs
    from .mujoco_model import MujocoRobot
    from .scene import (
        BoxObstacle,
        CapsuleObstacle,
        CompliantSurface,
        Ground,
        MeshObstacle,
        RobotShapes,
        SphereObstacle,
        slanted_plane,
        table,
        wall,
    )

__all__ = [
    "load",
    "available",
    "from_urdf",
    "from_mjcf",
    "srdf_pose",
    "check_against_mujoco",
    "DescriptionError",
    "URDFError",
    "MJCFError",
    "Robot",
    "Foot",
    "MujocoRobot",
    "ContactSphere",
    "Ground",
    "CompliantSurface",
    "table",
    "wall",
    "slanted_plane",
    "SphereObstacle",
    "BoxObstacle",
    "CapsuleObstacle",
    "MeshObstacle",
    "RobotShapes",
]

# simulation-side names, imported on first use (PEP 562): they need MuJoCo
_LAZY = {"MujocoRobot": "mujoco_model", "Ground": "scene", "CompliantSurface": "scene", "table": "scene",
         "wall": "scene", "slanted_plane": "scene", "SphereObstacle": "scene", "MeshObstacle": "scene",
         "BoxObstacle": "scene", "CapsuleObstacle": "scene",
         "RobotShapes": "scene"}


def __getattr__(name: str):
    module = _LAZY.get(name)
    if module is None:
        raise AttributeError(f"module 'robots' has no attribute {name!r}")
    import importlib

    value = getattr(importlib.import_module(f".{module}", __name__), name)
    globals()[name] = value
    return value
