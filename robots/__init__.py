"""Robot loading: one description → a pinocchio model and a MuJoCo model, plus scenes.

>>> import robots
>>> panda = robots.load("panda")
>>> panda.model.nv, panda.mj_model.nu
(7, 7)
"""

from .catalog import available, load
from .robot import ContactSphere, MujocoRobot, Robot
from .scene import CompliantSurface, Ground, slanted_plane, table, wall

__all__ = [
    "load",
    "available",
    "Robot",
    "MujocoRobot",
    "ContactSphere",
    "Ground",
    "CompliantSurface",
    "table",
    "wall",
    "slanted_plane",
]
