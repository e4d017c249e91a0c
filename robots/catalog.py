"""The robot catalogue behind :func:`robots.load`."""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np

from .descriptions import cartesian2d_urdf, slider1d_urdf
from .loaders import from_urdf, srdf_pose
from .robot import ContactSphere, Foot, Robot
from .urdf import (
    add_frame,
    example_robot_data_dir,
    read_example_robot_urdf,
)

__all__ = ["available", "load"]

TOOL_RADIUS = 0.01  # [m] contact sphere of the arms' tools


def _panda(**kw) -> Robot:
    """Franka Emika Panda from example-robot-data: 7 arm joints, both finger joints welded shut.

    Tool frame ``panda_hand_tcp`` (between the fingertips, z along the fingers) is the
    centre of a 1 cm contact sphere; the wrist F/T sensor sits at the flange ``panda_link8``
    (the hand, 0.76 kg, is beyond it and is compensated). Torque-rate limit 1000 N·m/s per
    joint (libfranka's ``kMaxTorqueRate``).
    """
    _no_kwargs("panda", kw)
    return from_urdf(
        _erd("panda_description/urdf/panda.urdf"),
        name="panda",
        tool_frame="panda_hand_tcp",
        locked_joints=["panda_finger_joint1", "panda_finger_joint2"],
        q_home=[0.0, -0.785398, 0.0, -2.356194, 0.0, 1.570796, 0.785398],
        tool_radius=TOOL_RADIUS,
        ft_frame="panda_link8",
        # libfranka's kMaxTorqueRate: the interface rejects a commanded torque changing faster
        torque_rate_limit=1000.0,
        torque_rate_period=1e-3,  # checked on every 1 kHz command
        description="Franka Emika Panda (example-robot-data), fingers fixed",
        verbose=False,
        check=False,
    )


def _ur5(**kw) -> Robot:
    """Universal Robots UR5 from example-robot-data (``ur5_robot.urdf``), tool frame ``tool0``."""
    _no_kwargs("ur5", kw)
    return from_urdf(_erd("ur_description/urdf/ur5_robot.urdf"), name="ur5", tool_frame="tool0",
                     q_home=[0.0, -1.3, 1.6, -1.87, -1.57, 0.0], tool_radius=TOOL_RADIUS, ft_frame="tool0",
                     description="Universal Robots UR5 (example-robot-data)", verbose=False, check=False)


def _xarm7(**kw) -> Robot:
    """UFactory xArm7 from example-robot-data (7 joints, no gripper): tool frame and wrist F/T sensor at the
    flange ``link_eef`` (massless, fixed to ``link7``), a 1 cm contact sphere there; the URDF's Coulomb joint
    friction (1 N·m, which the controller's model lacks) removed, its viscous damping kept."""
    _no_kwargs("xarm7", kw)
    return from_urdf(_erd("xarm_description/urdf/xarm7.urdf"), name="xarm7", tool_frame="link_eef",
                     q_home=[0.0, 0.0, 0.0, 1.0, 0.0, 1.0, 0.0], tool_radius=TOOL_RADIUS, ft_frame="link_eef",
                     description="UFactory xArm7 (example-robot-data)", verbose=False, check=False)


def _slider1d(mass: float = 1.0, **kw) -> Robot:
    """A 1-DOF prismatic slider of mass ``mass`` [kg] on the joint ``x`` (world x): the textbook 1-DOF
    stiffness-control example (:func:`robots.descriptions.slider1d_urdf`), a 2 cm contact sphere at ``tool``."""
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
    """A 2-DOF Cartesian robot: a vertical joint ``q2`` (world z) carrying a carriage of mass ``m2`` [kg] and a
    horizontal joint ``q1`` (world x) carrying an effector of mass ``m1`` [kg] (joint order
    ``[q2 (z, vertical), q1 (x)]``, :func:`robots.descriptions.cartesian2d_urdf`); the textbook 2-DOF
    force-control example on a slanted surface, a 2 cm contact sphere at ``tool``."""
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


