"""The robot catalogue behind :func:`robots.load`."""

from __future__ import annotations

from typing import Callable

import numpy as np

from .descriptions import cartesian2d_urdf, slider1d_urdf
from .robot import ContactSphere, Robot
from .urdf import lock_joints, read_example_robot_urdf, strip_geometry

__all__ = ["load", "available"]

TOOL_RADIUS = 0.01  # [m] contact sphere of the arms' tools


def _panda(**kw) -> Robot:
    """Franka Emika Panda from example-robot-data: 7 arm joints, both finger joints welded shut.

    Tool frame ``panda_hand_tcp`` (between the fingertips, z along the fingers) is the
    centre of a 1 cm contact sphere; the wrist F/T sensor sits at the flange ``panda_link8``
    (the hand, 0.76 kg, is beyond it and is compensated).
    """
    _no_kwargs("panda", kw)
    urdf = read_example_robot_urdf("panda_description/urdf/panda.urdf")
    urdf = strip_geometry(lock_joints(urdf, ["panda_finger_joint1", "panda_finger_joint2"]))
    return Robot(
        "panda",
        urdf,
        tool_frame="panda_hand_tcp",
        q_home=[0.0, -0.785398, 0.0, -2.356194, 0.0, 1.570796, 0.785398],
        contact_spheres=[ContactSphere("panda_hand_tcp", TOOL_RADIUS)],
        ft_sensor_link="panda_link8",
        description="Franka Emika Panda (example-robot-data), fingers fixed",
    )


def _ur5(**kw) -> Robot:
    """Universal Robots UR5 from example-robot-data (``ur5_robot.urdf``), tool frame ``tool0``."""
    _no_kwargs("ur5", kw)
    urdf = strip_geometry(read_example_robot_urdf("ur_description/urdf/ur5_robot.urdf"))
    return Robot(
        "ur5",
        urdf,
        tool_frame="tool0",
        q_home=[0.0, -1.3, 1.6, -1.87, -1.57, 0.0],
        contact_spheres=[ContactSphere("tool0", TOOL_RADIUS)],
        ft_sensor_link="tool0",
        description="Universal Robots UR5 (example-robot-data)",
    )


def _slider1d(mass: float = 1.0, **kw) -> Robot:
    """Seed 001's 1-DOF robot: mass ``mass`` [kg] on the prismatic joint ``x`` (world x)."""
    _no_kwargs("slider1d", kw)
    return Robot(
        "slider1d",
        slider1d_urdf(mass=mass),
        tool_frame="tool",
        q_home=[0.0],
        contact_spheres=[ContactSphere("tool", 0.02)],
        ft_sensor_link="tool",
        description=f"1-DOF point mass m = {mass} kg on a prismatic joint along world x",
    )


def _cartesian2d(m1: float = 1.0, m2: float = 1.0, **kw) -> Robot:
    """Seed 001's 2-DOF Cartesian robot (joint order ``[q2 (z, vertical), q1 (x)]``)."""
    _no_kwargs("cartesian2d", kw)
    return Robot(
        "cartesian2d",
        cartesian2d_urdf(m1=m1, m2=m2),
        tool_frame="tool",
        q_home=[0.0, 0.0],
        contact_spheres=[ContactSphere("tool", 0.02)],
        ft_sensor_link="tool",
        description=f"2-DOF Cartesian robot, m1 = {m1} kg (x stage), m2 = {m2} kg (z carriage)",
    )


_CATALOG: dict[str, Callable[..., Robot]] = {
    "panda": _panda,
    "ur5": _ur5,
    "slider1d": _slider1d,
    "cartesian2d": _cartesian2d,
}


def _no_kwargs(name: str, kw: dict) -> None:
    if kw:
        raise TypeError(f"robot {name!r} takes no parameter(s) {sorted(kw)}")


def available() -> list[str]:
    """Names accepted by :func:`load`."""
    return sorted(_CATALOG)


def load(name: str, **params) -> Robot:
    """Load robot ``name`` (see :func:`available`); ``params`` go to its builder (e.g. ``mass=2.0``).

    Returns a :class:`~robots.robot.Robot` holding the pinocchio model and building MuJoCo
    models from the same URDF text.
    """
    try:
        builder = _CATALOG[name]
    except KeyError:
        import difflib

        close = difflib.get_close_matches(str(name), _CATALOG, n=3)
        hint = f" (did you mean {', '.join(close)}?)" if close else ""
        raise KeyError(f"unknown robot {name!r}{hint}; available: {', '.join(available())}") from None
    robot = builder(**params)
    assert np.all(np.isfinite(robot.effort_limit))
    return robot