# ---------------------------------------------------------------- floating base


TALOS_FOOT = (0.10, 0.065)  # [m] half length, half width of Talos' sole (TSID's talos configuration)


def _talos(**kw) -> Robot:
    """PAL Talos (example-robot-data ``talos_reduced.urdf``, 32 joints + free flyer, 90.3 kg).

    Feet: the sole frames ``leg_left_sole_fix_joint`` / ``leg_right_sole_fix_joint`` (the
    frames TSID and the peers' benchmark use), 0.20 × 0.13 m soles; start posture: the SRDF
    ``half_sitting``. The URDF's Coulomb joint friction (1 N·m) is removed from the description
    (the controller's dynamics model has no dry friction); its viscous damping is kept.
    """
    _no_kwargs("talos", kw)
    path = _erd("talos_data/robots/talos_reduced.urdf")
    lx, ly = TALOS_FOOT
    feet = [Foot("leg_left_sole_fix_joint", "surface", lx, ly, body="left_sole_link"),
            Foot("leg_right_sole_fix_joint", "surface", lx, ly, body="right_sole_link")]
    return from_urdf(path, name="talos", floating_base=True, feet=feet, tool_frame="arm_left_7_link", tool_radius=0.0,
                     q_home=srdf_pose(path, _erd("talos_data/srdf/talos.srdf"), "half_sitting"),
                     description="PAL Talos (example-robot-data talos_reduced), free flyer, 32 joints",
                     verbose=False, check=False)


G1_FOOT = (0.085, 0.025)  # [m] half length, half width: the rectangle of the description's four sole spheres


def _g1(**kw) -> Robot:
    """Unitree G1 (example-robot-data ``g1_29dof_rev_1_0.urdf``, 29 joints + free flyer, 33.3 kg).

    Sole frames ``left_sole`` / ``right_sole`` are added below the ankle roll links, at the
    centre of the rectangle spanned by the description's four sole collision spheres
    (x ∈ [−0.05, 0.12] m, |y| ≤ 0.025 m, z = −0.035 m in the ankle frame). Hand contact frames
    ``left_hand_contact`` / ``right_hand_contact`` (2 cm spheres) sit 8 cm ahead of the wrist on
    the rubber hands; the wrist F/T sensor is at ``left_wrist_yaw_link``. Start posture: knees
    bent 0.4 rad, feet flat.
    """
    _no_kwargs("g1", kw)
    urdf = read_example_robot_urdf("g1_description/urdf/g1_29dof_rev_1_0.urdf")
    for side in ("left", "right"):
        urdf = add_frame(urdf, f"{side}_sole", f"{side}_ankle_roll_link", (0.035, 0.0, -0.035))
        urdf = add_frame(urdf, f"{side}_hand_contact", f"{side}_rubber_hand", (0.08, 0.0, 0.0))
    lx, ly = G1_FOOT
    feet = [Foot("left_sole", "surface", lx, ly), Foot("right_sole", "surface", lx, ly)]
    pose = {}
    for side, roll in (("left", 0.2), ("right", -0.2)):
        pose.update({f"{side}_hip_pitch_joint": -0.2, f"{side}_knee_joint": 0.4, f"{side}_ankle_pitch_joint": -0.2,
                     f"{side}_shoulder_roll_joint": roll, f"{side}_elbow_joint": 0.9})
    hands = [ContactSphere("left_hand_contact", 0.02), ContactSphere("right_hand_contact", 0.02)]
    return from_urdf(urdf, name="g1", floating_base=True, feet=feet, tool_frame="left_hand_contact", tool_radius=0.0,
                     contact_spheres=hands, ft_frame="left_wrist_yaw_link", q_home=pose,
                     description="Unitree G1 29-DoF (example-robot-data), free flyer", verbose=False, check=False)


GO2_FOOT_RADIUS = 0.022  # [m]


def _go2(**kw) -> Robot:
    """Unitree Go2 quadruped (example-robot-data ``go2.urdf``, 12 joints + free flyer, 16.1 kg).

    Point feet: each foot is a 2.2 cm sphere centred on ``FL_foot`` … ``RR_foot`` (the feet's
    contact model is a rolling sphere, :class:`tasks.PointContact` with ``radius``: the contact
    point is the sphere's lowest point, the leg may roll about it as MuJoCo's sphere does);
    start posture: the SRDF ``standing``.
    """
    _no_kwargs("go2", kw)
    path = _erd("go2_description/urdf/go2.urdf")
    feet = [Foot(f"{leg}_foot", "point", radius=GO2_FOOT_RADIUS) for leg in ("FL", "FR", "RL", "RR")]
    return from_urdf(path, name="go2", floating_base=True, feet=feet, tool_frame="FL_foot", tool_radius=0.0,
                     q_home=srdf_pose(path, _erd("go2_description/srdf/go2.srdf"), "standing"),
                     description="Unitree Go2 (example-robot-data), free flyer, rolling point feet",
                     verbose=False, check=False)


_CATALOG: dict[str, Callable[..., Robot]] = {
    "panda": _panda,
    "ur5": _ur5,
    "xarm7": _xarm7,
    "slider1d": _slider1d,
    "cartesian2d": _cartesian2d,
    "talos": _talos,
    "g1": _g1,
    "go2": _go2,
}


def _erd(relative_path: str) -> str:
    """The path of ``robots/<relative_path>`` in example-robot-data."""
    import os

    return os.path.join(example_robot_data_dir(), relative_path)


def _no_kwargs(name: str, kw: dict) -> None:
    if kw:
        raise TypeError(f"robot {name!r} takes no parameter(s) {sorted(kw)}")


def available() -> list[str]:
    """Names accepted by :func:`load`, sorted.

    Returns:
        The catalogue's robot names (``"cartesian2d"``, ``"g1"``, ``"go2"``, ``"panda"``, …).
    """
    return sorted(_CATALOG)


def load(name: str, **params: Any) -> Robot:
    """Load robot ``name`` (see :func:`available`); ``params`` go to its builder (e.g. ``mass=2.0``). A path to
    a ``.urdf`` or MJCF ``.xml`` file is loaded with :func:`robots.from_urdf` / :func:`robots.from_mjcf`
    (``params`` are theirs).

    Returns a :class:`~robots.robot.Robot` holding the pinocchio model and building MuJoCo
    models from the same description.

    Args:
        name: a catalogue name (:func:`available`: ``"panda"``, ``"ur5"``, ``"xarm7"``, ``"slider1d"``,
            ``"cartesian2d"``, ``"talos"``, ``"g1"``, ``"go2"``), or the path (``str`` or ``os.PathLike``) of a
            ``.urdf`` or MJCF ``.xml`` file.
        **params: the builder's parameters: ``mass`` [kg] (default 1.0) for ``"slider1d"``; ``m1`` and ``m2``
            [kg] (default 1.0 each) for ``"cartesian2d"``; none for the other catalogue robots; for a file, the
            keyword arguments of :func:`robots.from_urdf` / :func:`robots.from_mjcf`.

    Returns:
        The robot (pinocchio model built; MuJoCo models built on request from the same description).

    Raises:
        KeyError: when ``name`` is neither a catalogue name nor a file (the closest names are listed).
        TypeError: when ``params`` holds a parameter the robot's builder does not take.
        ValueError: when a mass in ``params`` is not finite and > 0.
        URDFError: when a ``.urdf`` file is refused (see :func:`robots.from_urdf`).
        MJCFError: when an MJCF file is refused (see :func:`robots.from_mjcf`).
        FileNotFoundError: when a path ending in ``.urdf`` or ``.xml`` is not a file.
    """
    import os

    if isinstance(name, (str, os.PathLike)) and (os.fspath(name).endswith((".urdf", ".xml")) or os.path.isfile(name)):
        if os.fspath(name).endswith(".xml"):
            from .mjcf import from_mjcf

            return from_mjcf(name, **params)
        return from_urdf(name, **params)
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
